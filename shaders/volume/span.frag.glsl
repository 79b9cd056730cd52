// Video span: the colour frame, opaque.

uniform sampler2DArray u_frames;

in vec2 v_uv;
flat in int v_layer;

out vec4 frag_colour;

void main() { frag_colour = vec4(texture(u_frames, vec3(v_uv, float(v_layer))).rgb, 1.0); }
