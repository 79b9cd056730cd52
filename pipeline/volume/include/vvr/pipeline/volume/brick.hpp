#pragma once

// Bricks (SPEC §3 "Bricking"): m consecutive frames with their fields. A brick
// is a logical range (first frame, frame count); its GPU slot is the
// renderer's business.

#include <cstdint>
#include <memory>
#include <optional>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "vvr/pipeline/source/frame.hpp"
#include "vvr/pipeline/volume/packed.hpp"
#include "vvr/pipeline/volume/seeds.hpp"

namespace vvr::pipeline {

// One frame with its fields as the flow workers and the object field make
// them, at full resolution and precision: what the event detector reads and
// the Bricker packs.
struct FrameFields {
    FramePtr frame;          // grey and colour at the working resolution
    std::int64_t index = 0;  // logical frame number: position in the volume's time axis
    cv::Mat moving;          // CV_8UC1 object fields (SPEC §2; analysis/object_field.hpp)
    cv::Mat stationary;
    cv::Mat flow;             // CV_32FC2, pixels per frame, motion to the next frame
    std::vector<Seed> seeds;  // SPEC §2
    float mean_flow = 0.0f;   // mean flow magnitude over the frame, pixels per frame
    double flow_ms = 0.0;     // time the flow took
    Clock::time_point flow_done;
};

// One frame of a brick as the brick keeps it while resident: its fields
// packed (packed.hpp), its colour only where the video span shows it.
// Immutable.
struct FieldFrame {
    FramePtr frame;          // its number and times; colour at span frames, else empty; no grey
    std::int64_t index = 0;  // logical frame number: position in the volume's time axis
    PackedGrey grey;         // the intensity field
    PackedMask moving;       // the object fields, lossless; stationary empty: none
    PackedMask stationary;
    PackedFlow flow;          // pixels per frame, motion to the next frame
    std::vector<Seed> seeds;  // SPEC §2, from the full flow
    float mean_flow = 0.0f;   // mean flow magnitude over the frame, pixels per frame
    double flow_ms = 0.0;     // time the flow took
    Clock::time_point flow_done;

    cv::Size size() const { return grey.size(); }  // the working size
    std::size_t bytes() const;                     // of pixels and samples held
};

using FieldFramePtr = std::shared_ptr<const FieldFrame>;

// The frame as a brick keeps it; its colour only if keep_colour.
FieldFramePtr pack(const FrameFields& fields, bool keep_colour);

struct Brick {
    std::int64_t index = 0;        // brick number in the stream, from 0
    std::int64_t first_frame = 0;  // logical number of its first frame
    int frame_count = 0;
    bool partial = false;  // fewer than m frames: the last brick of a stream, or growing
    // A snapshot of the brick still being filled (the live edge): the same
    // brick follows with more frames, and finally complete (growing false).
    bool growing = false;
    std::vector<FieldFramePtr> frames;
    cv::Mat
        newest_colour;  // CV_8UC3: the colour of frames.back(), which keeps it only at a span frame
    Clock::time_point done;

    float mean_flow() const;  // over the brick's frames
    std::size_t seed_count() const;
};

using BrickPtr = std::shared_ptr<const Brick>;

// m = round(brick_seconds · fps), at least 1.
int frames_per_brick(double brick_seconds, double fps);

// The video span's stride: the largest divisor of m not above `frames` (at
// least 1), so span frames stay aligned with bricks and each brick's first
// frame is one of them.
int span_stride_for(int frames_per_brick, int frames);

// Groups frames, given in logical order, into bricks of m frames, packing
// each: frames keep their colour every colour_stride-th frame (the video
// span's, SPEC §3; a divisor of m keeps it aligned with bricks), and each
// brick that of its newest frame.
// Thread-compatible; the pipeline's bricker thread owns one.
class Bricker {
  public:
    explicit Bricker(int frames_per_brick, int colour_stride = 1);

    int frames_per_brick() const { return m_; }

    // Returns the brick this frame completes, if it completes one.
    std::optional<Brick> add(const FrameFields& frame);

    // At end of stream: the partial brick, if frames are left.
    std::optional<Brick> finish();

    // The brick being filled as it is now (growing), if it has frames the
    // last snapshot did not have.
    std::optional<Brick> snapshot();

  private:
    Brick take(bool partial);

    int m_;
    int colour_stride_;
    std::int64_t next_index_ = 0;
    cv::Mat newest_colour_;
    std::vector<FieldFramePtr> frames_;
    std::size_t snapshot_frames_ = 0;  // frames_.size() at the last snapshot
};

}  // namespace vvr::pipeline
