#include "vvr/server/daemon.hpp"

#include <spdlog/spdlog.h>
#include <nlohmann/json.hpp>

#include <cmath>

#include "vvr/pipeline/analysis/background_model.hpp"
#include "vvr/pipeline/record/clip.hpp"
#include "vvr/pipeline/source/network.hpp"
#include "vvr/pipeline/source/recording.hpp"
#include "vvr/pipeline/source/source.hpp"
#include "vvr/pipeline/volume/brick.hpp"
#include "vvr/pipeline/volume/preprocess.hpp"
#include "vvr/render/brick_ring.hpp"
#include "vvr/server/jpeg.hpp"
#include "vvr/version.hpp"

namespace vvr::server {

namespace {

// A source's ring (render/brick_ring.hpp) for its input: the frame size it
// works at and the settings the render thread will make its ring with.
struct RingNeeds {
    cv::Size frame;
    render::RingSettings ring;
};

RingNeeds ring_needs(const config::DaemonConfig& config, cv::Size input, double fps) {
    const int m = pipeline::frames_per_brick(config.pipeline.brick_seconds, fps);
    return {pipeline::working_size(input, config.pipeline.max_width, config.pipeline.max_height),
            render::ring_settings_for(config.render, m, fps)};
}

}  // namespace

// The config as a whole against the GPU: each source's ring within the
// context's texture limits, all of them within /server/memory_budget_mb.
// Sizes are those the inputs report, or for those not open yet (cameras,
// absent files) the capture settings and the working-size bound.
Status check_gpu_memory(const config::DaemonConfig& config,
                        const std::vector<std::optional<pipeline::SourceInfo>>& infos,
                        const render::GlInfo& gl) {
    std::uint64_t total = 0;
    std::string per_source;
    for (std::size_t i = 0; i < config.sources.size(); ++i) {
        const auto& src = config.sources[i];
        cv::Size input(src.input_settings.capture.width, src.input_settings.capture.height);
        double fps = pipeline::is_device_input(src.input) ? src.input_settings.capture.fps
                                                          : src.input_settings.fallback_fps;
        if (i < infos.size() && infos[i]) {
            input = {infos[i]->width, infos[i]->height};
            if (infos[i]->fps > 0.0) fps = infos[i]->fps;
        }
        const RingNeeds n = ring_needs(config, input, fps);
        const int frames = n.ring.frames();
        const int layers = n.ring.colour_layers();
        const std::uint64_t bytes = n.ring.gpu_bytes(n.frame);
        const std::string at = "/sources/" + std::to_string(i) + " (" + src.id + ")";
        if (gl.max_3d_texture_size > 0 &&
            (frames > gl.max_3d_texture_size || n.frame.width > gl.max_3d_texture_size ||
             n.frame.height > gl.max_3d_texture_size)) {
            return usage_error(
                at + ": its ring of " + std::to_string(frames) + " frames of " +
                std::to_string(n.frame.width) + "x" + std::to_string(n.frame.height) +
                " exceeds the GPU's 3D texture size " + std::to_string(gl.max_3d_texture_size) +
                "; lower /render/bricks, /pipeline/brick_seconds or "
                "/pipeline/max_width and max_height");
        }
        if (gl.max_array_texture_layers > 0 && layers > gl.max_array_texture_layers) {
            return usage_error(at + ": its video span needs " + std::to_string(layers) +
                               " colour layers, more than the GPU's " +
                               std::to_string(gl.max_array_texture_layers) +
                               "; raise /render/span_interval_s or lower /render/bricks");
        }
        // A recorded source has a second ring for its review.
        const std::uint64_t rings = src.record.enabled ? 2 : 1;
        total += rings * bytes;
        per_source += (per_source.empty() ? "" : ", ") + src.id + " " +
                      std::to_string((rings * bytes) >> 20) + " MB" +
                      (rings > 1 ? " (with its review)" : "");
    }
    const std::uint64_t budget = static_cast<std::uint64_t>(config.server.memory_budget_mb) << 20;
    if (total > budget) {
        return usage_error("/server/memory_budget_mb: the sources' rings need " +
                           std::to_string(total >> 20) + " MB of GPU memory (" + per_source +
                           "), more than the budget of " +
                           std::to_string(config.server.memory_budget_mb) +
                           " MB; lower /render/bricks, /pipeline/brick_seconds or "
                           "/pipeline/max_width and max_height, or raise the budget");
    }
    spdlog::info("GPU rings: {} MB ({}) of a {} MB budget", total >> 20, per_source,
                 config.server.memory_budget_mb);
    return {};
}

Daemon::Daemon(const config::DaemonConfig& config)
    : config_(config), started_(std::chrono::steady_clock::now()) {
    for (const auto& s : config.sources) ids_.push_back(s.id);
}

Result<std::unique_ptr<Daemon>> Daemon::start(const config::DaemonConfig& config,
                                              const render::EglOptions& egl) {
    if (Status s = config::check_daemon_config(config); !s) return s.error();
    // Inputs that cannot be right (a malformed spec, an unknown scene) stop
    // the start; one that is merely absent now is retried by its runner.
    std::vector<std::optional<pipeline::SourceInfo>> infos;
    for (std::size_t i = 0; i < config.sources.size(); ++i) {
        const auto& src = config.sources[i];
        if (pipeline::is_live_input(src.input)) {
            // A camera is opened once, by its runner: opening it here too would
            // stream it, close it and open it again (and a network camera may
            // take its open timeout to answer).
            if (Status s = pipeline::check_live_input(src.input, src.input_settings); !s) {
                return usage_error("/sources/" + std::to_string(i) +
                                   "/input: " + s.error().message);
            }
            infos.push_back(std::nullopt);
            continue;
        }
        auto opened = pipeline::open_source(src.input, src.input_settings);
        if (!opened && opened.error().kind == ErrorKind::usage) {
            return usage_error("/sources/" + std::to_string(i) +
                               "/input: " + opened.error().message);
        }
        if (!opened) spdlog::warn("source {}: {} (will retry)", src.id, opened.error().message);
        infos.push_back(opened ? std::optional((*opened)->info()) : std::nullopt);
    }
    std::unique_ptr<Daemon> d(new Daemon(config));
    Daemon* self = d.get();
    if (Status s = d->start_recorders(); !s) return s.error();
    // The event store opens first: a folder it cannot use stops the start.
    auto password = config::load_mqtt_password(config.events.mqtt);
    if (!password) return password.error();
    auto events = EventHub::start(config.events, *password);
    if (!events) return events.error();
    d->events_ = std::move(events).value();
    spdlog::info("events: {}", d->events_->store().path());
    // The render service's slots: the sources, then a review of each recorded one.
    std::vector<std::string> slots = d->ids_;
    for (std::size_t i = 0; i < config.sources.size(); ++i) {
        if (d->recorders_[i]) slots.push_back(d->ids_[i] + "~review");
    }
    d->slots_ = slots.size();
    auto render =
        RenderService::start(slots, config.render, config.stream, egl, [self](std::size_t source) {
            if (HttpServer* h = self->notify_.load()) h->notify_image(source);
        });
    if (!render) return render.error();
    d->render_ = std::move(render).value();
    spdlog::info("renderer: {}", d->render_->renderer());
    if (Status s = check_gpu_memory(config, infos, d->render_->gl_info()); !s) return s.error();
    for (std::size_t i = 0; i < config.sources.size(); ++i) {
        d->runners_.push_back(std::make_unique<SourceRunner>(
            i, config.sources[i], config.pipeline, config.stream, config.render, *d->render_));
        if (infos[i]) d->runners_.back()->describe(*infos[i]);
        EventHub* hub = d->events_.get();
        const std::string id = config.sources[i].id;
        d->runners_.back()->set_events(
            config.events.rules, [hub](const pipeline::EventUpdate& u) { hub->publish(u); },
            [hub, id](const pipeline::TrackCounts& c) { hub->set_track_counts(id, c); });
        if (pipeline::Recorder* recorder = d->recorders_[i].get()) {
            d->runners_.back()->set_packet_sink(
                [recorder](const pipeline::EncodedPacket& p) { recorder->push(p); });
        }
    }
    // A review runner per recorded source, in the slots after the sources.
    d->review_slots_.assign(config.sources.size(), 0);
    for (std::size_t i = 0; i < config.sources.size(); ++i) {
        if (!d->recorders_[i]) continue;
        const std::size_t slot = d->runners_.size();
        config::SourceSettings review = config.sources[i];
        review.input = "recordings:" + d->recordings_dir_.string() + "?source=" + review.id;
        d->runners_.push_back(std::make_unique<SourceRunner>(
            slot, review, config.pipeline, config.stream, config.render, *d->render_));
        d->runners_.back()->set_review(d->recordings_dir_.string());
        d->render_->keep_off_wall(slot);
        d->review_slots_[i] = slot;
    }
    auto http = HttpServer::start(config.server, *d);
    if (!http) return http.error();
    d->http_ = std::move(http).value();
    d->notify_ = d->http_.get();
    for (auto& r : d->runners_) r->start();
    return d;
}

Daemon::~Daemon() { stop(); }

void Daemon::stop() {
    if (stopped_) return;
    stopped_ = true;
    using Clock = std::chrono::steady_clock;
    const auto ms = [](Clock::time_point since) {
        return std::chrono::duration<double, std::milli>(Clock::now() - since).count();
    };
    auto t = Clock::now();
    for (auto& r : runners_) r->stop();
    spdlog::debug("sources stopped in {:.0f} ms", ms(t));
    notify_ = nullptr;
    t = Clock::now();
    if (render_) render_->stop();
    spdlog::debug("render thread stopped in {:.0f} ms", ms(t));
    t = Clock::now();
    if (http_) http_->stop();
    spdlog::debug("server stopped in {:.0f} ms", ms(t));
    t = Clock::now();
    recorders_.clear();  // each closes its open segment
    spdlog::debug("recordings closed in {:.0f} ms", ms(t));
    t = Clock::now();
    events_.reset();  // writes what is queued, says offline to MQTT
    spdlog::debug("events stopped in {:.0f} ms", ms(t));
}

std::string Daemon::url() const {
    const std::string host =
        config_.server.listen == "0.0.0.0" ? "127.0.0.1" : config_.server.listen;
    return std::string(http_->tls() ? "https" : "http") + "://" + host + ":" +
           std::to_string(port()) + "/";
}

Status Daemon::start_recorders() {
    const config::RecordingsSettings& settings = config_.recordings;
    recordings_dir_ = settings.dir.empty()
                          ? std::filesystem::path(default_event_dir()) / "recordings"
                          : std::filesystem::path(settings.dir);
    recording_budget_ = std::make_shared<pipeline::RecordingBudget>(
        static_cast<std::uint64_t>(settings.budget_gb * 1e9));
    for (std::size_t i = 0; i < config_.sources.size(); ++i) {
        const auto& src = config_.sources[i];
        recorders_.emplace_back();
        if (!src.record.enabled) continue;
        const std::string at = "/sources/" + std::to_string(i) + "/record/enabled";
        if (!pipeline::is_network_input(src.input) && !pipeline::is_device_input(src.input)) {
            return usage_error(at + ": " + pipeline::display_input(src.input) +
                               " gives no encoded video to record; cameras are recorded: network "
                               "ones (rtsp://, rtsps://, http(s)://) and V4L2 ones (v4l2:)");
        }
        pipeline::RecordOptions options;
        options.dir = recordings_dir_ / src.id;
        options.segment_s = src.record.segment_s;
        options.retain_hours = src.record.retain_hours;
        options.retain_bytes = static_cast<std::uint64_t>(src.record.retain_gb * 1e9);
        options.queue = settings.queue;
        options.budget = recording_budget_;
        auto recorder = pipeline::Recorder::start(std::move(options));
        if (!recorder) return usage_error("/recordings/dir: " + recorder.error().message);
        recorders_.back() = std::move(recorder).value();
        spdlog::info("source {}: recording into {}", src.id, (recordings_dir_ / src.id).string());
    }
    return {};
}

std::vector<pipeline::Segment> Daemon::segments_of(std::size_t source) const {
    if (const auto& r = recorders_.at(source)) return r->segments();
    std::error_code ec;
    const auto dir = recordings_dir_ / ids_.at(source);
    if (!std::filesystem::is_directory(dir, ec)) return {};
    return pipeline::list_segments(dir);
}

std::size_t Daemon::home_of(std::size_t slot) const {
    for (std::size_t i = 0; i < review_slots_.size(); ++i) {
        if (review_slots_[i] == slot) return i;
    }
    return slot;
}

std::optional<std::size_t> Daemon::review_slot(std::size_t source) const {
    if (source >= review_slots_.size() || review_slots_[source] == 0) return std::nullopt;
    return review_slots_[source];
}

std::optional<RecordingStatus> Daemon::recording_status(std::size_t source) const {
    const auto& recorder = recorders_.at(source);
    if (!recorder) return std::nullopt;
    const pipeline::RecorderStats stats = recorder->stats();
    RecordingStatus r;
    const SourceState state = runners_.at(source)->status().state;
    r.state = !stats.recording                  ? "stopped"
              : state == SourceState::streaming ? "recording"
                                                : "waiting";
    r.reason = stats.reason;
    const auto segments = recorder->segments();
    r.segments = segments.size();
    for (const auto& s : segments) r.disk_bytes += s.bytes;
    if (!segments.empty()) {
        r.from_unix_ms = segments.front().start_unix_ms;
        r.to_unix_ms = segments.back().end_unix_ms;
    }
    r.bytes_written = stats.bytes_written;
    r.segments_deleted = stats.deleted;
    r.packets_dropped = stats.packets_dropped;
    return r;
}

std::string Daemon::api_recordings(std::optional<std::size_t> source) const {
    const auto one = [this](std::size_t i) {
        nlohmann::json segments = nlohmann::json::array();
        for (const auto& s : segments_of(i)) {
            segments.push_back({{"file", s.file},
                                {"from", pipeline::format_wall_time(s.start_unix_ms)},
                                {"to", pipeline::format_wall_time(s.end_unix_ms)},
                                {"from_ms", s.start_unix_ms},
                                {"to_ms", s.end_unix_ms},
                                {"bytes", s.bytes},
                                {"packets", s.packets},
                                {"writing", s.writing}});
        }
        const auto status = recording_status(i);
        return nlohmann::json{
            {"source", ids_.at(i)},
            {"recording", status ? recording_json(*status) : nlohmann::json(nullptr)},
            {"segments", std::move(segments)}};
    };
    if (source) return one(*source).dump(2) + "\n";
    nlohmann::json sources = nlohmann::json::array();
    for (std::size_t i = 0; i < ids_.size(); ++i) {
        nlohmann::json j = one(i);
        if (j["recording"].is_null() && j["segments"].empty()) continue;
        sources.push_back(std::move(j));
    }
    return nlohmann::json{{"sources", std::move(sources)}}.dump(2) + "\n";
}

namespace {

class ClipBody final : public BodyStream {
  public:
    explicit ClipBody(std::unique_ptr<pipeline::ClipReader> reader) : reader_(std::move(reader)) {}
    Result<bool> read(std::string& out, std::size_t want) override {
        return reader_->read(out, want);
    }

