#pragma once

// 1D transfer functions (SPEC §3 "Volume"): field value in [0, 1] → colour and
// opacity, as a 256-entry table that becomes a 1D texture. Opacity is per
// voxel step; the ray caster corrects it for its own step length.

#include <array>
#include <cstdint>
#include <string_view>
#include <vector>

#include "vvr/config/result.hpp"
#include "vvr/config/settings.hpp"

namespace vvr::render {

struct TransferFunction {
    static constexpr int kSize = 256;
    std::array<std::array<float, 4>, kSize> rgba{};  // straight (not premultiplied) RGBA

    // The largest opacity over the entries lo..hi (inclusive): a macro-cell
    // whose values span [lo, hi] is empty under this function if this is 0.
    float max_opacity(int lo, int hi) const;

    // RGBA8 bytes, kSize × 4, for the texture.
    std::vector<std::uint8_t> rgba8() const;
};

// Piecewise linear through the points (values increasing); constant beyond the ends.
TransferFunction from_points(const std::vector<config::ControlPoint>& points);

// "grey": the whole volume, grey levels at low opacity; "objects": background
// (small object-field values) transparent, moving objects orange and opaque;
// "heat": flow magnitude, still transparent, fast red and opaque.
Result<TransferFunction> preset(std::string_view name);

// A preset's function for the stationary field: "objects" gives the same
// opacities as its moving field in blue, so what stopped stands apart from
// what moves; the other presets give their own function.
Result<TransferFunction> stationary_preset(std::string_view name);

// The settings' points if given, else its preset.
Result<TransferFunction> make_transfer_function(const config::TransferFunctionSettings& settings);

// The stationary field's: the settings' stationary_points if given, else
// the preset's stationary function.
Result<TransferFunction> make_stationary_transfer_function(
    const config::TransferFunctionSettings& settings);

// a's colours with, per entry, the larger opacity of a and b: a macro-cell
// of two fields is empty only where both functions are transparent.
TransferFunction with_max_opacity(TransferFunction a, const TransferFunction& b);

}  // namespace vvr::render
