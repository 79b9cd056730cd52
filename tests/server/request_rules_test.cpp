// Who may do what on the daemon's port (request_rules.hpp): Host, Origin,
// tokens and roles, and the control-message rate.

#include "vvr/server/request_rules.hpp"

#include <gtest/gtest.h>

namespace vvr::server {
namespace {

AccessPolicy policy_with(const std::string& listen = "127.0.0.1") {
    config::ServerSettings s;
    s.listen = listen;
    return AccessPolicy::from(s, false);
}

RequestHead head(std::string_view host, std::string_view path = "/") {
    RequestHead h;
    h.host = host;
    h.path = path;
    return h;
}

TEST(RequestRules, HostNamesParseWithPortsAndBrackets) {
    EXPECT_EQ(host_name("Example.ORG:8080"), "example.org");
    EXPECT_EQ(host_name("localhost"), "localhost");
    EXPECT_EQ(host_name("[::1]:8080"), "::1");
    EXPECT_EQ(host_name("[fe80::1]"), "fe80::1");
    EXPECT_EQ(host_name("10.0.0.7:80"), "10.0.0.7");
    EXPECT_FALSE(host_name(""));
    EXPECT_FALSE(host_name(":80"));
    EXPECT_FALSE(host_name("a.org:"));
    EXPECT_FALSE(host_name("a.org:80:80"));
    EXPECT_FALSE(host_name("a.org:8o"));
    EXPECT_FALSE(host_name("[::1"));
    EXPECT_FALSE(host_name("[example.org]"));
    EXPECT_FALSE(host_name("a b.org"));
    EXPECT_FALSE(host_name("evil.org/path"));
    EXPECT_FALSE(host_name(std::string(300, 'a')));
}

TEST(RequestRules, AddressesAreLiterals) {
    EXPECT_TRUE(is_ip_literal("127.0.0.1"));
    EXPECT_TRUE(is_ip_literal("192.168.1.20"));
    EXPECT_TRUE(is_ip_literal("::1"));
    EXPECT_TRUE(is_ip_literal("fe80::1"));
    EXPECT_FALSE(is_ip_literal("localhost"));
    EXPECT_FALSE(is_ip_literal("1.2.3"));
    EXPECT_FALSE(is_ip_literal("1.2.3.4.example.org"));
    EXPECT_FALSE(is_ip_literal(""));
}

// A page on a name that an attacker's DNS points at this machine must not be
// answered (DNS rebinding); addresses, localhost and listed names are.
TEST(RequestRules, UnknownHostNamesAreMisdirected) {
    AccessPolicy p = policy_with("0.0.0.0");
    p.allowed_hosts = {"nvr.example.org", ".cams.example.org"};
    EXPECT_TRUE(check_request(head("127.0.0.1:8080"), p).allowed());
    EXPECT_TRUE(check_request(head("192.168.1.20:8080"), p).allowed());
    EXPECT_TRUE(check_request(head("[::1]:8080"), p).allowed());
    EXPECT_TRUE(check_request(head("localhost:8080"), p).allowed());
    EXPECT_TRUE(check_request(head("NVR.example.org"), p).allowed());
    EXPECT_TRUE(check_request(head("hall.cams.example.org:443"), p).allowed());
    const Access evil = check_request(head("evil.example:8080"), p);
    EXPECT_EQ(evil.status, 421u);
    EXPECT_NE(evil.reason.find("evil.example"), std::string::npos) << evil.reason;
    EXPECT_NE(evil.reason.find("/server/allowed_hosts"), std::string::npos) << evil.reason;
    EXPECT_EQ(check_request(head("cams.example.org"), p).status, 421u);  // not a subdomain
    EXPECT_EQ(check_request(head("xcams.example.org"), p).status, 421u);
    EXPECT_EQ(check_request(head(""), p).status, 400u);
    EXPECT_EQ(check_request(head("a b"), p).status, 400u);
    // The listen address, when it is a name.
    EXPECT_TRUE(check_request(head("vvr.lan:8080"), policy_with("vvr.lan")).allowed());
}

TEST(RequestRules, MethodAndPathAreChecked) {
    RequestHead h = head("localhost");
    h.get = false;
    EXPECT_EQ(check_request(h, policy_with()).status, 405u);
    EXPECT_EQ(check_request(head("localhost", "/../etc/passwd"), policy_with()).status, 400u);
    EXPECT_EQ(check_request(head("localhost", "//x"), policy_with()).status, 400u);
    EXPECT_TRUE(check_request(head("localhost", "/app.js"), policy_with()).allowed());
}

// A WebSocket opened by another site's page carries that page's origin.
TEST(RequestRules, WebSocketsFromOtherOriginsAreForbidden) {
    AccessPolicy p = policy_with();
    p.allowed_origins = {"https://nvr.example.org:8443"};
    RequestHead ws = head("127.0.0.1:8080", "/ws");
    ws.websocket = true;
    ws.origin = "http://127.0.0.1:8080";  // the daemon's own page
    EXPECT_TRUE(check_request(ws, p).allowed());
    ws.origin = "HTTP://127.0.0.1:8080";
    EXPECT_TRUE(check_request(ws, p).allowed());
    ws.origin = "https://nvr.example.org:8443";
    EXPECT_TRUE(check_request(ws, p).allowed());
    ws.origin = "";  // not a browser (an NVR, a script)
    EXPECT_TRUE(check_request(ws, p).allowed());
    for (const char* other : {"http://evil.example", "http://127.0.0.1:8081", "null",
                              "https://127.0.0.1:8080", "https://nvr.example.org"}) {
        ws.origin = other;
        const Access a = check_request(ws, p);
        EXPECT_EQ(a.status, 403u) << other;
        EXPECT_NE(a.reason.find("/server/allowed_origins"), std::string::npos) << a.reason;
    }
    // Plain requests are not WebSocket upgrades: Origin is the browser's business there.
    RequestHead get = head("127.0.0.1:8080", "/api/status");
    get.origin = "http://evil.example";
    EXPECT_TRUE(check_request(get, p).allowed());
    // Under TLS the daemon's own origin is https.
    AccessPolicy tls = policy_with();
    tls.tls = true;
    ws.origin = "https://127.0.0.1:8080";
    EXPECT_TRUE(check_request(ws, tls).allowed());
    ws.origin = "http://127.0.0.1:8080";
    EXPECT_EQ(check_request(ws, tls).status, 403u);
}

TEST(RequestRules, TokensGiveRolesAndTheSingleTokenIsAnOperators) {
    config::ServerSettings s;
    s.token = "operator-secret-1";
    s.tokens = {{"wall", "viewer-secret-2", "", config::TokenRole::viewer},
                {"desk", "operator-secret-3", "", config::TokenRole::operator_}};
    const AccessPolicy p = AccessPolicy::from(s, false);
    RequestHead h = head("localhost", "/api/status");
    EXPECT_EQ(check_request(h, p).status, 401u);

    h.authorization = "Bearer viewer-secret-2";
    Access a = check_request(h, p);
    ASSERT_TRUE(a.allowed());
    EXPECT_EQ(a.role, Role::viewer);
    EXPECT_EQ(a.token_name, "wall");
    EXPECT_FALSE(a.set_cookie_token);

    h.authorization = "bearer operator-secret-1";
    a = check_request(h, p);
    EXPECT_EQ(a.role, Role::operator_);
    EXPECT_EQ(a.token_name, "token");

    h.authorization = "Bearer operator-secret-";  // a prefix is not the token
    EXPECT_EQ(check_request(h, p).status, 401u);
    h.authorization = "Basic b3BlcmF0b3ItMw==";
    EXPECT_EQ(check_request(h, p).status, 401u);

    h.authorization = "";
    h.token_arg = "operator-secret-3";
    a = check_request(h, p);
    EXPECT_EQ(a.role, Role::operator_);
    EXPECT_EQ(a.token_name, "desk");
    EXPECT_EQ(a.set_cookie_token, "operator-secret-3");  // the one presented

    h.token_arg.reset();
    h.cookie = "theme=dark; vvr_token=viewer-secret-2";
    a = check_request(h, p);
    EXPECT_EQ(a.role, Role::viewer);
    h.cookie = "vvr_token=nope";
    EXPECT_EQ(check_request(h, p).status, 401u);
}

TEST(RequestRules, WithoutTokensEveryClientIsAnOperator) {
    const Access a = check_request(head("localhost", "/ws"), policy_with());
    ASSERT_TRUE(a.allowed());
    EXPECT_EQ(a.role, Role::operator_);
}

TEST(RequestRules, HostIsCheckedBeforeTheToken) {
    config::ServerSettings s;
    s.token = "t0ken-t0ken";
    RequestHead h = head("evil.example", "/");
    h.authorization = "Bearer t0ken-t0ken";
    EXPECT_EQ(check_request(h, AccessPolicy::from(s, false)).status, 421u);
}

TEST(RequestRules, CookieValuesAreFoundByName) {
    EXPECT_EQ(cookie_value("a=1; vvr_token=x; b=2", "vvr_token"), "x");
    EXPECT_EQ(cookie_value("vvr_token=", "vvr_token"), "");  // empty: matches no token
    EXPECT_EQ(cookie_value("xvvr_token=1", "vvr_token"), std::nullopt);
    EXPECT_EQ(cookie_value("", "vvr_token"), std::nullopt);
}

TEST(TokenBucket, AllowsABurstThenTheRate) {
    TokenBucket b(8.0, 5.0);
    int taken = 0;
    for (int i = 0; i < 20; ++i) taken += b.take(100.0);  // 20 at one instant
    EXPECT_EQ(taken, 5);
    EXPECT_FALSE(b.take(100.0625));  // half a token came back
    EXPECT_TRUE(b.take(100.125));    // one
    EXPECT_FALSE(b.take(100.125));
    taken = 0;
    for (int i = 0; i < 20; ++i) taken += b.take(200.0);  // long idle: only the burst
    EXPECT_EQ(taken, 5);
    // A clock that goes back gives nothing.
    EXPECT_FALSE(b.take(150.0));
}

}  // namespace
}  // namespace vvr::server
