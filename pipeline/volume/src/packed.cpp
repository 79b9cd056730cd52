#include "vvr/pipeline/volume/packed.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>

#include <opencv2/imgproc.hpp>

#include "vvr/config/result.hpp"

namespace vvr::pipeline {

namespace {

// PackBits: a control byte c < 128 is followed by c + 1 literal bytes; c > 128
// by one byte repeated 257 − c times (2…128).
constexpr std::size_t kMaxRun = 128;

void pack_bits(const std::uint8_t* in, std::size_t n, std::vector<std::uint8_t>& out) {
    std::size_t i = 0;
    std::size_t literal = 0;  // start of the literal bytes not yet written
    auto flush_literal = [&](std::size_t end) {
        while (literal < end) {
            const std::size_t count = std::min(kMaxRun, end - literal);
            out.push_back(static_cast<std::uint8_t>(count - 1));
            out.insert(out.end(), in + literal, in + literal + count);
            literal += count;
        }
    };
    while (i < n) {
        std::size_t run = 1;
        while (i + run < n && run < kMaxRun && in[i + run] == in[i]) ++run;
        // A run of two inside literals saves nothing: it stays literal.
        if (run >= 3 || (run == 2 && literal == i)) {
            flush_literal(i);
            out.push_back(static_cast<std::uint8_t>(257 - run));
            out.push_back(in[i]);
            i += run;
            literal = i;
        } else {
            i += run;
        }
    }
    flush_literal(n);
}

void unpack_bits(const std::vector<std::uint8_t>& in, std::uint8_t* out, std::size_t n) {
    std::size_t o = 0;
    std::size_t i = 0;
    while (i < in.size()) {
        const std::uint8_t c = in[i++];
        if (c < 128) {
            const std::size_t count = std::size_t{c} + 1;
            VVR_CHECK(i + count <= in.size() && o + count <= n, "packed mask: literal overruns");
            std::memcpy(out + o, in.data() + i, count);
            i += count;
            o += count;
        } else {
            const std::size_t count = 257u - c;
            VVR_CHECK(c != 128 && i < in.size() && o + count <= n, "packed mask: run overruns");
            std::memset(out + o, in[i++], count);
            o += count;
        }
    }
    VVR_CHECK(o == n, "packed mask: fewer bytes than pixels");
}

}  // namespace

PackedMask PackedMask::pack(const cv::Mat& mask) {
    PackedMask p;
    if (mask.empty()) return p;
    VVR_CHECK(mask.type() == CV_8UC1, "packed mask: expected CV_8UC1");
    p.size_ = mask.size();
    const cv::Mat dense = mask.isContinuous() ? mask : mask.clone();
    pack_bits(dense.ptr<std::uint8_t>(), dense.total(), p.data_);
    p.data_.shrink_to_fit();
    return p;
}

cv::Mat PackedMask::unpack() const {
    if (empty()) return {};
    cv::Mat mask(size_, CV_8UC1);
    unpack_bits(data_, mask.ptr<std::uint8_t>(), mask.total());
    return mask;
}

cv::Size scaled_down(cv::Size size, int scale) {
    return {(size.width + scale - 1) / scale, (size.height + scale - 1) / scale};
}

PackedGrey PackedGrey::pack(const cv::Mat& grey) {
    PackedGrey p;
    if (grey.empty()) return p;
    VVR_CHECK(grey.type() == CV_8UC1, "packed grey: expected CV_8UC1");
    p.size_ = grey.size();
    cv::resize(grey, p.samples_, scaled_down(p.size_, kScale), 0.0, 0.0, cv::INTER_AREA);
    return p;
}

cv::Mat PackedGrey::unpack() const {
    if (empty()) return {};
    cv::Mat grey;
    cv::resize(samples_, grey, size_, 0.0, 0.0, cv::INTER_LINEAR);
    return grey;
}

PackedFlow PackedFlow::pack(const cv::Mat& flow) {
    PackedFlow p;
    if (flow.empty()) return p;
    VVR_CHECK(flow.type() == CV_32FC2, "packed flow: expected CV_32FC2");
    p.size_ = flow.size();
    cv::Mat means;
    cv::resize(flow, means, scaled_down(p.size_, kScale), 0.0, 0.0, cv::INTER_AREA);
    // Rounds and saturates to ±32767 steps.
    means.convertTo(p.samples_, CV_16SC2, 1.0 / kUnit);
    return p;
}

cv::Vec2f PackedFlow::at(float x, float y) const {
    if (empty()) return {0.0f, 0.0f};
    const int w = samples_.cols;
    const int h = samples_.rows;
    // Sample centres as cv::resize places them: pixel centre x + ½ scaled.
    const float sx = static_cast<float>(w) / static_cast<float>(size_.width);
    const float sy = static_cast<float>(h) / static_cast<float>(size_.height);
    const float fx = std::clamp((x + 0.5f) * sx - 0.5f, 0.0f, static_cast<float>(w - 1));
    const float fy = std::clamp((y + 0.5f) * sy - 0.5f, 0.0f, static_cast<float>(h - 1));
    const int x0 = static_cast<int>(fx);
    const int y0 = static_cast<int>(fy);
    const int x1 = std::min(x0 + 1, w - 1);
    const int y1 = std::min(y0 + 1, h - 1);
    const float ax = fx - static_cast<float>(x0);
    const float ay = fy - static_cast<float>(y0);
    const auto* r0 = samples_.ptr<cv::Vec2s>(y0);
    const auto* r1 = samples_.ptr<cv::Vec2s>(y1);
    cv::Vec2f v;
    for (int c = 0; c < 2; ++c) {
        const float top =
            static_cast<float>(r0[x0][c]) * (1.0f - ax) + static_cast<float>(r0[x1][c]) * ax;
        const float bottom =
            static_cast<float>(r1[x0][c]) * (1.0f - ax) + static_cast<float>(r1[x1][c]) * ax;
        v[c] = (top * (1.0f - ay) + bottom * ay) * kUnit;
    }
    return v;
}

cv::Mat PackedFlow::unpack() const {
    if (empty()) return {};
    cv::Mat samples;
    samples_.convertTo(samples, CV_32FC2, kUnit);
    cv::Mat flow;
    cv::resize(samples, flow, size_, 0.0, 0.0, cv::INTER_LINEAR);
    return flow;
}

}  // namespace vvr::pipeline
