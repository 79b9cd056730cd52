#include "vvr/server/http_server.hpp"

#include "vvr/server/event_hub.hpp"

#include <libwebsockets.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <deque>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <set>

#include <spdlog/spdlog.h>
#include <nlohmann/json.hpp>

#include "vvr/pipeline/source/recording.hpp"
#include "web_assets.hpp"

namespace vvr::server {
namespace {

constexpr std::size_t kChunk = 64 * 1024;  // HTTP body bytes per write
constexpr std::size_t kMaxOutbox = 64;     // queued text replies per WebSocket
constexpr lws_usec_t kStatusPeriod = LWS_USEC_PER_SEC;
constexpr char kBoundary[] = "vvrframe";
constexpr std::int64_t kMaxClipMs = 24 * 3600 * 1000;

// A buffer with the LWS_PRE bytes libwebsockets writes frame headers into.
struct Framed {
    std::vector<unsigned char> bytes;
    explicit Framed(std::string_view payload) : bytes(LWS_PRE) { append(payload); }
    Framed(std::string_view head, const std::vector<std::uint8_t>& body, std::string_view tail)
        : bytes(LWS_PRE) {
        bytes.reserve(LWS_PRE + head.size() + body.size() + tail.size());
        append(head);
        bytes.insert(bytes.end(), body.begin(), body.end());
        append(tail);
    }
    void append(std::string_view s) { bytes.insert(bytes.end(), s.begin(), s.end()); }
    unsigned char* payload() { return bytes.data() + LWS_PRE; }
    std::size_t size() const { return bytes.size() - LWS_PRE; }
};

// One image framed for every kind of client, built once on first use.
struct FramedImage {
    StreamImagePtr image;
    Framed metadata;
    Framed jpeg;
    std::optional<Framed> mjpeg_part;  // built when an MJPEG client first wants it
    explicit FramedImage(StreamImagePtr img)
        : image(img), metadata(img->metadata), jpeg({}, img->jpeg, {}) {}
};

// A wall tile framed for the wall's WebSockets: metadata, horseshoe, frame.
struct FramedTile {
    StreamImagePtr image;
    Framed metadata;
    Framed horseshoe;
    Framed frame;
    explicit FramedTile(StreamImagePtr img)
        : image(img),
          metadata(img->metadata),
          horseshoe({}, img->jpeg, {}),
          frame({}, img->frame_jpeg, {}) {}
};

struct WsSession {
    lws* wsi = nullptr;
    // The wall (/ws/wall): every source's tiles and status, no control.
    bool wall = false;
    std::vector<std::uint64_t> tile_sent;    // per source, the newest tile sent
    std::vector<std::uint64_t> wall_events;  // per source, the newest event message
    std::size_t next_tile = 0;               // round robin over the sources
    std::shared_ptr<FramedTile> tile_next;   // metadata sent, images not yet
    int tile_parts_sent = 0;
    Role role = Role::none;
    std::optional<TokenBucket> bucket;  // control messages
    std::size_t home = 0;               // the source of /ws?source=ID
    std::size_t source = 0;             // the slot it watches: home, or home's review
    bool valid_source = true;
    std::uint64_t sent_seq = 0;
    std::uint64_t event_seq = 0;               // the newest event message sent or skipped
    std::shared_ptr<FramedImage> binary_next;  // metadata sent, image not yet
    std::deque<std::string> outbox;
    std::string rx;
    bool rx_done = true;  // the last message ended; the next fragment starts a new one
    bool rx_too_big = false;
    bool rx_binary = false;
};

struct HttpSession {
    enum class Kind { response, mjpeg, snapshot, streamed } kind = Kind::response;
    // A response: status line and headers sent, body pending.
    std::string body;
    std::string_view body_view;  // into body, or into an embedded file
    std::size_t offset = 0;
    std::vector<unsigned char> buffer;
    // MJPEG and snapshots.
    std::size_t source = 0;
    std::uint64_t after_seq = 0;  // a snapshot waits for an image newer than this
    std::uint64_t sent_seq = 0;
    bool timed_out = false;  // a snapshot that waited too long: 503
    bool counted = false;    // counted as a stream client
    // A body made as it is sent (a clip), its length not known in advance.
    std::unique_ptr<BodyStream> streamed;
    std::string streamed_id;  // for the log
};

std::string header(lws* wsi, lws_token_indexes token) {
    const int n = lws_hdr_total_length(wsi, token);
    if (n <= 0) return {};
    std::string out(static_cast<std::size_t>(n) + 1, '\0');
    if (lws_hdr_copy(wsi, out.data(), n + 1, token) < 0) return {};
    out.resize(static_cast<std::size_t>(n));
    return out;
}

std::optional<std::string> url_arg(lws* wsi, const char* name_eq) {
    char buf[512];
    const char* v = lws_get_urlarg_by_name(wsi, name_eq, buf, sizeof buf);
    if (!v) return std::nullopt;
    return std::string(v);
}

}  // namespace

std::string_view mime_type(std::string_view name) {
    auto ends = [&](std::string_view ext) { return name.ends_with(ext); };
    if (ends(".html")) return "text/html; charset=utf-8";
    if (ends(".js")) return "text/javascript; charset=utf-8";
    if (ends(".css")) return "text/css; charset=utf-8";
    if (ends(".svg")) return "image/svg+xml";
    if (ends(".json")) return "application/json";
    if (ends(".txt")) return "text/plain; charset=utf-8";
    return "application/octet-stream";
}

struct HttpServer::Impl {
    config::ServerSettings settings;
    AccessPolicy policy;
    StreamBackend& backend;
    lws_context* context = nullptr;
    std::set<WsSession*> ws_sessions;
    std::set<HttpSession*> stream_sessions;                 // MJPEG and waiting snapshots
    std::vector<std::shared_ptr<FramedImage>> framed;       // per source, the newest
    std::vector<std::shared_ptr<FramedTile>> framed_tiles;  // per source, the newest

    std::mutex mu;
    std::vector<bool> new_image;  // guarded by mu: per source, since the last wake
    ServerCounters counters;      // guarded by mu

    Impl(const config::ServerSettings& s, StreamBackend& b)
        : settings(s),
          policy(AccessPolicy::from(s, !s.tls_cert.empty())),
          backend(b),
          framed(b.slot_count()),
          framed_tiles(b.slot_count()),
          new_image(b.slot_count(), false) {}

