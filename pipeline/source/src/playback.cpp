#include "vvr/pipeline/source/playback.hpp"

#include <algorithm>
#include <chrono>

namespace vvr::pipeline {
namespace {

// A source that fell this far behind its clock (a slow pipeline, a long
// decode) restarts the clock rather than rushing to catch up.
constexpr std::chrono::milliseconds kMaxLag{500};

}  // namespace

void PlaybackControl::pause() {
    std::lock_guard lock(mu_);
    paused_ = true;
    ++generation_;
    changed_.notify_all();
}

void PlaybackControl::resume() {
    std::lock_guard lock(mu_);
    paused_ = false;
    ++generation_;
    changed_.notify_all();
}

void PlaybackControl::set_speed(double speed) {
    std::lock_guard lock(mu_);
    speed_ = std::clamp(speed, 0.0, kMaxSpeed);
    ++generation_;
    changed_.notify_all();
}

void PlaybackControl::cancel() {
    std::lock_guard lock(mu_);
    cancelled_ = true;
    changed_.notify_all();
}

void PlaybackControl::rearm() {
    std::lock_guard lock(mu_);
    cancelled_ = false;
}

bool PlaybackControl::paused() const {
    std::lock_guard lock(mu_);
    return paused_;
}

bool PlaybackControl::cancelled() const {
    std::lock_guard lock(mu_);
    return cancelled_;
}

double PlaybackControl::speed() const {
    std::lock_guard lock(mu_);
    return speed_;
}

bool PlaybackControl::wait_until_due(Clock& clock, double t) {
    std::unique_lock lock(mu_);
    for (;;) {
        if (cancelled_) return false;
        if (paused_) {
            changed_.wait(lock);
            continue;
        }
        if (speed_ <= 0.0) return true;
        const auto now = pipeline::Clock::now();
        if (!clock.wall || clock.generation != generation_) {
            clock = {now, t, generation_};
            return true;
        }
        const auto due =
            *clock.wall + std::chrono::duration_cast<pipeline::Clock::duration>(
                              std::chrono::duration<double>((t - clock.media) / speed_));
        if (due <= now) {
            if (now - due > kMaxLag) clock = {now, t, generation_};
            return true;
        }
        changed_.wait_until(lock, due);
    }
}

void PlaybackControl::start_clock(Clock& clock, double t) const {
    std::lock_guard lock(mu_);
    clock = {pipeline::Clock::now(), t, generation_};
}

PlaybackSource::PlaybackSource(std::unique_ptr<Source> inner,
                               std::shared_ptr<PlaybackControl> control, std::int64_t refill_frames)
    : inner_(std::move(inner)), control_(std::move(control)), refill_left_(refill_frames) {}

std::unique_ptr<PlaybackSource> PlaybackSource::refilled_until(
    std::unique_ptr<Source> inner, std::shared_ptr<PlaybackControl> control,
    double refill_until_s) {
    auto source = std::make_unique<PlaybackSource>(std::move(inner), std::move(control), 0);
    source->refill_until_s_ = refill_until_s;
    return source;
}

Result<std::optional<Frame>> PlaybackSource::next() {
    if (control_->cancelled()) return std::optional<Frame>{};  // also in a refill
    auto frame = inner_->next();
    if (!frame || !frame->has_value()) return frame;
    if (refill_left_ > 0) {
        --refill_left_;
    } else if (refill_until_s_ && (*frame)->timestamp_s <= *refill_until_s_) {
        // Part of the refill.
    } else if (!lead_sent_) {
        // The refill's last frame (the position) is due now, paused or not;
        // this frame lets the pipeline finish it.
        lead_sent_ = true;
        if (previous_) control_->start_clock(clock_, *previous_);
    } else if (!control_->wait_until_due(clock_, *previous_)) {
        return std::optional<Frame>{};
    }
    previous_ = (*frame)->timestamp_s;
    return frame;
}

}  // namespace vvr::pipeline
