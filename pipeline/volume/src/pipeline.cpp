#include "vvr/pipeline/volume/pipeline.hpp"

#include <cctype>
#include <chrono>
#include <cmath>
#include <map>
#include <new>

#include <spdlog/spdlog.h>

#include "vvr/pipeline/flow/estimator.hpp"

namespace vvr::pipeline {
namespace {

double ms_between(Clock::time_point a, Clock::time_point b) {
    return std::chrono::duration<double, std::milli>(b - a).count();
}

float mean_magnitude(const cv::Mat& flow) {
    double sum = 0.0;
    for (int y = 0; y < flow.rows; ++y) {
        const auto* row = flow.ptr<cv::Vec2f>(y);
        float row_sum = 0.0f;
        for (int x = 0; x < flow.cols; ++x) {
            row_sum += std::sqrt(row[x][0] * row[x][0] + row[x][1] * row[x][1]);
        }
        sum += row_sum;
    }
    return flow.total() ? static_cast<float>(sum / static_cast<double>(flow.total())) : 0.0f;
}

std::string what_of(const std::exception& e) {
    std::string text = e.what();
    // OpenCV's messages end in a newline.
    while (!text.empty() && std::isspace(static_cast<unsigned char>(text.back()))) text.pop_back();
    return text;
}

}  // namespace

Result<std::unique_ptr<Pipeline>> Pipeline::create(std::unique_ptr<Source> source,
                                                   const PipelineOptions& options) {
    VVR_CHECK(source != nullptr);
    const SourceInfo& info = source->info();
    auto preprocessor =
        Preprocessor::create(options.pipeline, cv::Size(info.width, info.height), info.fps);
    if (!preprocessor) return preprocessor.error();
    if (options.reference) {
        if (options.reference->colour.size() != cv::Size(info.width, info.height)) {
            return usage_error(info.name +
                               ": the reference frame's size differs from the source's");
        }
        preprocessor->process(*options.reference);  // sets R; the frame itself is not used
    }
    return std::unique_ptr<Pipeline>(
        new Pipeline(std::move(source), options, std::move(preprocessor).value()));
}

Pipeline::Pipeline(std::unique_ptr<Source> source, const PipelineOptions& options,
                   Preprocessor preprocessor)
    : source_(std::move(source)),
      options_(options),
      preprocessor_(std::move(preprocessor)),
      frames_per_brick_(
          vvr::pipeline::frames_per_brick(options.pipeline.brick_seconds, source_->info().fps)),
      frame_policy_(source_->info().live || options.pace == config::Pacing::realtime
                        ? Overflow::drop_oldest
                        : Overflow::block),
      jobs_(static_cast<std::size_t>(options.pipeline.queue_capacity), frame_policy_),
      results_(static_cast<std::size_t>(options.pipeline.queue_capacity), Overflow::block),
      bricks_(static_cast<std::size_t>(options.pipeline.queue_capacity), Overflow::block),
      event_frames_(static_cast<std::size_t>(options.pipeline.queue_capacity) * 4,
                    Overflow::block) {
    if (detects_events()) {
        const SourceInfo& info = source_->info();
        detector_ = std::make_unique<EventDetector>(
            options_.events, options_.pipeline.object_field.stationary_after_s,
            preprocessor_.size(), cv::Size(info.width, info.height), info.fps,
            options_.source_id.empty() ? info.name : options_.source_id);
    }
}

int Pipeline::colour_stride() const {
    if (options_.span_interval_s <= 0.0) return 1;
    return span_stride_for(
        frames_per_brick_,
        static_cast<int>(std::lround(options_.span_interval_s * source_->info().fps)));
}

bool Pipeline::detects_events() const {
    return options_.events.enabled && (options_.on_event || options_.on_track_counts);
}

Pipeline::~Pipeline() { stop(); }

void Pipeline::start() {
    VVR_CHECK(!started_, "a pipeline starts once");
    started_ = true;
    const int n = options_.pipeline.workers;
    workers_running_ = n;
    bricker_thread_ = std::thread([this] { guarded("bricker", [this] { run_bricker(); }); });
    if (detector_) {
        event_thread_ = std::thread([this] { guarded("events", [this] { run_events(); }); });
    }
    for (int i = 0; i < n; ++i) {
        workers_.emplace_back([this] {
            guarded("flow worker", [this] { run_worker(); });
            if (--workers_running_ == 0) results_.close();
        });
    }
    source_thread_ = std::thread([this] {
        const SourceStopScope stop_scope(stop_);
        guarded("source thread", [this] { run_source(); });
    });
}

void Pipeline::guarded(const char* stage, const std::function<void()>& body) {
    const auto where = [&] { return source_->info().name + ": " + stage + ": "; };
    try {
        body();
    } catch (const std::bad_alloc&) {
        fail(runtime_error(where() + "out of memory"));
    } catch (const std::exception& e) {
        fail(runtime_error(where() + what_of(e)));
    } catch (...) {
        fail(runtime_error(where() + "unknown exception"));
    }
}

void Pipeline::fail(Error error) {
    {
        std::lock_guard lock(mu_);
        if (status_) {  // the first fault wins; the others follow from it
            if (options_.log_errors) spdlog::error("{}", error.message);
            status_ = std::move(error);
        }
        stop_ = true;
    }
    stopping_.notify_all();
    jobs_.close();
    results_.close();
    bricks_.close();
    event_frames_.close();
}

void Pipeline::request_stop() {
    {
        std::lock_guard lock(mu_);
        stop_ = true;
    }
    stopping_.notify_all();
    jobs_.close();
    results_.close();
    bricks_.close();
    event_frames_.close();
}

void Pipeline::stop() {
    request_stop();
    if (source_thread_.joinable()) source_thread_.join();
    for (auto& w : workers_) {
        if (w.joinable()) w.join();
    }
    if (bricker_thread_.joinable()) bricker_thread_.join();
    if (event_thread_.joinable()) event_thread_.join();
}

std::optional<BrickPtr> Pipeline::next_brick() { return bricks_.pop(); }

Status Pipeline::status() const {
    std::lock_guard lock(mu_);
    return status_;
}

PipelineStats Pipeline::stats() const {
    PipelineStats s;
    s.dropped = jobs_.dropped();
    s.corrupt = source_->corrupt_frames();
    std::lock_guard lock(mu_);
    s.frames_in = frames_in_;
    s.frames_out = frames_out_;
    s.bricks = bricks_out_;
    s.growing_bricks = growing_out_;
    s.flow_ms_per_frame = flow_count_ ? flow_ms_total_ / static_cast<double>(flow_count_) : 0.0;
    s.brick_latency_ms = brick_latency_ms_;
    return s;
}

void Pipeline::run_source() {
    PreparedFramePtr previous;
    std::optional<double> first_timestamp;
    const Clock::time_point start = Clock::now();
    std::int64_t count = 0;
    while (!stop_) {
        if (options_.max_frames > 0 && count >= options_.max_frames) break;
        auto next = source_->next();
        if (!next) {
            if (options_.log_errors) spdlog::error("{}", next.error().message);
            std::lock_guard lock(mu_);
            status_ = next.error();
            break;
        }
        if (!next->has_value()) break;  // end of stream
        Frame frame = std::move(**next);
        // A live source comes at its own pace: its clock (a camera's) may
        // jump, and waiting on it would only delay frames.
        if (options_.pace == config::Pacing::realtime && !source_->info().live) {
            if (!first_timestamp) first_timestamp = frame.timestamp_s;
            const auto due =
                start + std::chrono::duration_cast<Clock::duration>(
                            std::chrono::duration<double>(frame.timestamp_s - *first_timestamp));
            // However slow the rate, stop() ends the wait.
            std::unique_lock lock(mu_);
            if (stopping_.wait_until(lock, due, [this] { return stop_.load(); })) break;
        }
        frame.ingest = Clock::now();
        // The object fields are made on the bricker thread, in frame order,
        // beside the flow, unless the flow is of the object field.
        PreparedFramePtr prepared = preprocessor_.flow_needs_fields()
                                        ? preprocessor_.process(std::move(frame))
                                        : preprocessor_.prepare(std::move(frame));
        ++count;
        {
            std::lock_guard lock(mu_);
            ++frames_in_;
        }
        // Frame t's flow needs frame t+1: the job for the previous frame goes now.
        if (previous) jobs_.push({std::move(previous), prepared});
        previous = std::move(prepared);
    }
    if (previous && !stop_) jobs_.push({std::move(previous), nullptr});
    jobs_.close();
}

void Pipeline::run_worker() {
    std::unique_ptr<FlowEstimator> flow = make_flow_estimator(options_.pipeline.flow);
    const cv::Mat& ignore = preprocessor_.ignore_mask();  // read-only after create()
    while (auto job = jobs_.pop_numbered()) {
        auto& [index, work] = *job;
        FrameFields out;
        out.frame = work.frame->frame;
        out.index = static_cast<std::int64_t>(index);
        out.moving = work.frame->moving;
        out.stationary = work.frame->stationary;
        const auto t0 = Clock::now();
        if (work.next && options_.compute_flow) {
            flow->compute(work.frame->flow_input, work.next->flow_input, out.flow);
        } else {
            // create + setTo, not Mat::zeros: OpenCV's MatExpr singleton is
            // initialised with an unsynchronised check that races across workers.
            out.flow.create(work.frame->flow_input.size(), CV_32FC2);
            out.flow.setTo(cv::Scalar::all(0));
        }
        if (!ignore.empty()) out.flow.setTo(cv::Scalar::all(0), ignore);
        out.flow_done = Clock::now();
        out.flow_ms = ms_between(t0, out.flow_done);
        out.mean_flow = mean_magnitude(out.flow);
        out.seeds = generate_seeds(out.flow, options_.pipeline.seeds, ignore, out.frame->seq);
        {
            std::lock_guard lock(mu_);
            flow_ms_total_ += out.flow_ms;
            ++flow_count_;
        }
        PreparedFramePtr fields_from = out.moving.empty() ? work.frame : nullptr;
        if (!results_.push({index, std::move(out), std::move(fields_from)})) break;
    }
}

void Pipeline::run_bricker() {
    Bricker bricker(frames_per_brick_, colour_stride());
    std::map<std::uint64_t, Numbered> pending;  // results that came out of order
    std::uint64_t next_index = 0;
    const auto live_edge = options_.live_edge_hz > 0.0
                               ? std::chrono::duration_cast<Clock::duration>(
                                     std::chrono::duration<double>(1.0 / options_.live_edge_hz))
                               : Clock::duration::zero();
    Clock::time_point last_delivery = Clock::now();
    auto emit = [&](std::optional<Brick> brick) {
        if (!brick) return true;
        last_delivery = brick->done;
        const double latency = ms_between(brick->frames.back()->frame->ingest, brick->done);
        {
            std::lock_guard lock(mu_);
            frames_out_ += static_cast<std::uint64_t>(brick->frame_count);
            ++bricks_out_;
            brick_latency_ms_ = latency;
        }
        return bricks_.push(std::make_shared<const Brick>(std::move(*brick)));
    };
    // The live edge also shows frames that stopped coming (a paused replay,
    // a stalled camera): the wait for results ends at the next snapshot time.
    Clock::time_point next_snapshot = Clock::now() + live_edge;
    auto take_snapshot = [&] {
        next_snapshot = Clock::now() + live_edge;
        // None when the brick gained no frames (a result that came out of order).
        auto snapshot = bricker.snapshot();
        if (!snapshot) return true;
        last_delivery = snapshot->done;
        {
            std::lock_guard lock(mu_);
            ++growing_out_;
        }
        return bricks_.push(std::make_shared<const Brick>(std::move(*snapshot)));
    };
    bool open = true;
    while (open) {
        std::optional<Numbered> result;
        if (live_edge > Clock::duration::zero()) {
            bool timed_out = false;
            result = results_.pop_until(next_snapshot, &timed_out);
            if (timed_out) {
                open = take_snapshot();
                continue;
            }
        } else {
            result = results_.pop();
        }
        if (!result) break;
        const std::uint64_t index = result->index;
        pending.emplace(index, std::move(*result));
        for (auto it = pending.begin(); it != pending.end() && it->first == next_index;
             it = pending.erase(it), ++next_index) {
            Numbered& r = it->second;
            if (r.prepared) {
                ObjectMasks masks = preprocessor_.object_fields(*r.prepared);
                r.frame.moving = std::move(masks.moving);
                r.frame.stationary = std::move(masks.stationary);
            }
            if (detector_ && !event_frames_.push(r.frame)) {
                open = false;
                break;
            }
            if (!emit(bricker.add(r.frame))) {
                open = false;
                break;
            }
        }
        if (open && live_edge > Clock::duration::zero() &&
            Clock::now() - last_delivery >= live_edge) {
            open = take_snapshot();
        }
    }
    // Every index below the last popped job reaches here, so nothing is pending
    // unless stop() cut the stream short.
    if (open && !stop_) emit(bricker.finish());
    bricks_.close();
    event_frames_.close();
}

void Pipeline::run_events() {
    const bool live = source_->info().live;
    TrackCounts counts;
    while (auto next = event_frames_.pop()) {
        const FrameFields& field = *next;
        EventFrame f;
        f.index = field.index;
        f.t = field.frame->timestamp_s;
        if (live) {
            // The wall time of its arrival, from the steady clock's ingest time.
            const auto age = Clock::now() - field.frame->ingest;
            f.wall = std::chrono::duration<double>(
                         (std::chrono::system_clock::now() -
                          std::chrono::duration_cast<std::chrono::system_clock::duration>(age))
                             .time_since_epoch())
                         .count();
        }
        f.colour = field.frame->colour;
        f.grey = field.frame->grey;
        f.moving = field.moving;
        f.stationary = field.stationary;
        f.flow = field.flow;
        for (const EventUpdate& u : detector_->update(f)) {
            if (options_.on_event) options_.on_event(u);
        }
        if (options_.on_track_counts && detector_->counts() != counts) {
            counts = detector_->counts();
            options_.on_track_counts(counts);
        }
    }
}

}  // namespace vvr::pipeline
