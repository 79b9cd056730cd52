#pragma once

// The daemon's one port (libwebsockets): the embedded viewer, the REST API,
// the MJPEG stream and the vvr.v1 WebSocket (README "HTTP API"). One service
// thread runs every connection; other threads only call notify_image(),
// which wakes it (lws_cancel_service). Each client is sent the newest image
// when its socket is writable, so a slow client skips images and never
// delays another (STYLE.md).

#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "vvr/config/daemon.hpp"
#include "vvr/config/result.hpp"
#include "vvr/server/control.hpp"
#include "vvr/server/event_store.hpp"
#include "vvr/server/request_rules.hpp"
#include "vvr/server/stream_image.hpp"

struct lws_context;

namespace vvr::server {

// A response body made as the client takes it (a recording's clip), of a
// length not known in advance: the connection closes after its end.
class BodyStream {
  public:
    virtual ~BodyStream() = default;
    // Appends about `want` more bytes to `out`; false once the body is whole.
    virtual Result<bool> read(std::string& out, std::size_t want) = 0;
};

// A recording's clip as the server answers GET /api/recordings/ID/clip.mkv.
struct ClipResponse {
    std::unique_ptr<BodyStream> body;
    std::string file_name;  // for Content-Disposition
};

// What the server asks of the daemon. Called on the service thread.
class StreamBackend {
  public:
    virtual ~StreamBackend() = default;

    virtual const std::vector<std::string>& source_ids() const = 0;
    // Slots are what images, watching and control address: the sources
    // (0..n-1), then a review ring for each recorded source (review_slot).
    virtual std::size_t slot_count() const { return source_ids().size(); }
    virtual std::optional<std::size_t> review_slot(std::size_t /*source*/) const {
        return std::nullopt;
    }
    virtual StreamImagePtr latest(std::size_t source) const = 0;
    virtual bool image_current(std::size_t source) const = 0;
    virtual void request_image(std::size_t source) = 0;
    virtual void watch(std::size_t source, int delta) = 0;
    // The wall (README "The wall"): a wall client opened (+1) or closed (-1);
    // a source's newest tile; the wall's first message; a source's status
    // for the wall, with its events' summary.
    virtual void watch_tiles(int /*delta*/) {}
    virtual StreamImagePtr latest_tile(std::size_t /*source*/) const { return nullptr; }
    virtual std::string wall_hello() const { return R"({"type":"wall","sources":[]})"; }
    virtual std::string wall_status(std::size_t source) const { return source_status(source); }
    // Applies a valid control message; the reply text (an ack or an error).
    virtual std::string control(std::size_t source, const ControlMessage& message) = 0;
    // JSON texts: the hello a WebSocket gets first, the status message it
    // gets every second, and the REST documents.
    virtual std::string hello(std::size_t source) const = 0;
    virtual std::string source_status(std::size_t source) const = 0;
    virtual std::string api_status() const = 0;
    virtual std::string api_sources() const = 0;
    virtual std::string metrics() const = 0;
    // The newest video frame with its object-field masks over it (JPEG), or
    // nothing before the source's first frame.
    virtual std::optional<std::vector<std::uint8_t>> mask_view(std::size_t source) const = 0;
    // GET /api/events (event_hub.hpp), its parameters validated: the JSON
    // page, or an error (runtime: 500). Without an event store: none.
    virtual Result<std::string> api_events(const EventQuery&) const {
        return runtime_error("no event store");
    }
    // An event's thumbnail (JPEG), none when it has none.
    virtual std::optional<std::vector<std::uint8_t>> event_thumbnail(const std::string&) const {
        return std::nullopt;
    }
    // GET /api/recordings (README "Recordings"): a source's segments, or
    // every recorded source's without one (nullopt).
    virtual std::string api_recordings(std::optional<std::size_t> /*source*/) const {
        return R"({"sources":[]})";
    }
    // A clip of a source's recording over [from, to] (Unix ms); an error of
    // kind usage when nothing is recorded then (404).
    virtual Result<ClipResponse> open_clip(std::size_t /*source*/, std::int64_t /*from*/,
                                           std::int64_t /*to*/) {
        return usage_error("no recordings");
    }
    // The WebSocket's event messages (event_hub.hpp): the newest number, and
    // those of a source after `after` (which moves on to the newest).
    virtual std::uint64_t event_seq() const { return 0; }
    virtual std::vector<std::string> event_messages(std::size_t, std::uint64_t&) const {
        return {};
    }
};

struct ServerCounters {
    std::uint64_t http_requests = 0;
    std::uint64_t ws_clients = 0;      // connected now
    std::uint64_t mjpeg_clients = 0;   // connected now
    std::uint64_t images_sent = 0;     // WebSocket and MJPEG
    std::uint64_t images_skipped = 0;  // newer images came before a client could take one
    std::uint64_t tiles_sent = 0;      // wall tiles, on the wall's WebSockets
    std::uint64_t bytes_sent = 0;
    std::uint64_t rejected = 0;               // unauthorised, over the client limit, bad request
    std::uint64_t rejected_host = 0;          // of which: a Host the daemon does not answer to
    std::uint64_t rejected_origin = 0;        // a WebSocket from another site's page
    std::uint64_t rejected_token = 0;         // no valid token
    std::uint64_t rejected_role = 0;          // control messages of viewers (connections stay)
    std::uint64_t rate_limited = 0;           // control messages over the rate
    std::uint64_t snapshots_unavailable = 0;  // snapshots answered 503: not rendered in time
};

class HttpServer {
  public:
    // Listens (or fails: port in use, bad address, TLS files) and starts the
    // service thread.
    static Result<std::unique_ptr<HttpServer>> start(const config::ServerSettings& settings,
                                                     StreamBackend& backend);
    ~HttpServer();  // stops

    HttpServer(const HttpServer&) = delete;
    HttpServer& operator=(const HttpServer&) = delete;

    int port() const { return port_; }
    bool tls() const { return tls_; }

    // Any thread: a new image of `source` is in its slot.
    void notify_image(std::size_t source);

    ServerCounters counters() const;

    // Closes every connection and joins the service thread. Idempotent.
    void stop();

    struct Impl;

  private:
    HttpServer() = default;

    std::unique_ptr<Impl> impl_;
    lws_context* context_ = nullptr;
    int port_ = 0;
    bool tls_ = false;
    std::atomic<bool> stop_{false};
    std::thread thread_;
};

// The content type for a file name, by extension.
std::string_view mime_type(std::string_view name);

}  // namespace vvr::server
