// Arrow glyphs (SPEC §3 "Glyphs"): one reference arrow mesh, indexed, drawn
// instanced; each instance puts it at a seed, turned to the space-time flow in
// P-space and scaled by its magnitude. Mesh and instances are pulled from
// storage buffers by gl_VertexID (the index) and gl_InstanceID.

// The mesh along +z from 0 to 1: position then normal, both as vec4.
layout(std430, binding = 0) readonly buffer ArrowMesh { vec4 u_mesh[]; };
// Per glyph: (position.xyz, length), (direction.xyz, 0), (colour.rgb, 0).
layout(std430, binding = 1) readonly buffer Glyphs { vec4 u_glyphs[]; };

uniform mat4 u_view_proj;
uniform vec3 u_eye;

out vec3 v_colour;
out vec3 v_normal;
out vec3 v_to_eye;

void main() {
    vec4 base = u_glyphs[3 * gl_InstanceID];
    vec3 d = u_glyphs[3 * gl_InstanceID + 1].xyz;
    v_colour = u_glyphs[3 * gl_InstanceID + 2].rgb;
    // An orthonormal frame (a, b, d) about the direction.
    vec3 helper = abs(d.y) < 0.9 ? vec3(0.0, 1.0, 0.0) : vec3(1.0, 0.0, 0.0);
    vec3 a = normalize(cross(helper, d));
    vec3 b = cross(d, a);
    vec3 local = u_mesh[2 * gl_VertexID].xyz;
    vec3 n = u_mesh[2 * gl_VertexID + 1].xyz;
    vec3 p = base.xyz + base.w * (local.x * a + local.y * b + local.z * d);
    v_normal = n.x * a + n.y * b + n.z * d;
    v_to_eye = u_eye - p;
    gl_Position = u_view_proj * vec4(p, 1.0);
}
