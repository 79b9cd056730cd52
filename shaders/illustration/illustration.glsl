// Toon shading and silhouettes of an iso-surface (SPEC §4), shared by the
// plain-volume ray caster and the video volume's. TOON: L·N above 0.5 +
// offset takes the light tone, else the dark one (without TOON the surface
// is the light tone, paper for the plain modes). SILHOUETTE: (N·V)² below
// the threshold is black. The including shader defines value_at().

uniform vec3 u_light;  // towards the light, unit
uniform vec3 u_tone_light;
uniform vec3 u_tone_dark;
uniform float u_toon_offset;
uniform float u_silhouette;
uniform float u_iso;
uniform float u_voxel;  // P-space length of a voxel (gradient step, texture coordinates, box)

// The field at P-space p (defined by the including shader).
float value_at(vec3 p);

// n: the outward normal (−∇F normalised); to_eye: unit, from the surface to the eye.
vec3 illustrate(vec3 n, vec3 to_eye) {
    vec3 colour = u_tone_light;
#ifdef TOON
    colour = dot(u_light, n) > 0.5 + u_toon_offset ? u_tone_light : u_tone_dark;
#endif
#ifdef SILHOUETTE
    float nv = dot(n, to_eye);
    if (nv * nv < u_silhouette) colour = vec3(0.0);
#endif
    return colour;
}

// The surface where the ray o + t dir crosses u_iso between t_below (a sample
// below) and t_above (the first at or above), refined by bisection and shaded
// with the negated gradient (central differences) as its normal. Called after
// the march: llvmpipe would run the refinement for every lane of every step.
vec3 illustrate_crossing(vec3 o, vec3 dir, float t_below, float t_above) {
    for (int i = 0; i < 6; ++i) {
        float mid = 0.5 * (t_below + t_above);
        if (value_at(o + mid * dir) >= u_iso) t_above = mid;
        else t_below = mid;
    }
    vec3 p = o + t_above * dir;
    vec3 e = vec3(u_voxel, 0.0, 0.0);
    vec3 g = vec3(value_at(p + e.xyy) - value_at(p - e.xyy), value_at(p + e.yxy) - value_at(p - e.yxy),
                  value_at(p + e.yyx) - value_at(p - e.yyx));
    vec3 n = length(g) > 0.0 ? -normalize(g) : -dir;
    return illustrate(n, -dir);
}
