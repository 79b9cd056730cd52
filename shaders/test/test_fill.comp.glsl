// Test compute shader: values[i] = i * u_scale + OFFSET. It carries its own #version, which the
// expander keeps (only comments may come before it).
#version 450 core

#include "common/common.glsl"

#ifndef OFFSET
#define OFFSET 0u
#endif

layout(local_size_x = 64) in;

layout(std430, binding = 0) buffer Values {
    uint values[];
};

uniform uint u_scale;

void main() {
    uint i = gl_GlobalInvocationID.x;
    if (i < uint(values.length())) values[i] = i * u_scale + OFFSET;
}
