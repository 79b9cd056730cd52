// Video span (SPEC §3): opaque colour frames as slices of the volume at
// given t_C, drawn before the volume with depth. One instance per slice, a
// unit quad from gl_VertexID (triangle strip).

#include "volume/volume_space.glsl"

const int kMaxSpans = 64;

uniform mat4 u_view_proj;
uniform float u_span_t[kMaxSpans];    // t_C of each slice
uniform int u_span_layer[kMaxSpans];  // its frame in u_frames

out vec2 v_uv;
flat out int v_layer;

void main() {
    vec2 q = vec2(float(gl_VertexID & 1), float(gl_VertexID >> 1));
    v_uv = vec2(q.x, 1.0 - q.y);
    v_layer = u_span_layer[gl_InstanceID];
    gl_Position = u_view_proj * vec4(c_to_p(vec3(q, u_span_t[gl_InstanceID])), 1.0);
}
