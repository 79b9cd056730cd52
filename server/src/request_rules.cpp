#include "vvr/server/request_rules.hpp"

#include <algorithm>
#include <cctype>

#include <arpa/inet.h>

namespace vvr::server {
namespace {

bool all_digits(std::string_view s) {
    return !s.empty() && s.size() <= 5 &&
           std::all_of(s.begin(), s.end(), [](unsigned char c) { return std::isdigit(c); });
}

bool host_allowed(const std::string& host, const AccessPolicy& policy) {
    // An address cannot be rebound to this machine by a DNS answer; a name can.
    if (is_ip_literal(host) || host == "localhost" || host == policy.listen) return true;
    return std::any_of(
        policy.allowed_hosts.begin(), policy.allowed_hosts.end(), [&](const std::string& allowed) {
            if (allowed == host) return true;
            return allowed.size() > 1 && allowed.front() == '.' && host.ends_with(allowed);
        });
}

bool origin_allowed(std::string_view origin, std::string_view host, const AccessPolicy& policy) {
    if (origin.empty()) return true;  // not a browser: browsers always send one on an upgrade
    const std::string o = ascii_lower(origin);
    const std::string own = std::string(policy.tls ? "https://" : "http://") + ascii_lower(host);
    if (o == own) return true;
    return std::find(policy.allowed_origins.begin(), policy.allowed_origins.end(), o) !=
           policy.allowed_origins.end();
}

// The role of the first configured token that one of the presented ones
// matches; every configured token is compared, so time does not say which.
const AccessPolicy::Token* match_token(std::string_view presented, const AccessPolicy& policy) {
    const AccessPolicy::Token* found = nullptr;
    for (const auto& t : policy.tokens) {
        if (token_matches(presented, t.token) && !found) found = &t;
    }
    return found;
}

}  // namespace

std::string_view role_name(Role role) {
    switch (role) {
        case Role::viewer:
            return "viewer";
        case Role::operator_:
            return "operator";
        case Role::none:
            break;
    }
    return "none";
}

AccessPolicy AccessPolicy::from(const config::ServerSettings& s, bool tls) {
    AccessPolicy p;
    if (!s.token.empty()) p.tokens.push_back({"token", s.token, Role::operator_});
    for (const auto& t : s.tokens) {
        p.tokens.push_back(
            {t.name, t.token,
             t.role == config::TokenRole::operator_ ? Role::operator_ : Role::viewer});
    }
    p.listen = ascii_lower(s.listen);
    for (const auto& h : s.allowed_hosts) p.allowed_hosts.push_back(ascii_lower(h));
    for (const auto& o : s.allowed_origins) p.allowed_origins.push_back(ascii_lower(o));
    p.tls = tls;
    return p;
}

std::string ascii_lower(std::string_view s) {
    std::string out(s);
    std::transform(out.begin(), out.end(), out.begin(),
                   [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    return out;
}

std::optional<std::string> host_name(std::string_view h) {
    if (h.empty() || h.size() > 255) return std::nullopt;
    std::string_view name;
    std::string_view rest;
    if (h.front() == '[') {
        const auto close = h.find(']');
        if (close == std::string_view::npos) return std::nullopt;
        name = h.substr(1, close - 1);
        rest = h.substr(close + 1);
        if (!is_ip_literal(name) || name.find(':') == std::string_view::npos) return std::nullopt;
    } else {
        const auto colon = h.find(':');
        name = h.substr(0, colon);
        rest = colon == std::string_view::npos ? std::string_view{} : h.substr(colon);
        if (name.empty()) return std::nullopt;
        const bool ok = std::all_of(name.begin(), name.end(), [](unsigned char c) {
            return std::isalnum(c) || c == '-' || c == '.' || c == '_';
        });
        if (!ok) return std::nullopt;
    }
    if (!rest.empty() && (rest.front() != ':' || !all_digits(rest.substr(1)))) return std::nullopt;
    return ascii_lower(name);
}

bool is_ip_literal(std::string_view host) {
    if (host.empty() || host.size() >= INET6_ADDRSTRLEN) return false;
    const std::string s(host);
    unsigned char buf[sizeof(in6_addr)];
    return inet_pton(AF_INET, s.c_str(), buf) == 1 || inet_pton(AF_INET6, s.c_str(), buf) == 1;
}

std::optional<std::string_view> cookie_value(std::string_view header, std::string_view name) {
    std::string_view rest = header;
    while (!rest.empty()) {
        const auto semi = rest.find(';');
        std::string_view item = rest.substr(0, semi);
        rest = semi == std::string_view::npos ? std::string_view{} : rest.substr(semi + 1);
        while (!item.empty() && item.front() == ' ') item.remove_prefix(1);
        if (item.size() > name.size() && item.starts_with(name) && item[name.size()] == '=') {
            return item.substr(name.size() + 1);
        }
    }
    return std::nullopt;
}

bool token_matches(std::string_view presented, std::string_view token) {
    if (token.empty()) return false;
    // Time depends on the presented length only, never on where a mismatch is.
    unsigned diff = presented.size() == token.size() ? 0u : 1u;
    for (std::size_t i = 0; i < presented.size(); ++i) {
        diff |= static_cast<unsigned char>(presented[i]) ^
                static_cast<unsigned char>(token[i % token.size()]);
    }
    return diff == 0;
}

bool unsafe_path(std::string_view path) {
    if (path.empty() || path.front() != '/') return true;
    if (path.find("..") != std::string_view::npos) return true;
    if (path.find("//") != std::string_view::npos) return true;
    return std::any_of(path.begin(), path.end(), [](char c) {
        return c == '\\' || static_cast<unsigned char>(c) < 0x20 || c == 0x7f;
    });
}

Access check_request(const RequestHead& head, const AccessPolicy& policy) {
    Access a;
    const auto refuse = [&](unsigned status, std::string reason) {
        a.status = status;
        a.reason = std::move(reason);
        return a;
    };
    if (!head.get) return refuse(405, "only GET is served");
    if (head.host.empty()) return refuse(400, "a Host header is required");
    const auto host = host_name(head.host);
    if (!host) return refuse(400, "malformed Host header");
    if (!host_allowed(*host, policy)) {
        return refuse(421, "this daemon does not answer to host \"" + *host +
                               "\" (add it to /server/allowed_hosts)");
    }
    if (unsafe_path(head.path)) return refuse(400, "bad path");
    if (head.websocket && !origin_allowed(head.origin, head.host, policy)) {
        return refuse(403, "WebSocket from origin \"" + std::string(head.origin.substr(0, 200)) +
                               "\" refused (add it to /server/allowed_origins)");
    }
    if (policy.tokens.empty()) {
        a.role = Role::operator_;
        return a;
    }
    const AccessPolicy::Token* t = nullptr;
    const std::string auth = ascii_lower(head.authorization.substr(0, 7));
    if (auth == "bearer ") t = match_token(head.authorization.substr(7), policy);
    if (!t && head.token_arg) {
        t = match_token(*head.token_arg, policy);
        if (t) a.set_cookie_token = t->token;
    }
    if (!t) {
        if (auto c = cookie_value(head.cookie, "vvr_token")) t = match_token(*c, policy);
    }
    if (!t) return refuse(401, "a token is required (Authorization: Bearer TOKEN, or ?token=)");
    a.role = t->role;
    a.token_name = t->name;
    return a;
}

bool TokenBucket::take(double now_s) {
    if (last_s_) tokens_ = std::min(burst_, tokens_ + std::max(0.0, now_s - *last_s_) * rate_);
    last_s_ = now_s;
    if (tokens_ < 1.0) return false;
    tokens_ -= 1.0;
    return true;
}

}  // namespace vvr::server
