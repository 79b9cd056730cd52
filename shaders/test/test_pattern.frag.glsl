// Test pattern for the render tests. Default: an exact 8-bit gradient, red = pixel x mod 256,
// green = pixel y mod 256 (y counted from the bottom), blue and alpha from u_colour. With SOLID
// defined: u_colour everywhere.

#include "common/common.glsl"

uniform vec4 u_colour;

in vec2 v_uv;
out vec4 frag_colour;

void main() {
#ifdef SOLID
    frag_colour = u_colour;
#else
    vec2 pixel = mod(floor(gl_FragCoord.xy), 256.0);
    frag_colour = vec4(unorm8(pixel.x), unorm8(pixel.y), u_colour.b, u_colour.a);
#endif
}
