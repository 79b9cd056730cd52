// Middlebury .flo files and the colour-wheel visualisation.

#include "vvr/pipeline/flow/flow_io.hpp"

#include <algorithm>
#include <array>
#include <bit>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <memory>
#include <vector>

#include <opencv2/core.hpp>

namespace vvr::pipeline {
namespace {

static_assert(std::endian::native == std::endian::little,
              ".flo files are little endian; this code writes memory as it is");

constexpr float kFloTag = 202021.25f;  // "PIEH" as a little-endian float
constexpr int kMaxSide = 99999;        // the reference reader's sanity limit
constexpr float kUnknown = 1e9f;       // |u| or |v| above this: no flow known

struct FileCloser {
    void operator()(std::FILE* f) const { std::fclose(f); }
};
using File = std::unique_ptr<std::FILE, FileCloser>;

std::string system_error(const std::string& path, const char* what) {
    return path + ": " + what + ": " + std::strerror(errno);
}

}  // namespace

Status write_flo(const std::string& path, const cv::Mat& flow) {
    if (flow.type() != CV_32FC2 || flow.empty()) {
        return usage_error(path + ": cannot write flow: expected a non-empty CV_32FC2 matrix");
    }
    File f(std::fopen(path.c_str(), "wb"));
    if (!f) return input_error(system_error(path, "cannot open for writing"));
    const std::int32_t size[2] = {flow.cols, flow.rows};
    bool ok = std::fwrite(&kFloTag, sizeof kFloTag, 1, f.get()) == 1 &&
              std::fwrite(size, sizeof size, 1, f.get()) == 1;
    for (int y = 0; ok && y < flow.rows; ++y) {
        const auto n = static_cast<std::size_t>(flow.cols) * 2;
        ok = std::fwrite(flow.ptr<float>(y), sizeof(float), n, f.get()) == n;
    }
    if (!ok) return input_error(system_error(path, "write failed"));
    if (std::fclose(f.release()) != 0) return input_error(system_error(path, "write failed"));
    return {};
}

namespace {

constexpr std::size_t kFloHeader = 12;  // tag, width, height

struct FloHeader {
    int width = 0;
    int height = 0;
    std::size_t bytes = 0;  // the whole file's length
};

Result<FloHeader> parse_flo_header(std::span<const std::uint8_t> bytes, const std::string& where) {
    if (bytes.size() < sizeof(float)) {
        return input_error(where + ": not a .flo file: shorter than its 12-byte header");
    }
    float tag = 0.0f;
    std::memcpy(&tag, bytes.data(), sizeof tag);
    if (tag != kFloTag) {
        return input_error(where + ": not a .flo file: the first 4 bytes are not \"PIEH\"");
    }
    if (bytes.size() < kFloHeader) {
        return input_error(where + ": truncated .flo file: shorter than its 12-byte header");
    }
    std::int32_t size[2] = {0, 0};
    std::memcpy(size, bytes.data() + sizeof tag, sizeof size);
    const int w = size[0];
    const int h = size[1];
    if (w < 1 || h < 1 || w > kMaxSide || h > kMaxSide) {
        return input_error(where + ": implausible .flo size " + std::to_string(w) + "x" +
                           std::to_string(h) + " (expected 1.." + std::to_string(kMaxSide) +
                           " each way)");
    }
    // At most 12 + 8 * 99999² bytes: no overflow in 64 bits.
    return FloHeader{w, h,
                     kFloHeader + 8 * static_cast<std::size_t>(w) * static_cast<std::size_t>(h)};
}

}  // namespace

Result<cv::Mat> read_flo_bytes(std::span<const std::uint8_t> bytes, std::string_view name) {
    const std::string where(name);
    auto header = parse_flo_header(bytes, where);
    if (!header) return header.error();
    const int w = header->width;
    const int h = header->height;
    const std::size_t row_bytes = 8 * static_cast<std::size_t>(w);
    // The length is checked before anything is allocated.
    if (bytes.size() < header->bytes) {
        return input_error(where + ": truncated .flo file: " + std::to_string(w) + "x" +
                           std::to_string(h) + " needs " + std::to_string(header->bytes) +
                           " bytes, data ends in row " +
                           std::to_string((bytes.size() - kFloHeader) / row_bytes));
    }
    if (bytes.size() > header->bytes) {
        return input_error(where + ": .flo file longer than its " + std::to_string(w) + "x" +
                           std::to_string(h) + " header says");
    }
    cv::Mat flow(h, w, CV_32FC2);
    for (int y = 0; y < h; ++y) {
        std::memcpy(flow.ptr<float>(y),
                    bytes.data() + kFloHeader + row_bytes * static_cast<std::size_t>(y), row_bytes);
    }
    return flow;
}

Result<cv::Mat> read_flo(const std::string& path) {
    File f(std::fopen(path.c_str(), "rb"));
    if (!f) return input_error(system_error(path, "cannot open flow file"));
    // The header, then at most what it promises and one byte more (a longer file is an error):
    // a lying header or a file that never ends (a device, a pipe) is not read into memory.
    std::vector<std::uint8_t> bytes(kFloHeader);
    bytes.resize(std::fread(bytes.data(), 1, kFloHeader, f.get()));
    if (auto header = parse_flo_header(bytes, path); header.ok()) {
        std::array<std::uint8_t, 1 << 16> chunk{};
        while (bytes.size() <= header->bytes) {
            const std::size_t want = std::min(chunk.size(), header->bytes + 1 - bytes.size());
            const std::size_t n = std::fread(chunk.data(), 1, want, f.get());
            if (n == 0) break;
            bytes.insert(bytes.end(), chunk.begin(),
                         chunk.begin() + static_cast<std::ptrdiff_t>(n));
        }
    }
    if (std::ferror(f.get())) return input_error(system_error(path, "cannot read flow file"));
    return read_flo_bytes(bytes, path);
}

namespace {

// The Middlebury colour wheel: 55 hues in six ramps (red–yellow 15,
// yellow–green 6, green–cyan 4, cyan–blue 11, blue–magenta 13, magenta–red 6),
// spaced by perceptual difference. RGB in 0..1.
std::vector<std::array<float, 3>> colour_wheel() {
    struct Ramp {
        int n;
        std::array<float, 3> from, to;
    };
    const Ramp ramps[] = {
        {15, {1, 0, 0}, {1, 1, 0}}, {6, {1, 1, 0}, {0, 1, 0}},  {4, {0, 1, 0}, {0, 1, 1}},
        {11, {0, 1, 1}, {0, 0, 1}}, {13, {0, 0, 1}, {1, 0, 1}}, {6, {1, 0, 1}, {1, 0, 0}},
    };
    std::vector<std::array<float, 3>> wheel;
    for (const Ramp& r : ramps) {
        for (int i = 0; i < r.n; ++i) {
            const float t = static_cast<float>(i) / static_cast<float>(r.n);
            wheel.push_back({r.from[0] + t * (r.to[0] - r.from[0]),
                             r.from[1] + t * (r.to[1] - r.from[1]),
                             r.from[2] + t * (r.to[2] - r.from[2])});
        }
    }
    return wheel;
}

bool known(float u, float v) {
    return std::isfinite(u) && std::isfinite(v) && std::abs(u) <= kUnknown &&
           std::abs(v) <= kUnknown;
}

}  // namespace

cv::Mat flow_to_colour(const cv::Mat& flow, float max_magnitude) {
    VVR_CHECK(flow.type() == CV_32FC2, "flow must be CV_32FC2");
    static const std::vector<std::array<float, 3>> wheel = colour_wheel();
    const int ncols = static_cast<int>(wheel.size());

    float max_rad = max_magnitude;
    if (!(max_rad > 0.0f)) {
        max_rad = 0.0f;
        for (int y = 0; y < flow.rows; ++y) {
            const auto* f = flow.ptr<cv::Vec2f>(y);
            for (int x = 0; x < flow.cols; ++x) {
                if (known(f[x][0], f[x][1]))
                    max_rad = std::max(max_rad, std::hypot(f[x][0], f[x][1]));
            }
        }
        if (max_rad == 0.0f) max_rad = 1.0f;  // all zero: everything white
    }

    cv::Mat bgr(flow.size(), CV_8UC3);
    for (int y = 0; y < flow.rows; ++y) {
        const auto* f = flow.ptr<cv::Vec2f>(y);
        auto* out = bgr.ptr<cv::Vec3b>(y);
        for (int x = 0; x < flow.cols; ++x) {
            if (!known(f[x][0], f[x][1])) {
                out[x] = {0, 0, 0};
                continue;
            }
            const float u = f[x][0] / max_rad;
            const float v = f[x][1] / max_rad;
            const float rad = std::hypot(u, v);
            // Angle from −π to π with motion to the right (u > 0) at the end of
            // the wheel, i.e. red, and upwards (v < 0) at a quarter before.
            const float a = std::atan2(-v, -u) / static_cast<float>(CV_PI);
            const float fk = (a + 1.0f) / 2.0f * static_cast<float>(ncols - 1);
            const int k0 = std::min(static_cast<int>(fk), ncols - 1);
            const int k1 = (k0 + 1) % ncols;
            const float t = fk - static_cast<float>(k0);
            cv::Vec3b px;
            for (int c = 0; c < 3; ++c) {
                float col =
                    (1.0f - t) * wheel[static_cast<std::size_t>(k0)][static_cast<std::size_t>(c)] +
                    t * wheel[static_cast<std::size_t>(k1)][static_cast<std::size_t>(c)];
                // Saturation grows with the magnitude; beyond the range, darker.
                col = rad <= 1.0f ? 1.0f - rad * (1.0f - col) : col * 0.75f;
                px[2 - c] = cv::saturate_cast<std::uint8_t>(255.0f * col);  // RGB to BGR
            }
            out[x] = px;
        }
    }
    return bgr;
}

}  // namespace vvr::pipeline

namespace vvr::pipeline {

double mean_endpoint_error(const cv::Mat& flow, const cv::Mat& truth, const cv::Mat& valid) {
    VVR_CHECK(flow.type() == CV_32FC2 && truth.type() == CV_32FC2 && flow.size() == truth.size(),
              "endpoint error needs two CV_32FC2 fields of one size");
    cv::Mat channels[2];
    cv::split(flow - truth, channels);
    cv::Mat magnitude;
    cv::magnitude(channels[0], channels[1], magnitude);
    return cv::mean(magnitude, valid)[0];
}

}  // namespace vvr::pipeline
