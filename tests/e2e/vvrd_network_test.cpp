// Network cameras in the daemon: an RTSP camera (GStreamer's RTSP server on
// loopback) that goes away and comes back, and another daemon's MJPEG stream
// read over HTTP. Passwords never show in the status, the metrics or the log.

#include <gtest/gtest.h>

#include "stream_servers.hpp"
#include "vvrd_fixture.hpp"

namespace vvr::test::vvrd {
namespace {

std::vector<cv::Mat> scene_frames() {
    return test::scene_frames("rotate?width=320&height=240&fps=25&seconds=4");
}

json network_config(const std::string& input, const json& network) {
    return {{"server", {{"port", 0}}},
            {"sources", json::array({{{"id", "cam"}, {"input", input}, {"network", network}}})},
            {"pipeline", {{"brick_seconds", 1.0}}},
            {"render", {{"width", 480}, {"height", 360}, {"bricks", 4}}}};
}

using VvrdNetwork = Vvrd;

TEST_F(VvrdNetwork, AnRtspCameraStreamsReconnectsAndNeverShowsItsPassword) {
    RtspServer camera(scene_frames(), 25, "viewer", "s3cret-pw");
    ASSERT_TRUE(camera.start());
    const std::string url = camera.url("viewer:s3cret-pw");
    const std::string masked = camera.url("viewer:***");
    std::ofstream(path("net.json")) << network_config(url, {{"read_timeout_s", 2.0}});
    daemon_ = std::make_unique<DaemonProcess>(
        VVRD_EXE, std::vector<std::string>{"--config", path("net.json"), "--log-level", "debug"},
        std::vector<std::string>{}, path("vvrd.log"));
    const auto address = daemon_->wait_for_url();
    ASSERT_TRUE(address);
    const int port = DaemonProcess::port_of(*address);

    const auto wait_for = [&](const std::string& want, std::chrono::milliseconds limit) {
        return wait_for_status(port, "cam", limit,
                               [&](const json& s) { return s["state"] == want; });
    };
    const json streaming = wait_for("streaming", scaled(20s));
    ASSERT_EQ(streaming["state"], "streaming") << streaming.dump();
    EXPECT_EQ(streaming["input"], masked);
    EXPECT_EQ(streaming["width"], 320);
    EXPECT_NEAR(streaming["fps"].get<double>(), 25.0, 0.5);
    auto ws = WsClient::connect(port, "/ws?source=cam");
    ASSERT_TRUE(ws);
    auto first = next_image(*ws, scaled(20s));
    ASSERT_TRUE(first) << "images from the camera";

    // The server goes away: reconnecting, with the reason naming the masked URL.
    camera.stop();
    const json lost = wait_for("reconnecting", scaled(10s));
    ASSERT_EQ(lost["state"], "reconnecting") << lost.dump();
    EXPECT_EQ(lost["reason"].get<std::string>().rfind(masked, 0), 0u) << lost.dump();

    // It comes back on the same port: streaming again, with new frames.
    ASSERT_TRUE(camera.start());
    const json back = wait_for("streaming", scaled(40s));
    ASSERT_EQ(back["state"], "streaming") << back.dump();
    const std::int64_t since = first->meta["newest_frame"].get<std::int64_t>();
    EXPECT_TRUE(next_image_where(*ws, [&](const json& m) {
        return m["newest_frame"].get<std::int64_t>() != since;
    })) << "images again after the camera came back";

    const std::string status = http_get(port, "/api/status").body;
    const std::string sources = http_get(port, "/api/sources").body;
    const std::string metrics = http_get(port, "/metrics").body;
    for (const std::string* text : {&status, &sources, &metrics}) {
        EXPECT_EQ(text->find("s3cret-pw"), std::string::npos) << *text;
    }
    EXPECT_NE(sources.find(masked), std::string::npos) << sources;
    daemon_.reset();  // the log is complete once the daemon has stopped
    std::ifstream log_file(path("vvrd.log"));
    const std::string log((std::istreambuf_iterator<char>(log_file)), {});
    EXPECT_NE(log.find(masked), std::string::npos) << log;
    EXPECT_EQ(log.find("s3cret-pw"), std::string::npos) << log;
}

TEST_F(VvrdNetwork, AWrongPasswordIsAnErrorNamingTheCamera) {
    RtspServer camera(scene_frames(), 25, "viewer", "right-pw");
    ASSERT_TRUE(camera.start());
    std::ofstream(path("cam.password")) << "wrong-pw\n";
    std::ofstream(path("net.json"))
        << network_config(camera.url("viewer"), {{"password_file", path("cam.password")}});
    daemon_ = std::make_unique<DaemonProcess>(
        VVRD_EXE, std::vector<std::string>{"--config", path("net.json")},
        std::vector<std::string>{}, path("vvrd.log"));
    const auto address = daemon_->wait_for_url();
    ASSERT_TRUE(address);
    const int port = DaemonProcess::port_of(*address);
    const json refused = wait_for_status(port, "cam", scaled(20s),
                                         [](const json& s) { return s["state"] == "error"; });
    ASSERT_EQ(refused["state"], "error") << refused.dump();
    const std::string reason = refused["reason"];
    EXPECT_EQ(reason.rfind(camera.url("viewer") + ": ", 0), 0u) << reason;
    EXPECT_NE(reason.find("access refused"), std::string::npos) << reason;
    EXPECT_EQ(reason.find("wrong-pw"), std::string::npos) << reason;
}

TEST_F(VvrdNetwork, AnotherDaemonsMjpegStreamIsACamera) {
    // The first daemon serves its synthetic scene as /stream.mjpg ...
    const int upstream = start();
    ASSERT_GT(upstream, 0);
    // ... which a second one reads as a network camera over HTTP.
    const std::string url =
        "http://127.0.0.1:" + std::to_string(upstream) + "/stream.mjpg?source=test";
    std::ofstream(path("net.json")) << network_config(url, json::object());
    DaemonProcess downstream(VVRD_EXE, std::vector<std::string>{"--config", path("net.json")},
                             std::vector<std::string>{}, path("downstream.log"));
    const auto address = downstream.wait_for_url();
    ASSERT_TRUE(address);
    const int port = DaemonProcess::port_of(*address);
    const json st = wait_for_status(port, "cam", scaled(20s),
                                    [](const json& s) { return s["state"] == "streaming"; });
    ASSERT_EQ(st["state"], "streaming") << st.dump() << downstream.log();
    EXPECT_EQ(st["input"], url);
    // The upstream's images are its render size.
    EXPECT_EQ(st["width"], kWidth);
    EXPECT_EQ(st["height"], kHeight);
    auto ws = WsClient::connect(port, "/ws?source=cam");
    ASSERT_TRUE(ws);
    auto a = next_image(*ws, scaled(20s));
    ASSERT_TRUE(a);
    EXPECT_TRUE(next_image_where(*ws, [&](const json& m) {
        return m["newest_frame"] != a->meta["newest_frame"];
    })) << "the stream goes on";
}

}  // namespace
}  // namespace vvr::test::vvrd
