#include "vvr/render/transfer_function.hpp"

#include <algorithm>
#include <cmath>
#include <string>

namespace vvr::render {
namespace {

constexpr std::array<float, 3> kMovingOrange = {1.0f, 0.55f, 0.15f};
constexpr std::array<float, 3> kStationaryBlue = {0.2f, 0.55f, 1.0f};

// The objects preset in one hue, for a field in [0, 1] — a background
// model's 0/255 masks or |I − R|: noise and shadows below ~0.1 vanish,
// objects become opaque tubes, a little lighter where the field is strong.
TransferFunction objects_function(std::array<float, 3> c) {
    auto lighter = [&c](int i, float w) {
        return c[static_cast<std::size_t>(i)] + w * (1.0f - c[static_cast<std::size_t>(i)]);
    };
    return from_points({{0.0f, c[0], c[1], c[2], 0.0f},
                        {0.10f, c[0], c[1], c[2], 0.0f},
                        {0.20f, c[0], c[1], c[2], 0.5f},
                        {0.45f, lighter(0, 0.1f), lighter(1, 0.1f), lighter(2, 0.1f), 0.85f},
                        {1.0f, lighter(0, 0.25f), lighter(1, 0.25f), lighter(2, 0.25f), 0.9f}});
}

}  // namespace

float TransferFunction::max_opacity(int lo, int hi) const {
    lo = std::clamp(lo, 0, kSize - 1);
    hi = std::clamp(hi, 0, kSize - 1);
    float m = 0.0f;
    for (int i = lo; i <= hi; ++i) m = std::max(m, rgba[static_cast<std::size_t>(i)][3]);
    return m;
}

std::vector<std::uint8_t> TransferFunction::rgba8() const {
    std::vector<std::uint8_t> out;
    out.reserve(kSize * 4);
    for (const auto& e : rgba) {
        for (float c : e) {
            out.push_back(
                static_cast<std::uint8_t>(std::lround(std::clamp(c, 0.0f, 1.0f) * 255.0f)));
        }
    }
    return out;
}

TransferFunction from_points(const std::vector<config::ControlPoint>& points) {
    VVR_CHECK(!points.empty(), "a transfer function needs a control point");
    TransferFunction tf;
    for (int i = 0; i < TransferFunction::kSize; ++i) {
        const float v = static_cast<float>(i) / (TransferFunction::kSize - 1);
        const auto upper =
            std::find_if(points.begin(), points.end(),
                         [v](const config::ControlPoint& p) { return p.value >= v; });
        config::ControlPoint c;
        if (upper == points.begin()) {
            c = points.front();
        } else if (upper == points.end()) {
            c = points.back();
        } else {
            const auto& a = *(upper - 1);
            const auto& b = *upper;
            const float w = (v - a.value) / (b.value - a.value);
            c = {v, a.r + w * (b.r - a.r), a.g + w * (b.g - a.g), a.b + w * (b.b - a.b),
                 a.a + w * (b.a - a.a)};
        }
        tf.rgba[static_cast<std::size_t>(i)] = {c.r, c.g, c.b, c.a};
    }
    return tf;
}

Result<TransferFunction> preset(std::string_view name) {
    if (name == "grey") {
        // Every voxel visible: colour is the grey level, opacity 0.3 per
        // voxel, so a ray sees about ten frames deep: the faces read as the
        // video's space-time slices, and rays end early (PLATFORM.md: cost
        // is samples per ray).
        return from_points({{0.0f, 0.0f, 0.0f, 0.0f, 0.3f}, {1.0f, 1.0f, 1.0f, 1.0f, 0.3f}});
    }
    if (name == "objects") return objects_function(kMovingOrange);
    if (name == "heat") {
        // Flow magnitude in [0, 1] of flow_max: still transparent, slow blue,
        // fast red and opaque.
        return from_points({{0.0f, 0.0f, 0.0f, 0.0f, 0.0f},
                            {0.06f, 0.1f, 0.2f, 0.9f, 0.0f},
                            {0.15f, 0.1f, 0.4f, 1.0f, 0.3f},
                            {0.5f, 1.0f, 0.9f, 0.1f, 0.7f},
                            {1.0f, 1.0f, 0.1f, 0.05f, 1.0f}});
    }
    return usage_error("unknown transfer function preset \"" + std::string(name) +
                       "\" (expected grey, objects or heat)");
}

Result<TransferFunction> stationary_preset(std::string_view name) {
    if (name == "objects") return objects_function(kStationaryBlue);
    return preset(name);
}

Result<TransferFunction> make_transfer_function(const config::TransferFunctionSettings& settings) {
    if (!settings.points.empty()) return from_points(settings.points);
    return preset(settings.preset);
}

Result<TransferFunction> make_stationary_transfer_function(
    const config::TransferFunctionSettings& settings) {
    if (!settings.stationary_points.empty()) return from_points(settings.stationary_points);
    return stationary_preset(settings.preset);
}

TransferFunction with_max_opacity(TransferFunction a, const TransferFunction& b) {
    for (std::size_t i = 0; i < a.rgba.size(); ++i)
        a.rgba[i][3] = std::max(a.rgba[i][3], b.rgba[i][3]);
    return a;
}

}  // namespace vvr::render
