// Streamlines (SPEC §3 "Streamlines", "Directional textured trace lines"):
// every line's vertices one after the other in one storage buffer, drawn as
// line strips (one multi-draw), each vertex pulled by gl_VertexID. Compiled
// with LAYOUT_BOX for the box layout.

#include "volume/volume_space.glsl"
#include "flow/flow_space.glsl"

// render/flow_geometry.hpp's TraceVertex.
struct TraceVertex {
    vec4 point;  // x_C, y_C, φ, texture coordinate along the line
    vec4 flow;   // (u, v) px/frame
};
layout(std430, binding = 3) readonly buffer Trace { TraceVertex u_trace[]; };

uniform mat4 u_view_proj;

out vec3 v_colour;
out float v_s;  // 0 at the seed .. 1 at the line's end
out float v_t;  // t_C: outside [0, 1] the frame is not in the window

void main() {
    TraceVertex tv = u_trace[gl_VertexID];
    vec3 c = frame_to_c(tv.point.xy, tv.point.z);
    v_colour = flow_colour(tv.flow.xy);
    v_s = tv.point.w;
    v_t = c.z;
    gl_Position = u_view_proj * vec4(c_to_p(c), 1.0);
}
