#pragma once

// Who may do what on the daemon's port, decided from what a request says of
// itself (README "Access"): the Host it names (a DNS-rebinding defence), the
// Origin of a WebSocket upgrade (a page on another site may not drive the
// daemon), and the token it carries, which gives a role. Pure functions of
// the request head and the policy: no libwebsockets here, so they are tested
// and fuzzed directly.

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "vvr/config/daemon.hpp"

namespace vvr::server {

// What a client may do: a viewer watches (viewer, images, snapshots, MJPEG,
// status); an operator also controls (view, render and playback messages).
enum class Role { none, viewer, operator_ };
std::string_view role_name(Role role);

struct AccessPolicy {
    struct Token {
        std::string name;
        std::string token;
        Role role = Role::viewer;
    };
    std::vector<Token> tokens;  // empty: every client is an operator (loopback default)
    std::string listen;         // the listen address, lower case
    std::vector<std::string> allowed_hosts;    // lower case; ".example.org" matches subdomains
    std::vector<std::string> allowed_origins;  // "scheme://host[:port]", lower case
    bool tls = false;

    // From the validated settings (token files already read): the single
    // /server/token is an operator's.
    static AccessPolicy from(const config::ServerSettings& settings, bool tls);
};

// The parts of a request the checks read, as the server received them.
struct RequestHead {
    bool get = true;  // the method is GET (only GET is served)
    std::string_view path;
    std::string_view host;                      // Host header ("" when absent)
    std::string_view origin;                    // Origin header ("" when absent)
    std::string_view authorization;             // Authorization header
    std::string_view cookie;                    // Cookie header
    std::optional<std::string_view> token_arg;  // ?token=
    bool websocket = false;                     // an upgrade to the vvr.v1 protocol
};

struct Access {
    unsigned status = 200;  // 200: allowed; else the HTTP status to answer with
    std::string reason;     // why not, for the body and the log
    Role role = Role::none;
    std::string token_name;                       // the token that matched ("" without tokens)
    std::optional<std::string> set_cookie_token;  // presented in the query: set it as a cookie
    bool allowed() const { return status == 200; }
};

// Checks, in order: the method (405), the Host (400 when absent, 421 for a
// name the daemon does not answer to), the path (400), a WebSocket's Origin
// (403), the token (401).
Access check_request(const RequestHead& head, const AccessPolicy& policy);

// Host header → host name or address, lower case, without port or IPv6
// brackets; nullopt if malformed.
// ASCII lower case (header names, hosts, origins compare case-insensitively).
std::string ascii_lower(std::string_view s);

std::optional<std::string> host_name(std::string_view host_header);
// An IPv4 or IPv6 address literal (cannot be rebound by DNS).
bool is_ip_literal(std::string_view host);
// The value of cookie `name` in a Cookie header.
std::optional<std::string_view> cookie_value(std::string_view header, std::string_view name);

// Constant-time comparison of a presented token with the configured one.
bool token_matches(std::string_view presented, std::string_view token);

// A request path that could leave the web root or is malformed: "..", "\",
// "//", NUL or control characters.
bool unsafe_path(std::string_view path);

// A per-connection token bucket for control messages: `rate` per second,
// up to `burst` at once.
class TokenBucket {
  public:
    TokenBucket(double rate, double burst) : rate_(rate), burst_(burst), tokens_(burst) {}
    // Takes one token at time `now_s` (seconds, monotonic); false when empty.
    bool take(double now_s);

  private:
    double rate_;
    double burst_;
    double tokens_;
    std::optional<double> last_s_;
};

}  // namespace vvr::server
