// vvrd_soak VVRD [SECONDS=600] [--sources N] [--ws N] [--mjpeg N]: the daemon
// under a long, churning load, to find what grows or breaks with time.
//
// Starts vvrd on a config of its own (N synthetic sources, 400x300 images,
// 3 s bricks, a free loopback port, max_clients well above the load) and keeps
// --ws WebSocket clients and --mjpeg MJPEG clients connected for SECONDS,
// spread over the sources. Each client lives a random 5-60 s (fixed seed),
// then leaves (a WebSocket mostly by the close handshake, else by dropping the
// connection) and another joins the same source. WebSocket clients read every
// message, answer pings and, about every 2 s, send a control message: a view
// change, now and then a drag (interactive views, then a resting one), a
// render change or an out-of-range view that must be refused; every reply is
// matched to its message. All clients run on one thread polling their sockets,
// so that the load costs the machine little next to the daemon.
//
// Every 10 s it prints the daemon's RSS, CPU, open files and threads, and its
// /api/status counters. At the end, a summary: RSS after the warm-up (the
// first minute, or a third of a shorter run), at the end, its maximum and its
// least-squares slope; images per second per client; control replies; failed
// connections and unexpected closes; CPU; how vvrd exits on SIGTERM; and the
// warnings and errors in its log. Exit status 1 if vvrd died or did not stop
// cleanly, or a client saw the protocol broken (an image message without its
// JPEG, a malformed frame, a reply to no message, a message never answered).

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <numeric>
#include <optional>
#include <random>
#include <set>
#include <sstream>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "daemon_process.hpp"
#include "net_client.hpp"
#include "process_stats.hpp"

namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;
using nlohmann::json;
using vvr::test::Clock;

constexpr auto kSampleEvery = 10s;
constexpr auto kHandshakeTimeout = 10s;
constexpr auto kReplyTimeout = 10s;  // a control message unanswered by then is a violation
constexpr auto kStarved = 10s;       // an open client without an image for this long
constexpr double kMinLifeS = 5.0;
constexpr double kMaxLifeS = 60.0;
constexpr double kControlEveryS = 2.0;
// RFC 6455's example key and the accept value it must produce.
constexpr char kWsKey[] = "dGhlIHNhbXBsZSBub25jZQ==";
constexpr char kWsAccept[] = "s3pPLMBiTxaQ9kYGzzhZRbK+xOo=";
constexpr char kBoundaryName[] = "vvrframe";
constexpr char kBoundary[] = "--vvrframe\r\n";

double seconds(Clock::duration d) { return std::chrono::duration<double>(d).count(); }

// --- Options and config --------------------------------------------------

struct Options {
    std::string vvrd;
    int seconds = 600;
    int sources = 4;
    int ws = 50;
    int mjpeg = 10;
};

bool parse_int(const char* text, int min, int max, int& out) {
    char* end = nullptr;
    errno = 0;
    const long v = std::strtol(text, &end, 10);
    if (errno != 0 || end == text || *end != '\0' || v < min || v > max) return false;
    out = static_cast<int>(v);
    return true;
}

std::optional<Options> parse_options(int argc, char** argv) {
    Options o;
    std::vector<std::string> positional;
    for (int i = 1; i < argc; ++i) {
        const std::string arg = argv[i];
        int* target = nullptr;
        int max = 0;
        if (arg == "--sources") {
            target = &o.sources;
            max = 16;  // the config's limit
        } else if (arg == "--ws") {
            target = &o.ws;
            max = 1000;
        } else if (arg == "--mjpeg") {
            target = &o.mjpeg;
            max = 1000;
        } else if (arg.rfind("--", 0) == 0) {
            return std::nullopt;
        } else {
            positional.push_back(arg);
            continue;
        }
        if (i + 1 >= argc || !parse_int(argv[++i], target == &o.sources ? 1 : 0, max, *target))
            return std::nullopt;
    }
    if (positional.empty() || positional.size() > 2) return std::nullopt;
    o.vvrd = positional[0];
    if (positional.size() == 2 && !parse_int(positional[1].c_str(), 10, 86400, o.seconds))
        return std::nullopt;
    return o;
}

constexpr std::array<const char*, 4> kScenes = {"left-box", "fall", "translate", "rotate"};

// left-box, fall, translate, rotate, left-box-2, ...
std::vector<std::string> source_ids(int n) {
    std::vector<std::string> ids;
    for (int i = 0; i < n; ++i) {
        std::string id = kScenes[static_cast<std::size_t>(i) % kScenes.size()];
        if (i >= static_cast<int>(kScenes.size()))
            id += "-" + std::to_string(i / static_cast<int>(kScenes.size()) + 1);
        ids.push_back(id);
    }
    return ids;
}

// Small images for a small machine; the rest (rate limits, keepalive) stays
// at its defaults.
json soak_config(int sources, int max_clients) {
    json list = json::array();
    const auto ids = source_ids(sources);
    for (std::size_t i = 0; i < ids.size(); ++i) {
        list.push_back(
            {{"id", ids[i]}, {"input", std::string("synthetic:") + kScenes[i % kScenes.size()]}});
    }
    return {{"server", {{"port", 0}, {"max_clients", max_clients}}},
            {"sources", list},
            {"pipeline", {{"brick_seconds", 3.0}}},
            {"render", {{"width", 400}, {"height", 300}}}};
}

// --- The daemon's process ------------------------------------------------

using vvr::bench::cpu_seconds;
using vvr::bench::percentile;

// A number from /proc/PID/status ("VmRSS:" in kB, "Threads:").
long proc_status(pid_t pid, const std::string& key) {
    std::ifstream in("/proc/" + std::to_string(pid) + "/status");
    std::string line;
    while (std::getline(in, line)) {
        if (line.rfind(key, 0) == 0) return std::atol(line.c_str() + key.size());
    }
    return 0;
}

int open_files(pid_t pid) {
    std::error_code ec;
    int n = 0;
    for (fs::directory_iterator it("/proc/" + std::to_string(pid) + "/fd", ec), end;
         !ec && it != end; it.increment(ec))
        ++n;
    return n;
}

double own_cpu_seconds() {
    rusage u{};
    ::getrusage(RUSAGE_SELF, &u);
    return static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
           static_cast<double>(u.ru_utime.tv_usec + u.ru_stime.tv_usec) * 1e-6;
}