    // WebSockets, MJPEG streams and snapshots waiting for their image.
    int clients() const { return static_cast<int>(ws_sessions.size() + stream_sessions.size()); }

    void count(auto update) {
        std::lock_guard lock(mu);
        update(counters);
    }

    std::optional<std::size_t> source_index(lws* wsi, bool* given) {
        const auto arg = url_arg(wsi, "source=");
        *given = arg.has_value();
        if (!arg) return 0;
        const auto& ids = backend.source_ids();
        const auto it = std::find(ids.begin(), ids.end(), *arg);
        if (it == ids.end()) return std::nullopt;
        return static_cast<std::size_t>(it - ids.begin());
    }

    std::string unknown_source_message(lws* wsi) {
        std::string known;
        for (const auto& id : backend.source_ids()) known += (known.empty() ? "" : ", ") + id;
        return "no source \"" + url_arg(wsi, "source=").value_or("") + "\"; sources: " + known;
    }

    // The request's access (request_rules.hpp): Host, path, a WebSocket's
    // Origin, and the token from the Authorization header, the token query
    // parameter or the vvr_token cookie (set when a browser first presents it).
    Access check(lws* wsi, std::string_view path, bool websocket) {
        const std::string host = header(wsi, WSI_TOKEN_HOST);
        const std::string origin = header(wsi, WSI_TOKEN_ORIGIN);
        const std::string auth = header(wsi, WSI_TOKEN_HTTP_AUTHORIZATION);
        const std::string cookies = header(wsi, WSI_TOKEN_HTTP_COOKIE);
        const auto token = url_arg(wsi, "token=");
        RequestHead head;
        head.get = lws_hdr_total_length(wsi, WSI_TOKEN_GET_URI) > 0;
        head.path = path;
        head.host = host;
        head.origin = origin;
        head.authorization = auth;
        head.cookie = cookies;
        if (token) head.token_arg = *token;
        head.websocket = websocket;
        Access a = check_request(head, policy);
        if (!a.allowed()) {
            count([&](ServerCounters& c) {
                ++c.rejected;
                if (a.status == 421) ++c.rejected_host;
                if (a.status == 403) ++c.rejected_origin;
                if (a.status == 401) ++c.rejected_token;
            });
        }
        return a;
    }

    std::shared_ptr<FramedImage> framed_latest(std::size_t source) {
        StreamImagePtr img = backend.latest(source);
        if (!img) return nullptr;
        auto& f = framed[source];
        if (!f || f->image->seq != img->seq) f = std::make_shared<FramedImage>(img);
        return f;
    }

    std::shared_ptr<FramedTile> framed_tile(std::size_t source) {
        StreamImagePtr img = backend.latest_tile(source);
        if (!img) return nullptr;
        auto& f = framed_tiles[source];
        if (!f || f->image->seq != img->seq) f = std::make_shared<FramedTile>(img);
        return f;
    }

    // Sends the status line and headers, and queues the body.
    int respond(lws* wsi, HttpSession& s, unsigned status, std::string_view type,
                std::string_view body, const std::vector<std::string>& extra = {}) {
        unsigned char buf[LWS_PRE + 2048];
        unsigned char* start = buf + LWS_PRE;
        unsigned char* p = start;
        unsigned char* end = buf + sizeof buf - 1;
        const std::string content_type(type);
        if (lws_add_http_common_headers(wsi, status, content_type.c_str(), body.size(), &p, end))
            return 1;
        if (lws_add_http_header_by_name(
                wsi, reinterpret_cast<const unsigned char*>("cache-control:"),
                reinterpret_cast<const unsigned char*>("no-store"), 8, &p, end))
            return 1;
        for (const auto& h : extra) {
            const auto colon = h.find(':');
            const std::string name = ascii_lower(h.substr(0, colon + 1));
            const std::string value = h.substr(colon + 2);
            if (lws_add_http_header_by_name(wsi,
                                            reinterpret_cast<const unsigned char*>(name.c_str()),
                                            reinterpret_cast<const unsigned char*>(value.c_str()),
                                            static_cast<int>(value.size()), &p, end))
                return 1;
        }
        if (lws_finalize_write_http_header(wsi, start, &p, end)) return 1;
        s.kind = HttpSession::Kind::response;
        s.body_view = body;
        s.offset = 0;
        lws_callback_on_writable(wsi);
        return 0;
    }

    int respond_text(lws* wsi, HttpSession& s, unsigned status, std::string text,
                     std::string_view type = "text/plain; charset=utf-8",
                     const std::vector<std::string>& extra = {}) {
        s.body = std::move(text);
        return respond(wsi, s, status, type, s.body, extra);
    }

    int respond_image(lws* wsi, HttpSession& s, const StreamImage& img) {
        s.body.assign(img.jpeg.begin(), img.jpeg.end());
        count([&](ServerCounters& c) { ++c.images_sent; });
        return respond(wsi, s, HTTP_STATUS_OK, "image/jpeg", s.body);
    }

    int write_body(lws* wsi, HttpSession& s) {
        const std::size_t n = std::min(kChunk, s.body_view.size() - s.offset);
        s.buffer.resize(LWS_PRE + n);
        std::memcpy(s.buffer.data() + LWS_PRE, s.body_view.data() + s.offset, n);
        s.offset += n;
        const bool last = s.offset == s.body_view.size();
        if (lws_write(wsi, s.buffer.data() + LWS_PRE, n,
                      last ? LWS_WRITE_HTTP_FINAL : LWS_WRITE_HTTP) != static_cast<int>(n))
            return -1;
        count([&](ServerCounters& c) { c.bytes_sent += n; });
        if (!last) {
            lws_callback_on_writable(wsi);
            return 0;
        }
        s.body.clear();
        s.body_view = {};
        return lws_http_transaction_completed(wsi) ? -1 : 0;
    }

