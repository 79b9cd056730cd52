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

int frames_per_brick(double brick_seconds, double fps) {
    return std::max(1, static_cast<int>(std::lround(brick_seconds * fps)));
}

Bricker::Bricker(int frames_per_brick) : m_(frames_per_brick) {
    VVR_CHECK(m_ >= 1, "a brick holds at least one frame");
    frames_.reserve(static_cast<std::size_t>(m_));
}

std::optional<Brick> Bricker::add(FieldFramePtr frame) {
    VVR_CHECK(frame != nullptr);
    if (!frames_.empty()) {
        VVR_CHECK(frame->index == frames_.back()->index + 1, "frames must arrive in logical order");
    }
    frames_.push_back(std::move(frame));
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
    brick.done = Clock::now();
    frames_.clear();
    snapshot_frames_ = 0;
    frames_.reserve(static_cast<std::size_t>(m_));
    return brick;
}

}  // namespace vvr::pipeline