// --- Statistics ----------------------------------------------------------

double mean(const std::vector<double>& v) {
    return v.empty() ? 0.0
                     : std::accumulate(v.begin(), v.end(), 0.0) / static_cast<double>(v.size());
}

// Least-squares slope of y over x.
double slope(const std::vector<double>& x, const std::vector<double>& y) {
    if (x.size() < 2) return 0.0;
    const double mx = mean(x);
    const double my = mean(y);
    double sxy = 0.0;
    double sxx = 0.0;
    for (std::size_t i = 0; i < x.size(); ++i) {
        sxy += (x[i] - mx) * (y[i] - my);
        sxx += (x[i] - mx) * (x[i] - mx);
    }
    return sxx > 0.0 ? sxy / sxx : 0.0;
}

// --- The clients ---------------------------------------------------------

enum class Kind { ws, mjpeg };

// How a client's life ended.
enum class End { left, run_over, failed, refused, closed_by_server, broken };

// One client connection, from connect to close; the load thread only.
struct Client {
    enum class State { connecting, handshake, open, closing };

    int fd = -1;
    State state = State::connecting;
    Clock::time_point started;
    Clock::time_point opened;
    Clock::time_point leave_at;
    Clock::time_point close_by;  // closing: the server's close frame by then
    Clock::time_point last_image;
    std::string in;   // received, not yet parsed
    std::string out;  // to send
    std::uint64_t images = 0;
    std::uint64_t bytes = 0;
    double max_gap_s = 0.0;  // longest wait for an image while open
    bool starved = false;
    // WebSocket
    bool hello = false;
    std::optional<std::size_t> jpeg_expected;  // set by an image message
    std::uint64_t last_seq = 0;
    int fragment_opcode = 0;  // of a message still in fragments; 0: none
    std::string fragment;
    Clock::time_point next_control;
    std::map<std::int64_t, Clock::time_point> pending;  // control ids awaiting a reply
    std::set<std::int64_t> invalid;                     // ids sent to be refused
    int drag_left = 0;
    double azimuth = 0.0;
    // MJPEG
    bool chunked = false;
    std::string body;  // the multipart stream, de-chunked
};

// Updated by the load thread, read by the sampler.
struct Live {
    std::atomic<int> ws_open{0};
    std::atomic<int> mjpeg_open{0};
    std::atomic<std::uint64_t> ws_images{0};
    std::atomic<std::uint64_t> mjpeg_images{0};
    std::atomic<std::uint64_t> control_sent{0};
    std::atomic<std::uint64_t> replies{0};
    std::atomic<std::uint64_t> connection_errors{0};
    std::atomic<std::uint64_t> violations{0};
};

// Read after the load thread has ended.
struct Tally {
    std::uint64_t ws_sessions = 0;
    std::uint64_t mjpeg_sessions = 0;
    std::uint64_t ws_bytes = 0;
    std::uint64_t mjpeg_bytes = 0;
    std::vector<double> ws_rates;  // images/s of each client life of kMinLifeS or more
    std::vector<double> mjpeg_rates;
    double ws_max_gap_s = 0.0;
    double mjpeg_max_gap_s = 0.0;
    std::uint64_t starved = 0;
    std::uint64_t views = 0;
    std::uint64_t drags = 0;
    std::uint64_t renders = 0;
    std::uint64_t invalid = 0;
    std::uint64_t acks = 0;
    std::map<std::string, std::uint64_t> errors;  // by "error" code, else by field
    std::uint64_t invalid_refused = 0;            // of `invalid`, refused as they should be
    std::vector<double> reply_ms;
    std::uint64_t left_unanswered = 0;  // sent just before the client left
    std::uint64_t pings = 0;
    std::uint64_t status_messages = 0;
    std::uint64_t abrupt_leaves = 0;     // WebSockets closed without a close frame
    std::uint64_t close_replied = 0;     // the server answered a client's close frame
    std::uint64_t close_unanswered = 0;  // it did not within 3 s
    std::map<std::string, std::uint64_t> unknown_types;
    std::map<std::string, std::uint64_t> failed_connects;    // by cause
    std::map<std::string, std::uint64_t> unexpected_closes;  // by cause
    std::uint64_t violations = 0;
    std::vector<std::string> first_violations;
};

class Load {
  public:
    Load(int port, std::vector<std::string> sources, int ws, int mjpeg, std::uint32_t seed)
        : port_(port), sources_(std::move(sources)), rng_(seed) {
        const auto now = Clock::now();
        std::uniform_real_distribution<double> stagger(0.0, 3.0);
        for (int i = 0; i < ws + mjpeg; ++i) {
            Slot s;
            s.kind = i < ws ? Kind::ws : Kind::mjpeg;
            s.source = static_cast<std::size_t>(i < ws ? i : i - ws) % sources_.size();
            s.join_at = now + std::chrono::duration_cast<Clock::duration>(
                                  std::chrono::duration<double>(stagger(rng_)));
            slots_.push_back(std::move(s));
        }
    }

    // Runs the clients until `stop` is set (on the load thread).
    void run(const std::atomic<bool>& stop) {
        std::vector<pollfd> fds;
        std::vector<Slot*> polled;
        while (!stop) {
            auto now = Clock::now();
            for (auto& slot : slots_) {
                if (!slot.client && now >= slot.join_at) join(slot, now);
                if (slot.client) tick(slot, now);
            }
            fds.clear();
            polled.clear();
            for (auto& slot : slots_) {
                if (!slot.client) continue;
                const Client& c = *slot.client;
                short events = POLLIN;
                if (c.state == Client::State::connecting || !c.out.empty()) events |= POLLOUT;
                fds.push_back({c.fd, events, 0});
                polled.push_back(&slot);
            }
            ::poll(fds.data(), fds.size(), 20);
            now = Clock::now();
            for (std::size_t i = 0; i < fds.size(); ++i) {
                if (fds[i].revents && polled[i]->client) ready(*polled[i], fds[i].revents, now);
            }
        }
        const auto now = Clock::now();
        for (auto& slot : slots_) {
            if (slot.client) end(slot, now, End::run_over);
        }
    }

    Live live;
    Tally tally;

  private:
    struct Slot {
        Kind kind = Kind::ws;
        std::size_t source = 0;
        std::unique_ptr<Client> client;
        Clock::time_point join_at;
    };

