// One triangle that covers the viewport, made from gl_VertexID alone: draw 3 vertices with an
// empty vertex array bound (core profile needs one) and no vertex buffer. The triangle's corners
// are (-1,-1), (3,-1), (-1,3) in clip space; outside the viewport it is clipped for free.

out vec2 v_uv;  // 0..1 across the viewport, (0,0) at the bottom left

void main() {
    vec2 p = vec2((gl_VertexID << 1) & 2, gl_VertexID & 2);  // (0,0), (2,0), (0,2)
    v_uv = p;
    gl_Position = vec4(p * 2.0 - 1.0, 0.0, 1.0);
}
