// Flow geometry from frame space to P-space (SPEC §3 "Flow in space-time"):
// records hold (x_C, y_C) and φ, the frame relative to the geometry's base
// frame; the window maps φ to t_C, so geometry built for a brick stays valid
// while the horseshoe advances. Include after volume/volume_space.glsl. The
// conventions match render/geometry.hpp (c_to_p_basis, flow_to_c).

uniform float u_end;        // the window's end frame, relative to the base
uniform float u_frames;     // frames in the window, n
uniform vec2 u_frame_size;  // frame width and height, pixels
uniform float u_vt;         // v_t, frames per frame
uniform int u_colour_mode;  // 0: hue by direction; 1: ramp by magnitude
uniform float u_flow_max;   // px/frame at the top of the ramp

// Frame φ's centre lies at t_C = (end − φ − 0.5) / n.
vec3 frame_to_c(vec2 xy, float phi) {
    return vec3(xy, (u_end - phi - 0.5) / u_frames);
}

// Space-time flow (u, v) px/frame and v_t in C-space units per frame; image
// rows grow downwards, y_C upwards, and t_C falls towards the newest frame.
vec3 flow_to_c(vec2 flow) {
    return vec3(flow.x / u_frame_size.x, -flow.y / u_frame_size.y, -u_vt / u_frames);
}

// A C-space vector at c in P-space: e_x v_x + e_y v_y + e_t v_t (the Jacobian
// of Eq. 1; the box's axes are constant).
vec3 vector_to_p(vec3 c, vec3 v) {
#ifdef LAYOUT_BOX
    return vec3(-u_width * v.x, u_y_s * v.y, u_depth * v.z);
#else
    float dr = u_r_max - u_r_min;
    float r = u_r_min + dr * c.x;
    float s = sin(kPi * c.z);
    float k = cos(kPi * c.z);
    return dr * vec3(-k, 0.0, s) * v.x + vec3(0.0, u_y_s, 0.0) * v.y +
           kPi * r * vec3(s, 0.0, k) * v.z;
#endif
}

// Hue by the image-plane direction (a colour wheel, as flow images are
// usually shown), or blue → red by magnitude.
vec3 flow_colour(vec2 flow) {
    if (u_colour_mode == 1) {
        float m = clamp(length(flow) / max(u_flow_max, 1e-6), 0.0, 1.0);
        return mix(vec3(0.2, 0.45, 1.0), vec3(1.0, 0.25, 0.1), m);
    }
    float h = (atan(flow.y, flow.x) + kPi) / (2.0 * kPi) * 6.0;
    vec3 rgb = clamp(abs(mod(h + vec3(0.0, 4.0, 2.0), 6.0) - 3.0) - 1.0, 0.0, 1.0);
    return rgb * 0.85 + 0.15;
}