    void violation(Slot& slot, const std::string& what) {
        ++live.violations;
        ++tally.violations;
        if (tally.first_violations.size() < 20) {
            tally.first_violations.push_back(std::string(slot.kind == Kind::ws ? "ws " : "mjpeg ") +
                                             sources_[slot.source] + ": " + what);
        }
    }

    // A client that did not get its stream (refused, timed out) or lost it
    // before it meant to leave.
    void connection_error(const std::string& cause, bool was_open = false) {
        ++live.connection_errors;
        ++(was_open ? tally.unexpected_closes : tally.failed_connects)[cause];
    }

    void join(Slot& slot, Clock::time_point now) {
        const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
        if (fd < 0) {
            connection_error(std::string("socket: ") + std::strerror(errno));
            slot.join_at = now + 1s;
            return;
        }
        sockaddr_in addr{};
        addr.sin_family = AF_INET;
        addr.sin_port = htons(static_cast<std::uint16_t>(port_));
        addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
        if (::connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0 &&
            errno != EINPROGRESS) {
            connection_error(std::string("connect: ") + std::strerror(errno));
            ::close(fd);
            slot.join_at = now + 1s;
            return;
        }
        auto c = std::make_unique<Client>();
        c->fd = fd;
        c->started = now;
        std::uniform_real_distribution<double> life(kMinLifeS, kMaxLifeS);
        c->leave_at = now + std::chrono::duration_cast<Clock::duration>(
                                std::chrono::duration<double>(life(rng_)));
        const std::string host = "Host: 127.0.0.1:" + std::to_string(port_) + "\r\n";
        if (slot.kind == Kind::ws) {
            c->out = "GET /ws?source=" + sources_[slot.source] + " HTTP/1.1\r\n" + host +
                     "Upgrade: websocket\r\nConnection: Upgrade\r\nSec-WebSocket-Key: " + kWsKey +
                     "\r\nSec-WebSocket-Version: 13\r\nSec-WebSocket-Protocol: vvr.v1\r\n\r\n";
        } else {
            c->out = "GET /stream.mjpg?source=" + sources_[slot.source] + " HTTP/1.1\r\n" + host +
                     "\r\n";
        }
        slot.client = std::move(c);
    }

    void end(Slot& slot, Clock::time_point now, End how) {
        Client& c = *slot.client;
        if (c.state == Client::State::open) {
            (slot.kind == Kind::ws ? live.ws_open : live.mjpeg_open) -= 1;
            const double life = seconds(now - c.opened);
            if (life >= kMinLifeS) {
                (slot.kind == Kind::ws ? tally.ws_rates : tally.mjpeg_rates)
                    .push_back(static_cast<double>(c.images) / life);
            }
            note_gap(slot, c, now);
            for (const auto& [id, sent] : c.pending) {
                if (now - sent >= 1s) ++tally.left_unanswered;
            }
            if (slot.kind == Kind::ws && how == End::left) {
                // Most leave as a browser closing the page does: a close frame
                // (1000), then wait for the server's; the others just go.
                std::uniform_real_distribution<double> unit(0.0, 1.0);
                if (unit(rng_) < 0.8) {
                    c.state = Client::State::closing;
                    c.close_by = now + 3s;
                    c.out.clear();
                    send_frame(c, 0x8, std::string("\x03\xe8", 2));
                    if (flush(c)) return;
                } else {
                    ++tally.abrupt_leaves;
                }
            }
        }
        ::close(c.fd);
        slot.client.reset();
        const bool failure = how != End::left && how != End::run_over;
        std::uniform_real_distribution<double> pause(0.0, 0.5);
        slot.join_at = now + (failure ? Clock::duration(1s)
                                      : std::chrono::duration_cast<Clock::duration>(
                                            std::chrono::duration<double>(pause(rng_))));
    }

    void note_gap(Slot& slot, Client& c, Clock::time_point now) {
        const double gap = seconds(now - c.last_image);
        c.max_gap_s = std::max(c.max_gap_s, gap);
        double& worst = slot.kind == Kind::ws ? tally.ws_max_gap_s : tally.mjpeg_max_gap_s;
        worst = std::max(worst, c.max_gap_s);
    }

    // Timers: the handshake's deadline, the client's departure, control
    // messages and their replies.
    void tick(Slot& slot, Clock::time_point now) {
        Client& c = *slot.client;
        if (c.state == Client::State::closing) {
            if (now > c.close_by) closed(slot, now, false);
            return;
        }
        if (c.state != Client::State::open) {
            if (now - c.started > kHandshakeTimeout) {
                connection_error(c.state == Client::State::connecting ? "connect timeout"
                                                                      : "handshake timeout");
                end(slot, now, End::failed);
            }
            return;
        }
        if (now >= c.leave_at) {
            end(slot, now, End::left);
            return;
        }
        if (!c.starved && now - c.last_image > kStarved) {
            c.starved = true;
            ++tally.starved;
        }
        if (slot.kind != Kind::ws || !c.hello) return;
        for (auto it = c.pending.begin(); it != c.pending.end();) {
            if (now - it->second > kReplyTimeout) {
                violation(slot, "no reply to control message " + std::to_string(it->first) +
                                    " within 10 s");
                c.invalid.erase(it->first);
                it = c.pending.erase(it);
            } else {
                ++it;
            }
        }
        if (now >= c.next_control) send_control(slot, c, now);
    }

