// C-space ↔ P-space (SPEC §3, Eq. 1) and the ray's way through the volume's
// shell. Compiled with LAYOUT_BOX defined for the undistorted box layout,
// without it for the horseshoe. The conventions match render/geometry.hpp:
// t_C runs from the newest frame (0) to the oldest (1); the box is mirrored in x.

const float kPi = 3.14159265358979;

uniform float u_r_min;  // horseshoe radii
uniform float u_r_max;
uniform float u_y_s;    // height
uniform float u_width;  // box: extent of x_C
uniform float u_depth;  // box: extent of t_C

vec3 c_to_p(vec3 c) {
#ifdef LAYOUT_BOX
    return vec3(u_width * (1.0 - c.x), u_y_s * c.y, u_depth * c.z);
#else
    float r = u_r_min + (u_r_max - u_r_min) * c.x;
    return vec3(-r * cos(kPi * c.z), u_y_s * c.y, r * sin(kPi * c.z));
#endif
}

// The inverse of Eq. 1 per sample; callers clip to the shell first, so no
// range test here.
vec3 p_to_c(vec3 p) {
#ifdef LAYOUT_BOX
    return vec3(1.0 - p.x / u_width, p.y / u_y_s, p.z / u_depth);
#else
    float r = length(p.xz);
    return vec3((r - u_r_min) / (u_r_max - u_r_min), p.y / u_y_s, atan(p.z, -p.x) / kPi);
#endif
}

// Ray parameter interval [t0, t1] inside the slab lo <= o + t d <= hi on one axis.
vec2 slab(float o, float d, float lo, float hi) {
    float inv = 1.0 / (abs(d) > 1e-12 ? d : 1e-12);
    float a = (lo - o) * inv;
    float b = (hi - o) * inv;
    return vec2(min(a, b), max(a, b));
}

// The parts of the ray o + t d (t >= 0) inside the volume: up to two
// intervals (the horseshoe's inner cylinder can split a ray). An empty
// interval has t0 >= t1.
void shell_intervals(vec3 o, vec3 d, out vec2 first, out vec2 second) {
#ifdef LAYOUT_BOX
    vec2 x = slab(o.x, d.x, 0.0, u_width);
    vec2 y = slab(o.y, d.y, 0.0, u_y_s);
    vec2 z = slab(o.z, d.z, 0.0, u_depth);
    first = vec2(max(max(x.x, y.x), max(z.x, 0.0)), min(min(x.y, y.y), z.y));
    second = vec2(0.0);
#else
    // Outer cylinder r <= r_max about the y axis.
    float a = dot(d.xz, d.xz);
    float b = dot(o.xz, d.xz);
    float c_out = dot(o.xz, o.xz) - u_r_max * u_r_max;
    float disc_out = b * b - a * c_out;
    float s_out = sqrt(max(disc_out, 0.0));
    vec2 outer = disc_out > 0.0 ? vec2(-b - s_out, -b + s_out) / a : vec2(1.0, 0.0);
    // Height slab and the half-space z >= 0 (θ in [0, π]).
    vec2 y = slab(o.y, d.y, 0.0, u_y_s);
    vec2 z = d.z > 0.0 ? vec2(-o.z / d.z, 1e30) : (d.z < 0.0 ? vec2(-1e30, -o.z / d.z)
                                                             : (o.z >= 0.0 ? vec2(-1e30, 1e30)
                                                                           : vec2(1.0, 0.0)));
    vec2 whole = vec2(max(max(outer.x, y.x), max(z.x, 0.0)), min(min(outer.y, y.y), z.y));
    // Remove the inner cylinder r < r_min.
    float c_in = dot(o.xz, o.xz) - u_r_min * u_r_min;
    float disc_in = b * b - a * c_in;
    float s_in = sqrt(max(disc_in, 0.0));
    vec2 inner = disc_in > 0.0 ? vec2(-b - s_in, -b + s_in) / a : vec2(1e30, 1e30);
    first = vec2(whole.x, min(whole.y, inner.x));
    second = vec2(max(whole.x, inner.y), whole.y);
#endif
}
