#pragma once

// Replay control for files and scenes (the daemon's file sources): frames
// paced at speed × real time, pause and resume, and after a seek a refill run
// of frames delivered at once (the window that ends at the seek position, so
// the ring shows it), then paced play from the position.

#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>

#include "vvr/pipeline/source/source.hpp"

namespace vvr::pipeline {

// Thread-safe: the server's threads change it, a source thread waits on it.
class PlaybackControl {
  public:
    static constexpr double kMaxSpeed = 16.0;

    explicit PlaybackControl(double speed = 1.0) : speed_(speed) {}

    void pause();
    void resume();
    // Media seconds per wall second, in (0, kMaxSpeed]; 0: as fast as the
    // pipeline allows.
    void set_speed(double speed);
    // Wakes every waiting source: their next() ends the stream, until rearm().
    void cancel();
    void rearm();

    bool paused() const;
    double speed() const;
    bool cancelled() const;

    // Where a paced source is in its clock; owned by the source.
    struct Clock {
        std::optional<pipeline::Clock::time_point> wall;  // when media time `media` was due
        double media = 0.0;
        std::uint64_t generation = 0;  // of the control when the clock was set
    };

    // Blocks while paused and until media time `t` is due on `clock`; false
    // once cancelled. A change of speed or a resume restarts the clock at `t`.
    bool wait_until_due(Clock& clock, double t);
    // Media time `t` is due now on `clock` (the position a seek went to).
    void start_clock(Clock& clock, double t) const;

  private:
    mutable std::mutex mu_;
    std::condition_variable changed_;
    bool paused_ = false;           // guarded by mu_
    double speed_;                  // guarded by mu_
    bool cancelled_ = false;        // guarded by mu_
    std::uint64_t generation_ = 0;  // guarded by mu_; bumped by every change
};

// Wraps a source: the first `refill_frames` frames (a seek's window, up to
// and including the position) go out at once, and so does the frame after
// them; from then on a frame goes out once the frame before it is due, as
// the control says.
//
// One frame ahead, because the pipeline finishes frame t (its flow) only
// once it has frame t+1: so each frame is shown when it is due, and a paused
// replay shows the frame it paused at, also right after a seek.
class PlaybackSource final : public Source {
  public:
    PlaybackSource(std::unique_ptr<Source> inner, std::shared_ptr<PlaybackControl> control,
                   std::int64_t refill_frames = 0);
    // A refill up to a time instead of a count: the frames stamped at or
    // before `refill_until_s` (a recording's review position).
    static std::unique_ptr<PlaybackSource> refilled_until(std::unique_ptr<Source> inner,
                                                          std::shared_ptr<PlaybackControl> control,
                                                          double refill_until_s);

    const SourceInfo& info() const override { return inner_->info(); }
    Result<std::optional<Frame>> next() override;
    Status seek(std::int64_t position) override { return inner_->seek(position); }

  private:
    std::unique_ptr<Source> inner_;
    std::shared_ptr<PlaybackControl> control_;
    std::int64_t refill_left_;
    std::optional<double> refill_until_s_;
    bool lead_sent_ = false;          // the frame after the refill went out
    std::optional<double> previous_;  // media time of the frame that went out last
    PlaybackControl::Clock clock_;
};

}  // namespace vvr::pipeline
