// Fuzzes the daemon's request checks (server/include/vvr/server/request_rules.hpp) on request
// heads as a client may send them. The input is text, one field a line:
//
//   flags    letters: P (not GET), W (a WebSocket upgrade), Q (a ?token= argument is present),
//            and a digit that picks the policy (below)
//   path, Host, Origin, Authorization, Cookie, the ?token= value
//
// Beyond not crashing, the outcome must be justified by the request: an allowed request has a
// well-formed Host, a safe path, an allowed Origin for a WebSocket, and, where tokens are
// configured, presents one of them exactly; a refused one says why. The helpers are checked
// against plain definitions (token_matches is string equality, host names are lower case).

#include <algorithm>
#include <array>
#include <cctype>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

#include "vvr/config/daemon.hpp"
#include "vvr/config/result.hpp"
#include "vvr/server/request_rules.hpp"

namespace {

using vvr::server::AccessPolicy;
using vvr::server::Role;

std::string lower(std::string_view s) {
    std::string out(s);
    std::transform(out.begin(), out.end(), out.begin(),
                   [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    return out;
}

// The policies a daemon runs with: the loopback default; a LAN daemon with named tokens,
// allowed hosts and origins; the same behind TLS with the single /server/token.
std::array<AccessPolicy, 4> make_policies() {
    vvr::config::ServerSettings loopback;

    vvr::config::ServerSettings lan;
    lan.listen = "0.0.0.0";
    lan.tokens = {{"wall", "view-secret-0123", "", vvr::config::TokenRole::viewer},
                  {"desk", "op-secret-4567", "", vvr::config::TokenRole::operator_},
                  {"short", "x", "", vvr::config::TokenRole::viewer}};
    lan.allowed_hosts = {"NVR.example.org", ".cams.example.net"};
    lan.allowed_origins = {"https://viewer.example.org", "http://10.0.0.5:8080"};

    vvr::config::ServerSettings tls = lan;
    tls.listen = "192.168.1.20";
    tls.tokens.clear();
    tls.token = "Single-Token";

    vvr::config::ServerSettings host_name = lan;
    host_name.listen = "nvr.local";

    return {AccessPolicy::from(loopback, false), AccessPolicy::from(lan, false),
            AccessPolicy::from(tls, true), AccessPolicy::from(host_name, false)};
}

// The next line of `rest` (without its newline); `rest` moves past it.
std::string_view next_line(std::string_view& rest) {
    const auto nl = rest.find('\n');
    const std::string_view line = rest.substr(0, nl);
    rest = nl == std::string_view::npos ? std::string_view{} : rest.substr(nl + 1);
    return line;
}

bool presented(std::string_view token, const vvr::server::RequestHead& head) {
    if (lower(head.authorization.substr(0, 7)) == "bearer " &&
        head.authorization.substr(7) == token) {
        return true;
    }
    if (head.token_arg && *head.token_arg == token) return true;
    const auto cookie = vvr::server::cookie_value(head.cookie, "vvr_token");
    return cookie && *cookie == token;
}

void check_helpers(const vvr::server::RequestHead& head) {
    using namespace vvr::server;
    if (const auto host = host_name(head.host)) {
        VVR_CHECK(!host->empty() && *host == lower(*host), "a host name is lower case");
        VVR_CHECK(host->find(':') == std::string::npos || is_ip_literal(*host),
                  "only an IPv6 address keeps a colon");
    }
    for (const std::string_view token : {head.cookie, head.authorization, head.origin}) {
        VVR_CHECK(token_matches(head.path, token) == (!token.empty() && head.path == token),
                  "token_matches is equality");
    }
    if (const auto value = cookie_value(head.cookie, "vvr_token")) {
        VVR_CHECK(value->data() >= head.cookie.data() &&
                      value->data() + value->size() <= head.cookie.data() + head.cookie.size(),
                  "a cookie value lies inside the header");
    }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    using namespace vvr::server;
    static const std::array<AccessPolicy, 4> policies = make_policies();

    std::string_view rest(reinterpret_cast<const char*>(data), size);
    const std::string_view flags = next_line(rest);
    RequestHead head;
    head.get = flags.find('P') == std::string_view::npos;
    head.websocket = flags.find('W') != std::string_view::npos;
    std::size_t which = 0;
    if (const auto digit = flags.find_first_of("0123456789"); digit != std::string_view::npos) {
        which = static_cast<std::size_t>(flags[digit] - '0') % policies.size();
    }
    const AccessPolicy& policy = policies[which];
    head.path = next_line(rest);
    head.host = next_line(rest);
    head.origin = next_line(rest);
    head.authorization = next_line(rest);
    head.cookie = next_line(rest);
    const std::string_view token_arg = next_line(rest);
    if (flags.find('Q') != std::string_view::npos) head.token_arg = token_arg;

    check_helpers(head);
    const Access a = check_request(head, policy);

    if (!a.allowed()) {
        VVR_CHECK(a.status == 400 || a.status == 401 || a.status == 403 || a.status == 405 ||
                      a.status == 421,
                  "a refusal is one of the documented statuses");
        VVR_CHECK(!a.reason.empty(), "a refusal says why");
        VVR_CHECK(!a.set_cookie_token, "no cookie for a refused request");
        return 0;
    }
    VVR_CHECK(head.get, "only GET is served");
    VVR_CHECK(host_name(head.host).has_value(), "an allowed request has a well-formed Host");
    VVR_CHECK(!unsafe_path(head.path), "an allowed request has a safe path");
    VVR_CHECK(head.path.find("..") == std::string_view::npos);
    if (head.websocket && !head.origin.empty()) {
        const std::string origin = lower(head.origin);
        const std::string own = (policy.tls ? "https://" : "http://") + lower(head.host);
        VVR_CHECK(
            origin == own || std::find(policy.allowed_origins.begin(), policy.allowed_origins.end(),
                                       origin) != policy.allowed_origins.end(),
            "a WebSocket's Origin is its own or an allowed one");
    }
    if (policy.tokens.empty()) {
        VVR_CHECK(a.role == Role::operator_, "without tokens every client is an operator");
        return 0;
    }
    VVR_CHECK(a.role != Role::none, "an allowed client has a role");
    const auto it = std::find_if(policy.tokens.begin(), policy.tokens.end(), [&](const auto& t) {
        return t.name == a.token_name && t.role == a.role && presented(t.token, head);
    });
    VVR_CHECK(it != policy.tokens.end(), "the role is that of a token the request presents");
    if (a.set_cookie_token) {
        VVR_CHECK(head.token_arg && *head.token_arg == *a.set_cookie_token,
                  "only a token given in the query is set as a cookie");
    }
    return 0;
}
