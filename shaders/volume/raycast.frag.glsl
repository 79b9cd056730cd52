// Ray casting of the video volume (SPEC §3 "Volume", "Compositing"): one ray
// per pixel through the horseshoe (or box), sampled only where it crosses the
// shell, front-to-back with early termination, stopping at the opaque
// geometry drawn before (video span), which it is composited over.
//
// Defines: LAYOUT_BOX (else horseshoe), SKIP_EMPTY (macro-cell distance field),
// TWO_FIELDS (the volume's red channel is the moving field, green the
// stationary one, each with its own transfer function; the stronger wins),
// ISO_SURFACE (with TOON and/or SILHOUETTE): instead of the transfer
// function's volume, the field's iso-surface (SPEC §4) — the first sample at
// or above u_iso, refined by bisection, its normal the negated P-space
// gradient (central differences through p_to_c), shaded by
// illustration/illustration.glsl.
// llvmpipe evaluates both sides of an if, so skipping is a step length, not a
// branch around the sampling.

#include "volume/volume_space.glsl"
#include "common/pixel_ray.glsl"
#ifdef ISO_SURFACE
#include "illustration/illustration.glsl"
#endif

uniform sampler3D u_volume;  // scalar field; frames along z as a ring (REPEAT)
uniform float u_z0;          // texture z of the newest frame's newer edge (t_C = 0)
uniform float u_z_per_t;     // visible frames / ring frames: texture z per unit t_C
uniform sampler1D u_tf;      // premultiplied RGBA, opacity corrected for u_step
#ifdef TWO_FIELDS
uniform sampler1D u_tf_stationary;  // ... for the green channel
#endif

uniform sampler2D u_geom_colour;  // the opaque pass: colour (background where empty)
uniform sampler2D u_geom_depth;   // ... and depth (1: nothing drawn)

uniform float u_step;   // sample spacing in P-space
uniform float u_early;  // stop once this opacity is reached

#ifdef SKIP_EMPTY
uniform sampler3D u_skip;      // per macro-cell: Chebyshev distance to a non-empty cell
uniform vec3 u_skip_scale;     // volume texture coordinates → macro-cell texture coordinates
uniform float u_skip_length;   // P-space length one macro-cell covers at least
#endif

out vec4 frag_colour;

// Frames at the window's ends: the ring's linear filter would blend the
// newest frame with the oldest across the wrap, so t_C stays within the
// centres of the first and last frames.
uniform vec2 u_t_range;

vec3 to_texture(vec3 c) {
    return vec3(c.x, 1.0 - c.y, u_z0 - clamp(c.z, u_t_range.x, u_t_range.y) * u_z_per_t);
}

// The iso-surface's field: a one-channel volume reads 0 in green, so this is
// its value, and for the two fields the surface of both.
float value_at(vec3 p) {
    vec2 v = texture(u_volume, to_texture(p_to_c(p))).rg;
    return max(v.r, v.g);
}

void main() {
    PixelRay ray = pixel_ray();
    vec3 dir = ray.dir;
    vec3 behind = texture(u_geom_colour, ray.uv).rgb;
    float t_geometry = depth_to_t(ray, texture(u_geom_depth, ray.uv).r);

    vec2 parts[2];
    shell_intervals(u_eye, dir, parts[0], parts[1]);

#ifdef ISO_SURFACE
    float t_hit = -1.0;
    float t_prev = 0.0;
    for (int i = 0; i < 2 && t_hit < 0.0; ++i) {
        float t_end = min(parts[i].y, t_geometry);
        t_prev = parts[i].x;
        for (float t = parts[i].x + 0.5 * u_step; t < t_end; t += u_step) {
            if (value_at(u_eye + t * dir) >= u_iso) {
                t_hit = t;
                break;
            }
            t_prev = t;
        }
    }
    if (t_hit < 0.0) {
        frag_colour = vec4(behind, 1.0);
        return;
    }
    frag_colour = vec4(illustrate_crossing(u_eye, dir, t_prev, t_hit), 1.0);
    return;
#endif

    vec4 sum = vec4(0.0);
    for (int i = 0; i < 2; ++i) {
        float t_end = min(parts[i].y, t_geometry);
        for (float t = parts[i].x + 0.5 * u_step; t < t_end && sum.a < u_early;) {
            vec3 tc = to_texture(p_to_c(u_eye + t * dir));
#ifdef TWO_FIELDS
            vec2 v = texture(u_volume, tc).rg;
            vec4 s = texture(u_tf, v.r);
            vec4 q = texture(u_tf_stationary, v.g);
            s = q.a > s.a ? q : s;
#else
            vec4 s = texture(u_tf, texture(u_volume, tc).r);
#endif
            sum += (1.0 - sum.a) * s;
#ifdef SKIP_EMPTY
            float cells = texture(u_skip, tc * u_skip_scale).r * 255.0;
            t += max(u_step, (cells - 1.0) * u_skip_length);
#else
            t += u_step;
#endif
        }
    }
    // A ray that stopped early is as good as opaque: renormalise instead of
    // blending the last few percent of what is behind.
    if (sum.a >= u_early) sum = vec4(sum.rgb / sum.a, 1.0);
    frag_colour = vec4(sum.rgb + (1.0 - sum.a) * behind, 1.0);
}
