#include "vvr/pipeline/volume/brick.hpp"

#include <algorithm>
#include <cmath>

#include "vvr/config/result.hpp"

namespace vvr::pipeline {

float Brick::mean_flow() const {
    if (frames.empty()) return 0.0f;
    double sum = 0.0;
    for (const auto& f : frames) sum += f->mean_flow;
    return static_cast<float>(sum / static_cast<double>(frames.size()));
}

std::size_t Brick::seed_count() const {
    std::size_t n = 0;
    for (const auto& f : frames) n += f->seeds.size();
    return n;
}

std::size_t FieldFrame::bytes() const {
    const auto pixels = [](const cv::Mat& m) { return m.total() * m.elemSize(); };
    return grey.bytes() + pixels(frame->colour) + moving.bytes() + stationary.bytes() +
           flow.bytes() + seeds.size() * sizeof(Seed);
}

FieldFramePtr pack(const FrameFields& fields, bool keep_colour) {
    VVR_CHECK(fields.frame != nullptr);
    auto out = std::make_shared<FieldFrame>();
    auto frame = std::make_shared<Frame>(*fields.frame);
    frame->grey.release();
    if (!keep_colour) frame->colour.release();
    out->frame = std::move(frame);
    out->index = fields.index;
    out->grey = PackedGrey::pack(fields.frame->grey);
    out->moving = PackedMask::pack(fields.moving);
    out->stationary = PackedMask::pack(fields.stationary);
    out->flow = PackedFlow::pack(fields.flow);
    out->seeds = fields.seeds;
    out->mean_flow = fields.mean_flow;
    out->flow_ms = fields.flow_ms;
    out->flow_done = fields.flow_done;
    return out;
}

int frames_per_brick(double brick_seconds, double fps) {
    return std::max(1, static_cast<int>(std::lround(brick_seconds * fps)));
}

int span_stride_for(int frames_per_brick, int frames) {
    for (int s = std::clamp(frames, 1, frames_per_brick); s > 1; --s) {
        if (frames_per_brick % s == 0) return s;
    }
    return 1;
}

Bricker::Bricker(int frames_per_brick, int colour_stride)
    : m_(frames_per_brick), colour_stride_(colour_stride) {
    VVR_CHECK(m_ >= 1, "a brick holds at least one frame");
    VVR_CHECK(colour_stride_ >= 1, "a colour stride of at least one frame");
    frames_.reserve(static_cast<std::size_t>(m_));
}

std::optional<Brick> Bricker::add(const FrameFields& frame) {
    VVR_CHECK(frame.frame != nullptr);
    if (!frames_.empty()) {
        VVR_CHECK(frame.index == frames_.back()->index + 1, "frames must arrive in logical order");
    }
    frames_.push_back(pack(frame, frame.index % colour_stride_ == 0));
    newest_colour_ = frame.frame->colour;
    if (static_cast<int>(frames_.size()) < m_) return std::nullopt;
    return take(false);
}

std::optional<Brick> Bricker::finish() {
    if (frames_.empty()) return std::nullopt;
    return take(true);
}

std::optional<Brick> Bricker::snapshot() {
    if (frames_.size() == snapshot_frames_) return std::nullopt;
    snapshot_frames_ = frames_.size();
    Brick brick;
    brick.index = next_index_;
    brick.first_frame = frames_.front()->index;
    brick.frame_count = static_cast<int>(frames_.size());
    brick.partial = true;
    brick.growing = true;
    brick.frames = frames_;
    brick.newest_colour = newest_colour_;
    brick.done = Clock::now();
    return brick;
}

Brick Bricker::take(bool partial) {
    Brick brick;
    brick.index = next_index_++;
    brick.first_frame = frames_.front()->index;
    brick.frame_count = static_cast<int>(frames_.size());
    brick.partial = partial;
    brick.frames = std::move(frames_);
    brick.newest_colour = newest_colour_;
    brick.done = Clock::now();
    frames_.clear();
    snapshot_frames_ = 0;
    frames_.reserve(static_cast<std::size_t>(m_));
    return brick;
}

}  // namespace vvr::pipeline
