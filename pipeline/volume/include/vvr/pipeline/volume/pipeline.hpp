#pragma once

// The runner: owns the threads of one source's pipeline (SPEC §1 data flow).
//
//   source thread: Source::next → pacing → Preprocessor → frame queue
//   flow workers (N): flow + seeds for frame t from frames (t, t+1)
//   bricker thread: restores frame order → object fields (in frame order) → Bricker →
//                   brick queue → next_brick()
//   event thread (when events are asked for): frames in order → EventDetector →
//                   on_event / on_track_counts
//
// Queue policies (STYLE.md): the frame queue drops the oldest frame when the
// source is live or paced at real time and the workers lag (counted as
// dropped), and blocks for files read as fast as possible (no loss); the
// result and brick queues block, since a gap would corrupt the volume.
//
// Faults stay inside the pipeline: an exception on any of its threads (an
// OpenCV error, memory exhausted for one buffer) ends the stream with an
// error naming the source and the stage, which status() returns.

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <thread>
#include <vector>

#include "vvr/config/result.hpp"
#include "vvr/config/settings.hpp"
#include "vvr/pipeline/analysis/event.hpp"
#include "vvr/pipeline/analysis/events.hpp"
#include "vvr/pipeline/source/source.hpp"
#include "vvr/pipeline/volume/bounded_queue.hpp"
#include "vvr/pipeline/volume/brick.hpp"
#include "vvr/pipeline/volume/preprocess.hpp"

namespace vvr::pipeline {

struct PipelineOptions {
    config::PipelineSettings pipeline;
    config::Pacing pace = config::Pacing::fast;
    std::int64_t max_frames = 0;  // stop after this many source frames (0: no limit)
    bool compute_flow = true;     // false: zero flow and no seeds (for views without flow)
    // The live edge: at most this often (Hz) the brick being filled is also
    // delivered as it grows (Brick::growing), so the newest frames show
    // before the brick is complete. 0: complete bricks only.
    double live_edge_hz = 0.0;
    // The video span's interval (SPEC §3, /render/span_interval_s): bricks
    // keep the colour of the span's frames, every span_stride_for(m, its
    // frames)-th, and of their newest (Bricker). 0: of every frame.
    double span_interval_s = 0.0;
    // The frame the object field's first-frame reference is taken from
    // instead of the stream's first (a replay that starts mid-file keeps the
    // file's own first frame as R). At the source's size.
    FramePtr reference;
    // Log the error that ends the stream (the command line's report); the
    // daemon reports its sources' errors itself, once per change.
    bool log_errors = true;
    // Events (analysis/events.hpp), detected from the fields on the
    // pipeline's event thread in frame order; each change and each change of
    // the track counts is handed to these on that thread. Neither set, or
    // events.enabled false: no detection.
    config::EventRuleSettings events;
    std::string source_id;  // names the events' source and is part of their ids
    std::function<void(const EventUpdate&)> on_event;
    std::function<void(const TrackCounts&)> on_track_counts;
};

struct PipelineStats {
    std::uint64_t frames_in = 0;   // frames read from the source
    std::uint64_t dropped = 0;     // frames dropped because the workers lagged
    std::uint64_t corrupt = 0;     // frames the source skipped as unusable (Source::corrupt_frames)
    std::uint64_t frames_out = 0;  // frames delivered in bricks
    std::uint64_t bricks = 0;
    std::uint64_t growing_bricks = 0;  // live-edge snapshots delivered
    double flow_ms_per_frame = 0.0;    // mean time of one flow estimate
    double brick_latency_ms = 0.0;     // last brick: from its newest frame's ingest to brick done
};

class Pipeline {
  public:
    // Prepares the stages; no thread runs until start().
    static Result<std::unique_ptr<Pipeline>> create(std::unique_ptr<Source> source,
                                                    const PipelineOptions& options);
    ~Pipeline();  // stops and joins

    Pipeline(const Pipeline&) = delete;
    Pipeline& operator=(const Pipeline&) = delete;

    const SourceInfo& source_info() const { return source_->info(); }
    cv::Size working_size() const { return preprocessor_.size(); }
    int frames_per_brick() const { return frames_per_brick_; }
    int colour_stride() const;  // bricks' frames keep their colour every this many
    bool drops_when_behind() const { return frame_policy_ == Overflow::drop_oldest; }

    void start();

    // Waits for the next completed brick; std::nullopt at the end of the
    // stream or after stop(). Then status() tells whether the stream failed.
    std::optional<BrickPtr> next_brick();

    // Asks every thread to finish and joins them. Idempotent.
    void stop();
    // Asks every thread to finish without waiting for them (a source waiting
    // for a frame, a paced wait): next_brick() then ends soon. Thread-safe.
    void request_stop();

    // The source's error, if reading failed.
    Status status() const;
    PipelineStats stats() const;

  private:
    struct FlowJob {
        PreparedFramePtr frame;
        PreparedFramePtr next;  // null for the last frame of the stream
    };
    struct Numbered {
        std::uint64_t index;
        FrameFields frame;
        PreparedFramePtr prepared;  // for its object fields, unless it has them
    };

    Pipeline(std::unique_ptr<Source> source, const PipelineOptions& options,
             Preprocessor preprocessor);

    void run_source();
    void run_worker();
    void run_bricker();
    void run_events();
    bool detects_events() const;
    // Runs one thread's body; an exception ends the stream with an error
    // naming the stage (the first fault wins) and wakes every thread.
    void guarded(const char* stage, const std::function<void()>& body);
    void fail(Error error);

    std::unique_ptr<Source> source_;
    PipelineOptions options_;
    // prepare() on the source thread; object_fields() on the bricker thread (or, when the
    // flow is of the object field, process() on the source thread)
    Preprocessor preprocessor_;
    int frames_per_brick_;
    Overflow frame_policy_;

    BoundedQueue<FlowJob> jobs_;
    BoundedQueue<Numbered> results_;
    BoundedQueue<BrickPtr> bricks_;
    // Frames in order, fields made, for the event thread (blocks: a gap would break the tracks).
    BoundedQueue<FrameFields> event_frames_;
    std::unique_ptr<EventDetector> detector_;  // used on the event thread only

    std::thread source_thread_;
    std::vector<std::thread> workers_;
    std::thread bricker_thread_;
    std::thread event_thread_;
    std::atomic<bool> stop_{false};
    std::condition_variable stopping_;  // with mu_: wakes the source thread's pacing
    std::atomic<int> workers_running_{0};
    bool started_ = false;

    mutable std::mutex mu_;
    Status status_;                  // guarded by mu_
    std::uint64_t frames_in_ = 0;    // guarded by mu_
    std::uint64_t frames_out_ = 0;   // guarded by mu_
    std::uint64_t bricks_out_ = 0;   // guarded by mu_
    std::uint64_t growing_out_ = 0;  // guarded by mu_
    double flow_ms_total_ = 0.0;     // guarded by mu_
    std::uint64_t flow_count_ = 0;   // guarded by mu_
    double brick_latency_ms_ = 0.0;  // guarded by mu_
};

}  // namespace vvr::pipeline
