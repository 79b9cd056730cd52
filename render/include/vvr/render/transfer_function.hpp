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
// (small object-field values) transparent, moving objects warm and opaque;
// "heat": flow magnitude, still transparent, fast red and opaque.
Result<TransferFunction> preset(std::string_view name);

// The settings' points if given, else its preset.
Result<TransferFunction> make_transfer_function(const config::TransferFunctionSettings& settings);

}  // namespace vvr::render