    int on_http(lws* wsi, HttpSession& s, std::string_view path) {
        count([](ServerCounters& c) { ++c.http_requests; });
        const Access access = check(wsi, path, false);
        if (!access.allowed()) {
            spdlog::debug("HTTP {} refused: {}", std::string(path.substr(0, 200)), access.reason);
            std::vector<std::string> extra;
            if (access.status == HTTP_STATUS_METHOD_NOT_ALLOWED) extra.push_back("allow: GET");
            if (access.status == HTTP_STATUS_UNAUTHORIZED)
                extra.push_back("www-authenticate: Bearer realm=\"vvr\"");
            return respond_text(wsi, s, access.status, access.reason + "\n",
                                "text/plain; charset=utf-8", extra);
        }
        if (path == "/healthz") return respond_text(wsi, s, HTTP_STATUS_OK, "ok\n");
        if (path == "/api/status")
            return respond_text(wsi, s, HTTP_STATUS_OK, backend.api_status(), "application/json");
        if (path == "/api/sources")
            return respond_text(wsi, s, HTTP_STATUS_OK, backend.api_sources(), "application/json");
        if (path == "/metrics") {
            return respond_text(wsi, s, HTTP_STATUS_OK, backend.metrics(),
                                "text/plain; version=0.0.4; charset=utf-8");
        }
        if (path == "/api/events") return respond_events(wsi, s);
        if (path == "/api/recordings") return respond_recordings(wsi, s);
        if (path.starts_with("/api/recordings/") && path.ends_with("/clip.mkv"))
            return start_clip(wsi, s, path, access);
        if (path.starts_with("/api/events/") && path.ends_with("/thumbnail.jpg"))
            return respond_thumbnail(wsi, s, path);
        if (path == "/api/masks.jpg" || path == "/api/snapshot.jpg" || path == "/stream.mjpg") {
            bool given = false;
            const auto source = source_index(wsi, &given);
            if (!source) {
                count([](ServerCounters& c) { ++c.rejected; });
                return respond_text(wsi, s, HTTP_STATUS_NOT_FOUND,
                                    unknown_source_message(wsi) + "\n");
            }
            if (path == "/api/masks.jpg") return respond_masks(wsi, s, *source);
            return path == "/stream.mjpg" ? start_mjpeg(wsi, s, *source)
                                          : start_snapshot(wsi, s, *source);
        }
        // The viewer.
        const std::string_view name = path == "/" ? std::string_view("index.html") : path.substr(1);
        std::vector<std::string> extra;
        if (access.set_cookie_token) {
            // The page's own requests (scripts, the WebSocket) carry the token as a cookie.
            extra.push_back("set-cookie: vvr_token=" + *access.set_cookie_token +
                            "; Path=/; HttpOnly; SameSite=Strict" + (policy.tls ? "; Secure" : ""));
        }
        if (!settings.web_dir.empty()) {
            if (auto text = read_web_file(name)) {
                return respond_text(wsi, s, HTTP_STATUS_OK, std::move(*text), mime_type(name),
                                    extra);
            }
            return respond_text(wsi, s, HTTP_STATUS_NOT_FOUND, "not found\n");
        }
        for (const auto& f : detail::web_files()) {
            if (f.name == name)
                return respond(wsi, s, HTTP_STATUS_OK, mime_type(f.name), f.text, extra);
        }
        return respond_text(wsi, s, HTTP_STATUS_NOT_FOUND, "not found\n");
    }

    // A regular file inside /server/web_dir (symbolic links may not lead out).
    std::optional<std::string> read_web_file(std::string_view name) const {
        namespace fs = std::filesystem;
        std::error_code ec;
        const fs::path root = fs::canonical(settings.web_dir, ec);
        if (ec) return std::nullopt;
        const fs::path file = fs::canonical(root / fs::path(name), ec);
        if (ec || !fs::is_regular_file(file, ec)) return std::nullopt;
        const auto rel = file.lexically_relative(root);
        if (rel.empty() || *rel.begin() == "..") return std::nullopt;
        std::ifstream in(file, std::ios::binary);
        std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
        if (!in && !in.eof()) return std::nullopt;
        return text;
    }

    int too_many_clients(lws* wsi, HttpSession& s) {
        count([](ServerCounters& c) { ++c.rejected; });
        return respond_text(
            wsi, s, HTTP_STATUS_SERVICE_UNAVAILABLE,
            "too many clients (/server/max_clients " + std::to_string(settings.max_clients) + ")\n",
            "text/plain; charset=utf-8", {"retry-after: 5"});
    }

    // GET /api/events: every parameter checked (400 naming it), an unknown source 404.
    int respond_events(lws* wsi, HttpSession& s) {
        auto q = parse_event_query(
            [&](const char* name) { return url_arg(wsi, (std::string(name) + "=").c_str()); });
        if (!q) {
            count([](ServerCounters& c) { ++c.rejected; });
            return respond_text(wsi, s, HTTP_STATUS_BAD_REQUEST, q.error().message + "\n");
        }
        if (q->source) {
            const auto& ids = backend.source_ids();
            if (std::find(ids.begin(), ids.end(), *q->source) == ids.end()) {
                count([](ServerCounters& c) { ++c.rejected; });
                return respond_text(wsi, s, HTTP_STATUS_NOT_FOUND,
                                    unknown_source_message(wsi) + "\n");
            }
        }
        auto page = backend.api_events(*q);
        if (!page) {
            const bool usage = page.error().kind == ErrorKind::usage;
            return respond_text(wsi, s,
                                usage ? HTTP_STATUS_BAD_REQUEST : HTTP_STATUS_INTERNAL_SERVER_ERROR,
                                page.error().message + "\n");
        }
        return respond_text(wsi, s, HTTP_STATUS_OK, std::move(page).value(), "application/json");
    }

    int bad_request(lws* wsi, HttpSession& s, unsigned status, const std::string& why) {
        count([](ServerCounters& c) { ++c.rejected; });
        return respond_text(wsi, s, status, why + "\n");
    }

    // GET /api/recordings[?source=ID]
    int respond_recordings(lws* wsi, HttpSession& s) {
        bool given = false;
        const auto source = source_index(wsi, &given);
        if (!source) return bad_request(wsi, s, HTTP_STATUS_NOT_FOUND, unknown_source_message(wsi));
        return respond_text(wsi, s, HTTP_STATUS_OK,
                            backend.api_recordings(given ? source : std::nullopt),
                            "application/json");
    }

