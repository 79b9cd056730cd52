// The status documents: /api/status JSON and the Prometheus text of /metrics.

#include <gtest/gtest.h>

#include <sstream>

#include "vvr/server/status.hpp"

namespace {

using namespace vvr::server;

DaemonSnapshot sample() {
    DaemonSnapshot d;
    d.version = "1.2.3";
    d.uptime_s = 12.5;
    d.renderer = "llvmpipe";
    SourceSnapshot a;
    a.source.id = "gate";
    a.source.state = SourceState::streaming;
    a.source.frames = 1000;
    a.source.dropped = 7;
    a.source.bricks = 13;
    a.source.fps_in = 25.0;
    a.source.duration_s = 40.0;
    a.source.seekable = true;
    a.render.images = 40;
    a.render.fps = 3.0;
    a.render.render_ms = 25.0;
    a.render.watchers = 2;
    SourceSnapshot b;
    b.source.id = "yard-2";
    b.source.state = SourceState::reconnecting;
    b.source.reason = "no such device";
    d.sources = {a, b};
    d.server.ws_clients = 2;
    d.server.images_sent = 80;
    return d;
}

TEST(Status, JsonHasEverySourceWithItsCounters) {
    const auto j = status_json(sample());
    EXPECT_EQ(j["version"], "1.2.3");
    ASSERT_EQ(j["sources"].size(), 2u);
    const auto& a = j["sources"][0];
    EXPECT_EQ(a["id"], "gate");
    EXPECT_EQ(a["state"], "streaming");
    EXPECT_EQ(a["frames"], 1000);
    EXPECT_EQ(a["dropped"], 7);
    EXPECT_EQ(a["fps_out"], 3.0);
    EXPECT_EQ(a["playback"]["duration_s"], 40.0);
    EXPECT_TRUE(a["last_frame_ms"].is_null());
    EXPECT_FALSE(a.contains("reason"));
    const auto& b = j["sources"][1];
    EXPECT_EQ(b["state"], "reconnecting");
    EXPECT_EQ(b["reason"], "no such device");
    EXPECT_TRUE(b["playback"]["duration_s"].is_null());
    EXPECT_EQ(j["server"]["images_sent"], 80);
}

// Every line is a comment or "name{labels} value" with a vvr_ name, and every
// family has HELP and TYPE before its samples.
TEST(Status, PrometheusTextIsWellFormed) {
    const std::string text = prometheus_text(sample());
    std::istringstream in(text);
    std::string line;
    std::string typed;
    int samples = 0;
    while (std::getline(in, line)) {
        ASSERT_FALSE(line.empty());
        if (line.rfind("# HELP ", 0) == 0) continue;
        if (line.rfind("# TYPE ", 0) == 0) {
            std::istringstream t(line.substr(7));
            std::string kind;
            t >> typed >> kind;
            EXPECT_TRUE(kind == "counter" || kind == "gauge") << line;
            if (kind == "counter") {
                EXPECT_TRUE(typed.ends_with("_total")) << typed;
            }
            continue;
        }
        ASSERT_EQ(line.rfind("vvr_", 0), 0u) << line;
        const std::string name = line.substr(0, line.find_first_of("{ "));
        EXPECT_EQ(name, typed) << "sample without its TYPE: " << line;
        const std::string value = line.substr(line.rfind(' ') + 1);
        EXPECT_NO_THROW((void)std::stod(value)) << line;
        ++samples;
    }
    EXPECT_GT(samples, 20);
    EXPECT_NE(text.find("vvr_frames_total{source=\"gate\"} 1000\n"), std::string::npos) << text;
    EXPECT_NE(text.find("vvr_frames_dropped_total{source=\"gate\"} 7\n"), std::string::npos);
    EXPECT_NE(text.find("vvr_source_up{source=\"gate\"} 1\n"), std::string::npos);
    EXPECT_NE(text.find("vvr_source_up{source=\"yard-2\"} 0\n"), std::string::npos);
    EXPECT_NE(text.find("vvr_render_seconds{source=\"gate\"} 0.025\n"), std::string::npos);
    EXPECT_NE(text.find("vvr_websocket_clients 2\n"), std::string::npos);
}

}  // namespace
