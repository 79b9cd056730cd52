#pragma once

// One source of the daemon: opens its input, runs its pipeline and hands the
// bricks (complete and, at the live-edge rate, growing) to the render
// service. Files and scenes play through a PlaybackControl (pause, speed,
// seek); a seek starts a new pipeline at the frames before the position, read
// at once so the ring shows the window ending there, then paced. A source that
// fails to open or fails while reading is retried with exponential backoff;
// so is one whose pipeline faults (an exception on any of its threads), shown
// as `error` meanwhile: a fault stays inside its source.
//
// Thread: its own; the public functions are thread-safe.

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include "vvr/config/daemon.hpp"
#include "vvr/config/result.hpp"
#include "vvr/pipeline/source/playback.hpp"
#include "vvr/pipeline/volume/pipeline.hpp"
#include "vvr/server/rate_meter.hpp"
#include "vvr/server/render_service.hpp"

namespace vvr::server {

enum class SourceState { starting, streaming, paused, ended, no_signal, reconnecting, error };
std::string_view state_name(SourceState state);

struct SourceStatus {
    std::string id;
    std::string input;
    SourceState state = SourceState::starting;
    std::string reason;  // for no_signal, reconnecting and error
    int width = 0;       // as the source delivers frames
    int height = 0;
    double fps = 0.0;                          // the source's nominal rate
    double fps_in = 0.0;                       // frames per second read lately
    std::uint64_t frames = 0;                  // read since the daemon started
    std::uint64_t dropped = 0;                 // dropped because the pipeline lagged
    std::uint64_t corrupt = 0;                 // skipped by the source as unusable (camera)
    std::uint64_t bricks = 0;                  // completed
    std::optional<double> last_frame_unix_ms;  // ingest time of the newest frame
    // A review (set_review): the recorded wall time of its newest frame.
    bool review = false;
    std::optional<std::int64_t> review_unix_ms;
    // Replay (files and scenes).
    bool seekable = false;
    std::optional<double> duration_s;  // of one pass
    double position_s = 0.0;           // of the newest frame within its pass
    bool paused = false;
    double speed = 1.0;  // 0: as fast as possible
};

class SourceRunner {
  public:
    SourceRunner(std::size_t index, config::SourceSettings source,
                 const config::PipelineSettings& pipeline, const config::StreamSettings& stream,
                 const config::RenderSettings& render_settings, RenderService& render);
    ~SourceRunner();  // stops and joins

    SourceRunner(const SourceRunner&) = delete;
    SourceRunner& operator=(const SourceRunner&) = delete;

    const std::string& id() const { return source_.id; }

    // What the source says of itself, before the first stream (the daemon
    // opens every input once at start).
    void describe(const pipeline::SourceInfo& info);

    // Where its events go (before start()): each pipeline of the source
    // detects them by `rules` and calls these on its event thread.
    void set_events(config::EventRuleSettings rules,
                    std::function<void(const pipeline::EventUpdate&)> on_event,
                    std::function<void(const pipeline::TrackCounts&)> on_track_counts);

    // Where its encoded packets go (before start()): each stream of the
    // source hands them on, if it has any (network cameras).
    void set_packet_sink(pipeline::PacketSink sink);
    // False once a stream said it has no encoded packets to give.
    bool gives_packets() const;

    // Makes this runner a source's review (before start()): idle until
    // review() asks for a time, then the recording of source id() in
    // `recordings_dir` replays into this runner's own ring from there.
    void set_review(std::string recordings_dir);
    bool is_review() const { return !review_dir_.empty(); }
    // The window that ends at `unix_ms` at once, then play on (paced, paused,
    // at a speed as the playback control says). Error unless a review.
    Status review(std::int64_t unix_ms);
    // Stops a review's stream (nobody watches it); idle until review().
    void end_review();

    void start();
    void stop();

    void pause();
    void resume();
    void set_speed(double speed);
    // Error if the source cannot seek (a camera, an image sequence).
    Status seek(double position_s);

    SourceStatus status() const;
    // The newest brick (its newest frame and that frame's colour), or null before the first.
    pipeline::BrickPtr newest_brick() const;

  private:
    void run();
    // One pipeline over the source; returns when it ends, fails, or a seek or
    // stop interrupts it.
    Status run_stream(const std::string& input, std::int64_t start_position, std::int64_t refill,
                      std::optional<double> refill_until_s);
    bool wait_or_stop(std::chrono::milliseconds delay);
    void set_state(SourceState state, std::string reason = {});
    void describe_locked(const pipeline::SourceInfo& info);

    std::size_t index_;
    config::SourceSettings source_;
    config::PipelineSettings pipeline_;
    config::StreamSettings stream_;
    int ring_bricks_;         // k: a seek refills k bricks' worth of frames
    double span_interval_s_;  // bricks keep colour for the video span's frames
    RenderService& render_;
    config::EventRuleSettings event_rules_;
    std::function<void(const pipeline::EventUpdate&)> on_event_;
    std::function<void(const pipeline::TrackCounts&)> on_track_counts_;
    pipeline::PacketSink packet_sink_;
    std::atomic<bool> gives_packets_{true};
    std::shared_ptr<pipeline::PlaybackControl> control_;
    pipeline::FramePtr reference_;  // the first frame of the input, for the object field

    mutable std::mutex mu_;
    std::condition_variable wake_;
    bool stop_ = false;                           // guarded by mu_
    std::optional<std::int64_t> seek_frame_;      // guarded by mu_
    std::string review_dir_;                      // set before start(): a review
    std::optional<std::int64_t> review_at_;       // guarded by mu_: a review asked for
    SourceStatus status_;                         // guarded by mu_
    pipeline::BrickPtr newest_;                   // guarded by mu_
    std::string logged_failure_;                  // guarded by mu_: until a stream delivers again
    std::uint64_t epoch_ = 0;                     // guarded by mu_
    std::uint64_t frames_before_ = 0;             // guarded by mu_: of earlier pipelines
    std::uint64_t dropped_before_ = 0;            // guarded by mu_
    std::uint64_t corrupt_before_ = 0;            // guarded by mu_
    pipeline::Pipeline* pipeline_now_ = nullptr;  // guarded by mu_
    RateMeter frames_rate_;                       // guarded by mu_
    std::uint64_t frames_seen_ = 0;               // guarded by mu_: frames_rate_'s last reading
    std::thread thread_;
};

}  // namespace vvr::server
