#include <gtest/gtest.h>

#include <cstdio>
#include <string>

#include "config_test_support.hpp"
#include "vvr/config/daemon.hpp"

namespace vvr::config {
namespace {

Result<DaemonConfig> parse(const std::string& text) {
    return parse_daemon_config(text, "vvrd.json");
}

std::string errors_of(const std::string& text) { return testing::errors_of(parse, text); }

TEST(DaemonConfig, DefaultsAreTheDocumentedFileAndOneSyntheticSource) {
    auto empty = parse("{}");
    ASSERT_TRUE(empty.ok()) << empty.error().message;
    EXPECT_EQ(*empty, DaemonConfig{});
    auto file = load_daemon_config_file(VVR_SOURCE_DIR "/config/vvrd.json");
    ASSERT_TRUE(file.ok()) << file.error().message;
    EXPECT_EQ(*file, DaemonConfig{});
    ASSERT_EQ(empty->sources.size(), 1u);
    EXPECT_EQ(empty->sources[0].id, "left-box");
    EXPECT_EQ(empty->sources[0].input, "synthetic:left-box");
    EXPECT_TRUE(empty->sources[0].input_settings.loop);
    EXPECT_EQ(empty->sources[0].input_settings.pace, Pacing::realtime);
}

TEST(DaemonConfig, SourcesTakeInputDefaultsAndTheirOwnOverrides) {
    auto result = parse(R"({
        "server": {"listen": "0.0.0.0", "port": 0, "token": "s3cret"},
        "stream": {"jpeg_quality": 70, "live_edge_hz": 0},
        "input": {"loop": false, "pace": "fast", "fallback_fps": 30},
        "render": {"width": 640, "height": 480},
        "sources": [
            {"id": "door", "input": "v4l2:/dev/video0", "pace": "realtime"},
            {"id": "review_1", "input": "/srv/recordings/monday.mkv", "loop": true}
        ]})");
    ASSERT_TRUE(result.ok()) << result.error().message;
    EXPECT_EQ(result->server.listen, "0.0.0.0");
    EXPECT_EQ(result->server.port, 0);
    EXPECT_EQ(result->server.token, "s3cret");
    EXPECT_EQ(result->stream.jpeg_quality, 70);
    EXPECT_EQ(result->stream.live_edge_hz, 0.0);
    EXPECT_EQ(result->render.width, 640);
    ASSERT_EQ(result->sources.size(), 2u);
    EXPECT_EQ(result->sources[0].id, "door");
    EXPECT_EQ(result->sources[0].input_settings.pace, Pacing::realtime);
    EXPECT_EQ(result->sources[0].input_settings.fallback_fps, 30.0);
    EXPECT_FALSE(result->sources[0].input_settings.loop);
    EXPECT_EQ(result->sources[1].input, "/srv/recordings/monday.mkv");
    EXPECT_EQ(result->sources[1].input_settings.pace, Pacing::fast);
    EXPECT_TRUE(result->sources[1].input_settings.loop);
}

TEST(DaemonConfig, ErrorsNameTheKeyAndAllComeAtOnce) {
    const std::string e = errors_of(R"({
        "server": {"port": 70000, "listen": "", "max_clients": 0, "tls": true},
        "stream": {"jpeg_quality": 0, "render_budget": 0, "tile_width": 8, "tile_hz": 0},
        "render": {"span": "sometimes"},
        "sources": [
            {"id": "cam 1", "input": "v4l2:/dev/video0"},
            {"id": "door", "input": ""},
            {"id": "door", "input": "synthetic:fall", "pace": "slow", "colour": "red"}
        ]})");
    for (const char* expected : {
             "vvrd.json: invalid config",
             "/server/port: must be in [0, 65535], got 70000",
             "/server/listen: must not be empty",
             "/server/max_clients: must be in [1, 4096], got 0",
             "/server/tls: unknown key",
             "/stream/jpeg_quality: must be in [1, 100], got 0",
             "/stream/render_budget: must be in (0, 1], got 0",
             "/stream/tile_width: must be in [32, 1920], got 8",
             "/stream/tile_hz: must be in (0, 30], got 0",
             "/render/span:",
             "/sources/0/id: must be 1 to 32 letters, digits, '_' or '-', got \"cam 1\"",
             "/sources/1/input: must name a file",
             "/sources/2/id: \"door\" names an earlier source too",
             "/sources/2/pace:",
             "/sources/2/colour: unknown key",
         }) {
        EXPECT_NE(e.find(expected), std::string::npos) << "missing: " << expected << "\n" << e;
    }
    EXPECT_NE(errors_of(R"({"sources": []})").find("/sources"), std::string::npos);
    EXPECT_NE(errors_of(R"({"sources": [{"input": "synthetic:fall"}]})").find("/sources/0/id"),
              std::string::npos);
    const auto missing = load_daemon_config_file("/nonexistent/vvrd.json");
    ASSERT_FALSE(missing.ok());
    EXPECT_EQ(missing.error().kind, ErrorKind::input);
    EXPECT_NE(missing.error().message.find("/nonexistent/vvrd.json"), std::string::npos);
}

