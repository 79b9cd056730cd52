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
#include "vvr/pipeline/volume/seeds.hpp"

namespace vvr::pipeline {

// One frame with its fields, as the flow workers publish it. Immutable.
struct FieldFrame {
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

using FieldFramePtr = std::shared_ptr<const FieldFrame>;

struct Brick {
    std::int64_t index = 0;        // brick number in the stream, from 0
    std::int64_t first_frame = 0;  // logical number of its first frame
    int frame_count = 0;
    bool partial = false;  // fewer than m frames: the last brick of a stream, or growing
    // A snapshot of the brick still being filled (the live edge): the same
    // brick follows with more frames, and finally complete (growing false).
    bool growing = false;
    std::vector<FieldFramePtr> frames;
    Clock::time_point done;

    float mean_flow() const;  // over the brick's frames
    std::size_t seed_count() const;
};

using BrickPtr = std::shared_ptr<const Brick>;

// m = round(brick_seconds · fps), at least 1.
int frames_per_brick(double brick_seconds, double fps);

// Groups frames, given in logical order, into bricks of m frames.
// Thread-compatible; the pipeline's bricker thread owns one.
class Bricker {
  public:
    explicit Bricker(int frames_per_brick);

    int frames_per_brick() const { return m_; }

    // Returns the brick this frame completes, if it completes one.
    std::optional<Brick> add(FieldFramePtr frame);

    // At end of stream: the partial brick, if frames are left.
    std::optional<Brick> finish();

    // The brick being filled as it is now (growing), if it has frames the
    // last snapshot did not have.
    std::optional<Brick> snapshot();

  private:
    Brick take(bool partial);

    int m_;
    std::int64_t next_index_ = 0;
    std::vector<FieldFramePtr> frames_;
    std::size_t snapshot_frames_ = 0;  // frames_.size() at the last snapshot
};

}  // namespace vvr::pipeline
