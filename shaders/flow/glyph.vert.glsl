// Arrow glyphs (SPEC §3 "Glyphs"): one reference arrow mesh, indexed, drawn
// instanced; each instance puts it at a seed, turned to the space-time flow in
// P-space and scaled by its magnitude. Mesh, instances and the shared seed
// points are pulled from storage buffers by gl_VertexID (the index) and
// gl_InstanceID. Compiled with LAYOUT_BOX for the box layout.

#include "volume/volume_space.glsl"
#include "flow/flow_space.glsl"

// The mesh along +z from 0 to 1: position then normal, both as vec4.
layout(std430, binding = 0) readonly buffer ArrowMesh { vec4 u_mesh[]; };
// render/flow_geometry.hpp's GlyphRecord.
struct GlyphRecord {
    uint seed;
    float phi;
    vec2 flow;
};
layout(std430, binding = 1) readonly buffer Glyphs { GlyphRecord u_glyphs[]; };
// (x_C, y_C) of the seed points the bricks share.
layout(std430, binding = 2) readonly buffer Seeds { vec2 u_seeds[]; };

uniform mat4 u_view_proj;
uniform vec3 u_eye;
uniform float u_length_per_flow;  // P-space length of a glyph per px/frame

// Lit per vertex: one interpolated colour is what a CPU rasteriser's
// triangle set-up can afford for thousands of small arrows.
out vec3 v_colour;

void main() {
    GlyphRecord g = u_glyphs[gl_InstanceID];
    vec3 c = frame_to_c(u_seeds[g.seed], g.phi);
    vec3 v = vector_to_p(c, flow_to_c(g.flow));
    float magnitude = length(g.flow);
    if (c.z < 0.0 || c.z > 1.0 || !(length(v) > 0.0)) {
        // Not in the window (or no direction): every vertex outside the clip volume.
        gl_Position = vec4(2.0, 2.0, 2.0, 1.0);
        v_colour = vec3(0.0);
        return;
    }
    vec3 d = normalize(v);
    // An orthonormal frame (a, b, d) about the direction.
    vec3 helper = abs(d.y) < 0.9 ? vec3(0.0, 1.0, 0.0) : vec3(1.0, 0.0, 0.0);
    vec3 a = normalize(cross(helper, d));
    vec3 b = cross(d, a);
    vec3 local = u_mesh[2 * gl_VertexID].xyz;
    vec3 n = u_mesh[2 * gl_VertexID + 1].xyz;
    vec3 p = c_to_p(c) + u_length_per_flow * magnitude * (local.x * a + local.y * b + local.z * d);
    // A headlight, from either side, so the shape reads from any view.
    float lambert = abs(dot(n.x * a + n.y * b + n.z * d, normalize(u_eye - p)));
    v_colour = flow_colour(g.flow) * (0.35 + 0.65 * lambert);
    gl_Position = u_view_proj * vec4(p, 1.0);
}
