// Hatching strokes (SPEC §4 "Stroke rendering"): every stroke's points one
// after the other in one storage buffer, drawn as line strips (one
// multi-draw), each vertex pulled by gl_VertexID. A stroke whose cone of
// normals faces wholly away from the eye is culled at once: its vertices go
// outside the clip volume.

// pipeline/hatching.hpp's strokes, as the renderer uploads them.
struct StrokeVertex {
    vec4 position;  // voxel coordinates, texture coordinate along the stroke
    vec4 gradient;  // ∇F (the outward normal is −∇F), w: the stroke's index
};
struct StrokeInfo {
    vec4 cone;    // mean outward normal, cosine of the cone's half-angle
    ivec4 range;  // first point, point count, cross-hatch (1), 0
};
layout(std430, binding = 0) readonly buffer Vertices { StrokeVertex u_vertices[]; };
layout(std430, binding = 1) readonly buffer Strokes { StrokeInfo u_strokes[]; };

uniform mat4 u_view_proj;
uniform float u_voxel;  // P-space length of a voxel (the box is voxels × u_voxel)
uniform vec3 u_eye;
uniform bool u_cull;    // back-face culling by the cone of normals

out vec3 v_position;  // P-space
out vec3 v_tangent;
out vec3 v_normal;
out float v_s;
flat out int v_cross;

void main() {
    StrokeVertex sv = u_vertices[gl_VertexID];
    StrokeInfo info = u_strokes[int(sv.gradient.w)];
    int first = info.range.x;
    int last = info.range.x + info.range.y - 1;
    vec3 before = u_vertices[max(gl_VertexID - 1, first)].position.xyz;
    vec3 after = u_vertices[min(gl_VertexID + 1, last)].position.xyz;
    v_position = sv.position.xyz * u_voxel;
    v_tangent = after - before;
    float g = length(sv.gradient.xyz);
    v_normal = g > 0.0 ? -sv.gradient.xyz / g : vec3(0.0);
    v_s = sv.position.w;
    v_cross = info.range.z;
    gl_Position = u_view_proj * vec4(v_position, 1.0);
    if (u_cull) {
        // Every normal within the cone faces away when the angle between its
        // axis and the view exceeds 90° plus the cone's half-angle.
        vec3 to_eye = normalize(u_eye - u_vertices[first].position.xyz * u_voxel);
        float sin_half = sqrt(max(0.0, 1.0 - info.cone.w * info.cone.w));
        if (info.cone.w > -1.0 && dot(info.cone.xyz, to_eye) < -sin_half) {
            gl_Position = vec4(2.0, 2.0, 2.0, 1.0);
        }
    }
}