    // GET /api/recordings/ID/clip.mkv?from=TIME&to=TIME: an export, for operators.
    int start_clip(lws* wsi, HttpSession& s, std::string_view path, const Access& access) {
        constexpr std::string_view head = "/api/recordings/";
        constexpr std::string_view tail = "/clip.mkv";
        const std::string id(path.substr(head.size(), path.size() - head.size() - tail.size()));
        const auto& ids = backend.source_ids();
        const auto it = std::find(ids.begin(), ids.end(), id);
        if (it == ids.end()) {
            return bad_request(wsi, s, HTTP_STATUS_NOT_FOUND,
                               "no source \"" + id.substr(0, 64) + "\"");
        }
        if (access.role != Role::operator_) {
            return bad_request(wsi, s, HTTP_STATUS_FORBIDDEN,
                               "exporting recordings is for operators: this token (" +
                                   access.token_name + ") is a viewer's");
        }
        std::int64_t range[2] = {0, 0};
        const char* names[2] = {"from", "to"};
        for (int i = 0; i < 2; ++i) {
            const auto text = url_arg(wsi, (std::string(names[i]) + "=").c_str());
            const auto t = text ? pipeline::parse_wall_time(*text) : std::nullopt;
            if (!t) {
                return bad_request(
                    wsi, s, HTTP_STATUS_BAD_REQUEST,
                    std::string(names[i]) + ": " +
                        (text ? "\"" + text->substr(0, 64) + "\" is not a time" : "missing") +
                        "; give 2026-12-24T23:56:57Z (ISO 8601) or Unix milliseconds");
            }
            range[i] = *t;
        }
        if (range[1] <= range[0])
            return bad_request(wsi, s, HTTP_STATUS_BAD_REQUEST, "to: not after from");
        if (range[1] - range[0] > kMaxClipMs) {
            return bad_request(wsi, s, HTTP_STATUS_BAD_REQUEST,
                               "to: a clip is at most 24 hours; export a longer time in parts");
        }
        if (clients() >= settings.max_clients) return too_many_clients(wsi, s);
        const auto index = static_cast<std::size_t>(it - ids.begin());
        auto clip = backend.open_clip(index, range[0], range[1]);
        if (!clip) {
            const bool none = clip.error().kind == ErrorKind::usage;
            return bad_request(wsi, s,
                               none ? HTTP_STATUS_NOT_FOUND : HTTP_STATUS_INTERNAL_SERVER_ERROR,
                               "source " + id + ": " + clip.error().message);
        }
        unsigned char buf[LWS_PRE + 1024];
        unsigned char* start = buf + LWS_PRE;
        unsigned char* p = start;
        unsigned char* end = buf + sizeof buf - 1;
        const std::string disposition = "attachment; filename=\"" + clip->file_name + "\"";
        const auto add = [&](const char* name, const std::string& value) {
            return lws_add_http_header_by_name(
                wsi, reinterpret_cast<const unsigned char*>(name),
                reinterpret_cast<const unsigned char*>(value.c_str()),
                static_cast<int>(value.size()), &p, end);
        };
        if (lws_add_http_common_headers(wsi, HTTP_STATUS_OK, "video/x-matroska",
                                        LWS_ILLEGAL_HTTP_CONTENT_LEN, &p, end) ||
            add("cache-control:", "no-store") || add("content-disposition:", disposition) ||
            lws_finalize_write_http_header(wsi, start, &p, end))
            return 1;
        spdlog::info("clip of {} from {} to {} for {}", id, pipeline::format_wall_time(range[0]),
                     pipeline::format_wall_time(range[1]),
                     access.token_name.empty() ? "a client" : access.token_name);
        s.kind = HttpSession::Kind::streamed;
        s.streamed = std::move(clip->body);
        s.streamed_id = id;
        s.counted = false;
        stream_sessions.insert(&s);
        lws_set_timeout(wsi, NO_PENDING_TIMEOUT, 0);
        lws_callback_on_writable(wsi);
        return 0;
    }

    // A control message; review and live move the connection between its
    // source's live ring and its review's (README "Recordings").
    void control(WsSession& ws, const ControlMessage& message) {
        const auto* p = std::get_if<PlaybackChange>(&message.change);
        using Action = PlaybackChange::Action;
        if (!p || (p->action != Action::review && p->action != Action::live)) {
            queue_text(ws, backend.control(ws.source, message));
            return;
        }
        std::size_t target = ws.home;
        if (p->action == Action::review) {
            const auto review = backend.review_slot(ws.home);
            if (!review) {
                // The backend says why (not recorded).
                queue_text(ws, backend.control(ws.home, message));
                return;
            }
            target = *review;
        }
        const std::string reply = backend.control(target, message);
        const auto j = nlohmann::json::parse(reply, nullptr, false);
        if (!j.is_discarded() && j.value("type", "") == "ack" && target != ws.source) {
            backend.watch(ws.source, -1);
            ws.source = target;
            backend.watch(ws.source, +1);
            ws.sent_seq = 0;  // the new ring's newest image goes out next (after any half sent)
            lws_callback_on_writable(ws.wsi);
        }
        queue_text(ws, reply);
    }

    // The next piece of a streamed body; the connection closes after the last.
    int write_streamed(lws* wsi, HttpSession& s) {
        std::string chunk;
        auto more = s.streamed->read(chunk, kChunk);
        if (!more) {
            spdlog::warn("clip of {}: {}; connection closed", s.streamed_id, more.error().message);
            return -1;
        }
        s.buffer.resize(LWS_PRE + chunk.size());
        std::memcpy(s.buffer.data() + LWS_PRE, chunk.data(), chunk.size());
        if (!chunk.empty() && lws_write(wsi, s.buffer.data() + LWS_PRE, chunk.size(),
                                        *more ? LWS_WRITE_HTTP : LWS_WRITE_HTTP_FINAL) !=
                                  static_cast<int>(chunk.size()))
            return -1;
        count([&](ServerCounters& c) { c.bytes_sent += chunk.size(); });
        if (*more) {
            lws_callback_on_writable(wsi);
            return 0;
        }
        return -1;  // the end of a body without a length
    }

    // GET /api/events/ID/thumbnail.jpg
    int respond_thumbnail(lws* wsi, HttpSession& s, std::string_view path) {
        constexpr std::string_view head = "/api/events/";
        constexpr std::string_view tail = "/thumbnail.jpg";
        const std::string id(path.substr(head.size(), path.size() - head.size() - tail.size()));
        std::optional<std::vector<std::uint8_t>> jpeg;
        if (!id.empty() && id.size() <= 200 && id.find('/') == std::string::npos)
            jpeg = backend.event_thumbnail(id);
        if (!jpeg) {
            return respond_text(wsi, s, HTTP_STATUS_NOT_FOUND,
                                "no thumbnail for event \"" + id.substr(0, 200) + "\"\n");
        }
        return respond_text(wsi, s, HTTP_STATUS_OK, std::string(jpeg->begin(), jpeg->end()),
                            "image/jpeg");
    }

