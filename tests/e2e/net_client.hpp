#pragma once

// A small blocking HTTP/1.1 and WebSocket (RFC 6455) client over raw
// sockets, for tests that talk to vvrd as a browser or an NVR would. Raw, so
// that tests control what goes on the wire (unnormalised paths, a client that
// never reads, a tiny receive buffer).

#include <arpa/inet.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <cstdint>
#include <cstring>
#include <map>
#include <optional>
#include <random>
#include <string>
#include <vector>

namespace vvr::test {

using Clock = std::chrono::steady_clock;

class Socket {
  public:
    Socket() = default;
    explicit Socket(int fd) : fd_(fd) {}
    Socket(Socket&& o) noexcept
        : fd_(std::exchange(o.fd_, -1)), buffered_(std::move(o.buffered_)) {}
    Socket& operator=(Socket&& o) noexcept {
        if (this != &o) {
            close();
            fd_ = std::exchange(o.fd_, -1);
            buffered_ = std::move(o.buffered_);
        }
        return *this;
    }
    ~Socket() { close(); }

    // receive_buffer > 0 shrinks SO_RCVBUF before connecting (a slow client).
    static std::optional<Socket> connect(int port, int receive_buffer = 0) {
        const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
        if (fd < 0) return std::nullopt;
        Socket s(fd);
        if (receive_buffer > 0) {
            ::setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &receive_buffer, sizeof receive_buffer);
        }
        sockaddr_in addr{};
        addr.sin_family = AF_INET;
        addr.sin_port = htons(static_cast<std::uint16_t>(port));
        addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
        if (::connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0)
            return std::nullopt;
        return s;
    }

    bool send_all(const std::string& data) {
        std::size_t off = 0;
        while (off < data.size()) {
            const ssize_t n = ::send(fd_, data.data() + off, data.size() - off, MSG_NOSIGNAL);
            if (n <= 0) return false;
            off += static_cast<std::size_t>(n);
        }
        return true;
    }

    // Reads whatever arrives within `timeout` (at least one byte, or false).
    bool read_some(std::chrono::milliseconds timeout) {
        pollfd p{fd_, POLLIN, 0};
        if (::poll(&p, 1, static_cast<int>(timeout.count())) <= 0) return false;
        char buf[65536];
        const ssize_t n = ::recv(fd_, buf, sizeof buf, 0);
        if (n <= 0) {
            closed_ = true;
            return false;
        }
        buffered_.append(buf, static_cast<std::size_t>(n));
        return true;
    }

    // Exactly n bytes, or nullopt at the deadline or on close.
    std::optional<std::string> read_exact(std::size_t n, Clock::time_point deadline) {
        while (buffered_.size() < n) {
            const auto left =
                std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now());
            if (left.count() <= 0 || closed_) return std::nullopt;
            read_some(left);
        }
        std::string out = buffered_.substr(0, n);
        buffered_.erase(0, n);
        return out;
    }

    std::optional<std::string> read_until(const std::string& delimiter,
                                          Clock::time_point deadline) {
        for (;;) {
            const auto at = buffered_.find(delimiter);
            if (at != std::string::npos) {
                std::string out = buffered_.substr(0, at + delimiter.size());
                buffered_.erase(0, at + delimiter.size());
                return out;
            }
            const auto left =
                std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now());
            if (left.count() <= 0 || closed_) return std::nullopt;
            read_some(left);
        }
    }

    std::string read_to_close(Clock::time_point deadline) {
        while (!closed_ && Clock::now() < deadline) {
            read_some(
                std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now()));
        }
        return std::exchange(buffered_, {});
    }

    bool closed() const { return closed_; }
    int fd() const { return fd_; }

  private:
    void close() {
        if (fd_ >= 0) ::close(fd_);
        fd_ = -1;
    }

    int fd_ = -1;
    std::string buffered_;
    bool closed_ = false;
};

struct HttpResponse {
    int status = 0;                              // 0: no response
    std::map<std::string, std::string> headers;  // names lower-case
    std::string body;

    std::string header(const std::string& name) const {
        auto it = headers.find(name);
        return it == headers.end() ? std::string() : it->second;
    }
};

