#pragma once

// Where the video volume sits in space (SPEC §3 "Spaces", Eq. 1) and the
// orbit camera that looks at it. C-space (x_C, y_C, t_C) ∈ [0,1]³ addresses
// the visible volume; P-space is the physical space it is drawn in.
//
// Conventions: x_C runs along the frame's columns, y_C up its rows (row 0 is
// y_C = 1), and t_C from the NEWEST frame (0) to the oldest (1). Seen from
// the default view (in front of the horseshoe's open end) the newest frame
// is then the face on the right and reads as in the video, not mirrored, and
// time runs left to right through the horseshoe.

#include <optional>

#include <glm/glm.hpp>

#include "vvr/config/settings.hpp"

namespace vvr::render {

struct VolumeGeometry {
    config::Layout layout = config::Layout::horseshoe;
    float r_min = 1.0f;  // horseshoe radii
    float r_max = 2.0f;
    float y_s = 0.75f;    // height (y_C = 1)
    float depth = 4.71f;  // box layout: extent of t_C (the horseshoe's mid arc length)
    float width = 1.0f;   // box layout: extent of x_C (= r_max − r_min)

    glm::vec3 bounds_min() const;
    glm::vec3 bounds_max() const;
};

// y_s = 0 in the settings means: keep the frames' aspect ratio.
VolumeGeometry make_geometry(const config::RenderSettings& settings, int frame_width,
                             int frame_height);

// Eq. 1: (−r cos πt_C, y_s y_C, r sin πt_C), r = r_min + Δr x_C; the box
// layout is (width (1 − x_C), y_s y_C, depth t_C), mirrored in x so that its
// front face reads as the video from the default view, as the horseshoe's does.
glm::vec3 c_to_p(const VolumeGeometry& g, const glm::vec3& c);

// The inverse (what the ray caster evaluates per sample); std::nullopt
// outside the volume.
std::optional<glm::vec3> p_to_c(const VolumeGeometry& g, const glm::vec3& p);

// The Jacobian of c_to_p at c: the P-space images of the C-space axes
// (SPEC §3 "Flow in space-time"). Horseshoe: e_x = Δr (−cos πt, 0, sin πt),
// e_y = (0, y_s, 0), e_t = π r (sin πt, 0, cos πt); box: constant axes.
struct SpaceTimeBasis {
    glm::vec3 e_x;
    glm::vec3 e_y;
    glm::vec3 e_t;
};
SpaceTimeBasis c_to_p_basis(const VolumeGeometry& g, const glm::vec3& c);

// A C-space vector at c, in P-space: e_x v_x + e_y v_y + e_t v_t.
glm::vec3 vector_to_p(const VolumeGeometry& g, const glm::vec3& c, const glm::vec3& v_c);

// Space-time flow v = (u, v, v_t) in C-space units per frame, for frames of
// width × height pixels in a window of `frames` frames: flow (u, v) in pixels
// per frame (image rows grow downwards, y_C upwards), v_t in frames per frame
// (1: a trace moves forward in time one frame a step; t_C falls towards the
// newest frame).
glm::vec3 flow_to_c(const glm::vec2& flow_px, float vt, int width, int height, int frames);

struct Camera {
    glm::mat4 view{1.0f};
    glm::mat4 projection{1.0f};
    glm::vec3 eye{0.0f};
    glm::vec3 target{0.0f};
    float near_plane = 0.1f;
    float far_plane = 100.0f;
};

// Orbit camera around the volume's centre: azimuth about the vertical axis,
// from the layout's default view (horseshoe: from −z at its open end, the
// newest frame on the right; box: the same turned by kBoxAzimuthDeg, so the
// time axis recedes from the newest face at the front right to the oldest at
// the back left; +90 moves the eye to +x), elevation above the horizon (90:
// top view, the horseshoe's apex up); distance 0 fits the whole volume.
inline constexpr float kBoxAzimuthDeg = 50.0f;
Camera orbit_camera(const config::CameraSettings& settings, const VolumeGeometry& g, float aspect);

// Towards the light that illustrations are shaded by: from the upper left,
// over the viewer's shoulder, so it moves with the camera. Unit.
glm::vec3 headlight(const Camera& camera);

}  // namespace vvr::render
