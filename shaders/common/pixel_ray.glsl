// The ray of a full-screen pass's pixel, from the eye through the pixel in
// P-space, and where the geometry an earlier pass drew there stops it. Shared
// by the ray casters (volume/raycast.frag.glsl and
// illustration/iso_surface.frag.glsl).

uniform mat4 u_inv_view_proj;
uniform vec3 u_eye;
uniform vec4 u_viewport;  // x, y, width, height of the pass, pixels

struct PixelRay {
    vec2 uv;   // 0..1 across the pass: where the earlier pass's targets are sampled
    vec2 ndc;
    vec3 dir;  // unit, from u_eye
};

PixelRay pixel_ray() {
    PixelRay r;
    r.uv = (gl_FragCoord.xy - u_viewport.xy) / u_viewport.zw;
    r.ndc = r.uv * 2.0 - 1.0;
    vec4 far_point = u_inv_view_proj * vec4(r.ndc, 1.0, 1.0);
    r.dir = normalize(far_point.xyz / far_point.w - u_eye);
    return r;
}

// The ray parameter t (u_eye + t dir) of what was drawn at window depth
// `depth`; 1e30 where nothing was (depth 1).
float depth_to_t(PixelRay r, float depth) {
    vec4 hit = u_inv_view_proj * vec4(r.ndc, depth * 2.0 - 1.0, 1.0);
    return depth < 1.0 ? dot(hit.xyz / hit.w - u_eye, r.dir) : 1e30;
}
