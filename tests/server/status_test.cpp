// The status documents: /api/status JSON and the Prometheus text of /metrics.

#include <gtest/gtest.h>

#include <limits>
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
    a.render.gpu_bytes = 104'000'000;
    a.render.frame_bytes = 55'000'000;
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
    EXPECT_EQ(a["memory"]["gpu_bytes"], 104'000'000);
    EXPECT_EQ(a["memory"]["frame_bytes"], 55'000'000);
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

// Counters are integers, printed exactly however large; measurements keep
// every digit of their double (printed with %.6g, 123456789012 read back as
// 1.23457e+11 and 0.1234567891 as 0.123457).
TEST(Status, PrometheusValuesKeepTheirDigits) {
    DaemonSnapshot d = sample();
    d.sources[0].source.frames = 123456789012;
    d.sources[0].source.dropped = 18446744073709551615u;  // the largest counter
    d.sources[0].source.fps_in = 0.1234567891;
    d.sources[0].render.render_ms = 1234.5678901;
    d.server.bytes_sent = 9007199254740993;  // 2^53 + 1: no double holds it
    d.uptime_s = 1e-7;
    const std::string text = prometheus_text(d);
    EXPECT_NE(text.find("vvr_frames_total{source=\"gate\"} 123456789012\n"), std::string::npos)
        << text;
    EXPECT_NE(text.find("vvr_frames_dropped_total{source=\"gate\"} 18446744073709551615\n"),
              std::string::npos)
        << text;
    EXPECT_NE(text.find("vvr_sent_bytes_total 9007199254740993\n"), std::string::npos) << text;
    EXPECT_NE(text.find("vvr_frames_per_second{source=\"gate\"} 0.1234567891\n"), std::string::npos)
        << text;
    EXPECT_NE(text.find("vvr_uptime_seconds 1e-07\n"), std::string::npos) << text;
    // Whatever the value, it reads back as the same double.
    const auto value_of = [&](const std::string& name) {
        const std::size_t at = text.find("\n" + name + " ");
        EXPECT_NE(at, std::string::npos) << name;
        return std::stod(text.substr(at + name.size() + 2));
    };
    EXPECT_EQ(value_of("vvr_uptime_seconds"), 1e-7);
    EXPECT_EQ(value_of("vvr_frames_per_second{source=\"gate\"}"), 0.1234567891);
    EXPECT_EQ(value_of("vvr_render_seconds{source=\"gate\"}"), 1234.5678901 / 1000.0);
}

// The text format's spellings of the special values.
TEST(Status, PrometheusSpecialValues) {
    DaemonSnapshot d = sample();
    d.sources[0].source.fps_in = std::numeric_limits<double>::quiet_NaN();
    d.sources[1].source.fps_in = std::numeric_limits<double>::infinity();
    d.uptime_s = 0.0;
    const std::string text = prometheus_text(d);
    EXPECT_NE(text.find("vvr_frames_per_second{source=\"gate\"} NaN\n"), std::string::npos) << text;
    EXPECT_NE(text.find("vvr_frames_per_second{source=\"yard-2\"} +Inf\n"), std::string::npos)
        << text;
    EXPECT_NE(text.find("vvr_uptime_seconds 0\n"), std::string::npos) << text;
}

}  // namespace