    // A view change mostly; now and then a drag, a render change or an
    // out-of-range azimuth (which must be refused).
    void send_control(Slot& slot, Client& c, Clock::time_point now) {
        std::uniform_real_distribution<double> unit(0.0, 1.0);
        const std::int64_t id = next_id_++;
        json msg;
        auto after = std::chrono::duration_cast<Clock::duration>(
            std::chrono::duration<double>(kControlEveryS * (0.5 + unit(rng_))));
        const double r = unit(rng_);
        if (c.drag_left > 0) {
            c.azimuth += 4.0;
            --c.drag_left;
            msg = {{"type", "view"}, {"azimuth", c.azimuth}, {"interactive", c.drag_left > 0}};
            if (c.drag_left > 0) after = 100ms;
            ++tally.views;
        } else if (r < 0.05) {
            msg = {{"type", "view"}, {"azimuth", 720}};
            c.invalid.insert(id);
            ++tally.invalid;
        } else if (r < 0.20) {
            static const std::array<json, 6> kRenders = {
                json{{"field", "intensity"}}, json{{"field", "object"}},
                json{{"span", "none"}},       json{{"span", "static"}},
                json{{"layout", "box"}},      json{{"layout", "horseshoe"}}};
            msg = kRenders[static_cast<std::size_t>(unit(rng_) * 5.999)];
            msg["type"] = "render";
            ++tally.renders;
        } else if (r < 0.35) {
            // A drag: three interactive views 100 ms apart, then one at rest.
            c.drag_left = 3;
            msg = {{"type", "view"}, {"azimuth", c.azimuth}, {"interactive", true}};
            after = 100ms;
            ++tally.drags;
            ++tally.views;
        } else {
            c.azimuth = std::round(unit(rng_) * 360.0 - 180.0);
            msg = {{"type", "view"},
                   {"azimuth", c.azimuth},
                   {"elevation", std::round(unit(rng_) * 60.0)}};
            ++tally.views;
        }
        msg["id"] = id;
        c.pending[id] = now;
        c.next_control = now + after;
        ++live.control_sent;
        send_frame(c, 0x1, msg.dump());
        if (!flush(c)) end(slot, now, End::closed_by_server);
    }

    // Appends one masked frame (as clients send them) to the output.
    void send_frame(Client& c, int opcode, const std::string& payload) {
        std::string f;
        f.push_back(static_cast<char>(0x80 | opcode));
        const std::size_t n = payload.size();
        if (n < 126) {
            f.push_back(static_cast<char>(0x80 | n));
        } else if (n < 65536) {
            f.push_back(static_cast<char>(0x80 | 126));
            f.push_back(static_cast<char>(n >> 8));
            f.push_back(static_cast<char>(n & 0xff));
        } else {
            f.push_back(static_cast<char>(0x80 | 127));
            for (int i = 7; i >= 0; --i) f.push_back(static_cast<char>((n >> (8 * i)) & 0xff));
        }
        std::array<std::uint8_t, 4> mask{};
        for (auto& m : mask) m = static_cast<std::uint8_t>(rng_());
        f.append(reinterpret_cast<const char*>(mask.data()), mask.size());
        for (std::size_t i = 0; i < n; ++i)
            f.push_back(static_cast<char>(payload[i] ^ mask[i % 4]));
        c.out += f;
    }

