// Hatching strokes (SPEC §4 "Stroke rendering"): every stroke's points one
// after the other in one storage buffer, drawn as line strips (one
// multi-draw), each vertex pulled by gl_VertexID. A stroke whose cone of
// normals faces wholly away from the eye is culled at once: its vertices go
// outside the clip volume.
//
// VIDEO (with LAYOUT_BOX or not): the strokes of one brick of the video
// volume, in its voxels (x, y: pixels / downsample, z: the brick's frame);
// they go to C-space with the window (flow/flow_space.glsl's frame_to_c) and on
// to P-space by Eq. 1, normals by the inverse transpose of its Jacobian.
// Their cones are in voxel space, so they are not culled.

// pipeline/hatching.hpp's PackedStrokes: a point is 4 words (x | y, z |
// texcoord as unorm16 over the volume; the outward normal, octahedral
// snorm16 × 2; the stroke's index), a stroke 3 (first point; count | cross
// << 31; the cone's axis, octahedral snorm8 × 2, and cosine, snorm16).
layout(std430, binding = 0) readonly buffer Points { uint u_points[]; };
layout(std430, binding = 1) readonly buffer Strokes { uint u_strokes[]; };

uniform vec3 u_span;  // dims − 1: unorm positions → voxels

vec3 from_octahedral(vec2 e) {
    vec3 n = vec3(e, 1.0 - abs(e.x) - abs(e.y));
    if (n.z < 0.0) n.xy = (1.0 - abs(e.yx)) * vec2(e.x >= 0.0 ? 1.0 : -1.0, e.y >= 0.0 ? 1.0 : -1.0);
    return normalize(n);
}

vec3 point_voxel(int i) {
    return vec3(unpackUnorm2x16(u_points[4 * i]), unpackUnorm2x16(u_points[4 * i + 1]).x) * u_span;
}

uniform mat4 u_view_proj;
uniform vec3 u_eye;
uniform bool u_cull;  // back-face culling by the cone of normals

#ifdef VIDEO
#include "volume/volume_space.glsl"
#include "flow/flow_space.glsl"
uniform vec2 u_cell;  // a voxel's size in x_C, y_C

out float v_t;  // t_C: outside [0, 1] the frame is not in the window

// u_end is the window's end relative to the brick's first frame.
vec3 voxel_to_c(vec3 v) {
    return frame_to_c(vec2((v.x + 0.5) * u_cell.x, 1.0 - (v.y + 0.5) * u_cell.y), v.z);
}
vec3 place(vec3 v) { return c_to_p(voxel_to_c(v)); }
// ∇F by the chain rule: voxel → C (x_C = (x + ½)·cell, y_C = 1 − (y + ½)·cell,
// t_C = (end − z − ½)/n), then C → P: ∇_P = J⁻ᵀ ∇_C.
vec3 normal_to_p(vec3 v, vec3 n) {
    vec3 c = voxel_to_c(v);
    mat3 jacobian = mat3(vector_to_p(c, vec3(1.0, 0.0, 0.0)), vector_to_p(c, vec3(0.0, 1.0, 0.0)),
                         vector_to_p(c, vec3(0.0, 0.0, 1.0)));
    vec3 gradient_c = -n * vec3(1.0 / u_cell.x, -1.0 / u_cell.y, -u_frames);
    return -normalize(transpose(inverse(jacobian)) * gradient_c);
}
#else
uniform float u_voxel;  // P-space length of a voxel (the box is voxels × u_voxel)
vec3 place(vec3 v) { return v * u_voxel; }
vec3 normal_to_p(vec3 v, vec3 n) { return n; }
#endif

out vec3 v_position;  // P-space
out vec3 v_tangent;
out vec3 v_normal;
out float v_s;
flat out int v_cross;

void main() {
    int i = gl_VertexID;
    int stroke = int(u_points[4 * i + 3]);
    int first = int(u_strokes[3 * stroke]);
    uint counted = u_strokes[3 * stroke + 1];
    int last = first + int(counted & 0x7FFFFFFFu) - 1;
    vec3 voxel = point_voxel(i);
    v_position = place(voxel);
    v_tangent = place(point_voxel(min(i + 1, last))) - place(point_voxel(max(i - 1, first)));
    v_normal = normal_to_p(voxel, from_octahedral(unpackSnorm2x16(u_points[4 * i + 2])));
#ifdef VIDEO
    v_t = voxel_to_c(voxel).z;
#endif
    v_s = unpackUnorm2x16(u_points[4 * i + 1]).y;
    v_cross = int(counted >> 31);
    gl_Position = u_view_proj * vec4(v_position, 1.0);
    if (u_cull) {
        // Every normal within the cone faces away when the angle between its
        // axis and the view exceeds 90° plus the cone's half-angle.
        uint cone = u_strokes[3 * stroke + 2];
        vec3 axis = from_octahedral(unpackSnorm4x8(cone).xy);
        float cos_half = unpackSnorm2x16(cone).y;
        // From both ends (under perspective the eye's direction changes along
        // the stroke); only a cone narrower than a hemisphere can face away.
        vec3 eye_first = normalize(u_eye - place(point_voxel(first)));
        vec3 eye_last = normalize(u_eye - place(point_voxel(last)));
        float sin_half = sqrt(max(0.0, 1.0 - cos_half * cos_half));
        if (cos_half > 0.0 && dot(axis, eye_first) < -sin_half &&
            dot(axis, eye_last) < -sin_half) {
            gl_Position = vec4(2.0, 2.0, 2.0, 1.0);
        }
    }
}