    // The mask tuner's image, made now from the newest frame.
    int respond_masks(lws* wsi, HttpSession& s, std::size_t source) {
        auto jpeg = backend.mask_view(source);
        if (!jpeg) {
            return respond_text(wsi, s, HTTP_STATUS_SERVICE_UNAVAILABLE,
                                "source " + backend.source_ids().at(source) + ": no frame yet\n",
                                "text/plain; charset=utf-8", {"retry-after: 1"});
        }
        // cache-control: no-store comes with every response.
        return respond_text(wsi, s, HTTP_STATUS_OK, std::string(jpeg->begin(), jpeg->end()),
                            "image/jpeg");
    }

    int start_snapshot(lws* wsi, HttpSession& s, std::size_t source) {
        if (backend.image_current(source)) {
            if (auto img = backend.latest(source)) return respond_image(wsi, s, *img);
        }
        if (clients() >= settings.max_clients) return too_many_clients(wsi, s);
        const auto img = backend.latest(source);
        s.kind = HttpSession::Kind::snapshot;
        s.source = source;
        s.after_seq = img ? img->seq : 0;
        stream_sessions.insert(&s);
        backend.request_image(source);
        // Our deadline answers it, not the library's idle timeout (which
        // would close the connection without a word).
        lws_set_timeout(wsi, NO_PENDING_TIMEOUT, 0);
        lws_set_timer_usecs(wsi, static_cast<lws_usec_t>(settings.snapshot_timeout_s *
                                                         static_cast<double>(LWS_USEC_PER_SEC)));
        return 0;
    }

    // A snapshot that was not rendered in time: 503, with when to ask again
    // and why, never a connection closed without an answer.
    int snapshot_unavailable(lws* wsi, HttpSession& s, bool had_image) {
        count([](ServerCounters& c) { ++c.snapshots_unavailable; });
        const std::string why =
            had_image ? "the renderer did not finish an image of the current view within " +
                            fmt_seconds(settings.snapshot_timeout_s) +
                            " (/server/snapshot_timeout_s); it is busy with other work"
                      : "no image yet: the source has delivered no frames within " +
                            fmt_seconds(settings.snapshot_timeout_s);
        return respond_text(wsi, s, HTTP_STATUS_SERVICE_UNAVAILABLE, why + "\n",
                            "text/plain; charset=utf-8", {"retry-after: 2"});
    }

    static std::string fmt_seconds(double s) {
        char buf[32];
        std::snprintf(buf, sizeof buf, "%.1f s", s);
        return buf;
    }

    int start_mjpeg(lws* wsi, HttpSession& s, std::size_t source) {
        if (clients() >= settings.max_clients) return too_many_clients(wsi, s);
        unsigned char buf[LWS_PRE + 1024];
        unsigned char* start = buf + LWS_PRE;
        unsigned char* p = start;
        unsigned char* end = buf + sizeof buf - 1;
        const std::string type = std::string("multipart/x-mixed-replace; boundary=") + kBoundary;
        if (lws_add_http_common_headers(wsi, HTTP_STATUS_OK, type.c_str(),
                                        LWS_ILLEGAL_HTTP_CONTENT_LEN, &p, end) ||
            lws_add_http_header_by_name(
                wsi, reinterpret_cast<const unsigned char*>("cache-control:"),
                reinterpret_cast<const unsigned char*>("no-store"), 8, &p, end) ||
            lws_finalize_write_http_header(wsi, start, &p, end))
            return 1;
        s.kind = HttpSession::Kind::mjpeg;
        s.source = source;
        s.counted = true;
        stream_sessions.insert(&s);
        backend.watch(source, +1);
        count([](ServerCounters& c) { ++c.mjpeg_clients; });
        lws_set_timeout(wsi, NO_PENDING_TIMEOUT, 0);
        lws_callback_on_writable(wsi);
        return 0;
    }

    int write_mjpeg(lws* wsi, HttpSession& s) {
        auto f = framed_latest(s.source);
        if (!f || f->image->seq == s.sent_seq) return 0;
        if (s.sent_seq != 0 && f->image->seq > s.sent_seq + 1) {
            count([&](ServerCounters& c) { c.images_skipped += f->image->seq - s.sent_seq - 1; });
        }
        if (!f->mjpeg_part) {
            const std::string head = std::string("--") + kBoundary +
                                     "\r\nContent-Type: image/jpeg\r\nContent-Length: " +
                                     std::to_string(f->image->jpeg.size()) + "\r\n\r\n";
            f->mjpeg_part.emplace(head, f->image->jpeg, "\r\n");
        }
        Framed& part = *f->mjpeg_part;
        if (lws_write(wsi, part.payload(), part.size(), LWS_WRITE_HTTP) !=
            static_cast<int>(part.size()))
            return -1;
        s.sent_seq = f->image->seq;
        count([&](ServerCounters& c) {
            ++c.images_sent;
            c.bytes_sent += part.size();
        });
        return 0;
    }

    void end_stream(HttpSession& s) {
        stream_sessions.erase(&s);
        if (s.counted) {
            backend.watch(s.source, -1);
            count([](ServerCounters& c) { --c.mjpeg_clients; });
            s.counted = false;
        }
    }

    // On the service thread after notify_image(): wake the clients of sources
    // with a new image.
    void dispatch_images() {
        std::vector<bool> fresh;
        {
            std::lock_guard lock(mu);
            fresh = new_image;
            std::fill(new_image.begin(), new_image.end(), false);
        }
        const bool any = std::find(fresh.begin(), fresh.end(), true) != fresh.end();
        for (WsSession* ws : ws_sessions) {
            if (ws->wall ? any : ws->valid_source && fresh[ws->source])
                lws_callback_on_writable(ws->wsi);
        }
        for (HttpSession* s : stream_sessions) {
            if (!fresh[s->source]) continue;
            if (s->kind == HttpSession::Kind::mjpeg) {
                lws_callback_on_writable(lws_wsi_of(s));
            } else if (s->kind == HttpSession::Kind::snapshot) {
                auto img = backend.latest(s->source);
                if (img && img->seq > s->after_seq && !img->preview)
                    lws_callback_on_writable(lws_wsi_of(s));
            }
        }
    }

    lws_retry_bo_t retry{};  // keepalive policy; the context points here

    // The role a WebSocket upgrade was granted, until it is established.
    std::map<lws*, Role> pending_role;