    // Sends what it can without blocking; false when the connection is gone.
    static bool flush(Client& c) {
        while (!c.out.empty()) {
            const ssize_t n = ::send(c.fd, c.out.data(), c.out.size(), MSG_NOSIGNAL | MSG_DONTWAIT);
            if (n > 0) {
                c.out.erase(0, static_cast<std::size_t>(n));
            } else if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR)) {
                return true;
            } else {
                return false;
            }
        }
        return true;
    }

    void ready(Slot& slot, short revents, Clock::time_point now) {
        Client& c = *slot.client;
        if (c.state == Client::State::connecting) {
            int err = 0;
            socklen_t len = sizeof err;
            ::getsockopt(c.fd, SOL_SOCKET, SO_ERROR, &err, &len);
            if (err != 0) {
                connection_error(std::string("connect: ") + std::strerror(err));
                end(slot, now, End::failed);
                return;
            }
            if (!(revents & POLLOUT)) return;
            c.state = Client::State::handshake;
        }
        if (!flush(c)) {
            end_unexpectedly(slot, now, "send failed");
            return;
        }
        if (!(revents & (POLLIN | POLLHUP | POLLERR))) return;
        bool eof = false;
        std::array<char, 65536> buf;
        for (int i = 0; i < 8; ++i) {  // a bounded share per wake-up, fair to the others
            const ssize_t n = ::recv(c.fd, buf.data(), buf.size(), MSG_DONTWAIT);
            if (n > 0) {
                c.in.append(buf.data(), static_cast<std::size_t>(n));
                if (static_cast<std::size_t>(n) < buf.size()) break;
            } else {
                eof = n == 0 || (errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR);
                break;
            }
        }
        if (!parse(slot, now)) return;  // the client ended
        if (eof) {
            end_unexpectedly(slot, now,
                             slot.kind == Kind::ws ? "closed without a close frame" : "closed");
        }
    }

    // The end of a client's close handshake: the server's close frame came
    // (or it did not in time, or the connection went without it).
    void closed(Slot& slot, Clock::time_point now, bool replied) {
        ++(replied ? tally.close_replied : tally.close_unanswered);
        end(slot, now, End::left);
    }

    void end_unexpectedly(Slot& slot, Clock::time_point now, const std::string& why) {
        if (slot.client->state == Client::State::closing) {
            closed(slot, now, false);
            return;
        }
        const bool was_open = slot.client->state == Client::State::open;
        connection_error((slot.kind == Kind::ws ? "ws " : "mjpeg ") +
                             std::string(was_open ? "" : "before the stream: ") + why,
                         was_open);
        end(slot, now, End::closed_by_server);
    }

    // Parses what has arrived; false if the client ended.
    bool parse(Slot& slot, Clock::time_point now) {
        Client& c = *slot.client;
        if (c.state == Client::State::handshake) {
            const auto at = c.in.find("\r\n\r\n");
            if (at == std::string::npos) {
                if (c.in.size() > 16384) {
                    violation(slot, "response head over 16 KiB");
                    end(slot, now, End::broken);
                    return false;
                }
                return true;
            }
            const auto head = vvr::test::parse_head(c.in.substr(0, at + 4));
            c.in.erase(0, at + 4);
            if (!accept_head(slot, c, head, now)) return false;
        }
        if (c.state != Client::State::open && c.state != Client::State::closing) return true;
        return slot.kind == Kind::ws ? parse_ws(slot, c, now) : parse_mjpeg(slot, c, now);
    }

    // The response to the upgrade or the MJPEG request: the client is open, or ended.
    bool accept_head(Slot& slot, Client& c, const vvr::test::HttpResponse& head,
                     Clock::time_point now) {
        const int want = slot.kind == Kind::ws ? 101 : 200;
        if (head.status != want) {
            connection_error(std::string(slot.kind == Kind::ws ? "ws" : "mjpeg") + " refused " +
                             std::to_string(head.status));
            end(slot, now, End::refused);
            return false;
        }
        if (slot.kind == Kind::ws) {
            if (head.header("sec-websocket-accept") != kWsAccept ||
                head.header("sec-websocket-protocol") != "vvr.v1") {
                violation(slot, "upgrade without the right accept key or protocol");
                end(slot, now, End::broken);
                return false;
            }
            std::uniform_real_distribution<double> first(0.5, 2.5);
            c.next_control = now + std::chrono::duration_cast<Clock::duration>(
                                       std::chrono::duration<double>(first(rng_)));
        } else {
            if (head.header("content-type") !=
                std::string("multipart/x-mixed-replace; boundary=") + kBoundaryName) {
                violation(slot, "MJPEG content type \"" + head.header("content-type") + "\"");
                end(slot, now, End::broken);
                return false;
            }
            c.chunked = vvr::test::lower(head.header("transfer-encoding")) == "chunked";
        }
        c.state = Client::State::open;
        c.opened = now;
        c.last_image = now;
        if (slot.kind == Kind::ws) {
            ++live.ws_open;
            ++tally.ws_sessions;
        } else {
            ++live.mjpeg_open;
            ++tally.mjpeg_sessions;
        }
        return true;
    }

    bool broken(Slot& slot, Clock::time_point now, const std::string& what) {
        violation(slot, what);
        end(slot, now, End::broken);
        return false;
    }

    // RFC 6455 frames from the server: unmasked, no reserved bits, control
    // frames short and whole, fragments in order.
    bool parse_ws(Slot& slot, Client& c, Clock::time_point now) {
        std::size_t pos = 0;
        bool alive = true;
        while (alive) {
            const std::size_t avail = c.in.size() - pos;
            if (avail < 2) break;
            const auto b0 = static_cast<std::uint8_t>(c.in[pos]);
            const auto b1 = static_cast<std::uint8_t>(c.in[pos + 1]);
            std::size_t head = 2;
            std::uint64_t len = b1 & 0x7f;
            if (len >= 126) {
                head = len == 126 ? 4 : 10;
                if (avail < head) break;
                len = 0;
                for (std::size_t i = 2; i < head; ++i)
                    len = (len << 8) | static_cast<std::uint8_t>(c.in[pos + i]);
            }
            if (b1 & 0x80) return broken(slot, now, "masked frame from the server");
            if (len > (64u << 20)) return broken(slot, now, "frame over 64 MiB");
            if (avail < head + len) break;
            const std::string payload = c.in.substr(pos + head, static_cast<std::size_t>(len));
            pos += head + static_cast<std::size_t>(len);
            alive = ws_frame(slot, c, b0, payload, now);
        }
        if (alive) c.in.erase(0, pos);
        return alive;
    }

    bool ws_frame(Slot& slot, Client& c, std::uint8_t b0, const std::string& payload,
                  Clock::time_point now) {
        const bool fin = b0 & 0x80;
        const int opcode = b0 & 0x0f;
        if (b0 & 0x70) return broken(slot, now, "reserved bits set");
        if (opcode >= 0x8) {
            if (!fin || payload.size() > 125) return broken(slot, now, "bad control frame");
            if (opcode == 0x9) {
                ++tally.pings;
                if (c.state == Client::State::open) send_frame(c, 0xa, payload);
                return true;
            }
            if (opcode == 0xa) return true;
            if (opcode == 0x8) {
                const int code = payload.size() >= 2
                                     ? (static_cast<std::uint8_t>(payload[0]) << 8) |
                                           static_cast<std::uint8_t>(payload[1])
                                     : 0;
                if (c.state == Client::State::closing) {
                    closed(slot, now, true);
                    return false;
                }
                end_unexpectedly(slot, now, "closed by the server (" + std::to_string(code) + ")");
                return false;
            }
            return broken(slot, now, "unknown opcode " + std::to_string(opcode));
        }
        if (opcode == 0x0) {
            if (c.fragment_opcode == 0) return broken(slot, now, "continuation without a start");
            c.fragment += payload;
        } else if (opcode == 0x1 || opcode == 0x2) {
            if (c.fragment_opcode != 0)
                return broken(slot, now, "new message inside a fragmented one");
            c.fragment_opcode = opcode;
            c.fragment = payload;
        } else {
            return broken(slot, now, "unknown opcode " + std::to_string(opcode));
        }
        if (!fin) return true;
        const bool binary = c.fragment_opcode == 0x2;
        c.fragment_opcode = 0;
        return binary ? ws_binary(slot, c, now) : ws_text(slot, c, now);
    }

    static bool is_jpeg(std::string_view b) {
        return b.size() >= 4 && static_cast<std::uint8_t>(b[0]) == 0xff &&
               static_cast<std::uint8_t>(b[1]) == 0xd8 &&
               static_cast<std::uint8_t>(b[b.size() - 2]) == 0xff &&
               static_cast<std::uint8_t>(b[b.size() - 1]) == 0xd9;
    }

    void got_image(Slot& slot, Client& c, std::size_t size, Clock::time_point now) {
        note_gap(slot, c, now);
        c.last_image = now;
        ++c.images;
        c.bytes += size;
        if (slot.kind == Kind::ws) {
            ++live.ws_images;
            tally.ws_bytes += size;
        } else {
            ++live.mjpeg_images;
            tally.mjpeg_bytes += size;
        }
    }

    bool ws_binary(Slot& slot, Client& c, Clock::time_point now) {
        if (!c.jpeg_expected) return broken(slot, now, "binary message without an image message");
        if (c.fragment.size() != *c.jpeg_expected) {
            return broken(slot, now,
                          "JPEG of " + std::to_string(c.fragment.size()) + " bytes, announced " +
                              std::to_string(*c.jpeg_expected));
        }
        if (!is_jpeg(c.fragment)) return broken(slot, now, "binary message is not a JPEG");
        c.jpeg_expected.reset();
        got_image(slot, c, c.fragment.size(), now);
        return true;
    }

    bool ws_text(Slot& slot, Client& c, Clock::time_point now) {
        const json j = json::parse(c.fragment, nullptr, false);
        if (j.is_discarded() || !j.is_object() || !j.contains("type") || !j["type"].is_string())
            return broken(slot, now, "text message is not a JSON object with a type");
        if (c.jpeg_expected) return broken(slot, now, "image message not followed by its JPEG");
        const std::string type = j["type"];
        if (!c.hello) {
            if (type != "hello" || j.value("protocol", "") != "vvr.v1")
                return broken(slot, now, "first message is \"" + type + "\", not hello");
            c.hello = true;
            return true;
        }
        if (type == "image") {
            const auto bytes = j.find("bytes");
            const auto seq = j.find("seq");
            if (bytes == j.end() || !bytes->is_number_unsigned() || seq == j.end() ||
                !seq->is_number_unsigned())
                return broken(slot, now, "image message without bytes or seq");
            const auto s = seq->get<std::uint64_t>();
            if (s <= c.last_seq) {
                return broken(
                    slot, now,
                    "image seq " + std::to_string(s) + " after " + std::to_string(c.last_seq));
            }
            c.last_seq = s;
            c.jpeg_expected = bytes->get<std::size_t>();
        } else if (type == "status") {
            ++tally.status_messages;
        } else if (type == "ack" || type == "error") {
            return reply(slot, c, j, type == "ack", now);
        } else if (type == "hello") {
            return broken(slot, now, "a second hello");
        } else {
            ++tally.unknown_types[type];
        }
        return true;
    }

    bool reply(Slot& slot, Client& c, const json& j, bool ack, Clock::time_point now) {
        ++live.replies;
        if (!j.contains("id") || !j["id"].is_number_integer()) {
            if (ack) return broken(slot, now, "ack without an id");
            ++tally.errors["no id: " + j.value("message", std::string())];
            return true;
        }
        const auto id = j["id"].get<std::int64_t>();
        const auto it = c.pending.find(id);
        if (it == c.pending.end())
            return broken(
                slot, now,
                "reply to control message " + std::to_string(id) + ", not sent or answered");
        tally.reply_ms.push_back(
            std::chrono::duration<double, std::milli>(now - it->second).count());
        c.pending.erase(it);
        const bool invalid = c.invalid.erase(id) > 0;
        if (ack) {
            if (invalid) return broken(slot, now, "out-of-range view acknowledged");
            ++tally.acks;
            return true;
        }
        const std::string code = j.value("error", std::string());
        if (invalid && code.empty()) {
            ++tally.invalid_refused;
        } else {
            ++tally.errors[code.empty() ? "field " + j.value("field", std::string("?")) : code];
        }
        return true;
    }

    // multipart/x-mixed-replace parts: "--vvrframe", Content-Type and
    // Content-Length, the JPEG, CRLF.
    bool parse_mjpeg(Slot& slot, Client& c, Clock::time_point now) {
        if (c.chunked) {
            for (;;) {
                const auto eol = c.in.find("\r\n");
                if (eol == std::string::npos) break;
                const std::size_t size = std::strtoul(c.in.c_str(), nullptr, 16);
                if (size == 0) {
                    end_unexpectedly(slot, now, "stream ended");
                    return false;
                }
                if (c.in.size() < eol + 2 + size + 2) break;
                c.body.append(c.in, eol + 2, size);
                c.in.erase(0, eol + 2 + size + 2);
            }
        } else {
            c.body += c.in;
            c.in.clear();
        }
        std::size_t pos = 0;
        for (;;) {
            const auto at = c.body.find("\r\n\r\n", pos);
            if (at == std::string::npos) {
                if (c.body.size() - pos > 4096) return broken(slot, now, "part head over 4 KiB");
                break;
            }
            if (c.body.compare(pos, std::strlen(kBoundary), kBoundary) != 0)
                return broken(slot, now, "part does not start with the boundary");
            const auto h = vvr::test::parse_head(
                "HTTP/1.1 200 OK\r\n" +
                c.body.substr(pos + std::strlen(kBoundary), at + 4 - pos - std::strlen(kBoundary)));
            if (h.header("content-type") != "image/jpeg" || h.header("content-length").empty())
                return broken(slot, now, "part without image/jpeg and its length");
            const std::size_t size = std::strtoul(h.header("content-length").c_str(), nullptr, 10);
            if (c.body.size() < at + 4 + size + 2) break;
            const std::string_view jpeg(c.body.data() + at + 4, size);
            if (!is_jpeg(jpeg)) return broken(slot, now, "part is not a JPEG");
            if (c.body.compare(at + 4 + size, 2, "\r\n") != 0)
                return broken(slot, now, "part not ended by CRLF");
            got_image(slot, c, size, now);
            pos = at + 4 + size + 2;
        }
        c.body.erase(0, pos);
        return true;
    }

    int port_;
    std::vector<std::string> sources_;
    std::mt19937 rng_;
    std::vector<Slot> slots_;
    std::int64_t next_id_ = 1;
};

