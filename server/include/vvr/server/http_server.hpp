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
#include <string>
#include <thread>
#include <vector>

#include "vvr/config/daemon.hpp"
#include "vvr/config/result.hpp"
#include "vvr/server/control.hpp"
#include "vvr/server/stream_image.hpp"

struct lws_context;

namespace vvr::server {

// What the server asks of the daemon. Called on the service thread.
class StreamBackend {
  public:
    virtual ~StreamBackend() = default;

    virtual const std::vector<std::string>& source_ids() const = 0;
    virtual StreamImagePtr latest(std::size_t source) const = 0;
    virtual bool image_current(std::size_t source) const = 0;
    virtual void request_image(std::size_t source) = 0;
    virtual void watch(std::size_t source, int delta) = 0;
    // Applies a valid control message; the reply text (an ack or an error).
    virtual std::string control(std::size_t source, const ControlMessage& message) = 0;
    // JSON texts: the hello a WebSocket gets first, the status message it
    // gets every second, and the REST documents.
    virtual std::string hello(std::size_t source) const = 0;
    virtual std::string source_status(std::size_t source) const = 0;
    virtual std::string api_status() const = 0;
    virtual std::string api_sources() const = 0;
    virtual std::string metrics() const = 0;
};

struct ServerCounters {
    std::uint64_t http_requests = 0;
    std::uint64_t ws_clients = 0;      // connected now
    std::uint64_t mjpeg_clients = 0;   // connected now
    std::uint64_t images_sent = 0;     // WebSocket and MJPEG
    std::uint64_t images_skipped = 0;  // newer images came before a client could take one
    std::uint64_t bytes_sent = 0;
    std::uint64_t rejected = 0;  // unauthorised, over the client limit, bad request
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

// Constant-time comparison of a presented token with the configured one.
bool token_matches(std::string_view presented, std::string_view token);

// The content type for a file name, by extension.
std::string_view mime_type(std::string_view name);

// A request path that could leave the web root or is malformed: "..", "\",
// "//", NUL or control characters.
bool unsafe_path(std::string_view path);

}  // namespace vvr::server