    // Sessions remember their connection through this map (lws owns both).
    std::map<HttpSession*, lws*> wsi_of;
    lws* lws_wsi_of(HttpSession* s) { return wsi_of.at(s); }

    // --- WebSocket -------------------------------------------------------

    void queue_text(WsSession& ws, std::string text) {
        if (ws.outbox.size() >= kMaxOutbox) ws.outbox.pop_front();
        ws.outbox.push_back(std::move(text));
        lws_callback_on_writable(ws.wsi);
    }

    int ws_write_text(WsSession& ws, std::string_view text) {
        Framed f(text);
        if (lws_write(ws.wsi, f.payload(), f.size(), LWS_WRITE_TEXT) != static_cast<int>(f.size()))
            return -1;
        count([&](ServerCounters& c) { c.bytes_sent += f.size(); });
        return 0;
    }

    int ws_write_binary(WsSession& ws, Framed& f) {
        if (lws_write(ws.wsi, f.payload(), f.size(), LWS_WRITE_BINARY) !=
            static_cast<int>(f.size()))
            return -1;
        count([&](ServerCounters& c) { c.bytes_sent += f.size(); });
        return 0;
    }

    // The wall: text first, then a tile's two images right after its
    // metadata, then the next source (round robin) with a newer tile.
    int wall_writable(WsSession& ws) {
        if (ws.tile_next) {
            FramedTile& t = *ws.tile_next;
            if (ws_write_binary(ws, ws.tile_parts_sent == 0 ? t.horseshoe : t.frame)) return -1;
            if (++ws.tile_parts_sent == 2) {
                ws.tile_next.reset();
                count([](ServerCounters& c) { ++c.tiles_sent; });
            }
            lws_callback_on_writable(ws.wsi);
            return 0;
        }
        if (!ws.outbox.empty()) {
            const std::string text = std::move(ws.outbox.front());
            ws.outbox.pop_front();
            if (ws_write_text(ws, text)) return -1;
            lws_callback_on_writable(ws.wsi);
            return 0;
        }
        const std::size_t n = ws.tile_sent.size();
        for (std::size_t k = 0; k < n; ++k) {
            const std::size_t i = (ws.next_tile + k) % n;
            auto f = framed_tile(i);
            if (!f || f->image->seq == ws.tile_sent[i]) continue;
            if (ws_write_text(ws, f->image->metadata)) return -1;
            ws.tile_sent[i] = f->image->seq;
            ws.tile_next = f;
            ws.tile_parts_sent = 0;
            ws.next_tile = (i + 1) % n;
            lws_callback_on_writable(ws.wsi);
            return 0;
        }
        return 0;
    }

    int ws_writable(WsSession& ws) {
        if (ws.wall) return wall_writable(ws);
        // An image's JPEG follows its metadata at once: nothing goes between them.
        if (ws.binary_next) {
            Framed& jpeg = ws.binary_next->jpeg;
            if (lws_write(ws.wsi, jpeg.payload(), jpeg.size(), LWS_WRITE_BINARY) !=
                static_cast<int>(jpeg.size()))
                return -1;
            ws.binary_next.reset();
            count([&](ServerCounters& c) {
                ++c.images_sent;
                c.bytes_sent += jpeg.size();
            });
            lws_callback_on_writable(ws.wsi);  // replies or a newer image may be waiting
            return 0;
        }
        if (!ws.outbox.empty()) {
            const std::string text = std::move(ws.outbox.front());
            ws.outbox.pop_front();
            if (ws_write_text(ws, text)) return -1;
            lws_callback_on_writable(ws.wsi);  // more text, an image, or the close
            return 0;
        }
        if (!ws.valid_source) {
            lws_close_reason(ws.wsi, LWS_CLOSE_STATUS_POLICY_VIOLATION, nullptr, 0);
            return -1;
        }
        auto f = framed_latest(ws.source);
        if (!f || f->image->seq == ws.sent_seq) return 0;
        if (ws.sent_seq != 0 && f->image->seq > ws.sent_seq + 1) {
            count([&](ServerCounters& c) { c.images_skipped += f->image->seq - ws.sent_seq - 1; });
        }
        Framed& meta = f->metadata;
        if (lws_write(ws.wsi, meta.payload(), meta.size(), LWS_WRITE_TEXT) !=
            static_cast<int>(meta.size()))
            return -1;
        ws.sent_seq = f->image->seq;
        ws.binary_next = f;
        lws_callback_on_writable(ws.wsi);
        return 0;
    }

    static double seconds_now() {
        return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch())
            .count();
    }
    static std::string fmt_rate(double r) {
        char buf[32];
        std::snprintf(buf, sizeof buf, "%g", r);
        return buf;
    }

    void ws_receive(WsSession& ws, const char* data, std::size_t len) {
        if (ws.rx_done) {
            ws.rx.clear();
            ws.rx_too_big = false;
            ws.rx_binary = lws_frame_is_binary(ws.wsi) != 0;
        }
        if (!ws.rx_too_big && !ws.rx_binary) {
            if (ws.rx.size() + len > static_cast<std::size_t>(settings.max_message_bytes)) {
                ws.rx_too_big = true;
                ws.rx.clear();
            } else {
                ws.rx.append(data, len);
            }
        }
        ws.rx_done = lws_is_final_fragment(ws.wsi) && lws_remaining_packet_payload(ws.wsi) == 0;
        if (!ws.rx_done) return;
        if (ws.rx_binary) {
            queue_text(ws, error_reply({nullptr, "/",
                                        "binary messages are not accepted; send "
                                        "JSON text"}));
        } else if (ws.rx_too_big) {
            queue_text(
                ws, error_reply({nullptr, "/",
                                 "message exceeds " + std::to_string(settings.max_message_bytes) +
                                     " bytes (/server/max_message_bytes)"}));
        } else if (!ws.bucket->take(seconds_now())) {
            count([](ServerCounters& c) { ++c.rate_limited; });
            queue_text(ws, error_reply({nullptr, "/",
                                        "too many control messages: at most " +
                                            std::to_string(settings.control_burst) +
                                            " at once and " + fmt_rate(settings.control_rate_hz) +
                                            " per second (/server/control_rate_hz)"},
                                       "rate"));
        } else {
            auto parsed = parse_control(ws.rx);
            if (auto* err = std::get_if<ControlError>(&parsed)) {
                queue_text(ws, error_reply(*err));
            } else if (ws.role != Role::operator_) {
                count([](ServerCounters& c) { ++c.rejected_role; });
                queue_text(ws, error_reply({std::get<ControlMessage>(parsed).id, "/type",
                                            "this connection's token has the role " +
                                                std::string(role_name(ws.role)) +
                                                ", which may watch but not control; control "
                                                "needs an operator token"},
                                           "role"));
            } else {
                // The service thread serves every client: a failure in one
                // message's handling is that message's error reply.
                try {
                    control(ws, std::get<ControlMessage>(parsed));
                } catch (const std::exception& e) {
                    spdlog::error("control message: {}", e.what());
                    queue_text(ws, error_reply({std::get<ControlMessage>(parsed).id, "/",
                                                std::string("not applied: ") + e.what()}));
                }
            }
        }
        ws.rx.clear();
    }
};

