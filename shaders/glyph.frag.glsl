// Arrow glyphs: opaque, lit by a headlight so their shape reads from any side.

in vec3 v_colour;
in vec3 v_normal;
in vec3 v_to_eye;

out vec4 frag_colour;

void main() {
    float lambert = abs(dot(normalize(v_normal), normalize(v_to_eye)));
    frag_colour = vec4(v_colour * (0.35 + 0.65 * lambert), 1.0);
}