  private:
    std::unique_ptr<pipeline::ClipReader> reader_;
};

}  // namespace

Result<ClipResponse> Daemon::open_clip(std::size_t source, std::int64_t from, std::int64_t to) {
    const auto dir = recordings_dir_ / ids_.at(source);
    auto reader = pipeline::ClipReader::open(dir, segments_of(source), from, to);
    if (!reader) return reader.error();
    std::string name = pipeline::segment_file_name(from);
    return ClipResponse{std::make_unique<ClipBody>(std::move(reader).value()),
                        ids_.at(source) + "-" + name};
}

DaemonSnapshot Daemon::snapshot() const {
    DaemonSnapshot d;
    d.version = kVersion;
    d.uptime_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - started_).count();
    d.renderer = render_->renderer();
    for (std::size_t i = 0; i < ids_.size(); ++i) {
        d.sources.push_back(source_snapshot(i));
    }
    if (http_) d.server = http_->counters();
    if (recording_budget_) d.recordings_budget_bytes = recording_budget_->bytes();
    return d;
}

// The runner's state, unless the source cannot be shown (its GPU ring or
// its renders fail): then that is its error.
SourceSnapshot Daemon::source_snapshot(std::size_t source) const {
    SourceSnapshot s{runners_.at(source)->status(), render_->stats(source),
                     recording_status(home_of(source))};
    if (!s.render.error.empty() && s.source.state != SourceState::error) {
        s.source.state = SourceState::error;
        s.source.reason = s.render.error;
    }
    return s;
}