namespace {

int http_callback(lws* wsi, lws_callback_reasons reason, void* user, void* in, std::size_t len) {
    auto* impl = static_cast<HttpServer::Impl*>(lws_context_user(lws_get_context(wsi)));
    // No session storage on a connection that never became ours (a refused
    // WebSocket upgrade closes through here without it).
    HttpSession* none = nullptr;
    auto** slot = user ? static_cast<HttpSession**>(user) : &none;
    switch (reason) {
        case LWS_CALLBACK_HTTP: {
            if (!user) return -1;
            if (!*slot) {
                *slot = new HttpSession;
                impl->wsi_of[*slot] = wsi;
            }
            HttpSession& s = **slot;
            impl->end_stream(s);
            s = HttpSession{};
            const std::string path(static_cast<const char*>(in), len);
            return impl->on_http(wsi, s, path);
        }
        case LWS_CALLBACK_HTTP_WRITEABLE: {
            if (!*slot) return 0;
            HttpSession& s = **slot;
            switch (s.kind) {
                case HttpSession::Kind::response:
                    if (s.body_view.empty() && s.offset == 0) return 0;
                    return impl->write_body(wsi, s);
                case HttpSession::Kind::mjpeg:
                    return impl->write_mjpeg(wsi, s);
                case HttpSession::Kind::streamed:
                    return impl->write_streamed(wsi, s);
                case HttpSession::Kind::snapshot: {
                    auto img = impl->backend.latest(s.source);
                    const bool fresh = img && img->seq > s.after_seq && !img->preview;
                    if (!fresh && !s.timed_out) return 0;
                    impl->end_stream(s);
                    lws_set_timer_usecs(wsi, LWS_SET_TIMER_USEC_CANCEL);
                    if (fresh) return impl->respond_image(wsi, s, *img);
                    return impl->snapshot_unavailable(wsi, s, img != nullptr);
                }
            }
            return 0;
        }
        case LWS_CALLBACK_TIMER:
            if (*slot && (*slot)->kind == HttpSession::Kind::snapshot) {
                (*slot)->timed_out = true;
                lws_callback_on_writable(wsi);
            }
            return 0;
        case LWS_CALLBACK_FILTER_PROTOCOL_CONNECTION:
            // A WebSocket without the vvr.v1 subprotocol.
            impl->count([](ServerCounters& c) { ++c.rejected; });
            return 1;
        case LWS_CALLBACK_EVENT_WAIT_CANCELLED:
            impl->dispatch_images();
            return 0;
        case LWS_CALLBACK_WSI_DESTROY:
            impl->pending_role.erase(wsi);
            break;
        case LWS_CALLBACK_HTTP_DROP_PROTOCOL:
        case LWS_CALLBACK_CLOSED_HTTP:
            if (*slot) {
                impl->end_stream(**slot);
                impl->wsi_of.erase(*slot);
                delete *slot;
                *slot = nullptr;
            }
            return 0;
        default:
            break;
    }
    return lws_callback_http_dummy(wsi, reason, user, in, len);
}

int ws_callback(lws* wsi, lws_callback_reasons reason, void* user, void* in, std::size_t len) {
    auto* impl = static_cast<HttpServer::Impl*>(lws_context_user(lws_get_context(wsi)));
    WsSession* none = nullptr;
    auto** slot = user ? static_cast<WsSession**>(user) : &none;
    switch (reason) {
        case LWS_CALLBACK_FILTER_PROTOCOL_CONNECTION: {
            const std::string uri = header(wsi, WSI_TOKEN_GET_URI);
            if (uri != "/ws" && uri != "/ws/wall") {
                impl->count([](ServerCounters& c) { ++c.rejected; });
                return 1;
            }
            const Access access = impl->check(wsi, uri, true);
            if (!access.allowed()) {
                spdlog::info("WebSocket refused ({}): {}", access.status, access.reason);
                // The upgrade is still HTTP: answer it with the status and why.
                lws_return_http_status(wsi, access.status, access.reason.c_str());
                return 1;
            }
            if (impl->clients() >= impl->settings.max_clients) {
                spdlog::warn("WebSocket refused: {} clients (/server/max_clients)",
                             impl->settings.max_clients);
                impl->count([](ServerCounters& c) { ++c.rejected; });
                return 1;
            }
            // ESTABLISHED follows on the same connection: the role goes with it.
            impl->pending_role[wsi] = access.role;
            return 0;
        }
        case LWS_CALLBACK_ESTABLISHED: {
            auto* ws = new WsSession;
            *slot = ws;
            ws->wsi = wsi;
            if (auto it = impl->pending_role.find(wsi); it != impl->pending_role.end()) {
                ws->role = it->second;
                impl->pending_role.erase(it);
            }
            ws->bucket.emplace(impl->settings.control_rate_hz, impl->settings.control_burst);
            impl->ws_sessions.insert(ws);
            impl->count([](ServerCounters& c) { ++c.ws_clients; });
            if (header(wsi, WSI_TOKEN_GET_URI) == "/ws/wall") {
                const std::size_t n = impl->backend.source_ids().size();
                ws->wall = true;
                ws->tile_sent.assign(n, 0);
                ws->wall_events.assign(n, impl->backend.event_seq());
                impl->backend.watch_tiles(+1);
                impl->queue_text(*ws, impl->backend.wall_hello());
                lws_set_timer_usecs(wsi, kStatusPeriod);
                return 0;
            }
            bool given = false;
            const auto source = impl->source_index(wsi, &given);
            if (!source) {
                ws->valid_source = false;
                impl->queue_text(
                    *ws, error_reply({nullptr, "/source", impl->unknown_source_message(wsi)}));
                return 0;
            }
            ws->home = ws->source = *source;
            impl->backend.watch(ws->source, +1);
            impl->queue_text(*ws, impl->backend.hello(ws->source));
            ws->event_seq = impl->backend.event_seq();  // history is GET /api/events
            lws_set_timer_usecs(wsi, kStatusPeriod);
            return 0;
        }
        case LWS_CALLBACK_SERVER_WRITEABLE:
            return *slot ? impl->ws_writable(**slot) : 0;
        case LWS_CALLBACK_RECEIVE:
            if (*slot && (*slot)->wall) {
                // Control is per source: the wall's connection only watches.
                WsSession& ws = **slot;
                if (lws_is_final_fragment(wsi) && lws_remaining_packet_payload(wsi) == 0)
                    impl->queue_text(ws, error_reply({nullptr, "/type",
                                                      "the wall (/ws/wall) takes no messages; "
                                                      "control a source on /ws?source=ID"}));
                return 0;
            }
            if (*slot && (*slot)->valid_source)
                impl->ws_receive(**slot, static_cast<const char*>(in), len);
            return 0;
        case LWS_CALLBACK_TIMER:
            if (*slot && (*slot)->wall) {
                WsSession& ws = **slot;
                for (std::size_t i = 0; i < ws.wall_events.size(); ++i) {
                    for (std::string& m : impl->backend.event_messages(i, ws.wall_events[i]))
                        impl->queue_text(ws, std::move(m));
                    impl->queue_text(ws, impl->backend.wall_status(i));
                }
                lws_set_timer_usecs(wsi, kStatusPeriod);
                return 0;
            }
            if (*slot && (*slot)->valid_source) {
                WsSession& ws = **slot;
                for (std::string& m : impl->backend.event_messages(ws.source, ws.event_seq)) {
                    impl->queue_text(ws, std::move(m));
                }
                impl->queue_text(ws, impl->backend.source_status(ws.source));
                lws_set_timer_usecs(wsi, kStatusPeriod);
            }
            return 0;
        case LWS_CALLBACK_WSI_DESTROY:
            impl->pending_role.erase(wsi);
            return 0;
        case LWS_CALLBACK_CLOSED:
            if (*slot) {
                WsSession* ws = *slot;
                impl->ws_sessions.erase(ws);
                if (ws->wall) {
                    impl->backend.watch_tiles(-1);
                } else if (ws->valid_source) {
                    impl->backend.watch(ws->source, -1);
                }
                impl->count([](ServerCounters& c) { --c.ws_clients; });
                delete ws;
                *slot = nullptr;
            }
            return 0;
        default:
            break;
    }
    return 0;
}

void log_lws(int level, const char* line) {
    std::string_view text(line);
    while (!text.empty() && (text.back() == '\n' || text.back() == '\r')) text.remove_suffix(1);
    if (level & LLL_ERR)
        spdlog::error("libwebsockets: {}", text);
    else
        spdlog::warn("libwebsockets: {}", text);
}

}  // namespace