TEST(DaemonConfig, TlsNeedsCertificateAndKeyTogether) {
    const std::string e = errors_of(R"({"server": {"tls_cert": "/etc/vvr/cert.pem"}})");
    EXPECT_NE(e.find("/server/tls_key: TLS needs both tls_cert and tls_key"), std::string::npos)
        << e;
    auto both = parse_daemon_config(R"({"server": {"tls_cert": "c.pem", "tls_key": "k.pem"}})",
                                    "vvrd.json");
    ASSERT_TRUE(both) << both.error().message;
    EXPECT_EQ(both->server.tls_key, "k.pem");
}

TEST(DaemonConfig, OnlyLoopbackMayGoWithoutAToken) {
    DaemonConfig c;
    EXPECT_TRUE(check_daemon_config(c));
    for (const char* loopback : {"127.0.0.1", "127.0.1.1", "::1", "localhost"}) {
        c.server.listen = loopback;
        EXPECT_TRUE(check_daemon_config(c)) << loopback;
    }
    c.server.listen = "0.0.0.0";
    const auto open = check_daemon_config(c);
    ASSERT_FALSE(open);
    EXPECT_EQ(open.error().message.rfind("/server/listen:", 0), 0u) << open.error().message;
    c.server.token = "t";
    EXPECT_TRUE(check_daemon_config(c));
    c.server.token.clear();
    c.server.tokens = {{"wall", "w", "", TokenRole::viewer}};
    EXPECT_TRUE(check_daemon_config(c));
}

TEST(DaemonConfig, TokensHostsAndOriginsAreRead) {
    auto c = parse(R"({"server": {
        "tokens": [{"name": "wall", "token": "viewer-secret", "role": "viewer"},
                   {"name": "desk", "token_file": "/etc/vvr/desk.token", "role": "operator"}],
        "allowed_hosts": ["nvr.example.org", ".cams.example.org"],
        "allowed_origins": ["https://nvr.example.org:8443"],
        "control_rate_hz": 5, "control_burst": 10, "keepalive_s": 10,
        "snapshot_timeout_s": 2.5, "memory_budget_mb": 512}})");
    ASSERT_TRUE(c.ok()) << c.error().message;
    ASSERT_EQ(c->server.tokens.size(), 2u);
    EXPECT_EQ(c->server.tokens[0].name, "wall");
    EXPECT_EQ(c->server.tokens[0].token, "viewer-secret");
    EXPECT_EQ(c->server.tokens[0].role, TokenRole::viewer);
    EXPECT_EQ(c->server.tokens[1].token_file, "/etc/vvr/desk.token");
    EXPECT_EQ(c->server.tokens[1].role, TokenRole::operator_);
    EXPECT_EQ(c->server.allowed_hosts.size(), 2u);
    EXPECT_EQ(c->server.allowed_origins[0], "https://nvr.example.org:8443");
    EXPECT_EQ(c->server.control_rate_hz, 5.0);
    EXPECT_EQ(c->server.control_burst, 10);
    EXPECT_EQ(c->server.keepalive_s, 10.0);
    EXPECT_EQ(c->server.snapshot_timeout_s, 2.5);
    EXPECT_EQ(c->server.memory_budget_mb, 512);
}

