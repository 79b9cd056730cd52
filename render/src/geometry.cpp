#include "vvr/render/geometry.hpp"

#include <algorithm>
#include <cmath>

#include <glm/gtc/matrix_transform.hpp>

namespace vvr::render {
namespace {

constexpr float kPi = 3.14159265358979f;

}  // namespace

glm::vec3 VolumeGeometry::bounds_min() const {
    if (layout == config::Layout::box) return {0.0f, 0.0f, 0.0f};
    return {-r_max, 0.0f, 0.0f};
}

glm::vec3 VolumeGeometry::bounds_max() const {
    if (layout == config::Layout::box) return {width, y_s, depth};
    return {r_max, y_s, r_max};
}

VolumeGeometry make_geometry(const config::RenderSettings& settings, int frame_width,
                             int frame_height) {
    VolumeGeometry g;
    g.layout = settings.layout;
    g.r_min = settings.horseshoe.r_min;
    g.r_max = settings.horseshoe.r_max;
    g.width = g.r_max - g.r_min;
    g.y_s = settings.horseshoe.y_s > 0.0f
                ? settings.horseshoe.y_s
                : g.width * static_cast<float>(frame_height) / static_cast<float>(frame_width);
    g.depth = kPi * 0.5f * (g.r_min + g.r_max);
    return g;
}

glm::vec3 c_to_p(const VolumeGeometry& g, const glm::vec3& c) {
    if (g.layout == config::Layout::box)
        return {g.width * (1.0f - c.x), g.y_s * c.y, g.depth * c.z};
    const float r = g.r_min + (g.r_max - g.r_min) * c.x;
    return {-r * std::cos(kPi * c.z), g.y_s * c.y, r * std::sin(kPi * c.z)};
}

std::optional<glm::vec3> p_to_c(const VolumeGeometry& g, const glm::vec3& p) {
    glm::vec3 c;
    if (g.layout == config::Layout::box) {
        c = {1.0f - p.x / g.width, p.y / g.y_s, p.z / g.depth};
    } else {
        if (p.z < 0.0f) return std::nullopt;
        const float r = std::sqrt(p.x * p.x + p.z * p.z);
        c = {(r - g.r_min) / (g.r_max - g.r_min), p.y / g.y_s, std::atan2(p.z, -p.x) / kPi};
    }
    for (int i = 0; i < 3; ++i) {
        if (!(c[i] >= 0.0f && c[i] <= 1.0f)) return std::nullopt;
    }
    return c;
}

SpaceTimeBasis c_to_p_basis(const VolumeGeometry& g, const glm::vec3& c) {
    if (g.layout == config::Layout::box) {
        return {{-g.width, 0.0f, 0.0f}, {0.0f, g.y_s, 0.0f}, {0.0f, 0.0f, g.depth}};
    }
    const float dr = g.r_max - g.r_min;
    const float r = g.r_min + dr * c.x;
    const float cs = std::cos(kPi * c.z);
    const float sn = std::sin(kPi * c.z);
    return {dr * glm::vec3(-cs, 0.0f, sn), {0.0f, g.y_s, 0.0f}, kPi * r * glm::vec3(sn, 0.0f, cs)};
}

glm::vec3 vector_to_p(const VolumeGeometry& g, const glm::vec3& c, const glm::vec3& v_c) {
    const SpaceTimeBasis b = c_to_p_basis(g, c);
    return b.e_x * v_c.x + b.e_y * v_c.y + b.e_t * v_c.z;
}

glm::vec3 flow_to_c(const glm::vec2& flow_px, float vt, int width, int height, int frames) {
    return {flow_px.x / static_cast<float>(width), -flow_px.y / static_cast<float>(height),
            -vt / static_cast<float>(frames)};
}

Camera orbit_camera(const config::CameraSettings& s, const VolumeGeometry& g, float aspect) {
    Camera cam;
    const glm::vec3 lo = g.bounds_min();
    const glm::vec3 hi = g.bounds_max();
    cam.target = 0.5f * (lo + hi) + glm::vec3(s.target[0], s.target[1], s.target[2]);
    // The bounds' sphere about the target.
    float radius = 0.0f;
    for (int corner = 0; corner < 8; ++corner) {
        const glm::vec3 c(corner & 1 ? hi.x : lo.x, corner & 2 ? hi.y : lo.y,
                          corner & 4 ? hi.z : lo.z);
        radius = std::max(radius, glm::length(c - cam.target));
    }
    const float fov = glm::radians(s.fov_deg);
    const float az =
        glm::radians(s.azimuth_deg + (g.layout == config::Layout::box ? kBoxAzimuthDeg : 0.0f));
    const float el = glm::radians(s.elevation_deg);
    const glm::vec3 dir(std::sin(az) * std::cos(el), std::sin(el), -std::cos(az) * std::cos(el));
    // Looking straight down, "up" on screen is the horseshoe's far side.
    const glm::vec3 up = std::abs(std::cos(el)) < 1e-4f
                             ? glm::vec3(std::sin(az), 0.0f, -std::cos(az)) * -std::sin(el)
                             : glm::vec3(0.0f, 1.0f, 0.0f);
    auto place = [&](float distance) {
        cam.eye = cam.target + distance * dir;
        cam.view = glm::lookAt(cam.eye, cam.target, up);
        cam.near_plane = std::max(1e-3f, distance - 1.5f * radius);
        cam.far_plane = distance + 1.5f * radius;
        cam.projection = glm::perspective(fov, aspect, cam.near_plane, cam.far_plane);
    };
    if (s.distance > 0.0f) {
        place(s.distance);
        return cam;
    }
    // Fit: the nearest distance at which every corner of the bounds projects
    // inside 90% of the view. The bounding sphere's distance always fits.
    const float half = std::min(fov, 2.0f * std::atan(std::tan(0.5f * fov) * aspect)) * 0.5f;
    float far = radius / std::sin(half);
    float near = 0.0f;
    auto fits = [&](float distance) {
        const glm::vec3 eye = cam.target + distance * dir;
        const glm::mat4 vp = glm::perspective(fov, aspect, 1e-3f, distance + 2.0f * radius) *
                             glm::lookAt(eye, cam.target, up);
        for (int corner = 0; corner < 8; ++corner) {
            const glm::vec4 c = vp * glm::vec4(corner & 1 ? hi.x : lo.x, corner & 2 ? hi.y : lo.y,
                                               corner & 4 ? hi.z : lo.z, 1.0f);
            if (c.w <= 0.0f || std::abs(c.x / c.w) > 0.9f || std::abs(c.y / c.w) > 0.9f) {
                return false;
            }
        }
        return true;
    };
    for (int i = 0; i < 40; ++i) {
        const float mid = 0.5f * (near + far);
        (fits(mid) ? far : near) = mid;
    }
    place(far);
    return cam;
}

glm::vec3 headlight(const Camera& camera) {
    // View space: x right, y up, z towards the viewer.
    const glm::mat3 to_world = glm::transpose(glm::mat3(camera.view));
    return glm::normalize(to_world * glm::vec3(-0.45f, 0.55f, 0.70f));
}

}  // namespace vvr::render