StreamImagePtr Daemon::latest(std::size_t source) const { return render_->latest(source); }
bool Daemon::image_current(std::size_t source) const { return render_->image_current(source); }
void Daemon::request_image(std::size_t source) { render_->request_image(source); }
void Daemon::watch(std::size_t source, int delta) {
    render_->watch(source, delta);
    // A review nobody watches any more stops: it would play on, unseen, up
    // to the newest recorded frame.
    SourceRunner& runner = *runners_.at(source);
    if (delta < 0 && runner.is_review() && render_->stats(source).watchers == 0)
        runner.end_review();
}

std::string Daemon::control(std::size_t source, const ControlMessage& message) {
    if (const auto* v = std::get_if<ViewChange>(&message.change)) {
        render_->change_view(source, *v);
        return ack_reply(message.id, "view");
    }
    if (const auto* r = std::get_if<RenderChange>(&message.change)) {
        render_->change_render(source, *r);
        return ack_reply(message.id, "render");
    }
    const auto& p = std::get<PlaybackChange>(message.change);
    SourceRunner& runner = *runners_.at(source);
    using Action = PlaybackChange::Action;
    if (p.action == Action::live) {
        // The connection watches the live ring again (the server switched it).
        nlohmann::json reply = nlohmann::json::parse(ack_reply(message.id, "playback"));
        reply["status"] = source_json(source_snapshot(source));
        return reply.dump();
    }
    if (p.action == Action::review && !runner.is_review()) {
        return error_reply({message.id, "/action",
                            "source " + runner.id() +
                                " is not recorded: a review needs /sources/N/record/enabled"});
    }
    if (!runner.status().seekable) {
        return error_reply({message.id, "/action",
                            "source " + runner.id() +
                                " is live: pause, resume, seek and speed are for files and "
                                "synthetic scenes"});
    }
    switch (p.action) {
        case Action::pause:
            runner.pause();
            break;
        case Action::resume:
            runner.resume();
            break;
        case Action::speed:
            runner.set_speed(p.speed);
            break;
        case Action::seek:
            if (Status s = runner.seek(p.position_s); !s) {
                return error_reply({message.id, "/position_s", s.error().message});
            }
            break;
        case Action::review:
            if (Status s = runner.review(p.time_ms); !s) {
                return error_reply({message.id, "/time_ms", s.error().message});
            }
            break;
        case Action::live:
            break;
    }
    nlohmann::json reply = nlohmann::json::parse(ack_reply(message.id, "playback"));
    reply["status"] = source_json(source_snapshot(source));
    return reply.dump();
}