inline std::string lower(std::string s) {
    for (auto& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    return s;
}

// Parses "HTTP/1.1 200 OK\r\nName: value\r\n...\r\n\r\n".
inline HttpResponse parse_head(const std::string& head) {
    HttpResponse r;
    std::size_t line_end = head.find("\r\n");
    const std::string status_line = head.substr(0, line_end);
    if (status_line.size() > 12) r.status = std::atoi(status_line.c_str() + 9);
    std::size_t pos = line_end + 2;
    while (pos < head.size()) {
        line_end = head.find("\r\n", pos);
        if (line_end == std::string::npos || line_end == pos) break;
        const std::string line = head.substr(pos, line_end - pos);
        const auto colon = line.find(':');
        if (colon != std::string::npos) {
            std::string value = line.substr(colon + 1);
            while (!value.empty() && value.front() == ' ') value.erase(0, 1);
            r.headers[lower(line.substr(0, colon))] = value;
        }
        pos = line_end + 2;
    }
    return r;
}

// The Host line of a request: a "Host: ..." among `headers` replaces the
// default (the loopback address and port).
inline std::string host_line(int port, const std::vector<std::string>& headers) {
    for (const auto& h : headers) {
        if (lower(h.substr(0, 5)) == "host:") return {};
    }
    return "Host: 127.0.0.1:" + std::to_string(port) + "\r\n";
}

// GET `target` exactly as given (no normalisation), Connection: close.
inline HttpResponse http_get(int port, const std::string& target,
                             const std::vector<std::string>& headers = {},
                             std::chrono::milliseconds timeout = std::chrono::seconds(20)) {
    auto s = Socket::connect(port);
    if (!s) return {};
    std::string req =
        "GET " + target + " HTTP/1.1\r\n" + host_line(port, headers) + "Connection: close\r\n";
    for (const auto& h : headers) req += h + "\r\n";
    req += "\r\n";
    if (!s->send_all(req)) return {};
    const auto deadline = Clock::now() + timeout;
    auto head = s->read_until("\r\n\r\n", deadline);
    if (!head) return {};
    HttpResponse r = parse_head(*head);
    const std::string length = r.header("content-length");
    if (!length.empty()) {
        auto body = s->read_exact(static_cast<std::size_t>(std::stoul(length)), deadline);
        if (body) r.body = *body;
    } else {
        r.body = s->read_to_close(deadline);
    }
    return r;
}

struct WsMessage {
    bool binary = false;
    std::string data;
};

class WsClient {
  public:
    // Performs the opening handshake; on refusal, `status` says what the
    // server answered (0: it closed the connection).
    static std::optional<WsClient> connect(int port, const std::string& target,
                                           const std::string& protocol = "vvr.v1",
                                           const std::vector<std::string>& headers = {},
                                           int receive_buffer = 0, int* status = nullptr) {
        auto s = Socket::connect(port, receive_buffer);
        if (!s) return std::nullopt;
        std::string req = "GET " + target + " HTTP/1.1\r\n" + host_line(port, headers) +
                          "Upgrade: websocket\r\nConnection: Upgrade\r\n"
                          "Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n"
                          "Sec-WebSocket-Version: 13\r\n";
        if (!protocol.empty()) req += "Sec-WebSocket-Protocol: " + protocol + "\r\n";
        for (const auto& h : headers) req += h + "\r\n";
        req += "\r\n";
        if (!s->send_all(req)) return std::nullopt;
        auto head = s->read_until("\r\n\r\n", Clock::now() + std::chrono::seconds(10));
        const int code = head ? parse_head(*head).status : 0;
        if (status) *status = code;
        if (code != 101) return std::nullopt;
        WsClient c;
        c.socket_ = std::move(*s);
        return c;
    }

    bool send_text(const std::string& text) { return send_frame(0x1, text); }

    // One masked frame, as clients send them (0x1 text, 0xA pong).
    bool send_frame(int opcode, const std::string& text) {
        std::string frame;
        frame.push_back(static_cast<char>(0x80 | opcode));
        const std::size_t n = text.size();
        if (n < 126) {
            frame.push_back(static_cast<char>(0x80 | n));
        } else if (n < 65536) {
            frame.push_back(static_cast<char>(0x80 | 126));
            frame.push_back(static_cast<char>(n >> 8));
            frame.push_back(static_cast<char>(n & 0xff));
        } else {
            frame.push_back(static_cast<char>(0x80 | 127));
            for (int i = 7; i >= 0; --i) frame.push_back(static_cast<char>((n >> (8 * i)) & 0xff));
        }
        // Clients mask what they send.
        std::uint8_t mask[4];
        for (auto& m : mask) m = static_cast<std::uint8_t>(rng_());
        frame.append(reinterpret_cast<const char*>(mask), 4);
        for (std::size_t i = 0; i < n; ++i)
            frame.push_back(static_cast<char>(text[i] ^ mask[i % 4]));
        return socket_.send_all(frame);
    }

    // The next data message (pings answered, fragments joined), or nullopt at
    // the timeout or when the server closes.
    std::optional<WsMessage> receive(std::chrono::milliseconds timeout) {
        const auto deadline = Clock::now() + timeout;
        WsMessage message;
        bool started = false;
        for (;;) {
            auto head = socket_.read_exact(2, deadline);
            if (!head) return std::nullopt;
            const auto b0 = static_cast<std::uint8_t>((*head)[0]);
            const auto b1 = static_cast<std::uint8_t>((*head)[1]);
            std::uint64_t len = b1 & 0x7f;
            if (len >= 126) {
                auto ext = socket_.read_exact(len == 126 ? 2 : 8, deadline);
                if (!ext) return std::nullopt;
                len = 0;
                for (char c : *ext) len = (len << 8) | static_cast<std::uint8_t>(c);
            }
            auto payload = socket_.read_exact(static_cast<std::size_t>(len), deadline);
            if (!payload) return std::nullopt;
            const int opcode = b0 & 0x0f;
            if (opcode == 0x8) {
                close_payload_ = *payload;
                closed_ = true;
                return std::nullopt;
            }
            if (opcode == 0x9) {  // ping: answered, as browsers do
                if (answer_pings_ && !send_frame(0xa, *payload)) return std::nullopt;
                ++pings_;
                continue;
            }
            if (opcode == 0xa) continue;  // pong
            if (!started) {
                message.binary = opcode == 0x2;
                started = true;
            }
            message.data += *payload;
            if (b0 & 0x80) return message;
        }
    }

    bool closed() const { return closed_ || socket_.closed(); }
    // A dead client's stand-in: pings are read but not answered.
    void answer_pings(bool answer) { answer_pings_ = answer; }
    int pings() const { return pings_; }
    Socket& socket() { return socket_; }

  private:
    WsClient() = default;

    bool answer_pings_ = true;
    int pings_ = 0;
    Socket socket_;
    std::string close_payload_;
    bool closed_ = false;
    std::mt19937 rng_{12345};
};

}  // namespace vvr::test
