#include "vvr/server/status.hpp"

#include <charconv>
#include <cmath>
#include <cstdint>
#include <functional>
#include <variant>

namespace vvr::server {
namespace {

// A sample's value: counts exactly as integers (a counter passes 2^53 long
// after it passes 10^6), measurements as the shortest decimal that reads
// back as the same double.
using Value = std::variant<std::uint64_t, double>;

std::string number(const Value& value) {
    char buf[32];
    if (const auto* n = std::get_if<std::uint64_t>(&value)) {
        return {buf, std::to_chars(buf, buf + sizeof buf, *n).ptr};
    }
    const double v = std::get<double>(value);
    // The Prometheus text format spells these NaN, +Inf and -Inf.
    if (std::isnan(v)) return "NaN";
    if (std::isinf(v)) return v > 0 ? "+Inf" : "-Inf";
    return {buf, std::to_chars(buf, buf + sizeof buf, v).ptr};
}

// One metric family: HELP, TYPE and a sample per source (ids are
// [A-Za-z0-9_-], so labels need no escaping).
void per_source(std::string& out, const DaemonSnapshot& d, const char* name, const char* type,
                const char* help, const std::function<Value(const SourceSnapshot&)>& value) {
    out += std::string("# HELP ") + name + " " + help + "\n# TYPE " + name + " " + type + "\n";
    for (const auto& s : d.sources) {
        out += std::string(name) + "{source=\"" + s.source.id + "\"} " + number(value(s)) + "\n";
    }
}

void single(std::string& out, const char* name, const char* type, const char* help,
            const Value& v) {
    out += std::string("# HELP ") + name + " " + help + "\n# TYPE " + name + " " + type + "\n" +
           name + " " + number(v) + "\n";
}

}  // namespace

nlohmann::json source_json(const SourceSnapshot& snap) {
    const SourceStatus& s = snap.source;
    const RenderStats& r = snap.render;
    nlohmann::json j = {
        {"id", s.id},
        {"input", s.input},
        {"state", state_name(s.state)},
        {"width", s.width},
        {"height", s.height},
        {"fps", s.fps},
        {"fps_in", s.fps_in},
        {"fps_out", r.fps},
        {"frames", s.frames},
        {"dropped", s.dropped},
        {"corrupt", s.corrupt},
        {"bricks", s.bricks},
        {"images", r.images},
        {"previews", r.previews},
        {"render_ms", r.render_ms},
        {"encode_ms", r.encode_ms},
        {"jpeg_bytes", r.jpeg_bytes},
        {"watchers", r.watchers},
        {"memory", {{"gpu_bytes", r.gpu_bytes}, {"frame_bytes", r.frame_bytes}}},
        {"tile", {{"images", r.tile_images}, {"fps", r.tile_fps}}},
        {"render_usage", r.usage},
        {"last_frame_ms",
         s.last_frame_unix_ms ? nlohmann::json(*s.last_frame_unix_ms) : nlohmann::json(nullptr)}};
    if (!s.reason.empty()) j["reason"] = s.reason;
    nlohmann::json playback = {{"seekable", s.seekable},
                               {"paused", s.paused},
                               {"speed", s.speed},
                               {"position_s", s.position_s}};
    playback["duration_s"] = s.duration_s ? nlohmann::json(*s.duration_s) : nlohmann::json(nullptr);
    if (s.review) {
        // The connection watches its source's review: the recorded time shown.
        playback["review"] = {{"time_ms", s.review_unix_ms ? nlohmann::json(*s.review_unix_ms)
                                                           : nlohmann::json(nullptr)}};
    }
    j["playback"] = playback;
    if (snap.recording) j["recording"] = recording_json(*snap.recording);
    return j;
}

nlohmann::json recording_json(const RecordingStatus& r) {
    const auto time = [](const std::optional<std::int64_t>& t) {
        return t ? nlohmann::json(*t) : nlohmann::json(nullptr);
    };
    nlohmann::json j = {{"state", r.state},
                        {"segments", r.segments},
                        {"disk_bytes", r.disk_bytes},
                        {"from_ms", time(r.from_unix_ms)},
                        {"to_ms", time(r.to_unix_ms)},
                        {"bytes_written", r.bytes_written},
                        {"segments_deleted", r.segments_deleted},
                        {"packets_dropped", r.packets_dropped}};
    if (!r.reason.empty()) j["reason"] = r.reason;
    return j;
}

nlohmann::json status_json(const DaemonSnapshot& d) {
    nlohmann::json sources = nlohmann::json::array();
    for (const auto& s : d.sources) sources.push_back(source_json(s));
    const ServerCounters& c = d.server;
    return {{"version", d.version},
            {"uptime_s", d.uptime_s},
            {"renderer", d.renderer},
            {"server",
             {{"http_requests", c.http_requests},
              {"ws_clients", c.ws_clients},
              {"mjpeg_clients", c.mjpeg_clients},
              {"images_sent", c.images_sent},
              {"images_skipped", c.images_skipped},
              {"tiles_sent", c.tiles_sent},
              {"bytes_sent", c.bytes_sent},
              {"rejected", c.rejected},
              {"rejected_host", c.rejected_host},
              {"rejected_origin", c.rejected_origin},
              {"rejected_token", c.rejected_token},
              {"rejected_role", c.rejected_role},
              {"rate_limited", c.rate_limited},
              {"snapshots_unavailable", c.snapshots_unavailable}}},
            {"recordings", {{"budget_bytes", d.recordings_budget_bytes}}},
            {"sources", sources}};
}

std::string prometheus_text(const DaemonSnapshot& d) {
    std::string out;
    out += "# HELP vvr_build_info The running version.\n# TYPE vvr_build_info gauge\n";
    out += "vvr_build_info{version=\"" + d.version + "\"} 1\n";
    single(out, "vvr_uptime_seconds", "gauge", "Seconds since the daemon started.", d.uptime_s);
    using S = SourceSnapshot;
    per_source(out, d, "vvr_source_up", "gauge",
               "1 while the source delivers frames (or is paused).", [](const S& s) {
                   return s.source.state == SourceState::streaming ||
                                  s.source.state == SourceState::paused
                              ? std::uint64_t{1}
                              : std::uint64_t{0};
               });
    per_source(out, d, "vvr_frames_total", "counter", "Frames read from the source.",
               [](const S& s) -> Value { return s.source.frames; });
    per_source(out, d, "vvr_gpu_memory_bytes", "gauge",
               "GPU memory of the source's ring: the volume and the video span's colour layers.",
               [](const S& s) -> Value { return s.render.gpu_bytes; });
    per_source(out, d, "vvr_frame_memory_bytes", "gauge",
               "CPU memory of the frames the source's ring keeps resident (packed fields, colour).",
               [](const S& s) -> Value { return s.render.frame_bytes; });
    per_source(out, d, "vvr_tiles_total", "counter", "Wall tiles rendered for the source.",
               [](const S& s) -> Value { return s.render.tile_images; });
    per_source(out, d, "vvr_render_usage_ratio", "gauge",
               "The share of the render thread's time the source took lately.",
               [](const S& s) -> Value { return s.render.usage; });
    per_source(out, d, "vvr_frames_dropped_total", "counter",
               "Frames dropped because the pipeline fell behind.",
               [](const S& s) -> Value { return s.source.dropped; });
    per_source(out, d, "vvr_frames_corrupt_total", "counter",
               "Frames the source skipped as unusable (a corrupt camera image).",
               [](const S& s) -> Value { return s.source.corrupt; });
    per_source(out, d, "vvr_bricks_total", "counter", "Bricks completed.",
               [](const S& s) -> Value { return s.source.bricks; });
    per_source(out, d, "vvr_images_total", "counter", "Images rendered and encoded.",
               [](const S& s) -> Value { return s.render.images; });
    per_source(out, d, "vvr_frames_per_second", "gauge", "Frames read per second lately.",
               [](const S& s) { return s.source.fps_in; });
    per_source(out, d, "vvr_images_per_second", "gauge", "Images rendered per second lately.",
               [](const S& s) { return s.render.fps; });
    per_source(out, d, "vvr_render_seconds", "gauge", "Render time of the last image.",
               [](const S& s) { return s.render.render_ms / 1000.0; });
    per_source(out, d, "vvr_watchers", "gauge", "Clients watching the source.",
               [](const S& s) -> Value { return static_cast<std::uint64_t>(s.render.watchers); });
    // Recordings: every source has a sample, 0 where it does not record.
    const auto rec = [](auto field) {
        return [field](const S& s) -> Value {
            return s.recording ? field(*s.recording) : std::uint64_t{0};
        };
    };
    per_source(out, d, "vvr_recording_active", "gauge",
               "1 while the source's stream is being recorded.",
               rec([](const RecordingStatus& r) { return std::uint64_t{r.state == "recording"}; }));
    per_source(out, d, "vvr_recording_stopped", "gauge",
               "1 when recording stopped on a failure (the disk full or too slow; see the status).",
               rec([](const RecordingStatus& r) { return std::uint64_t{r.state == "stopped"}; }));
    per_source(out, d, "vvr_recording_disk_bytes", "gauge",
               "Bytes of the source's recorded segments on disk.",
               rec([](const RecordingStatus& r) { return r.disk_bytes; }));
    per_source(out, d, "vvr_recording_segments", "gauge", "The source's segments on disk.",
               rec([](const RecordingStatus& r) { return r.segments; }));
    per_source(out, d, "vvr_recording_written_bytes_total", "counter",
               "Bytes of segments the source's recording closed.",
               rec([](const RecordingStatus& r) { return r.bytes_written; }));
    per_source(out, d, "vvr_recording_segments_deleted_total", "counter",
               "Segments deleted by retention (age, the source's size, the daemon's budget).",
               rec([](const RecordingStatus& r) { return r.segments_deleted; }));
    per_source(out, d, "vvr_recording_packets_dropped_total", "counter",
               "Packets not recorded because recording had stopped.",
               rec([](const RecordingStatus& r) { return r.packets_dropped; }));
    single(out, "vvr_recording_budget_bytes", "gauge",
           "What all sources' recordings together may take (/recordings/budget_gb).",
           Value{d.recordings_budget_bytes});
    const ServerCounters& c = d.server;
    single(out, "vvr_http_requests_total", "counter", "HTTP requests served.",
           Value{c.http_requests});
    single(out, "vvr_websocket_clients", "gauge", "WebSocket clients connected.",
           Value{c.ws_clients});
    single(out, "vvr_mjpeg_clients", "gauge", "MJPEG clients connected.", Value{c.mjpeg_clients});
    single(out, "vvr_images_sent_total", "counter", "Images sent to clients.",
           Value{c.images_sent});
    single(out, "vvr_tiles_sent_total", "counter", "Wall tiles sent to the wall's clients.",
           Value{c.tiles_sent});
    single(out, "vvr_images_skipped_total", "counter",
           "Images a client skipped because a newer one came first.", Value{c.images_skipped});
    single(out, "vvr_sent_bytes_total", "counter", "Bytes sent to clients.", Value{c.bytes_sent});
    single(out, "vvr_rejected_requests_total", "counter",
           "Requests refused (no token, bad path, too many clients).", Value{c.rejected});
    single(out, "vvr_rejected_host_total", "counter",
           "Requests for a host name the daemon does not answer to (421).", Value{c.rejected_host});
    single(out, "vvr_rejected_origin_total", "counter",
           "WebSockets refused for their page's origin (403).", Value{c.rejected_origin});
    single(out, "vvr_rejected_token_total", "counter", "Requests without a valid token (401).",
           Value{c.rejected_token});
    single(out, "vvr_control_refused_role_total", "counter",
           "Control messages of viewers (the role may not control).", Value{c.rejected_role});
    single(out, "vvr_control_rate_limited_total", "counter",
           "Control messages over the per-connection rate.", Value{c.rate_limited});
    single(out, "vvr_snapshots_unavailable_total", "counter",
           "Snapshots answered 503: not rendered within /server/snapshot_timeout_s.",
           Value{c.snapshots_unavailable});
    return out;
}

}  // namespace vvr::server