// --- Samples -------------------------------------------------------------

struct Sample {
    double t = 0.0;  // seconds since the clients started
    double rss_mb = 0.0;
    double cpu_s = 0.0;
    std::optional<json> status;  // /api/status, if it answered
};

void print_sample(double t, double rss, double cpu_pct, int files, long threads, const Live& live,
                  const std::optional<json>& status) {
    std::printf(
        "t %4.0f s  RSS %7.1f MB  CPU %5.1f%%  fds %4d  threads %3ld  clients ws %3d mjpeg %3d", t,
        rss, cpu_pct, files, threads, live.ws_open.load(), live.mjpeg_open.load());
    if (!status) {
        std::printf("  /api/status: no answer\n");
        return;
    }
    const json& s = (*status)["server"];
    std::printf(" (server %d/%d)  rejected %llu  rate_limited %llu  skipped %llu |",
                s.value("ws_clients", -1), s.value("mjpeg_clients", -1),
                static_cast<unsigned long long>(s.value("rejected", 0ull)),
                static_cast<unsigned long long>(s.value("rate_limited", 0ull)),
                static_cast<unsigned long long>(s.value("images_skipped", 0ull)));
    for (const auto& src : (*status)["sources"]) {
        std::printf(" %s %s %llu img %.1f/s render %.0f ms in %.1f/s drop %llu",
                    src.value("id", "?").c_str(), src.value("state", "?").c_str(),
                    static_cast<unsigned long long>(src.value("images", 0ull)),
                    src.value("fps_out", 0.0), src.value("render_ms", 0.0),
                    src.value("fps_in", 0.0),
                    static_cast<unsigned long long>(src.value("dropped", 0ull)));
    }
    std::printf("\n");
    std::fflush(stdout);
}

