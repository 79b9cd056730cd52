#include "vvr/server/render_service.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <future>
#include <map>
#include <optional>

#include <opencv2/imgproc.hpp>

#include <spdlog/spdlog.h>
#include <nlohmann/json.hpp>

#include "vvr/config/config.hpp"
#include "vvr/config/names.hpp"
#include "vvr/render/brick_ring.hpp"
#include "vvr/render/time_labels.hpp"
#include "vvr/render/volume_renderer.hpp"
#include "vvr/server/jpeg.hpp"
#include "vvr/server/render_scheduler.hpp"
#include "vvr/server/wall_clock.hpp"

namespace vvr::server {
namespace {

// When the newest frame shown was captured (Unix ms): a live camera's own
// clock where it sends one (a network camera's sender reports), else when
// the frame entered the pipeline. (A recording's frames carry the times they
// were recorded at: they are not live.)
double capture_unix_ms(const pipeline::Frame& frame, bool live) {
    return frame.camera_clock && live ? frame.timestamp_s * 1000.0 : unix_ms_of(frame.ingest);
}

using Clock = std::chrono::steady_clock;

// After the last interactive view change, the full-resolution image follows
// this much later (a drag sends changes far more often).
constexpr auto kRefineDelay = std::chrono::milliseconds(200);
// While hatching strokes are being built, an image this often shows those done.
constexpr auto kStrokePoll = std::chrono::milliseconds(250);
// A failing render, JPEG encoding or ring is tried again after this, doubling.
constexpr auto kFirstBackoff = std::chrono::milliseconds(500);
constexpr auto kMaxBackoff = std::chrono::milliseconds(30000);

}  // namespace

// One kind of failure of a source's rendering: logged once per cause (and
// when it ends), then tried again after a backoff that doubles, never in a
// tight loop.
struct RenderService::Backoff {
    explicit Backoff(std::string what_failed) : what(std::move(what_failed)) {}

    std::string what;   // "render", "GPU ring"
    std::string cause;  // empty: not failing
    Clock::time_point retry_at{};
    Clock::duration delay = kFirstBackoff;

    bool failing() const { return !cause.empty(); }
    bool due(Clock::time_point now) const { return cause.empty() || now >= retry_at; }
    void fail(const std::string& source, const std::string& message, Clock::time_point now) {
        if (message != cause) {
            spdlog::error("source {}: {}: {} (tried again with backoff)", source, what, message);
            delay = kFirstBackoff;
        } else {
            delay = std::min<Clock::duration>(delay * 2, kMaxBackoff);
        }
        cause = message;
        retry_at = now + delay;
    }
    void succeed(const std::string& source) {
        if (cause.empty()) return;
        spdlog::info("source {}: {} works again", source, what);
        cause.clear();
        delay = kFirstBackoff;
    }
};

nlohmann::json view_json(const ViewState& v) {
    const auto& r = v.render;
    const auto& tf = r.transfer_function;
    return {{"azimuth", r.camera.azimuth_deg},
            {"elevation", r.camera.elevation_deg},
            {"distance", r.camera.distance},
            {"effective_distance", v.effective_distance},
            {"layout", layout_name(r.layout)},
            {"field", field_name(r.field)},
            {"transfer_function", tf.points.empty() ? tf.preset : std::string("custom")},
            {"span", span_name(r.span)},
            {"geometry",
             {{"glyphs", r.glyphs.enabled},
              {"glyph_scale", r.glyphs.scale},
              {"streamline_steps", r.streamlines.steps},
              {"streamline_dt", r.streamlines.dt},
              {"trace_texture", r.streamlines.texture},
              {"seeds", config::seed_selection_name(r.seeds)},
              {"vt", r.vt},
              {"animate", v.animate}}},
            {"illustration",
             {{"mode", config::name_of(config::kIllustrationModeNames, r.illustration.mode)},
              {"iso", r.illustration.iso}}}};
}

struct RenderService::Slot {
    std::string id;
    ViewState view;
    std::uint64_t view_version = 1;
    bool interactive = false;
    Clock::time_point view_changed;
    std::optional<StreamShape> shape;  // a new stream, not yet seen by the render thread
    std::uint64_t epoch = 0;
    std::vector<pipeline::BrickPtr> pending;
    std::uint64_t dropped = 0;
    int watchers = 0;
    int requests = 0;
    StreamImagePtr latest;
    std::uint64_t next_seq = 1;
    // Set by the render thread.
    std::uint64_t ring_version = 0;  // 0: nothing to show yet
    std::uint64_t rendered_ring_version = 0;
    std::uint64_t rendered_view_version = 0;
    bool rendered_preview = false;
    RenderStats stats;
    RateMeter images;
    // The source's newest events by id, for the markers on its images.
    std::map<std::string, render::EventMarker> markers;