Result<std::unique_ptr<HttpServer>> HttpServer::start(const config::ServerSettings& settings,
                                                      StreamBackend& backend) {
    std::unique_ptr<HttpServer> server(new HttpServer);
    server->impl_ = std::make_unique<Impl>(settings, backend);
    lws_set_log_level(LLL_ERR | LLL_WARN, log_lws);

    static const lws_protocols protocols[] = {
        {"http", http_callback, sizeof(HttpSession*), 0, 0, nullptr, 0},
        {"vvr.v1", ws_callback, sizeof(WsSession*), 16 * 1024, 0, nullptr, 1 << 20},
        {nullptr, nullptr, 0, 0, 0, nullptr, 0}};

    // Keepalive: a WebSocket quiet for half of keepalive_s is pinged; one
    // that has not answered by keepalive_s is closed and its slot freed.
    const auto keepalive =
        static_cast<std::uint16_t>(std::clamp(settings.keepalive_s, 2.0, 3600.0));
    server->impl_->retry = lws_retry_bo_t{};
    server->impl_->retry.secs_since_valid_ping = static_cast<std::uint16_t>(keepalive / 2);
    server->impl_->retry.secs_since_valid_hangup = keepalive;

    lws_context_creation_info info;
    std::memset(&info, 0, sizeof info);
    info.retry_and_idle_policy = &server->impl_->retry;
    info.port = settings.port;
    info.iface = settings.listen.c_str();
    info.protocols = protocols;
    info.user = server->impl_.get();
    info.max_http_header_data = 4096;
    info.options = LWS_SERVER_OPTION_HTTP_HEADERS_SECURITY_BEST_PRACTICES_ENFORCE |
                   LWS_SERVER_OPTION_VALIDATE_UTF8;
    if (!settings.tls_cert.empty()) {
        info.options |= LWS_SERVER_OPTION_DO_SSL_GLOBAL_INIT;
        info.ssl_cert_filepath = settings.tls_cert.c_str();
        info.ssl_private_key_filepath = settings.tls_key.c_str();
        server->tls_ = true;
    }
    server->context_ = lws_create_context(&info);
    if (!server->context_) {
        return runtime_error(
            "cannot listen on " + settings.listen + ":" + std::to_string(settings.port) +
            " (port in use, an address not on this machine" +
            (server->tls_ ? ", or unreadable /server/tls_cert or tls_key" : "") + ")");
    }
    server->impl_->context = server->context_;
    lws_vhost* vhost = lws_get_vhost_by_name(server->context_, "default");
    server->port_ = vhost ? lws_get_vhost_listen_port(vhost) : settings.port;
    server->thread_ = std::thread([s = server.get()] {
        while (!s->stop_) {
            if (lws_service(s->context_, 0) < 0) break;
        }
    });
    return server;
}

HttpServer::~HttpServer() { stop(); }

void HttpServer::stop() {
    if (!thread_.joinable()) return;
    stop_ = true;
    lws_cancel_service(context_);
    thread_.join();
    // With the service thread gone, this thread is the context's only user:
    // destroying it closes every connection and runs their CLOSED callbacks here.
    lws_context_destroy(context_);
    context_ = nullptr;
}

// The daemon stops calling this before it stops the server.
void HttpServer::notify_image(std::size_t source) {
    {
        std::lock_guard lock(impl_->mu);
        impl_->new_image.at(source) = true;
    }
    lws_cancel_service(context_);
}

ServerCounters HttpServer::counters() const {
    std::lock_guard lock(impl_->mu);
    return impl_->counters;
}

}  // namespace vvr::server