// Per source, between two samples: images rendered per second, frames
// dropped, the state at the end; and the server's refusals.
void report_sources(const Sample& a, const Sample& b) {
    if (!a.status || !b.status) return;
    const double dt = b.t - a.t;
    if (dt <= 0.0) return;
    std::printf("per source after the warm-up (rendered images/s, frames dropped, state):");
    for (const auto& end : (*b.status)["sources"]) {
        const std::string id = end.value("id", "?");
        std::uint64_t images0 = 0;
        std::uint64_t dropped0 = 0;
        for (const auto& start : (*a.status)["sources"]) {
            if (start.value("id", "") != id) continue;
            images0 = start.value("images", 0ull);
            dropped0 = start.value("dropped", 0ull);
        }
        std::printf(" %s %.2f, %llu, %s;", id.c_str(),
                    static_cast<double>(end.value("images", 0ull) - images0) / dt,
                    static_cast<unsigned long long>(end.value("dropped", 0ull) - dropped0),
                    end.value("state", "?").c_str());
    }
    const json& s = (*b.status)["server"];
    std::printf(
        "\nserver at the end: rejected %llu, rate_limited %llu, images sent %llu, "
        "skipped %llu\n",
        static_cast<unsigned long long>(s.value("rejected", 0ull)),
        static_cast<unsigned long long>(s.value("rate_limited", 0ull)),
        static_cast<unsigned long long>(s.value("images_sent", 0ull)),
        static_cast<unsigned long long>(s.value("images_skipped", 0ull)));
}

std::optional<json> fetch_status(int port) {
    const auto r = vvr::test::http_get(port, "/api/status", {}, 5s);
    if (r.status != 200) return std::nullopt;
    json j = json::parse(r.body, nullptr, false);
    if (j.is_discarded() || !j.is_object()) return std::nullopt;
    return j;
}

// Lines of the log at warn or error level: "YYYY-MM-DD HH:MM:SS.mmm LEVEL ...".
void report_log(const std::string& log) {
    std::istringstream in(log);
    std::string line;
    std::map<std::string, int> counts;
    std::vector<std::string> shown;
    while (std::getline(in, line)) {
        std::istringstream words(line);
        std::string date;
        std::string time;
        std::string level;
        words >> date >> time >> level;
        if (level != "warn" && level != "error") continue;
        ++counts[level];
        if (shown.size() < 12) shown.push_back(line);
    }
    std::printf("vvrd log: %d warnings, %d errors\n", counts["warn"], counts["error"]);
    for (const auto& l : shown) std::printf("  %s\n", l.c_str());
}

}  // namespace