std::string Daemon::hello(std::size_t source) const {
    nlohmann::json j = {{"type", "hello"},
                        {"protocol", "vvr.v1"},
                        {"version", kVersion},
                        {"source", ids_.at(source)},
                        {"sources", ids_},
                        {"renderer", render_->renderer()},
                        {"view", view_json(render_->view(source))},
                        {"status", source_json(source_snapshot(source))}};
    return j.dump();
}

std::string Daemon::source_status(std::size_t source) const {
    nlohmann::json j = source_json(source_snapshot(source));
    j["type"] = "status";
    return j.dump();
}

void Daemon::watch_tiles(int delta) { render_->watch_tiles(delta); }
StreamImagePtr Daemon::latest_tile(std::size_t source) const {
    return render_->latest_tile(source);
}

std::string Daemon::wall_hello() const {
    nlohmann::json sources = nlohmann::json::array();
    for (std::size_t i = 0; i < ids_.size(); ++i) {
        nlohmann::json s = source_json(source_snapshot(i));
        s["events"] = events_->summary(ids_[i]);
        sources.push_back(std::move(s));
    }
    const nlohmann::json j = {{"type", "wall"},
                              {"protocol", "vvr.v1"},
                              {"version", kVersion},
                              {"tile",
                               {{"width", config_.stream.tile_width},
                                {"height", config_.stream.tile_height},
                                {"hz", config_.stream.tile_hz}}},
                              {"sources", std::move(sources)}};
    return j.dump();
}

