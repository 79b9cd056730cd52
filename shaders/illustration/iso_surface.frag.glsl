// The iso-surface of a plain volume, ray cast in its box (SPEC §4 "Toon
// shading", "Silhouettes"): the first sample at or above the iso-value,
// refined by bisection; the normal is the negated gradient of the field
// (central differences), shaded by illustration.glsl. Strokes drawn before
// (colour and depth) show where they are in front of the surface, or where
// no surface is.

#include "common/pixel_ray.glsl"
#include "illustration/illustration.glsl"

uniform sampler3D u_volume;
uniform vec3 u_dims;   // voxels per axis
uniform float u_step;  // along the ray, P-space

// Empty-space skipping with the pyramid (SPEC §4): per region of
// u_skip_cells³ cells its quantised min and max; a region whose max is below
// the iso-value holds no surface, and the ray jumps to where it leaves it.
uniform sampler3D u_skip;
uniform vec3 u_skip_dims;
uniform float u_skip_cells;
uniform vec2 u_skip_range;  // the values 0 and 255 stand for

uniform sampler2D u_stroke_colour;  // background where no stroke
uniform sampler2D u_stroke_depth;   // 1: no stroke

out vec4 frag_colour;

// P-space → texture coordinates: voxel centres at (i + 0.5) / n.
vec3 to_texture(vec3 p) { return (p / u_voxel + 0.5) / u_dims; }
float value_at(vec3 p) { return texture(u_volume, to_texture(p)).r; }

void main() {
    PixelRay ray = pixel_ray();
    vec3 dir = ray.dir;
    vec3 stroke = texture(u_stroke_colour, ray.uv).rgb;
    float t_stroke = depth_to_t(ray, texture(u_stroke_depth, ray.uv).r);

    // The box from voxel 0 to voxel n − 1.
    vec3 box = (u_dims - 1.0) * u_voxel;
    vec3 inv = 1.0 / dir;
    vec3 t0 = (vec3(0.0) - u_eye) * inv;
    vec3 t1 = (box - u_eye) * inv;
    vec3 near_t = min(t0, t1);
    vec3 far_t = max(t0, t1);
    float t_in = max(max(max(near_t.x, near_t.y), near_t.z), 0.0);
    float t_out = min(min(min(far_t.x, far_t.y), far_t.z), t_stroke);

    float hit = -1.0;
    float t_prev = t_in;
    float region = u_skip_cells * u_voxel;  // P-space side of a region
    for (float t = t_in; t <= t_out;) {
        vec3 p = u_eye + t * dir;
        vec3 cell = floor(p / region);
        float vmax = mix(u_skip_range.x, u_skip_range.y,
                         texture(u_skip, (cell + 0.5) / u_skip_dims).g);
        if (vmax < u_iso) {
            // To the region's far side along the ray (a step length, no
            // branch around the sampling for llvmpipe to take both of).
            vec3 bound = (cell + step(0.0, dir)) * region;
            vec3 leave = (bound - u_eye) * inv;
            t_prev = t;
            t = max(t + u_step, min(min(leave.x, leave.y), leave.z) + 1e-4 * u_voxel);
            continue;
        }
        if (value_at(p) >= u_iso) {
            hit = t;
            break;
        }
        t_prev = t;
        t += u_step;
    }
    if (hit < 0.0) {
        frag_colour = vec4(stroke, 1.0);
        return;
    }
    frag_colour = vec4(illustrate_crossing(u_eye, dir, t_prev, hit), 1.0);
}