TEST(DaemonConfig, BadTokensHostsAndOriginsNameTheirKeys) {
    const std::string e = errors_of(R"({"server": {
        "tokens": [{"name": "a b", "token": "x", "role": "admin"},
                   {"name": "both", "token": "x", "token_file": "f"},
                   {"name": "none"}],
        "allowed_hosts": ["nvr.example.org/x", "ok.org"],
        "allowed_origins": ["nvr.example.org", "https://ok.org"]}})");
    for (const char* expected : {"/server/tokens/0/name:", "/server/tokens/0/role:",
                                 "/server/tokens/1/token: give exactly one of token and token_file",
                                 "/server/tokens/2/token: give exactly one",
                                 "/server/allowed_hosts/0: must be a host name",
                                 "/server/allowed_origins/0: must be an origin"}) {
        EXPECT_NE(e.find(expected), std::string::npos) << expected << " in\n" << e;
    }
    EXPECT_EQ(e.find("allowed_hosts/1"), std::string::npos) << e;
    EXPECT_EQ(e.find("allowed_origins/1"), std::string::npos) << e;
}

TEST(DaemonConfig, TokenFilesAreReadAndTokensMustDiffer) {
    const std::string file = ::testing::TempDir() + "/vvr_desk.token";
    {
        std::FILE* f = std::fopen(file.c_str(), "w");
        ASSERT_TRUE(f);
        std::fputs("desk-secret\n", f);
        std::fclose(f);
    }
    DaemonConfig c;
    c.server.token = "op-secret";
    c.server.tokens = {{"desk", "", file, TokenRole::operator_},
                       {"wall", "op-secret", "", TokenRole::viewer},
                       {"gone", "", "/nonexistent/vvr.token", TokenRole::viewer}};
    const Status s = load_token_files(c);
    ASSERT_FALSE(s);
    EXPECT_EQ(c.server.tokens[0].token, "desk-secret");  // without the newline
    const std::string& e = s.error().message;
    EXPECT_NE(e.find("/server/tokens/1/token: is the same as /server/token"), std::string::npos)
        << e;
    EXPECT_NE(e.find("/server/tokens/2/token_file:"), std::string::npos) << e;
    EXPECT_NE(e.find("/nonexistent/vvr.token"), std::string::npos) << e;
    c.server.tokens.resize(1);
    EXPECT_TRUE(load_token_files(c));
    std::remove(file.c_str());
}

TEST(DaemonConfig, EventStoreAndMqttAreRead) {
    auto c = parse(R"({"events": {
        "min_track_s": 1.0,
        "store": {"dir": "/var/lib/vvr", "retain_days": 7, "retain_mb": 64, "queue": 16},
        "mqtt": {"host": "broker.lan", "port": 8883, "topic_prefix": "site/vvr",
                 "client_id": "vvr-gate", "username": "vvr", "password_file": "/etc/vvr/mqtt",
                 "tls": true, "ca_file": "/etc/ssl/ca.pem", "queue": 50}}})");
    ASSERT_TRUE(c.ok()) << c.error().message;
    EXPECT_EQ(c->events.rules.min_track_s, 1.0);
    EXPECT_EQ(c->events.store.dir, "/var/lib/vvr");
    EXPECT_EQ(c->events.store.retain_days, 7.0);
    EXPECT_EQ(c->events.store.retain_mb, 64.0);
    EXPECT_EQ(c->events.store.queue, 16);
    const auto& m = c->events.mqtt;
    EXPECT_EQ(m.host, "broker.lan");
    EXPECT_EQ(m.port, 8883);
    EXPECT_EQ(m.topic_prefix, "site/vvr");
    EXPECT_EQ(m.client_id, "vvr-gate");
    EXPECT_EQ(m.username, "vvr");
    EXPECT_EQ(m.password_file, "/etc/vvr/mqtt");
    EXPECT_TRUE(m.tls);
    EXPECT_EQ(m.ca_file, "/etc/ssl/ca.pem");
    EXPECT_EQ(m.queue, 50);
}

