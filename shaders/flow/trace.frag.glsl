// Streamlines: opaque, with depth. With the trace texture a 1D zebra texture
// runs along each line, shifted by the phase, so that as the phase grows the
// stripes move from the seed towards the end: in the flow's direction.

in vec3 v_colour;
in float v_s;
in float v_t;

uniform sampler1D u_zebra;  // one period, repeating
uniform bool u_textured;
uniform float u_stripes;  // periods along a line
uniform float u_phase;    // offset, periods

out vec4 frag_colour;

void main() {
    if (v_t < 0.0 || v_t > 1.0) discard;
    float shade = u_textured ? texture(u_zebra, v_s * u_stripes - u_phase).r : 1.0;
    frag_colour = vec4(v_colour * shade, 1.0);
}