int main(int argc, char** argv) {
    const auto options = parse_options(argc, argv);
    if (!options) {
        std::fprintf(stderr, "usage: %s VVRD [SECONDS=600] [--sources 4] [--ws 50] [--mjpeg 10]\n",
                     argv[0]);
        return 2;
    }
    const Options& o = *options;
    const int clients = o.ws + o.mjpeg;
    std::string dir_template = (fs::temp_directory_path() / "vvrd_soak.XXXXXX").string();
    if (!::mkdtemp(dir_template.data())) {
        std::perror("mkdtemp");
        return 1;
    }
    const fs::path dir = dir_template;
    std::ofstream(dir / "vvrd.json") << soak_config(o.sources, std::max(128, 2 * clients)).dump(2);
    const std::string log_path = (dir / "vvrd.log").string();
    vvr::test::DaemonProcess daemon(
        o.vvrd, {"--config", (dir / "vvrd.json").string(), "--log-level", "info"}, {}, log_path);
    const auto url = daemon.wait_for_url();
    if (!url) {
        std::fprintf(stderr, "vvrd did not start:\n%s", daemon.log().c_str());
        return 1;
    }
    const int port = vvr::test::DaemonProcess::port_of(*url);
    const double warmup_s = std::min(60.0, o.seconds / 3.0);
    std::printf(
        "vvrd_soak: %d s, %d sources (400x300, 3 s bricks), %d WebSocket + %d MJPEG clients, "
        "each for 5-60 s; warm-up %.0f s; vvrd log %s\n",
        o.seconds, o.sources, o.ws, o.mjpeg, warmup_s, log_path.c_str());
    std::this_thread::sleep_for(2s);  // the sources past their start

    Load load(port, source_ids(o.sources), o.ws, o.mjpeg, 20240601u);
    std::atomic<bool> stop{false};
    const double own_cpu0 = own_cpu_seconds();
    const auto t0 = Clock::now();
    std::thread load_thread([&] { load.run(stop); });

    std::vector<Sample> samples;
    std::optional<int> died;
    double last_cpu = cpu_seconds(daemon.pid());
    samples.push_back({0.0, proc_status(daemon.pid(), "VmRSS:") / 1024.0, last_cpu, {}});
    for (int k = 1; !died; ++k) {
        const auto at = t0 + k * kSampleEvery;
        if (at > t0 + std::chrono::seconds(o.seconds)) break;
        while (Clock::now() < at && !died) {
            std::this_thread::sleep_for(200ms);
            died = daemon.wait(1ms);
        }
        if (died) break;
        const double t = seconds(Clock::now() - t0);
        const double cpu = cpu_seconds(daemon.pid());
        const double rss = proc_status(daemon.pid(), "VmRSS:") / 1024.0;
        const double pct = 100.0 * (cpu - last_cpu) / (t - samples.back().t);
        auto status = fetch_status(port);
        print_sample(t, rss, pct, open_files(daemon.pid()), proc_status(daemon.pid(), "Threads:"),
                     load.live, status);
        samples.push_back({t, rss, cpu, std::move(status)});
        last_cpu = cpu;
    }
    stop = true;
    load_thread.join();
    const double run_s = seconds(Clock::now() - t0);
    const double own_cpu = own_cpu_seconds() - own_cpu0;

    // Let the daemon see the last clients go, then check that it counts none.
    // The daemon should free every client's place soon after the clients
    // have gone: how long until it counts none (or still counts after 15 s).
    std::optional<json> after;
    double freed_s = -1.0;
    const auto gone = Clock::now();
    while (!died && Clock::now() - gone < 15s) {
        after = fetch_status(port);
        if (after && (*after)["server"].value("ws_clients", -1) == 0 &&
            (*after)["server"].value("mjpeg_clients", -1) == 0) {
            freed_s = seconds(Clock::now() - gone);
            break;
        }
        std::this_thread::sleep_for(250ms);
        died = daemon.wait(1ms);
    }
    std::optional<int> exit_code;
    std::chrono::milliseconds took{0};
    if (!died) exit_code = daemon.stop(SIGTERM, 10s, &took);

    const Tally& t = load.tally;
    std::printf("\n== summary: %.0f s, %d sources, %d WebSocket + %d MJPEG clients ==\n", run_s,
                o.sources, o.ws, o.mjpeg);
    std::vector<double> xs;
    std::vector<double> ys;
    double rss_max = 0.0;
    const Sample* first = nullptr;
    for (const auto& s : samples) {
        rss_max = std::max(rss_max, s.rss_mb);
        if (s.t + 1e-6 < warmup_s) continue;
        if (!first) first = &s;
        xs.push_back(s.t / 60.0);
        ys.push_back(s.rss_mb);
    }
    if (first && samples.size() > 1) {
        const Sample& last = samples.back();
        std::printf(
            "RSS: %.1f MB after the warm-up (t %.0f s), %.1f MB at the end, max %.1f MB; slope "
            "%+.2f MB/min over %zu samples\n",
            first->rss_mb, first->t, last.rss_mb, rss_max, slope(xs, ys), xs.size());
        std::printf(
            "daemon CPU (user + system, of one core): %.1f%% after the warm-up, %.1f%% "
            "over the run; the soak's clients %.1f%%\n",
            last.t > first->t ? 100.0 * (last.cpu_s - first->cpu_s) / (last.t - first->t) : 0.0,
            100.0 * (last.cpu_s - samples.front().cpu_s) / last.t, 100.0 * own_cpu / run_s);
        report_sources(*first, last);
    }
    std::printf(
        "images/s per client: WebSocket mean %.2f p10 %.2f (%zu lives of 5 s or more, %llu in "
        "all, %.1f MB)\n",
        mean(t.ws_rates), percentile(t.ws_rates, 0.1), t.ws_rates.size(),
        static_cast<unsigned long long>(t.ws_sessions), static_cast<double>(t.ws_bytes) / 1e6);
    std::printf(
        "                     MJPEG mean %.2f p10 %.2f (%zu lives of 5 s or more, %llu in all, "
        "%.1f MB)\n",
        mean(t.mjpeg_rates), percentile(t.mjpeg_rates, 0.1), t.mjpeg_rates.size(),
        static_cast<unsigned long long>(t.mjpeg_sessions),
        static_cast<double>(t.mjpeg_bytes) / 1e6);
    std::printf(
        "longest wait for an image: WebSocket %.1f s, MJPEG %.1f s; clients without an image for "
        "10 s: %llu\n",
        t.ws_max_gap_s, t.mjpeg_max_gap_s, static_cast<unsigned long long>(t.starved));
    std::printf(
        "control: %llu sent (%llu views in which %llu drags, %llu renders, %llu out of range), "
        "%llu acked, %llu out-of-range refused, %llu left unanswered as the client left\n",
        static_cast<unsigned long long>(load.live.control_sent.load()),
        static_cast<unsigned long long>(t.views), static_cast<unsigned long long>(t.drags),
        static_cast<unsigned long long>(t.renders), static_cast<unsigned long long>(t.invalid),
        static_cast<unsigned long long>(t.acks), static_cast<unsigned long long>(t.invalid_refused),
        static_cast<unsigned long long>(t.left_unanswered));
    std::printf("         reply time median %.1f ms p99 %.1f ms max %.1f ms\n",
                percentile(t.reply_ms, 0.5), percentile(t.reply_ms, 0.99),
                percentile(t.reply_ms, 1.0));
    std::printf("         other error replies:");
    if (t.errors.empty()) std::printf(" none");
    for (const auto& [code, n] : t.errors)
        std::printf(" %s %llu;", code.c_str(), static_cast<unsigned long long>(n));
    std::printf(
        "\nWebSocket: %llu pings answered, %llu status messages; leaving: %llu close frames "
        "answered, %llu not within 3 s, %llu left without one",
        static_cast<unsigned long long>(t.pings),
        static_cast<unsigned long long>(t.status_messages),
        static_cast<unsigned long long>(t.close_replied),
        static_cast<unsigned long long>(t.close_unanswered),
        static_cast<unsigned long long>(t.abrupt_leaves));
    for (const auto& [type, n] : t.unknown_types)
        std::printf(", %llu of unknown type \"%s\"", static_cast<unsigned long long>(n),
                    type.c_str());
    const auto total = [](const std::map<std::string, std::uint64_t>& m) {
        std::uint64_t n = 0;
        for (const auto& [cause, k] : m) n += k;
        return static_cast<unsigned long long>(n);
    };
    std::printf("\nfailed connects: %llu", total(t.failed_connects));
    for (const auto& [cause, n] : t.failed_connects)
        std::printf("; %s %llu", cause.c_str(), static_cast<unsigned long long>(n));
    std::printf("\nunexpected closes: %llu", total(t.unexpected_closes));
    for (const auto& [cause, n] : t.unexpected_closes)
        std::printf("; %s %llu", cause.c_str(), static_cast<unsigned long long>(n));
    std::printf("\nprotocol violations: %llu\n", static_cast<unsigned long long>(t.violations));
    for (const auto& v : t.first_violations) std::printf("  %s\n", v.c_str());
    if (freed_s >= 0.0) {
        std::printf("after the clients left: the daemon counted none within %.2f s\n", freed_s);
    } else if (after) {
        const json& s = (*after)["server"];
        std::printf(
            "after the clients left: the daemon still counts %d WebSocket and %d MJPEG "
            "clients 15 s later\n",
            s.value("ws_clients", -1), s.value("mjpeg_clients", -1));
    }
    bool ok = t.violations == 0 && load.live.ws_images + load.live.mjpeg_images > 0;
    if (died) {
        std::printf("vvrd DIED during the run (status %d)\n", *died);
        ok = false;
    } else if (!exit_code) {
        std::printf("vvrd did not exit within 10 s of SIGTERM\n");
        ok = false;
    } else {
        // The README promises a stop within 2 s.
        std::printf("vvrd after SIGTERM: exit code %d in %lld ms%s\n", *exit_code,
                    static_cast<long long>(took.count()),
                    took > 2s ? " (over the documented 2 s)" : "");
        ok = ok && *exit_code == 0;
    }
    report_log(daemon.log());
    std::printf("%s\n", ok ? "PASS" : "FAIL");
    return ok ? 0 : 1;
}
