#include "vvr/pipeline/illustration/scalar_volume.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <fstream>

#include <opencv2/core/utility.hpp>

namespace vvr::pipeline {
namespace {

// Separable Gaussian, border values repeated; one pass along `axis`.
void smooth_axis(const Volume& in, Volume& out, int axis, const std::vector<float>& kernel) {
    const int radius = static_cast<int>(kernel.size() / 2);
    const auto& d = in.dims;
    cv::parallel_for_(cv::Range(0, d[2]), [&](const cv::Range& zs) {
        for (int z = zs.start; z < zs.end; ++z)
            for (int y = 0; y < d[1]; ++y)
                for (int x = 0; x < d[0]; ++x) {
                    float sum = 0.0f;
                    for (int k = -radius; k <= radius; ++k) {
                        const float w = kernel[static_cast<std::size_t>(k + radius)];
                        sum += w * in.clamped(x + (axis == 0 ? k : 0), y + (axis == 1 ? k : 0),
                                              z + (axis == 2 ? k : 0));
                    }
                    out.at(x, y, z) = sum;
                }
    });
}

}  // namespace

Volume gaussian_smooth(const Volume& v, float sigma, const std::atomic<bool>* cancel) {
    if (sigma < 1e-3f) return v;  // less is no smoothing (and σ² would underflow)
    const int radius = std::max(1, static_cast<int>(std::ceil(3.0f * sigma)));
    std::vector<float> kernel(static_cast<std::size_t>(2 * radius + 1));
    float total = 0.0f;
    for (int k = -radius; k <= radius; ++k) {
        const float w = std::exp(-0.5f * static_cast<float>(k * k) / (sigma * sigma));
        kernel[static_cast<std::size_t>(k + radius)] = w;
        total += w;
    }
    for (float& w : kernel) w /= total;
    const auto cancelled = [cancel] { return cancel && cancel->load(std::memory_order_relaxed); };
    Volume a(v.dims), b(v.dims);
    smooth_axis(v, a, 0, kernel);
    if (cancelled()) return a;
    smooth_axis(a, b, 1, kernel);
    if (cancelled()) return b;
    smooth_axis(b, a, 2, kernel);
    return a;
}

float Volume::clamped(int x, int y, int z) const {
    x = std::clamp(x, 0, dims[0] - 1);
    y = std::clamp(y, 0, dims[1] - 1);
    z = std::clamp(z, 0, dims[2] - 1);
    return at(x, y, z);
}

float Volume::sample(const cv::Vec3f& p) const {
    const float x = std::clamp(p[0], 0.0f, dims[0] - 1.0f);
    const float y = std::clamp(p[1], 0.0f, dims[1] - 1.0f);
    const float z = std::clamp(p[2], 0.0f, dims[2] - 1.0f);
    const int x0 = std::min(static_cast<int>(x), std::max(dims[0] - 2, 0));
    const int y0 = std::min(static_cast<int>(y), std::max(dims[1] - 2, 0));
    const int z0 = std::min(static_cast<int>(z), std::max(dims[2] - 2, 0));
    const float fx = x - x0, fy = y - y0, fz = z - z0;
    const auto v = [&](int dx, int dy, int dz) { return clamped(x0 + dx, y0 + dy, z0 + dz); };
    const float c00 = v(0, 0, 0) + fx * (v(1, 0, 0) - v(0, 0, 0));
    const float c10 = v(0, 1, 0) + fx * (v(1, 1, 0) - v(0, 1, 0));
    const float c01 = v(0, 0, 1) + fx * (v(1, 0, 1) - v(0, 0, 1));
    const float c11 = v(0, 1, 1) + fx * (v(1, 1, 1) - v(0, 1, 1));
    const float c0 = c00 + fy * (c10 - c00);
    const float c1 = c01 + fy * (c11 - c01);
    return c0 + fz * (c1 - c0);
}

Volume Volume::from_function(std::array<int, 3> dims,
                             const std::function<float(float, float, float)>& f) {
    Volume v(dims);
    for (int z = 0; z < dims[2]; ++z)
        for (int y = 0; y < dims[1]; ++y)
            for (int x = 0; x < dims[0]; ++x)
                v.at(x, y, z) =
                    f(static_cast<float>(x), static_cast<float>(y), static_cast<float>(z));
    return v;
}

Result<VoxelType> parse_voxel_type(std::string_view text) {
    if (text == "u8") return VoxelType::u8;
    if (text == "u16") return VoxelType::u16;
    return usage_error("voxel type '" + std::string(text) + "': expected u8 or u16");
}

Result<std::array<int, 3>> parse_dims(std::string_view text) {
    std::array<int, 3> dims{};
    const char* p = text.data();
    const char* end = text.data() + text.size();
    for (int i = 0; i < 3; ++i) {
        const auto [next, ec] = std::from_chars(p, end, dims[static_cast<std::size_t>(i)]);
        const bool separator_ok = i == 2 ? next == end : next != end && *next == 'x';
        if (ec != std::errc() || !separator_ok || dims[static_cast<std::size_t>(i)] < 1 ||
            dims[static_cast<std::size_t>(i)] > 4096) {
            return usage_error("volume size '" + std::string(text) +
                               "': expected XxYxZ, each 1..4096 (e.g. 256x256x128)");
        }
        p = next + (i == 2 ? 0 : 1);
    }
    return dims;
}

Result<Volume> load_raw_volume(const std::string& path, std::array<int, 3> dims, VoxelType type) {
    const std::size_t bytes_per_voxel = type == VoxelType::u8 ? 1 : 2;
    Volume v(dims);
    const std::size_t expected = v.voxels() * bytes_per_voxel;
    std::error_code ec;
    const auto size = std::filesystem::file_size(path, ec);
    if (ec) return input_error(path + ": " + ec.message());
    if (size != expected) {
        return input_error(path + ": " + std::to_string(size) + " bytes, but " +
                           std::to_string(dims[0]) + "x" + std::to_string(dims[1]) + "x" +
                           std::to_string(dims[2]) + " " + (type == VoxelType::u8 ? "u8" : "u16") +
                           " voxels need " + std::to_string(expected));
    }
    std::ifstream in(path, std::ios::binary);
    std::vector<unsigned char> raw(expected);
    if (!in.read(reinterpret_cast<char*>(raw.data()), static_cast<std::streamsize>(expected))) {
        return input_error(path + ": read failed");
    }
    if (type == VoxelType::u8) {
        for (std::size_t i = 0; i < v.voxels(); ++i) v.values[i] = raw[i] / 255.0f;
    } else {
        for (std::size_t i = 0; i < v.voxels(); ++i) {
            v.values[i] = static_cast<float>(raw[2 * i] | (raw[2 * i + 1] << 8)) / 65535.0f;
        }
    }
    return v;
}

std::string_view synthetic_volume_names() { return "sphere, cylinder, torus, molecule"; }

Result<Volume> synthetic_volume(std::string_view name, int n) {
    if (n < 8 || n > 1024) {
        return usage_error("synthetic volume size " + std::to_string(n) + ": expected 8..1024");
    }
    const float c = (n - 1) / 2.0f;
    const float s = static_cast<float>(n);
    // Distance-like: 1/2 at the surface, rising by 1/n per voxel inwards.
    const auto distance_like = [&](auto signed_distance) {
        return Volume::from_function({n, n, n}, [=](float x, float y, float z) {
            return std::clamp(0.5f - signed_distance(x - c, y - c, z - c) / s, 0.0f, 1.0f);
        });
    };
    if (name == "sphere") {
        const float r = 0.3f * s;
        return distance_like(
            [=](float x, float y, float z) { return std::sqrt(x * x + y * y + z * z) - r; });
    }
    if (name == "cylinder") {
        const float r = 0.25f * s;
        return distance_like([=](float x, float y, float) { return std::hypot(x, y) - r; });
    }
    if (name == "torus") {
        const float major = 0.28f * s;
        const float minor = 0.12f * s;
        return distance_like([=](float x, float y, float z) {
            return std::hypot(std::hypot(x, y) - major, z) - minor;
        });
    }
    if (name == "molecule") {
        // |ψ_2pz|² ∝ z² e^(-r/a), largest (4a²/e²) at r = 2a on the axis.
        const float a = 0.1f * s;
        const float peak = 4.0f * a * a * std::exp(-2.0f);
        return Volume::from_function({n, n, n}, [=](float x, float y, float z) {
            const float dx = x - c, dy = y - c, dz = z - c;
            const float r = std::sqrt(dx * dx + dy * dy + dz * dz);
            return dz * dz * std::exp(-r / a) / peak;
        });
    }
    return usage_error("synthetic volume '" + std::string(name) + "': expected one of " +
                       std::string(synthetic_volume_names()));
}

Result<Volume> open_volume(std::string_view spec, std::array<int, 3> dims, VoxelType type,
                           int synthetic_size) {
    constexpr std::string_view kSynthetic = "synthetic:";
    if (spec.starts_with(kSynthetic)) {
        return synthetic_volume(spec.substr(kSynthetic.size()), synthetic_size);
    }
    if (dims[0] <= 0) {
        return usage_error("volume " + std::string(spec) +
                           ": a raw file needs its size (--dims XxYxZ)");
    }
    return load_raw_volume(std::string(spec), dims, type);
}

}  // namespace vvr::pipeline
