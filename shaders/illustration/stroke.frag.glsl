// Hatching strokes lit with the anisotropic line model (Banks): a line has a
// normal in every direction perpendicular to its tangent T, so its diffuse
// term is √(1 − (L·T)²) and its specular one (√(1 − (L·T)²) √(1 − (V·T)²) −
// (L·T)(V·T))ⁿ. Ink for the front- and back-facing parts is blended by N·V;
// lit parts fade towards the paper, so shadowed regions read darker. Cross-
// hatches (minimum-curvature strokes) show only where the surface turns away
// from the light (SPEC §4).

in vec3 v_position;
in vec3 v_tangent;
in vec3 v_normal;
in float v_s;
flat in int v_cross;
#ifdef VIDEO
in float v_t;
#endif

uniform vec3 u_eye;
uniform vec3 u_light;  // towards the light, unit
uniform vec3 u_ink_front;
uniform vec3 u_ink_back;
uniform vec3 u_paper;
uniform float u_cross_cos;  // cross-hatches where N·L is below this

out vec4 frag_colour;

void main() {
#ifdef VIDEO
    if (v_t < 0.0 || v_t > 1.0) discard;  // a frame outside the window
#endif
    vec3 n = normalize(v_normal);
    float nl = dot(n, u_light);
    if (v_cross == 1 && nl > u_cross_cos) discard;
    vec3 t = normalize(v_tangent);
    vec3 v = normalize(u_eye - v_position);
    float lt = dot(u_light, t);
    float vt = dot(v, t);
    float diffuse = sqrt(max(0.0, 1.0 - lt * lt));
    float specular = pow(max(0.0, diffuse * sqrt(max(0.0, 1.0 - vt * vt)) - lt * vt), 16.0);
    float lit = clamp(0.55 * diffuse * (0.5 + 0.5 * nl) + 0.35 * specular, 0.0, 1.0);
    vec3 ink = mix(u_ink_back, u_ink_front, smoothstep(-0.3, 0.3, dot(n, v)));
    // Pen pressure: strokes lighten towards their ends.
    float taper = smoothstep(0.0, 0.25, 1.0 - abs(2.0 * v_s - 1.0));
    frag_colour = vec4(mix(u_paper, mix(ink, u_paper, 0.7 * lit), 0.45 + 0.55 * taper), 1.0);
}
