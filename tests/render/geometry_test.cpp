#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>

#include "vvr/render/geometry.hpp"

namespace vvr::render {
namespace {

constexpr float kPi = 3.14159265358979f;

VolumeGeometry geometry(config::Layout layout) {
    config::RenderSettings s;
    s.layout = layout;
    return make_geometry(s, 384, 288);
}

glm::vec2 project(const Camera& cam, const glm::vec3& p) {
    const glm::vec4 clip = cam.projection * cam.view * glm::vec4(p, 1.0f);
    return glm::vec2(clip) / clip.w;
}

TEST(Geometry, HeightKeepsTheFramesAspect) {
    const VolumeGeometry g = geometry(config::Layout::horseshoe);
    EXPECT_FLOAT_EQ(g.y_s, (g.r_max - g.r_min) * 288.0f / 384.0f);
    config::RenderSettings s;
    s.horseshoe.y_s = 2.5f;
    EXPECT_FLOAT_EQ(make_geometry(s, 384, 288).y_s, 2.5f);
}

TEST(Geometry, EquationOneAtKnownPoints) {
    const VolumeGeometry g = geometry(config::Layout::horseshoe);
    auto near = [](glm::vec3 a, glm::vec3 b) { return glm::length(a - b) < 1e-5f; };
    EXPECT_TRUE(near(c_to_p(g, {0, 0, 0}), {-g.r_min, 0, 0}));
    EXPECT_TRUE(near(c_to_p(g, {1, 0, 0}), {-g.r_max, 0, 0}));
    EXPECT_TRUE(near(c_to_p(g, {1, 1, 0.5f}), {0, g.y_s, g.r_max}));
    EXPECT_TRUE(near(c_to_p(g, {0, 0, 1}), {g.r_min, 0, 0}));
    const glm::vec3 p = c_to_p(g, {0.5f, 0.25f, 0.25f});
    const float r = 0.5f * (g.r_min + g.r_max);
    EXPECT_TRUE(near(p, {-r * std::cos(kPi / 4), 0.25f * g.y_s, r * std::sin(kPi / 4)}));
}

TEST(Geometry, InverseRoundTripsAndRejectsOutside) {
    std::mt19937 rng(3);
    std::uniform_real_distribution<float> unit(0.0f, 1.0f);
    for (const auto layout : {config::Layout::horseshoe, config::Layout::box}) {
        const VolumeGeometry g = geometry(layout);
        for (int i = 0; i < 1000; ++i) {
            const glm::vec3 c(unit(rng), unit(rng), unit(rng));
            const auto back = p_to_c(g, c_to_p(g, c));
            ASSERT_TRUE(back.has_value());
            EXPECT_LT(glm::length(*back - c), 1e-4f);
        }
        EXPECT_FALSE(p_to_c(g, {0.0f, -0.1f, 0.5f}).has_value());  // below the volume
    }
    const VolumeGeometry g = geometry(config::Layout::horseshoe);
    EXPECT_FALSE(p_to_c(g, {0.0f, 0.1f, 0.5f * g.r_min}).has_value());  // inside r_min
    EXPECT_FALSE(p_to_c(g, {0.0f, 0.1f, 1.1f * g.r_max}).has_value());  // beyond r_max
    EXPECT_FALSE(p_to_c(g, {-1.5f, 0.1f, -0.1f}).has_value());          // z < 0
}

// SPEC §3: the basis is the derivative of Eq. 1; central differences in
// double precision of the same mapping agree to float rounding.
TEST(Geometry, SpaceTimeBasisIsTheJacobianOfEquationOne) {
    for (const auto layout : {vvr::config::Layout::horseshoe, vvr::config::Layout::box}) {
        vvr::config::RenderSettings s;
        s.layout = layout;
        s.horseshoe = {0.7f, 2.3f, 0.9f};
        const VolumeGeometry g = make_geometry(s, 384, 288);
        const auto p_of = [&](double x, double y, double t) {
            if (layout == vvr::config::Layout::box) {
                return glm::dvec3(g.width * (1.0 - x), g.y_s * y, g.depth * t);
            }
            const double r = g.r_min + (g.r_max - g.r_min) * x;
            return glm::dvec3(-r * std::cos(std::numbers::pi * t), g.y_s * y,
                              r * std::sin(std::numbers::pi * t));
        };
        double worst = 0.0;
        for (int i = 0; i <= 10; ++i) {
            for (int j = 0; j <= 4; ++j) {
                for (int k = 0; k <= 20; ++k) {
                    const glm::dvec3 c(i / 10.0, j / 4.0, k / 20.0);
                    const SpaceTimeBasis b = c_to_p_basis(g, glm::vec3(c));
                    const double h = 1e-6;
                    const glm::dvec3 fd[3] = {
                        (p_of(c.x + h, c.y, c.z) - p_of(c.x - h, c.y, c.z)) / (2 * h),
                        (p_of(c.x, c.y + h, c.z) - p_of(c.x, c.y - h, c.z)) / (2 * h),
                        (p_of(c.x, c.y, c.z + h) - p_of(c.x, c.y, c.z - h)) / (2 * h)};
                    const glm::vec3 analytic[3] = {b.e_x, b.e_y, b.e_t};
                    for (int a = 0; a < 3; ++a) {
                        worst = std::max(worst, glm::length(fd[a] - glm::dvec3(analytic[a])));
                    }
                    // c_to_p agrees with the reference mapping too.
                    worst = std::max(worst, glm::length(p_of(c.x, c.y, c.z) -
                                                        glm::dvec3(c_to_p(g, glm::vec3(c)))));
                }
            }
        }
        EXPECT_LT(worst, 2e-5) << (layout == vvr::config::Layout::box ? "box" : "horseshoe");
    }
}

TEST(Geometry, FlowGoesToCSpaceThenAlongTheBasis) {
    // 3.84 px/frame right and 2.88 px/frame down in a 384×288 frame: 1% of
    // the width and −1% of the height (y_C points up); v_t 2 frames/frame in
    // a 100-frame window is −0.02 (towards the newest frame).
    const glm::vec3 v = flow_to_c({3.84f, 2.88f}, 2.0f, 384, 288, 100);
    EXPECT_NEAR(v.x, 0.01f, 1e-7f);
    EXPECT_NEAR(v.y, -0.01f, 1e-7f);
    EXPECT_NEAR(v.z, -0.02f, 1e-7f);
    vvr::config::RenderSettings s;
    const VolumeGeometry g = make_geometry(s, 384, 288);
    // At the newest frame (t_C = 0) of the horseshoe: e_x = Δr (−1, 0, 0),
    // e_t = π r (0, 0, 1) with r = 1.5 at x_C = 0.5.
    const glm::vec3 c(0.5f, 0.5f, 0.0f);
    const glm::vec3 p = vector_to_p(g, c, {1.0f, 0.0f, 0.0f});
    EXPECT_NEAR(p.x, -(g.r_max - g.r_min), 1e-6f);
    const glm::vec3 t = vector_to_p(g, c, {0.0f, 0.0f, 1.0f});
    EXPECT_NEAR(t.z, 3.14159265f * 1.5f, 1e-5f);
    EXPECT_NEAR(t.x, 0.0f, 1e-6f);
}

TEST(Camera, AutomaticDistanceShowsTheWholeVolume) {
    config::CameraSettings off_centre;
    off_centre.target = {0.8f, -0.2f, 1.5f};
    for (const auto& settings : {config::CameraSettings{}, off_centre}) {
        for (const auto layout : {config::Layout::horseshoe, config::Layout::box}) {
            const VolumeGeometry g = geometry(layout);
            const Camera cam = orbit_camera(settings, g, 800.0f / 600.0f);
            const glm::vec3 centre = 0.5f * (g.bounds_min() + g.bounds_max());
            EXPECT_LT(
                glm::length(cam.target - centre -
                            glm::vec3(settings.target[0], settings.target[1], settings.target[2])),
                1e-5f);
            const glm::vec3 lo = g.bounds_min();
            const glm::vec3 hi = g.bounds_max();
            for (int corner = 0; corner < 8; ++corner) {
                const glm::vec3 p(corner & 1 ? hi.x : lo.x, corner & 2 ? hi.y : lo.y,
                                  corner & 4 ? hi.z : lo.z);
                const glm::vec2 ndc = project(cam, p);
                EXPECT_LT(std::abs(ndc.x), 1.0f) << corner;
                EXPECT_LT(std::abs(ndc.y), 1.0f) << corner;
            }
            EXPECT_LT(glm::length(project(cam, cam.target)), 1e-5f);
        }
    }
}

TEST(Camera, DefaultViewPutsTheNewestFrameOnTheRightUnmirrored) {
    const VolumeGeometry g = geometry(config::Layout::horseshoe);
    const Camera cam = orbit_camera(config::CameraSettings{}, g, 4.0f / 3.0f);
    const glm::vec2 newest_left = project(cam, c_to_p(g, {0.0f, 0.5f, 0.0f}));
    const glm::vec2 newest_right = project(cam, c_to_p(g, {1.0f, 0.5f, 0.0f}));
    const glm::vec2 oldest = project(cam, c_to_p(g, {0.5f, 0.5f, 1.0f}));
    EXPECT_GT(newest_left.x, 0.0f);
    EXPECT_GT(oldest.x * -1.0f, 0.0f);
    EXPECT_LT(newest_left.x, newest_right.x);  // x_C grows to the right: not mirrored
    const glm::vec2 top = project(cam, c_to_p(g, {0.5f, 1.0f, 0.0f}));
    const glm::vec2 bottom = project(cam, c_to_p(g, {0.5f, 0.0f, 0.0f}));
    EXPECT_GT(top.y, bottom.y);
    // The box's front face reads the same way.
    const VolumeGeometry box = geometry(config::Layout::box);
    const Camera box_cam = orbit_camera(config::CameraSettings{}, box, 4.0f / 3.0f);
    EXPECT_LT(project(box_cam, c_to_p(box, {0.0f, 0.5f, 0.0f})).x,
              project(box_cam, c_to_p(box, {1.0f, 0.5f, 0.0f})).x);
    // ... seen three quarters on: the time axis runs from the newest face on
    // the right to the oldest on the left, and the newest face is the nearer.
    const glm::vec3 newest_face = c_to_p(box, {0.5f, 0.5f, 0.0f});
    const glm::vec3 oldest_face = c_to_p(box, {0.5f, 0.5f, 1.0f});
    EXPECT_GT(project(box_cam, newest_face).x, project(box_cam, oldest_face).x + 0.3f);
    EXPECT_LT(glm::length(newest_face - box_cam.eye), glm::length(oldest_face - box_cam.eye));
}

TEST(Camera, TopViewShowsTheApexUp) {
    const VolumeGeometry g = geometry(config::Layout::horseshoe);
    config::CameraSettings s;
    s.elevation_deg = 90.0f;
    const Camera cam = orbit_camera(s, g, 1.0f);
    const glm::vec2 apex = project(cam, c_to_p(g, {1.0f, 0.0f, 0.5f}));
    const glm::vec2 newest = project(cam, c_to_p(g, {1.0f, 0.0f, 0.0f}));
    const glm::vec2 oldest = project(cam, c_to_p(g, {1.0f, 0.0f, 1.0f}));
    EXPECT_GT(apex.y, newest.y);
    EXPECT_GT(newest.x, oldest.x);  // newest on the right, as in the default view
    EXPECT_NEAR(newest.y, oldest.y, 1e-4f);
}

}  // namespace
}  // namespace vvr::render
