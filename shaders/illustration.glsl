// Toon shading and silhouettes of an iso-surface (SPEC §4), shared by the
// plain-volume ray caster and the video volume's. TOON: L·N above 0.5 +
// offset takes the light tone, else the dark one (without TOON the surface
// is the light tone, paper for the plain modes). SILHOUETTE: (N·V)² below
// the threshold is black.

uniform vec3 u_light;  // towards the light, unit
uniform vec3 u_tone_light;
uniform vec3 u_tone_dark;
uniform float u_toon_offset;
uniform float u_silhouette;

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