TEST(DaemonConfig, BadEventStoreAndMqttKeysNameTheirKeys) {
    const std::string e = errors_of(R"({"events": {
        "store": {"retain_days": 0, "retain_mb": 0.5, "queue": 0, "path": "/x"},
        "mqtt": {"host": "broker lan", "port": 0, "topic_prefix": "vvr/#", "client_id": 5,
                 "password_file": "/etc/vvr/mqtt", "tls": "yes", "ca_file": "ca.pem",
                 "queue": 0, "qos": 2}}})");
    for (const char* expected : {
             "/events/store/retain_days: must be in (0, 36500], got 0",
             "/events/store/retain_mb: must be in [1, 100000], got 0.5",
             "/events/store/queue: must be in [1, 65536], got 0",
             "/events/store/path: unknown key",
             "/events/mqtt/host: must be a host name",
             "/events/mqtt/port: must be in [1, 65535], got 0",
             "/events/mqtt/topic_prefix: must be 1 to 200 characters",
             "/events/mqtt/client_id:",
             "/events/mqtt/password_file: a password needs /events/mqtt/username",
             "/events/mqtt/tls:",
             "/events/mqtt/ca_file: is for TLS",
             "/events/mqtt/queue: must be in [1, 100000], got 0",
             "/events/mqtt/qos: unknown key",
         }) {
        EXPECT_NE(e.find(expected), std::string::npos) << "missing: " << expected << "\n" << e;
    }
    for (const char* prefix : {"", "/vvr", "vvr/", "a//b", "a b", "a+b"}) {
        const std::string p =
            errors_of(std::string(R"({"events": {"mqtt": {"topic_prefix": ")") + prefix + "\"}}}");
        EXPECT_NE(p.find("/events/mqtt/topic_prefix:"), std::string::npos) << prefix;
    }
}

TEST(DaemonConfig, MqttPasswordIsReadFromItsFile) {
    MqttSettings m;
    auto none = load_mqtt_password(m);
    ASSERT_TRUE(none.ok());
    EXPECT_EQ(*none, "");
    const std::string file = ::testing::TempDir() + "/vvr_mqtt.password";
    {
        std::FILE* f = std::fopen(file.c_str(), "w");
        ASSERT_TRUE(f);
        std::fputs("p4ss word\n", f);
        std::fclose(f);
    }
    m.password_file = file;
    auto read = load_mqtt_password(m);
    ASSERT_TRUE(read.ok()) << read.error().message;
    EXPECT_EQ(*read, "p4ss word");  // spaces kept, the newline dropped
    {
        std::FILE* f = std::fopen(file.c_str(), "w");
        ASSERT_TRUE(f);
        std::fclose(f);
    }
    auto empty = load_mqtt_password(m);
    ASSERT_FALSE(empty.ok());
    EXPECT_NE(empty.error().message.find("/events/mqtt/password_file: " + file + " holds no"),
              std::string::npos)
        << empty.error().message;
    m.password_file = "/nonexistent/vvr.mqtt";
    auto missing = load_mqtt_password(m);
    ASSERT_FALSE(missing.ok());
    EXPECT_EQ(missing.error().message.rfind("/events/mqtt/password_file:", 0), 0u);
    EXPECT_NE(missing.error().message.find("/nonexistent/vvr.mqtt"), std::string::npos);
    std::remove(file.c_str());
}

}  // namespace
}  // namespace vvr::config
