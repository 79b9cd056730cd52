#pragma once

// A scalar volume for illustration (SPEC §4): a plain data set (a raw file,
// a synthetic field) or a field of the video volume. Values are floats;
// objects are where the value is at or above the iso-value, so a stroke in
// front of a surface has values below it.

#include <array>
#include <atomic>
#include <cstddef>
#include <functional>
#include <string>
#include <string_view>
#include <vector>

#include <opencv2/core.hpp>

#include "vvr/config/result.hpp"

namespace vvr::pipeline {

struct Volume {
    std::array<int, 3> dims{0, 0, 0};  // x, y, z voxels
    std::vector<float> values;         // x fastest

    Volume() = default;
    explicit Volume(std::array<int, 3> d)
        : dims(d), values(static_cast<std::size_t>(d[0]) * d[1] * d[2], 0.0f) {}

    std::size_t voxels() const { return values.size(); }
    std::size_t index(int x, int y, int z) const {
        return (static_cast<std::size_t>(z) * dims[1] + y) * dims[0] + x;
    }
    float at(int x, int y, int z) const { return values[index(x, y, z)]; }
    float& at(int x, int y, int z) { return values[index(x, y, z)]; }
    // The value at a voxel, coordinates clamped to the volume.
    float clamped(int x, int y, int z) const;
    // Trilinear; voxel centres at integer coordinates, clamped at the border.
    float sample(const cv::Vec3f& p) const;
    bool contains(const cv::Vec3f& p) const {
        return p[0] >= 0.0f && p[1] >= 0.0f && p[2] >= 0.0f && p[0] <= dims[0] - 1.0f &&
               p[1] <= dims[1] - 1.0f && p[2] <= dims[2] - 1.0f;
    }

    // Sampled from a function of the voxel's coordinates.
    static Volume from_function(std::array<int, 3> dims,
                                const std::function<float(float, float, float)>& f);
};

// A separable Gaussian of σ voxels (3σ each side), border values repeated;
// σ below 0.001 gives the volume as it is.
// `cancel`, set by another thread, ends it after the current axis (the result
// is then only partly smoothed: the caller drops it).
Volume gaussian_smooth(const Volume& v, float sigma, const std::atomic<bool>* cancel = nullptr);

enum class VoxelType { u8, u16 };
Result<VoxelType> parse_voxel_type(std::string_view text);
// "XxYxZ", each 1..4096.
Result<std::array<int, 3>> parse_dims(std::string_view text);

// A headerless file of dims voxels (x fastest, little-endian u16), scaled to
// [0, 1]. Errors name the file and say what size was expected.
Result<Volume> load_raw_volume(const std::string& path, std::array<int, 3> dims, VoxelType type);

// Built-in fields, n³ voxels, values in [0, 1], 0.5 on the named surface:
// sphere, cylinder (axis z), torus (axis z) — distance-like: 1/2 - d/n with d
// the distance to the surface — and molecule, a two-lobed field like a
// hydrogen 2p orbital's density (z² e^(-r)).
Result<Volume> synthetic_volume(std::string_view name, int n);
std::string_view synthetic_volume_names();  // "sphere, cylinder, torus, molecule"

// "synthetic:NAME" or a raw file path (then dims and type are needed).
Result<Volume> open_volume(std::string_view spec, std::array<int, 3> dims, VoxelType type,
                           int synthetic_size);

}  // namespace vvr::pipeline
