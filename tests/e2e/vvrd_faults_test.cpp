// vvrd when things go wrong or wait: a source whose input fails while it is
// read, a camera that sends nothing, pacing at a very low rate, and a seek
// while paused. Faults stay inside their source, and a stop never waits for
// a frame.

#include <sys/types.h>

#include <csignal>

#include "vvrd_fixture.hpp"

namespace {

using namespace vvr::test::vvrd;

// The config of a daemon serving `source` beside the synthetic scene "scene",
// whose images show that the daemon goes on whatever `source` does.
json beside_a_scene(json source) {
    return {{"server", {{"port", 0}}},
            {"sources",
             json::array({std::move(source), {{"id", "scene"}, {"input", "synthetic:left-box"}}})},
            {"pipeline", {{"brick_seconds", 1.0}}},
            {"render", {{"width", 480}, {"height", 360}, {"bricks", 4}}}};
}

// Scrubbing while paused shows the moment scrubbed to: the ring refills
// with the k·m frames that end at the position, the frame at the position
// included, and the source stays paused.
TEST_F(Vvrd, ASeekWhilePausedShowsTheWindowEndingAtThePosition) {
    const int port = start();
    auto ws = WsClient::connect(port, "/ws");
    ASSERT_TRUE(ws);
    ASSERT_TRUE(next_image(*ws));
    ASSERT_TRUE(ws->send_text(R"({"type":"playback","action":"pause"})"));
    ASSERT_TRUE(next_of_type(*ws, "ack"));
    ASSERT_TRUE(ws->send_text(R"({"type":"playback","action":"seek","position_s":8})"));
    ASSERT_TRUE(next_of_type(*ws, "ack"));
    // 8 s at 25 fps is frame 200; the ring holds 4 bricks of 25 frames.
    auto seeked = next_image_where(
        *ws,
        [](const json& m) {
            return !m["preview"].get<bool>() && m["newest_frame"].get<std::int64_t>() >= 200;
        },
        scaled(20s));
    ASSERT_TRUE(seeked) << "no image of the window ending at frame 200";
    const json& meta = seeked->meta;
    EXPECT_EQ(meta["newest_frame"], 200) << meta.dump();
    EXPECT_DOUBLE_EQ(meta["media_time_s"].get<double>(), 8.0);
    const auto first = meta["frames"][0].get<std::int64_t>();
    const auto end = meta["frames"][1].get<std::int64_t>();
    EXPECT_EQ(end - first, 100) << "the ring is full: " << meta.dump();
    EXPECT_FALSE(meta["growing"].get<bool>()) << meta.dump();

    // And there it stays.
    std::this_thread::sleep_for(1s);
    const json st = source_status(port, "test");
    EXPECT_EQ(st["state"], "paused") << st.dump();
    EXPECT_TRUE(st["playback"]["paused"].get<bool>());
    EXPECT_DOUBLE_EQ(st["playback"]["position_s"].get<double>(), 8.0) << st.dump();
    while (auto more = next_image(*ws, 500ms)) {
        EXPECT_EQ(more->meta["newest_frame"], 200) << "nothing plays while paused";
    }
}

// A file cut short while it is read is an error of that source, with the
// reason; the daemon and the other source go on.
TEST_F(Vvrd, AFileTruncatedWhileReadFailsAloneAndTheOtherSourceStreams) {
    // 12 s of MJPG: every frame differs, so each is a sizeable JPEG.
    const std::string clip = path("clip.avi");
    {
        cv::VideoWriter writer(clip, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 25, {160, 120});
        ASSERT_TRUE(writer.isOpened());
        cv::RNG rng(7);
        for (int i = 0; i < 300; ++i) {
            cv::Mat frame(120, 160, CV_8UC3);
            rng.fill(frame, cv::RNG::UNIFORM, 0, 255);
            cv::rectangle(frame, cv::Rect(i % 140, 40, 20, 40), cv::Scalar(255, 255, 255),
                          cv::FILLED);
            writer.write(frame);
        }
    }
    json config =
        beside_a_scene({{"id", "clip"}, {"input", clip}, {"loop", false}, {"pace", "realtime"}});
    config["stream"] = {{"live_edge_hz", 4}};
    std::ofstream(path("vvrd.json")) << config;
    const int port = start();
    ASSERT_GT(port, 0);
    auto clip_ws = WsClient::connect(port, "/ws?source=clip");
    ASSERT_TRUE(clip_ws);
    ASSERT_TRUE(next_image(*clip_ws)) << "the clip streams";
    auto scene_ws = WsClient::connect(port, "/ws?source=scene");
    ASSERT_TRUE(scene_ws);
    ASSERT_TRUE(next_image(*scene_ws));
    ASSERT_EQ(source_status(port, "clip")["state"], "streaming");

    // A third of the file remains: the reader gets there in about 3 s.
    const auto bytes = fs::file_size(clip);
    fs::resize_file(clip, bytes / 3);
    const json failed = wait_for_status(port, "clip", scaled(15s), [](const json& s) {
        return s["state"] != "streaming" && s["state"] != "paused";
    });
    EXPECT_EQ(failed["state"], "reconnecting") << failed.dump();
    const std::string reason = failed.value("reason", "");
    EXPECT_NE(reason.find(clip), std::string::npos) << failed.dump();
    EXPECT_NE(reason.find("truncated while being read"), std::string::npos) << failed.dump();

    // The other source was not disturbed: new images keep coming.
    std::int64_t newest = -1;
    int fresh = 0;
    for (int i = 0; i < 20 && fresh < 3; ++i) {
        auto img = next_image(*scene_ws, scaled(5s));
        ASSERT_TRUE(img) << "the scene goes on";
        const auto n = img->meta["newest_frame"].get<std::int64_t>();
        if (n > newest) {
            if (newest >= 0) ++fresh;
            newest = n;
        }
    }
    EXPECT_GE(fresh, 3) << "the scene's frames advance";
    EXPECT_EQ(source_status(port, "scene")["state"], "streaming");
    EXPECT_FALSE(daemon_->wait(50ms)) << "vvrd is still running";
    EXPECT_EQ(http_get(port, "/healthz").status, 200);
    // Logged once, by the source's runner.
    const std::string log = daemon_->log();
    const auto first_line = log.find("truncated while being read");
    EXPECT_NE(first_line, std::string::npos) << log;
    EXPECT_EQ(log.find("truncated while being read", first_line + 1), std::string::npos) << log;

    // Retried with backoff: the truncated file opens again and plays what is left.
    const json again = wait_for_status(port, "clip", scaled(10s), [](const json& s) {
        return s["state"] == "streaming" || s["state"] == "ended";
    });
    EXPECT_TRUE(again["state"] == "streaming" || again["state"] == "ended") << again.dump();
}

// A camera that sends nothing, waited for up to a long no_signal_s: SIGTERM
// still stops vvrd within 2 s.
TEST_F(Vvrd, StopsWithinTwoSecondsWhileACameraWaitsForAFrame) {
    std::ofstream(path("vvrd.json")) << camera_config(10);
    const int port = start({}, fake_camera_env("width=320;height=240;fps=25;stall_after=0"));
    ASSERT_GT(port, 0);
    const json st = wait_for_status(port, "cam", scaled(10s),
                                    [](const json& s) { return s["state"] == "streaming"; });
    ASSERT_EQ(st["state"], "streaming") << "the camera opened: " << st.dump();
    std::this_thread::sleep_for(1s);  // well inside the 10 s wait for its first frame
    expect_stops_within(2000ms);
}

// Real-time pacing at very low rates (an image sequence at 0.2 fps, a scene
// replayed at 0.05× speed): SIGTERM does not wait for the next frame.
TEST_F(Vvrd, StopsWithinTwoSecondsWhilePacingWaits) {
    fs::create_directories(dir_ / "seq");
    for (int i = 0; i < 4; ++i) {
        cv::Mat frame(48, 64, CV_8UC3, cv::Scalar(40 * i, 80, 120));
        char name[32];
        std::snprintf(name, sizeof name, "frame_%04d.png", i);
        ASSERT_TRUE(cv::imwrite((dir_ / "seq" / name).string(), frame));
    }
    std::ofstream(path("vvrd.json")) << beside_a_scene({{"id", "slow"},
                                                        {"input", path("seq/frame_%04d.png")},
                                                        {"fallback_fps", 0.2},
                                                        {"pace", "realtime"}});
    const int port = start();
    ASSERT_GT(port, 0);
    auto ws = WsClient::connect(port, "/ws?source=scene");
    ASSERT_TRUE(ws);
    ASSERT_TRUE(next_image(*ws));
    ASSERT_TRUE(ws->send_text(R"({"type":"playback","action":"speed","speed":0.05})"));
    ASSERT_TRUE(next_of_type(*ws, "ack"));
    const json slow = wait_for_status(port, "slow", scaled(10s),
                                      [](const json& s) { return s["frames"].get<int>() >= 1; });
    ASSERT_EQ(slow["state"], "streaming") << slow.dump();
    std::this_thread::sleep_for(1s);  // the next frame is seconds away for both
    expect_stops_within(2000ms);
}

// Hatching strokes being built for large bricks, and superseded again and
// again by new iso-values: SIGTERM does not wait for the builds.
TEST_F(Vvrd, StopsWithinTwoSecondsWhileStrokeBuildsRun) {
    std::ofstream(path("vvrd.json")) << R"({
      "server": {"port": 0},
      "sources": [{"id": "big", "input": "synthetic:left-box?width=768&height=576"}],
      "pipeline": {"brick_seconds": 1.0, "max_width": 768, "max_height": 576},
      "render": {"width": 320, "height": 240, "bricks": 4}
    })";
    const int port = start();
    ASSERT_GT(port, 0);
    auto ws = WsClient::connect(port, "/ws?source=big");
    ASSERT_TRUE(ws);
    // Frames 100 to 200 hold the figure walking in (the scene's first seconds are empty).
    ASSERT_TRUE(ws->send_text(R"({"type":"playback","action":"pause"})"));
    ASSERT_TRUE(ws->send_text(R"({"type":"playback","action":"seek","position_s":8})"));
    ASSERT_TRUE(next_image_where(
        *ws, [](const json& m) { return m["newest_frame"] == 200; }, scaled(60s)));
    ASSERT_TRUE(ws->send_text(R"({"type":"render","illustration":"hatching","iso":0.3})"));
    auto hatched = next_image_where(
        *ws, [](const json& m) { return m["strokes"].get<int>() > 0; }, scaled(60s));
    ASSERT_TRUE(hatched) << "no strokes were built";
    for (int i = 0; i < 5; ++i) {  // each iso-value supersedes the builds of the one before
        ASSERT_TRUE(
            ws->send_text(R"({"type":"render","iso":)" + std::to_string(0.3 + 0.05 * i) + "}"));
    }
    std::this_thread::sleep_for(200ms);
    expect_stops_within(2000ms);
}

}  // namespace