    bool refine_due(Clock::time_point now) const {
        return rendered_preview && !interactive_recent(now);
    }
    bool interactive_recent(Clock::time_point now) const {
        return interactive && now - view_changed < kRefineDelay;
    }
    // Animated trace lines want a new image every `period`.
    bool animating() const { return view.animate && view.render.streamlines.steps > 0; }
    bool animation_due(Clock::time_point now, Clock::duration period) const {
        return animating() && watchers > 0 && ring_version != 0 && now - last_image >= period;
    }
    // Hatching strokes were still being built at the last image: another
    // shows them when they are ready.
    bool strokes_pending = false;
    bool strokes_due(Clock::time_point now) const {
        return strokes_pending && watchers > 0 && ring_version != 0 &&
               now - last_image >= kStrokePoll;
    }
    Clock::time_point last_image;
    // Failures, guarded by mu_ like the rest.
    Backoff render_failure{"render"};
    Backoff ring_failure{"GPU ring"};

    bool stale() const {
        return ring_version != 0 &&
               (ring_version != rendered_ring_version || view_version != rendered_view_version);
    }

    // The wall's tile: the ring and view it shows, when, and how often.
    StreamImagePtr tile;
    std::uint64_t next_tile_seq = 1;
    std::uint64_t tile_ring_version = 0;
    std::uint64_t tile_view_version = 0;
    Clock::time_point tile_last{};
    RateMeter tiles;
    bool on_wall = true;  // false: a review's slot, which the wall does not show
    bool tile_stale() const {
        return on_wall && ring_version != 0 &&
               (ring_version != tile_ring_version || view_version != tile_view_version);
    }
};

// What the render thread takes of a slot for one turn.
struct RenderService::Job {
    std::optional<StreamShape> shape;
    std::vector<pipeline::BrickPtr> bricks;
    ViewState view;
    std::uint64_t view_version = 0;
    std::uint64_t dropped = 0;
    bool preview = false;
};

// The render thread's own part of a slot: the source's ring and what the
// renderer keeps of it (geometry, empty-space map, strokes), which go
// together when the source's stream starts afresh.
struct RenderService::Local {
    std::optional<StreamShape> shape;
    std::optional<render::BrickRing> ring;
    render::RingRenderState state;
};

RenderService::RenderService(std::vector<std::string> ids, const config::RenderSettings& render,
                             const config::StreamSettings& stream, ImageCallback on_image)
    : stream_(stream), on_image_(std::move(on_image)) {
    for (auto& id : ids) {
        auto slot = std::make_unique<Slot>();
        slot->id = std::move(id);
        slot->view.render = render;
        slots_.push_back(std::move(slot));
    }
}

Result<std::unique_ptr<RenderService>> RenderService::start(std::vector<std::string> source_ids,
                                                            const config::RenderSettings& render,
                                                            const config::StreamSettings& stream,
                                                            const render::EglOptions& egl,
                                                            ImageCallback on_image) {
    std::unique_ptr<RenderService> service(
        new RenderService(std::move(source_ids), render, stream, std::move(on_image)));
    std::promise<Status> started;
    auto result = started.get_future();
    service->thread_ = std::thread([svc = service.get(), egl, &started] {
        svc->run(egl, [&](Status s) { started.set_value(s); });
    });
    Status s = result.get();
    if (!s) {
        service->thread_.join();
        return s.error();
    }
    return service;
}

RenderService::~RenderService() { stop(); }

void RenderService::stop() {
    {
        std::lock_guard lock(mu_);
        stop_ = true;
    }
    wake_.notify_all();
    if (thread_.joinable()) thread_.join();
}

void RenderService::note_event(std::size_t source, const pipeline::Event& event,
                               cv::Size input_size) {
    if (event.type == pipeline::EventType::scene_empty || input_size.area() <= 0) return;
    render::EventMarker m;
    m.id = event.id;
    m.type = pipeline::to_string(event.type);
    m.frame = event.first_frame;
    m.centre = {(static_cast<float>(event.bbox.x) + 0.5f * static_cast<float>(event.bbox.width)) /
                    static_cast<float>(input_size.width),
                (static_cast<float>(event.bbox.y) + 0.5f * static_cast<float>(event.bbox.height)) /
                    static_cast<float>(input_size.height)};
    std::lock_guard lock(mu_);
    auto& markers = slots_.at(source)->markers;
    markers[m.id] = std::move(m);
    // Bounded: the oldest by frame go first.
    while (markers.size() > kMaxMarkers) {
        const auto oldest = std::min_element(
            markers.begin(), markers.end(),
            [](const auto& a, const auto& b) { return a.second.frame < b.second.frame; });
        markers.erase(oldest);
    }
}

void RenderService::begin_stream(std::size_t source, const StreamShape& shape) {
    std::lock_guard lock(mu_);
    Slot& s = *slots_.at(source);
    s.shape = shape;
    s.markers.clear();  // a new stream numbers its frames afresh
    s.epoch = shape.epoch;
    s.pending.clear();
    wake_.notify_all();
}

void RenderService::submit(std::size_t source, std::uint64_t epoch, pipeline::BrickPtr brick,
                           std::uint64_t dropped_frames) {
    std::lock_guard lock(mu_);
    Slot& s = *slots_.at(source);
    if (epoch != s.epoch) return;  // from a stream that a seek has replaced
    s.dropped = dropped_frames;
    // A growing brick supersedes the snapshot of the same brick still waiting.
    if (!s.pending.empty() && s.pending.back()->index == brick->index) {
        s.pending.back() = std::move(brick);
    } else {
        s.pending.push_back(std::move(brick));
    }
    // Bricks older than the ring holds would be overwritten unseen.
    const auto slots = static_cast<std::size_t>(s.view.render.bricks) + 1;
    if (s.pending.size() > slots) s.pending.erase(s.pending.begin());
    wake_.notify_all();
}

void RenderService::watch(std::size_t source, int delta) {
    std::lock_guard lock(mu_);
    Slot& s = *slots_.at(source);
    s.watchers += delta;
    s.stats.watchers = s.watchers;
    wake_.notify_all();
}

void RenderService::change_view(std::size_t source, const ViewChange& change) {
    std::lock_guard lock(mu_);
    Slot& s = *slots_.at(source);
    auto& cam = s.view.render.camera;
    if (change.azimuth_deg) cam.azimuth_deg = *change.azimuth_deg;
    if (change.elevation_deg) cam.elevation_deg = *change.elevation_deg;
    if (change.distance) cam.distance = *change.distance;
    s.interactive = change.interactive;
    s.view_changed = Clock::now();
    ++s.view_version;
    wake_.notify_all();
}

void RenderService::change_render(std::size_t source, const RenderChange& change) {
    std::lock_guard lock(mu_);
    Slot& s = *slots_.at(source);
    change.apply(s.view.render, s.view.animate);
    s.interactive = false;
    ++s.view_version;
    wake_.notify_all();
}

void RenderService::request_image(std::size_t source) {
    std::lock_guard lock(mu_);
    ++slots_.at(source)->requests;
    wake_.notify_all();
}

void RenderService::keep_off_wall(std::size_t source) {
    std::lock_guard lock(mu_);
    slots_.at(source)->on_wall = false;
}

void RenderService::watch_tiles(int delta) {
    std::lock_guard lock(mu_);
    tile_watchers_ += delta;
    wake_.notify_all();
}

StreamImagePtr RenderService::latest_tile(std::size_t source) const {
    std::lock_guard lock(mu_);
    return slots_.at(source)->tile;
}

StreamImagePtr RenderService::latest(std::size_t source) const {
    std::lock_guard lock(mu_);
    return slots_.at(source)->latest;
}

bool RenderService::image_current(std::size_t source) const {
    std::lock_guard lock(mu_);
    const Slot& s = *slots_.at(source);
    return s.latest && !s.stale() && !s.rendered_preview && s.shape == std::nullopt &&
           s.pending.empty();
}

ViewState RenderService::view(std::size_t source) const {
    std::lock_guard lock(mu_);
    return slots_.at(source)->view;
}

RenderStats RenderService::stats(std::size_t source) const {
    std::lock_guard lock(mu_);
    const Slot& s = *slots_.at(source);
    RenderStats out = s.stats;
    const auto now = Clock::now();
    out.fps = s.images.rate(now);
    out.tile_fps = s.tiles.rate(now);
    return out;
}

bool RenderService::uploads_pending_locked() const {
    return std::any_of(slots_.begin(), slots_.end(),
                       [](const auto& p) { return p->shape || !p->pending.empty(); });
}

bool RenderService::render_due_locked(const Slot& s, Clock::time_point now) const {
    if (s.ring_version == 0 || !s.render_failure.due(now)) return false;
    return s.requests > 0 || (s.watchers > 0 && (s.stale() || s.refine_due(now))) ||
           s.animation_due(now, animate_period()) || s.strokes_due(now);
}

bool RenderService::tile_due_locked(const Slot& s, Clock::time_point now) const {
    return tile_watchers_ > 0 && s.tile_stale() && s.render_failure.due(now) &&
           (!s.tile || now - s.tile_last >= tile_period());
}

void RenderService::run(const render::EglOptions& egl, std::function<void(Status)> started) {
    auto context = render::EglContext::create(egl);
    if (!context) {
        started(context.error());
        return;
    }
    auto renderer = render::VolumeRenderer::create();
    if (!renderer) {
        started(renderer.error());
        return;
    }
    // A stroke build never holds up an image; a few run at once for all sources.
    renderer->set_asynchronous_strokes(true, stream_.stroke_builds);
    auto encoder = JpegEncoder::create();
    if (!encoder) {
        started(encoder.error());
        return;
    }
    renderer_ = context->info().gl_renderer + " (" + context->info().platform + ")";
    gl_info_ = context->info();
    started(Status{});
    started = nullptr;  // the promise it refers to is gone once start() returns

    std::vector<Local> locals(slots_.size());
    RenderScheduler scheduler(slots_.size(), stream_.render_budget);
    bool uploaded_again = false;
    // Each turn: every source's new bricks into its ring, then one render,
    // of the source the scheduler picks.
    for (;;) {
        std::vector<Job> jobs(slots_.size());
        {
            std::unique_lock lock(mu_);
            for (;;) {
                if (stop_ || uploads_pending_locked()) break;
                const auto now = Clock::now();
                const bool due = std::any_of(slots_.begin(), slots_.end(), [&](const auto& p) {
                    return render_due_locked(*p, now) || tile_due_locked(*p, now);
                });
                // Sleep until woken, the budget allows the next render, or
                // the next refine, animation step, stroke poll, retry or tile.
                std::optional<Clock::time_point> deadline;
                const auto until = [&](Clock::time_point t) {
                    if (!deadline || t < *deadline) deadline = t;
                };
                if (due) {
                    const auto wait = scheduler.wait(now);
                    if (wait <= Clock::duration::zero()) break;
                    until(now + wait);
                }
                for (const auto& p : slots_) {
                    if (p->rendered_preview && p->watchers > 0)
                        until(p->view_changed + kRefineDelay);
                    if (p->animating() && p->watchers > 0 && p->ring_version != 0)
                        until(p->last_image + animate_period());
                    if (p->strokes_pending && p->watchers > 0 && p->ring_version != 0)
                        until(p->last_image + kStrokePoll);
                    if (p->render_failure.failing() &&
                        (p->watchers > 0 || p->requests > 0 || tile_watchers_ > 0))
                        until(p->render_failure.retry_at);
                    if (tile_watchers_ > 0 && p->tile_stale()) until(p->tile_last + tile_period());
                }
                if (deadline)
                    wake_.wait_until(lock, *deadline);
                else
                    wake_.wait(lock);
            }
            if (stop_) break;
            const auto now = Clock::now();
            for (std::size_t i = 0; i < slots_.size(); ++i) {
                Slot& s = *slots_[i];
                Job& j = jobs[i];
                j.shape = std::exchange(s.shape, std::nullopt);
                j.bricks = std::exchange(s.pending, {});
                j.view = s.view;
                j.view_version = s.view_version;
                j.dropped = s.dropped;
                j.preview = s.interactive_recent(now) && s.requests == 0;
            }
        }

        for (std::size_t i = 0; i < slots_.size(); ++i) {
            if (!jobs[i].shape && jobs[i].bricks.empty()) continue;
            const auto t0 = Clock::now();
            upload(i, jobs[i], locals[i]);
            const auto t1 = Clock::now();
            scheduler.spend(t1 - t0, t1);
        }

        // The one render of this turn: a viewer's image before the source's tile.
        std::vector<std::size_t> due;
        std::vector<bool> view_due(slots_.size(), false);
        const auto now = Clock::now();
        if (scheduler.wait(now) > Clock::duration::zero()) continue;
        {
            std::lock_guard lock(mu_);
            for (std::size_t i = 0; i < slots_.size(); ++i) {
                const Local& L = locals[i];
                if (!L.ring || L.ring->end_frame() <= 0) continue;
                view_due[i] = render_due_locked(*slots_[i], now);
                if (view_due[i] || tile_due_locked(*slots_[i], now)) due.push_back(i);
            }
        }
        const auto pick = scheduler.pick(due, now);
        if (!pick) continue;
        {
            // Bricks that came during the uploads go in first, so the image
            // shows them; once per image, so a stream of bricks never holds
            // images back.
            std::lock_guard lock(mu_);
            if (!uploaded_again && uploads_pending_locked()) {
                uploaded_again = true;
                continue;
            }
        }
        uploaded_again = false;
        const std::size_t i = *pick;
        const bool made = view_due[i] ? render_view(i, jobs[i], locals[i], *renderer, *encoder)
                                      : render_tile(i, jobs[i], locals[i], *renderer, *encoder);
        const auto t1 = Clock::now();
        scheduler.charge(i, t1 - now, t1);
        {
            std::lock_guard lock(mu_);
            for (std::size_t k = 0; k < slots_.size(); ++k)
                slots_[k]->stats.usage = scheduler.usage(k, t1);
        }
        if (made && on_image_) on_image_(i);
    }
    // GL objects go before the context, on this thread; the renderer's
    // stroke builds stop at their next row or seed.
    const auto t0 = Clock::now();
    locals.clear();
    renderer = Result<render::VolumeRenderer>(usage_error("stopped"));
    spdlog::debug("renderer released in {:.0f} ms",
                  std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
}

bool RenderService::upload(std::size_t i, Job& j, Local& L) {
    Slot& slot = *slots_[i];
    const config::RenderSettings& rs = j.view.render;
    bool pushed = false;
    if (j.shape) {
        L.shape = j.shape;
        L.ring.reset();
        L.state = {};
    }
    for (const auto& brick : j.bricks) {
        if (!L.ring && L.shape) {
            {
                std::lock_guard lock(mu_);
                if (!slot.ring_failure.due(Clock::now())) break;  // backing off
            }
            auto created = render::BrickRing::create(
                L.shape->frame_size,
                render::ring_settings_for(rs, L.shape->frames_per_brick, L.shape->fps));
            std::lock_guard lock(mu_);
            if (!created) {
                slot.ring_failure.fail(slot.id, created.error().message, Clock::now());
                slot.stats.error = "GPU ring: " + created.error().message;
                ++slot.stats.failures;
                break;
            }
            slot.ring_failure.succeed(slot.id);
            slot.stats.error.clear();
            L.ring.emplace(std::move(created).value());
        }
        if (!L.ring) break;
        if (Status s = L.ring->push(brick); !s) {
            spdlog::error("source {}: brick {}: {}", slot.id, brick->index, s.error().message);
            continue;
        }
        pushed = true;
    }
    if (L.ring &&
        (L.ring->settings().field != rs.field || L.ring->settings().flow_max != rs.flow_max)) {
        if (Status s = L.ring->set_field(rs.field, rs.flow_max); !s) {
            spdlog::error("source {}: {}", slot.id, s.error().message);
        }
        pushed = true;
    }
    std::lock_guard lock(mu_);
    if (j.shape) {
        // A new ring, counted afresh: what was rendered of the old one says
        // nothing of it (its versions could come round to the same numbers).
        slot.ring_version = 0;
        slot.rendered_ring_version = 0;
        slot.tile_ring_version = 0;
    }
    if (pushed) {
        ++slot.ring_version;
        slot.stats.bricks += j.bricks.size();
    }
    if (j.shape || pushed) {
        slot.stats.gpu_bytes = L.ring ? L.ring->gpu_bytes() : 0;
        slot.stats.frame_bytes = L.ring ? L.ring->frame_bytes() : 0;
    }
    return j.shape || pushed;
}

bool RenderService::render_view(std::size_t i, Job& j, Local& L, render::VolumeRenderer& renderer,
                                JpegEncoder& encoder) {
    Slot& slot = *slots_[i];
    const float scale = j.preview ? stream_.preview_scale : 1.0f;
    config::RenderSettings settings = j.view.render;
    if (j.view.animate) {
        // The phase runs with the clock, so every viewer sees the stripes move alike.
        settings.streamlines.texture = true;
        settings.streamlines.phase += static_cast<float>(
            stream_.animate_speed *
            std::fmod(std::chrono::duration<double>(Clock::now() - started_at_).count(), 3600.0));
    }
    // A failure is this image's: the source keeps its last image, is tried
    // again after a backoff, and the other sources go on. The image stays
    // due (stale), so the backoff's due() alone times the retry, also for a
    // source that gets no new brick (paused, ended).
    const auto failed = [&](const std::string& message) {
        std::lock_guard lock(mu_);
        slot.render_failure.fail(slot.id, message, Clock::now());
        slot.stats.error = "render: " + message;
        ++slot.stats.failures;
    };
    Result<cv::Mat> image = usage_error("not rendered");
    try {
        image = renderer.render(*L.ring, L.state, settings, std::nullopt, scale);
    } catch (const std::exception& e) {  // out of memory for one buffer, an OpenCV error
        image = runtime_error(e.what());
    }
    if (!image) {
        failed(image.error().message);
        return false;
    }
    const auto t0 = Clock::now();
    auto jpeg = encoder.encode(*image, stream_.jpeg_quality);
    const double encode_ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
    if (!jpeg) {
        failed("JPEG: " + jpeg.error().message);
        return false;
    }
    const auto& resident = L.ring->resident();
    const pipeline::Brick& newest = *resident.back();
    const pipeline::Frame& frame = *newest.frames.back()->frame;
    const auto& stats = renderer.last();
    const auto& cam = renderer.camera();
    const render::FrameWindow& shown = renderer.window();
    // Live sources are labelled by the wall clock, files and scenes by media time.
    const auto labels = render::time_labels(
        *L.ring, renderer, image->size(),
        L.shape && L.shape->live ? render::LabelClock::wall : render::LabelClock::media);
    nlohmann::json labels_json = nlohmann::json::array();
    for (const render::TimeLabel& l : labels) {
        labels_json.push_back({{"text", l.text},
                               {"x", l.x},
                               {"y", l.y},
                               {"frame", l.frame},
                               {"side", render::label_side_name(l.side)}});
    }
    auto out = std::make_shared<StreamImage>();
    out->source = i;
    out->width = image->cols;
    out->height = image->rows;
    out->preview = j.preview;
    out->jpeg = std::move(jpeg).value();
    j.view.effective_distance = glm::length(cam.eye - cam.target);
    std::lock_guard lock(mu_);
    const auto now = Clock::now();
    slot.view.effective_distance = j.view.effective_distance;
    out->seq = slot.next_seq++;
    slot.images.add(now);
    nlohmann::json meta = {{"type", "image"},
                           {"source", slot.id},
                           {"seq", out->seq},
                           {"width", out->width},
                           {"height", out->height},
                           {"bytes", out->jpeg.size()},
                           {"preview", j.preview},
                           {"frames", {shown.first, shown.end}},
                           {"brick", newest.index},
                           {"growing", newest.growing},
                           {"newest_frame", frame.seq},
                           {"media_time_s", frame.timestamp_s},
                           {"capture_ms", capture_unix_ms(frame, L.shape && L.shape->live)},
                           {"rendered_ms", unix_ms(std::chrono::system_clock::now())},
                           {"render_ms", stats.render_ms},
                           {"glyphs", stats.glyphs},
                           {"strokes", stats.strokes},
                           {"lines", stats.lines},
                           {"encode_ms", encode_ms},
                           {"fps", slot.images.rate(now)},
                           {"dropped", j.dropped},
                           {"view", view_json(j.view)}};
    meta["labels"] = std::move(labels_json);
    std::vector<render::EventMarker> markers;
    for (const auto& [id, m] : slot.markers) markers.push_back(m);
    std::sort(markers.begin(), markers.end(),
              [](const auto& a, const auto& b) { return a.frame < b.frame; });
    nlohmann::json markers_json = nlohmann::json::array();
    for (const render::EventMarker& m : render::place_markers(
             std::move(markers), shown, renderer.geometry(), cam, image->size())) {
        markers_json.push_back(
            {{"id", m.id}, {"type", m.type}, {"frame", m.frame}, {"x", m.x}, {"y", m.y}});
    }
    meta["markers"] = std::move(markers_json);
    meta["label_px"] = render::LabelLayout::for_image(image->size()).font_px;
    out->metadata = meta.dump();
    if (slot.render_failure.failing()) {
        slot.render_failure.succeed(slot.id);
        slot.stats.error.clear();
    }
    slot.latest = out;
    slot.requests = 0;
    slot.rendered_ring_version = slot.ring_version;
    slot.rendered_view_version = j.view_version;
    slot.rendered_preview = j.preview;
    slot.last_image = now;
    slot.strokes_pending =
        renderer.strokes_pending() > 0 &&
        (settings.illustration.mode == config::IllustrationMode::hatching ||
         settings.illustration.mode == config::IllustrationMode::hatching_surface);
    ++slot.stats.images;
    if (j.preview) ++slot.stats.previews;
    slot.stats.render_ms = stats.render_ms;
    slot.stats.encode_ms = encode_ms;
    slot.stats.jpeg_bytes = out->jpeg.size();
    return true;
}

bool RenderService::render_tile(std::size_t i, Job& j, Local& L, render::VolumeRenderer& renderer,
                                JpegEncoder& encoder) {
    Slot& slot = *slots_[i];
    // The source's view, small and still: no preview, no moving stripes.
    config::RenderSettings settings = j.view.render;
    settings.width = stream_.tile_width;
    settings.height = stream_.tile_height;
    std::uint64_t ring_version = 0;
    {
        std::lock_guard lock(mu_);
        ring_version = slot.ring_version;
    }
    Result<std::vector<std::uint8_t>> horseshoe = usage_error("not rendered");
    Result<std::vector<std::uint8_t>> frame_jpeg = usage_error("no frame");
    const pipeline::Brick& newest = *L.ring->resident().back();
    try {
        auto image = renderer.render(*L.ring, L.state, settings);
        horseshoe = image ? encoder.encode(*image, stream_.jpeg_quality)
                          : Result<std::vector<std::uint8_t>>(image.error());
        // The newest video frame, no larger than the tile.
        if (!newest.newest_colour.empty()) {
            cv::Mat frame = newest.newest_colour;
            const double fit = std::min(
                {1.0, double(settings.width) / frame.cols, double(settings.height) / frame.rows});
            if (fit < 1.0) cv::resize(frame, frame, {}, fit, fit, cv::INTER_AREA);
            frame_jpeg = encoder.encode(frame, stream_.jpeg_quality);
        }
    } catch (const std::exception& e) {
        horseshoe = runtime_error(e.what());
    }
    std::lock_guard lock(mu_);
    const auto now = Clock::now();
    // A tile that failed waits for the ring or view to change, or its period.
    slot.tile_ring_version = ring_version;
    slot.tile_view_version = j.view_version;
    slot.tile_last = now;
    if (!horseshoe) {
        spdlog::debug("source {}: tile: {}", slot.id, horseshoe.error().message);
        return false;
    }
    auto out = std::make_shared<StreamImage>();
    out->source = i;
    out->width = settings.width;
    out->height = settings.height;
    out->jpeg = std::move(horseshoe).value();
    if (frame_jpeg) out->frame_jpeg = std::move(frame_jpeg).value();
    out->seq = slot.next_tile_seq++;
    slot.tiles.add(now);
    const pipeline::Frame& frame = *newest.frames.back()->frame;
    out->metadata = nlohmann::json{{"type", "tile"},
                                   {"source", slot.id},
                                   {"seq", out->seq},
                                   {"width", out->width},
                                   {"height", out->height},
                                   {"bytes", out->jpeg.size()},
                                   {"frame_bytes", out->frame_jpeg.size()},
                                   {"newest_frame", frame.seq},
                                   {"media_time_s", frame.timestamp_s},
                                   {"capture_ms", capture_unix_ms(frame, L.shape && L.shape->live)},
                                   {"rendered_ms", unix_ms(std::chrono::system_clock::now())},
                                   {"render_ms", renderer.last().render_ms},
                                   {"fps", slot.tiles.rate(now)}}
                        .dump();
    slot.tile = out;
    ++slot.stats.tile_images;
    return true;
}

}  // namespace vvr::server
