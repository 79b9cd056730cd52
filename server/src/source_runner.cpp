#include "vvr/server/source_runner.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>

#include <spdlog/spdlog.h>

#include "vvr/server/wall_clock.hpp"

namespace vvr::server {
namespace {

constexpr std::chrono::milliseconds kFirstRetry{500};
constexpr std::chrono::milliseconds kMaxRetry{30000};

// What a failed stream shows as until its retry: a silent camera is reopened
// like a lost one but says what it is; an input that cannot be read is
// reconnected to; anything else is a fault of the source's pipeline.
SourceState failure_state(ErrorKind kind) {
    switch (kind) {
        case ErrorKind::no_signal:
            return SourceState::no_signal;
        case ErrorKind::input:
            return SourceState::reconnecting;
        case ErrorKind::usage:
        case ErrorKind::runtime:
            break;
    }
    return SourceState::error;
}

}  // namespace

std::string_view state_name(SourceState state) {
    switch (state) {
        case SourceState::starting:
            return "starting";
        case SourceState::streaming:
            return "streaming";
        case SourceState::paused:
            return "paused";
        case SourceState::ended:
            return "ended";
        case SourceState::no_signal:
            return "no-signal";
        case SourceState::reconnecting:
            return "reconnecting";
        case SourceState::error:
            break;
    }
    return "error";
}

SourceRunner::SourceRunner(std::size_t index, config::SourceSettings source,
                           const config::PipelineSettings& pipeline,
                           const config::StreamSettings& stream,
                           const config::RenderSettings& render_settings, RenderService& render)
    : index_(index),
      source_(std::move(source)),
      pipeline_(pipeline),
      stream_(stream),
      ring_bricks_(render_settings.bricks),
      span_interval_s_(render_settings.span_interval_s),
      render_(render),
      control_(std::make_shared<pipeline::PlaybackControl>(
          source_.input_settings.pace == config::Pacing::realtime ? 1.0 : 0.0)) {
    status_.id = source_.id;
    status_.input = pipeline::display_input(source_.input);
    status_.speed = control_->speed();
}

SourceRunner::~SourceRunner() { stop(); }

void SourceRunner::set_events(config::EventRuleSettings rules,
                              std::function<void(const pipeline::EventUpdate&)> on_event,
                              std::function<void(const pipeline::TrackCounts&)> on_track_counts) {
    event_rules_ = std::move(rules);
    on_event_ = std::move(on_event);
    on_track_counts_ = std::move(on_track_counts);
}

void SourceRunner::set_packet_sink(pipeline::PacketSink sink) { packet_sink_ = std::move(sink); }

bool SourceRunner::gives_packets() const { return gives_packets_.load(); }

void SourceRunner::set_review(std::string recordings_dir) {
    review_dir_ = std::move(recordings_dir);
    status_.seekable = true;  // pause, resume and speed as for a file
    status_.review = true;
}

Status SourceRunner::review(std::int64_t unix_ms) {
    if (!is_review()) return usage_error("source " + source_.id + " is not a review");
    std::lock_guard lock(mu_);
    review_at_ = unix_ms;
    control_->cancel();  // ends the running review's stream; run() starts the next
    wake_.notify_all();
    return {};
}

void SourceRunner::end_review() {
    if (!is_review()) return;
    std::lock_guard lock(mu_);
    review_at_.reset();
    control_->cancel();
    if (pipeline_now_) pipeline_now_->request_stop();
    wake_.notify_all();
}

void SourceRunner::start() {
    thread_ = std::thread([this] { run(); });
}

void SourceRunner::stop() {
    {
        std::lock_guard lock(mu_);
        stop_ = true;
        control_->cancel();
        // Also a stream that is not paced by the control (a camera waiting
        // for a frame) ends now.
        if (pipeline_now_) pipeline_now_->request_stop();
    }
    wake_.notify_all();
    if (thread_.joinable()) thread_.join();
}

void SourceRunner::pause() { control_->pause(); }
void SourceRunner::resume() { control_->resume(); }

void SourceRunner::set_speed(double speed) {
    control_->set_speed(speed);
    std::lock_guard lock(mu_);
    status_.speed = control_->speed();
}

Status SourceRunner::seek(double position_s) {
    std::lock_guard lock(mu_);
    if (is_review()) {
        return usage_error("source " + source_.id +
                           ": a review seeks by time: {\"action\": \"review\", \"time_ms\": T}");
    }
    if (!status_.seekable || status_.fps <= 0.0 || !status_.duration_s) {
        return usage_error("source " + source_.id + " (" + status_.input +
                           ") cannot seek: only files and synthetic scenes can");
    }
    const auto pass = static_cast<std::int64_t>(std::llround(*status_.duration_s * status_.fps));
    const auto frame = std::clamp<std::int64_t>(
        static_cast<std::int64_t>(std::floor(position_s * status_.fps)), 0, pass - 1);
    seek_frame_ = frame;
    control_->cancel();  // ends the running pipeline's stream; run() starts the next
    wake_.notify_all();
    return {};
}

pipeline::BrickPtr SourceRunner::newest_brick() const {
    std::lock_guard lock(mu_);
    return newest_;
}

SourceStatus SourceRunner::status() const {
    std::lock_guard lock(mu_);
    SourceStatus s = status_;
    if (pipeline_now_) {
        const pipeline::PipelineStats p = pipeline_now_->stats();
        s.frames = frames_before_ + p.frames_in;
        s.dropped = dropped_before_ + p.dropped;
        s.corrupt = corrupt_before_ + p.corrupt;
    }
    s.fps_in = frames_rate_.rate(pipeline::Clock::now());
    s.paused = control_->paused();
    if (s.state == SourceState::streaming && s.paused) s.state = SourceState::paused;
    return s;
}

void SourceRunner::describe(const pipeline::SourceInfo& info) {
    std::lock_guard lock(mu_);
    describe_locked(info);
}

void SourceRunner::describe_locked(const pipeline::SourceInfo& info) {
    status_.width = info.width;
    status_.height = info.height;
    status_.fps = info.fps;
    status_.seekable = info.seekable || is_review();
    status_.duration_s.reset();
    if (info.pass_frames && info.fps > 0.0) {
        status_.duration_s = static_cast<double>(*info.pass_frames) / info.fps;
    }
}

void SourceRunner::set_state(SourceState state, std::string reason) {
    status_.state = state;
    status_.reason = std::move(reason);
    switch (state) {
        case SourceState::no_signal:
        case SourceState::reconnecting:
        case SourceState::error:
            // Once per change: a source that keeps failing the same way says
            // so once, not at every retry.
            if (status_.reason == logged_failure_) break;
            logged_failure_ = status_.reason;
            if (state == SourceState::error) {
                spdlog::error("source {}: {}; restarting with backoff", source_.id, status_.reason);
            } else {
                spdlog::warn("source {}: {}; retrying with backoff", source_.id, status_.reason);
            }
            break;
        case SourceState::ended:
            spdlog::info("source {}: end of {}", source_.id, status_.input);
            break;
        case SourceState::starting:
        case SourceState::streaming:
        case SourceState::paused:
            break;
    }
}

bool SourceRunner::wait_or_stop(std::chrono::milliseconds delay) {
    std::unique_lock lock(mu_);
    wake_.wait_for(lock, delay,
                   [this] { return stop_ || seek_frame_.has_value() || review_at_.has_value(); });
    return !stop_;
}

void SourceRunner::run() {
    auto retry = kFirstRetry;
    std::int64_t start = 0;
    std::int64_t refill = 0;
    std::string input = source_.input;
    std::optional<double> refill_until_s;
    for (;;) {
        {
            std::unique_lock lock(mu_);
            if (is_review()) {
                // Idle until a time is asked for; then the recording from the
                // window's first frame, read at once up to that time.
                wake_.wait(lock, [this] { return stop_ || review_at_.has_value(); });
                if (stop_) break;
                // The window, and before it the background model's short
                // history: a model started at the window's first frame would
                // show that whole frame as moving.
                const auto window_ms = static_cast<std::int64_t>(
                    std::llround((ring_bricks_ * pipeline_.brick_seconds +
                                  pipeline_.object_field.short_history_s) *
                                 1000.0));
                input = "recordings:" + review_dir_ + "?source=" + source_.id +
                        "&from=" + std::to_string(*review_at_ - window_ms);
                refill_until_s = static_cast<double>(*review_at_) / 1000.0;
                review_at_.reset();
                control_->rearm();
            }
            if (stop_) break;
            if (seek_frame_) {
                // The window that ends at the seek position (the position
                // included): its frames at once, then play.
                const std::int64_t ring_frames =
                    static_cast<std::int64_t>(ring_bricks_) *
                    pipeline::frames_per_brick(pipeline_.brick_seconds, status_.fps);
                start = std::max<std::int64_t>(0, *seek_frame_ - (ring_frames - 1));
                refill = *seek_frame_ - start + 1;
                seek_frame_.reset();
                control_->rearm();
            }
        }
        // A fault of this source (an OpenCV exception, memory exhausted for
        // one of its buffers) ends its stream, not the daemon.
        Status s;
        try {
            s = run_stream(input, start, refill, refill_until_s);
        } catch (const std::exception& e) {
            s = runtime_error(status_.input + ": " + e.what());
        } catch (...) {
            s = runtime_error(status_.input + ": unknown exception");
        }
        std::unique_lock lock(mu_);
        if (stop_) break;
        if (seek_frame_ || review_at_) continue;
        start = 0;
        refill = 0;
        if (!s && is_review()) {
            // Nothing recorded then, or a segment that does not read: said,
            // and the review waits for the next time asked for.
            set_state(failure_state(s.error().kind), s.error().message);
            continue;
        }
        if (!s) {
            set_state(failure_state(s.error().kind), s.error().message);
            spdlog::debug("source {}: retrying in {} ms", source_.id, retry.count());
            lock.unlock();
            if (!wait_or_stop(retry)) break;
            retry = std::min(retry * 2, kMaxRetry);
            continue;
        }
        retry = kFirstRetry;
        set_state(SourceState::ended);
        wake_.wait(lock,
                   [this] { return stop_ || seek_frame_.has_value() || review_at_.has_value(); });
    }
}

Status SourceRunner::run_stream(const std::string& input, std::int64_t start_position,
                                std::int64_t refill, std::optional<double> refill_until_s) {
    auto opened = pipeline::open_source(input, source_.input_settings);
    if (!opened) return opened.error();
    std::unique_ptr<pipeline::Source> source = std::move(opened).value();
    if (packet_sink_ && !source->set_packet_sink(packet_sink_)) gives_packets_ = false;
    const pipeline::SourceInfo info = source->info();
    if (info.seekable) {
        // The object field compares with the input's own first frame, also
        // when play starts later in the file.
        if (!reference_ && pipeline_.object_field.reference == config::ReferenceMode::first_frame) {
            auto first = source->next();
            if (!first) return first.error();
            if (first->has_value())
                reference_ = std::make_shared<pipeline::Frame>(std::move(**first));
        }
        if (Status s = source->seek(start_position); !s) return s;
        source = std::make_unique<pipeline::PlaybackSource>(std::move(source), control_, refill);
    } else if (refill_until_s) {
        source =
            pipeline::PlaybackSource::refilled_until(std::move(source), control_, *refill_until_s);
    }
    pipeline::PipelineOptions options;
    options.pipeline = pipeline_;
    // Files and scenes are paced by the playback control, without loss;
    // cameras keep the newest frames.
    options.pace =
        info.seekable || is_review() ? config::Pacing::fast : source_.input_settings.pace;
    options.live_edge_hz = stream_.live_edge_hz;
    options.span_interval_s = span_interval_s_;
    options.reference = reference_;
    options.log_errors = false;  // set_state() logs them, once per change
    options.source_id = source_.id;
    if (on_event_ || on_track_counts_) {
        options.events = event_rules_;
        // Each change goes on (the daemon's hub) and marks the source's images.
        const cv::Size frame_size(info.width, info.height);
        options.on_event = [this, frame_size](const pipeline::EventUpdate& u) {
            if (on_event_) on_event_(u);
            render_.note_event(index_, u.event, frame_size);
        };
        options.on_track_counts = on_track_counts_;
    } else {
        options.events.enabled = false;
    }
    auto created = pipeline::Pipeline::create(std::move(source), options);
    if (!created) return created.error();
    pipeline::Pipeline& pipe = **created;

    // However the stream ends (an exception included), the status stops
    // reading this pipeline and keeps its counts.
    struct Detach {
        SourceRunner& runner;
        pipeline::Pipeline& pipe;
        ~Detach() {
            pipe.stop();
            const pipeline::PipelineStats stats = pipe.stats();
            std::lock_guard lock(runner.mu_);
            runner.pipeline_now_ = nullptr;
            runner.frames_before_ += stats.frames_in;
            runner.dropped_before_ += stats.dropped;
            runner.corrupt_before_ += stats.corrupt;
            runner.status_.frames = runner.frames_before_;
            runner.status_.dropped = runner.dropped_before_;
            runner.status_.corrupt = runner.corrupt_before_;
        }
    };
    std::uint64_t epoch = 0;
    {
        std::lock_guard lock(mu_);
        epoch = ++epoch_;
        describe_locked(info);
        set_state(SourceState::streaming);
        pipeline_now_ = &pipe;
        if (stop_) pipe.request_stop();  // stop() came while this stream was being set up
    }
    const Detach detach{*this, pipe};
    render_.begin_stream(
        index_, {epoch, pipe.working_size(), pipe.frames_per_brick(), info.fps, info.live});
    pipe.start();
    std::uint64_t frames_counted = 0;
    while (auto brick = pipe.next_brick()) {
        const pipeline::PipelineStats stats = pipe.stats();
        const pipeline::Frame& newest = *(*brick)->frames.back()->frame;
        std::lock_guard lock(mu_);
        render_.submit(index_, epoch, *brick, dropped_before_ + stats.dropped);
        frames_rate_.add(pipeline::Clock::now(),
                         static_cast<double>(stats.frames_in - frames_counted));
        frames_counted = stats.frames_in;
        status_.last_frame_unix_ms = unix_ms_of(newest.ingest);
        if (is_review() && newest.camera_clock)
            status_.review_unix_ms = std::llround(newest.timestamp_s * 1000.0);
        newest_ = *brick;
        if (!(*brick)->growing) ++status_.bricks;
        if (!logged_failure_.empty()) {
            spdlog::info("source {}: streaming again", source_.id);
            logged_failure_.clear();
        }
        if (info.pass_frames && info.fps > 0.0) {
            status_.position_s = static_cast<double>(newest.seq % *info.pass_frames) / info.fps;
        }
        if (stop_ || seek_frame_) break;
    }
    pipe.stop();
    return pipe.status();
}

}  // namespace vvr::server
