#pragma once

// The compact forms a brick keeps its frames' fields in while it is resident
// (brick.hpp): a source holds (k+1)·m frames, 450 at the defaults, so each
// byte per pixel of a 384×288 frame costs 50 MB per source.
//
// - PackedMask: an 8-bit field, losslessly run-length coded (PackBits). The
//   object fields are mostly zero with a few solid blobs: a frame's mask
//   packs into a few kilobytes. Noise packs no worse than the raw bytes and
//   one in 128 more.
// - PackedGrey: the grey frame, the intensity field, at half the resolution
//   (2×2 means): the volume is drawn with linear filtering at about the
//   working size, and the video itself is in the colour frames.
// - PackedFlow: the flow at half the resolution (2×2 means) in 16-bit fixed
//   point of 1/64 px per frame. Horn–Schunck flow is smooth by construction
//   (SPEC §2), and the glyphs and trace lines sample it bilinearly: a quarter
//   of the pixels and half the bytes of each lose nothing one can see.
//
// Thread-compatible values; immutable once made.

#include <cstdint>
#include <vector>

#include <opencv2/core/mat.hpp>

namespace vvr::pipeline {

class PackedMask {
  public:
    PackedMask() = default;  // no field
    // mask: CV_8UC1, or empty for no field.
    static PackedMask pack(const cv::Mat& mask);

    bool empty() const { return size_.empty(); }
    cv::Size size() const { return size_; }
    std::size_t bytes() const { return data_.size(); }
    // CV_8UC1 of size(), as packed; empty for no field.
    cv::Mat unpack() const;

  private:
    cv::Size size_;
    std::vector<std::uint8_t> data_;
};

class PackedGrey {
  public:
    static constexpr int kScale = 2;

    PackedGrey() = default;
    // grey: CV_8UC1, or empty.
    static PackedGrey pack(const cv::Mat& grey);

    bool empty() const { return size_.empty(); }
    cv::Size size() const { return size_; }  // of the frame packed
    std::size_t bytes() const { return samples_.total(); }
    // CV_8UC1 of size(), bilinear from the samples; empty for none.
    cv::Mat unpack() const;

  private:
    cv::Size size_;
    cv::Mat samples_;  // CV_8UC1, ceil(size / kScale)
};

class PackedFlow {
  public:
    static constexpr int kScale = 2;              // one sample per kScale × kScale pixels
    static constexpr float kUnit = 1.0f / 64.0f;  // px/frame of one step

    PackedFlow() = default;  // no flow
    // flow: CV_32FC2 in px/frame, or empty. Vectors beyond ±511 px/frame are
    // clamped.
    static PackedFlow pack(const cv::Mat& flow);

    bool empty() const { return size_.empty(); }
    cv::Size size() const { return size_; }  // of the flow packed, in pixels
    std::size_t bytes() const { return samples_.total() * samples_.elemSize(); }
    // The flow at pixel (x, y), bilinear between the samples; clamped to the
    // frame. px/frame.
    cv::Vec2f at(float x, float y) const;
    // CV_32FC2 of size(), bilinear from the samples; empty for no flow.
    cv::Mat unpack() const;

  private:
    cv::Size size_;
    cv::Mat samples_;  // CV_16SC2, ceil(size / kScale), in kUnit
};

}  // namespace vvr::pipeline