std::string Daemon::wall_status(std::size_t source) const {
    nlohmann::json j = source_json(source_snapshot(source));
    j["type"] = "status";
    j["events"] = events_->summary(ids_.at(source));
    return j.dump();
}

std::string Daemon::api_status() const { return status_json(snapshot()).dump(2) + "\n"; }

std::optional<std::vector<std::uint8_t>> Daemon::mask_view(std::size_t source) const {
    const pipeline::BrickPtr brick = runners_.at(source)->newest_brick();
    if (!brick) return std::nullopt;
    const pipeline::FieldFrame& frame = *brick->frames.back();
    const cv::Mat image = pipeline::overlay_masks(brick->newest_colour, frame.moving.unpack(),
                                                  frame.stationary.unpack());
    // A handle per request: the service thread is the only caller, and a
    // tuner asks about twice a second.
    auto encoder = JpegEncoder::create();
    if (!encoder) return std::nullopt;
    auto jpeg = encoder->encode(image, 85);
    if (!jpeg) return std::nullopt;
    return std::move(jpeg).value();
}

std::string Daemon::api_sources() const {
    nlohmann::json out = nlohmann::json::array();
    for (std::size_t i = 0; i < ids_.size(); ++i) {
        const SourceStatus s = runners_[i]->status();
        out.push_back(
            {{"id", s.id},
             {"input", s.input},
             {"width", s.width},
             {"height", s.height},
             {"fps", s.fps},
             {"seekable", s.seekable},
             {"duration_s", s.duration_s ? nlohmann::json(*s.duration_s) : nlohmann::json(nullptr)},
             {"view", view_json(render_->view(i))}});
    }
    return out.dump(2) + "\n";
}

std::string Daemon::metrics() const {
    return prometheus_text(snapshot()) + (events_ ? events_->prometheus_text() : std::string());
}

Result<std::string> Daemon::api_events(const EventQuery& query) const {
    if (!events_) return runtime_error("no event store");
    auto page = events_->store().query(query);
    if (!page) return page.error();
    return events_json(*page);
}

std::optional<std::vector<std::uint8_t>> Daemon::event_thumbnail(const std::string& id) const {
    if (!events_) return std::nullopt;
    return events_->store().thumbnail(id);
}

std::uint64_t Daemon::event_seq() const { return events_ ? events_->event_seq() : 0; }

std::vector<std::string> Daemon::event_messages(std::size_t source, std::uint64_t& after) const {
    if (!events_) return {};
    return events_->event_messages(runners_.at(source)->id(), after);
}

}  // namespace vvr::server
