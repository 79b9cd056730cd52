// Recordings in the daemon: an RTSP camera (GStreamer's RTSP server on
// loopback) recorded into segments, listed by GET /api/recordings, exported
// as a clip that plays as the scene, and a segment cut by SIGKILL that is
// still listed and exported after a restart.

#include <gtest/gtest.h>

#include "stream_servers.hpp"
#include "vvr/pipeline/source/recording.hpp"
#include "vvrd_fixture.hpp"

namespace vvr::test::vvrd {
namespace {

std::vector<cv::Mat> scene_frames() {
    return test::scene_frames("rotate?width=320&height=240&fps=25&seconds=4");
}

// vvr with `args`: its exit code and output.
std::pair<int, std::string> run_vvr(const std::string& args) {
    const std::string command = std::string(VVR_EXE) + " " + args + " 2>&1";
    FILE* pipe = ::popen(command.c_str(), "r");
    if (!pipe) return {-1, "cannot run " + command};
    std::string output;
    char buffer[4096];
    while (std::size_t n = std::fread(buffer, 1, sizeof buffer, pipe)) output.append(buffer, n);
    const int status = ::pclose(pipe);
    return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, output};
}

const std::vector<std::string> kOperator = {"Authorization: Bearer op-secret-rec"};
const std::vector<std::string> kViewer = {"Authorization: Bearer viewer-secret-rec"};

class VvrdRecordings : public Vvrd {
  protected:
    void SetUp() override {
        Vvrd::SetUp();
        camera_ = std::make_unique<RtspServer>(scene_frames());
        ASSERT_TRUE(camera_->start());
    }

    json config(double segment_s) {
        return {
            {"server",
             {{"port", 0},
              {"token", "op-secret-rec"},
              {"tokens",
               json::array(
                   {{{"name", "desk"}, {"token", "viewer-secret-rec"}, {"role", "viewer"}}})}}},
            {"sources", json::array({{{"id", "cam"},
                                      {"input", camera_->url()},
                                      {"record", {{"enabled", true}, {"segment_s", segment_s}}}}})},
            {"recordings", {{"dir", path("rec")}}},
            {"pipeline", {{"brick_seconds", 1.0}}},
            {"render", {{"width", 320}, {"height", 240}, {"bricks", 3}}}};
    }

    // Starts vvrd on `cfg`; its port (0 when it did not start).
    int start_daemon(const json& cfg, const std::string& log,
                     const std::vector<std::string>& env = {}) {
        std::ofstream(path("rec.json")) << cfg;
        daemon_ = std::make_unique<DaemonProcess>(
            VVRD_EXE, std::vector<std::string>{"--config", path("rec.json")}, env, path(log));
        const auto address = daemon_->wait_for_url();
        return address ? DaemonProcess::port_of(*address) : 0;
    }

    json status(int port) {
        const auto r = http_get(port, "/api/status", kOperator);
        const json j = json::parse(r.body, nullptr, false);
        return j.is_discarded() ? json::object() : j["sources"][0];
    }

    // Waits until the recording has `closed` closed segments; its status then.
    json wait_for_segments(int port, std::size_t closed, std::chrono::milliseconds limit) {
        json last;
        const auto deadline = vvr::test::Clock::now() + limit;
        while (vvr::test::Clock::now() < deadline) {
            last = status(port);
            if (last.contains("recording") &&
                last["recording"]["segments"].get<std::size_t>() >= closed + 1)
                return last;
            std::this_thread::sleep_for(200ms);
        }
        return last;
    }

    // Status messages until one's review satisfies `done`; the last review seen.
    json wait_for_review(WsClient& ws, const std::function<bool(const json&)>& done) {
        json last;
        const auto deadline = vvr::test::Clock::now() + scaled(20s);
        while (vvr::test::Clock::now() < deadline) {
            const auto st = next_of_type(ws, "status", scaled(5s));
            if (!st) break;
            if (!(*st)["playback"].contains("review")) continue;
            last = (*st)["playback"]["review"];
            if (done(last)) break;
        }
        return last;
    }

    // The frames of an exported clip, and how many look like a scene frame.
    std::pair<int, int> play(const std::string& bytes) {
        const std::string file = path("clip.mkv");
        std::ofstream(file, std::ios::binary) << bytes;
        cv::VideoCapture in(file, cv::CAP_FFMPEG);
        const auto scene = scene_frames();
        int frames = 0;
        int alike = 0;
        cv::Mat f;
        while (in.read(f)) {
            ++frames;
            double best = 1e9;
            for (const cv::Mat& s : scene) {
                cv::Mat d;
                cv::absdiff(s, f, d);
                best = std::min(best, cv::mean(d)[0]);
            }
            alike += best < 8.0;
        }
        return {frames, alike};
    }

    std::unique_ptr<RtspServer> camera_;
};

TEST_F(VvrdRecordings, ACameraIsRecordedListedAndExported) {
    const int port = start_daemon(config(1.0), "vvrd.log");
    ASSERT_GT(port, 0) << daemon_->log();
    const json st = wait_for_segments(port, 3, scaled(30s));
    ASSERT_TRUE(st.contains("recording")) << st.dump();
    const json& rec = st["recording"];
    EXPECT_EQ(rec["state"], "recording") << st.dump();
    EXPECT_GT(rec["disk_bytes"].get<std::uint64_t>(), 0u);
    EXPECT_EQ(rec["packets_dropped"], 0);

    const auto listed = http_get(port, "/api/recordings?source=cam", kViewer);
    ASSERT_EQ(listed.status, 200) << listed.body;
    const json list = json::parse(listed.body);
    EXPECT_EQ(list["source"], "cam");
    const json& segments = list["segments"];
    ASSERT_GE(segments.size(), 4u) << list.dump();
    for (std::size_t i = 0; i < segments.size(); ++i) {
        const json& s = segments[i];
        EXPECT_EQ(s["writing"], i + 1 == segments.size()) << s.dump();
        EXPECT_TRUE(fs::exists(path("rec") + "/cam/" + s["file"].get<std::string>())) << s.dump();
        EXPECT_GE(s["to_ms"].get<std::int64_t>(), s["from_ms"].get<std::int64_t>()) << s.dump();
        if (i > 0) {
            EXPECT_GE(s["from_ms"].get<std::int64_t>(),
                      segments[i - 1]["to_ms"].get<std::int64_t>() - 100)
                << "segments follow each other";
        }
    }
    // Without a source: every recorded source.
    const json all = json::parse(http_get(port, "/api/recordings", kViewer).body);
    ASSERT_EQ(all["sources"].size(), 1u) << all.dump();
    EXPECT_EQ(all["sources"][0]["source"], "cam");

    // Two seconds across the closed segments, from half a second into the first.
    const std::int64_t from = segments[0]["from_ms"].get<std::int64_t>() + 500;
    const std::int64_t to = from + 2000;
    const std::string target =
        "/api/recordings/cam/clip.mkv?from=" + std::to_string(from) + "&to=" + std::to_string(to);
    const auto clip = http_get(port, target, kOperator);
    ASSERT_EQ(clip.status, 200) << clip.body.substr(0, 200);
    EXPECT_EQ(clip.header("content-type"), "video/x-matroska");
    EXPECT_NE(clip.header("content-disposition").find("cam-"), std::string::npos);
    const auto [frames, alike] = play(clip.body);
    // From the keyframe at or before `from` (a keyframe a second): 2 to 3 s at 25 fps.
    EXPECT_GE(frames, 2 * 25 - 3);
    EXPECT_LE(frames, 3 * 25 + 3);
    EXPECT_EQ(alike, frames) << "frames unlike the scene";

    // The same range in ISO 8601 is the same clip.
    const std::string iso =
        "/api/recordings/cam/clip.mkv?from=" + pipeline::format_wall_time(from) +
        "&to=" + pipeline::format_wall_time(to);
    EXPECT_EQ(http_get(port, iso, kOperator).body.size(), clip.body.size()) << iso;

    // Exports are the operator's; bad ranges and unknown sources say what is wrong.
    const auto viewer = http_get(port, target, kViewer);
    EXPECT_EQ(viewer.status, 403) << viewer.body;
    EXPECT_NE(viewer.body.find("operators"), std::string::npos) << viewer.body;
    const auto no_from = http_get(port, "/api/recordings/cam/clip.mkv?to=1", kOperator);
    EXPECT_EQ(no_from.status, 400);
    EXPECT_EQ(no_from.body.rfind("from: missing", 0), 0u) << no_from.body;
    const auto bad_to =
        http_get(port, "/api/recordings/cam/clip.mkv?from=1&to=yesterday", kOperator);
    EXPECT_EQ(bad_to.status, 400);
    EXPECT_NE(bad_to.body.find("\"yesterday\" is not a time"), std::string::npos) << bad_to.body;
    const auto before = http_get(
        port, "/api/recordings/cam/clip.mkv?from=2000-01-01T00:00:00Z&to=2000-01-01T01:00:00Z",
        kOperator);
    EXPECT_EQ(before.status, 404);
    EXPECT_NE(before.body.find("no recording between"), std::string::npos) << before.body;
    EXPECT_EQ(http_get(port, "/api/recordings/nope/clip.mkv?from=1&to=2", kOperator).status, 404);
    EXPECT_EQ(http_get(port, "/api/recordings?source=nope", kOperator).status, 404);

    const std::string metrics = http_get(port, "/metrics", kOperator).body;
    EXPECT_NE(metrics.find("vvr_recording_active{source=\"cam\"} 1"), std::string::npos);
    EXPECT_NE(metrics.find("vvr_recording_disk_bytes{source=\"cam\"} "), std::string::npos);
    EXPECT_NE(metrics.find("vvr_recording_budget_bytes 100000000000"), std::string::npos);
}

TEST_F(VvrdRecordings, ASegmentCutBySigkillIsListedAndExportedAfterARestart) {
    // One long segment, being written when the daemon is killed.
    int port = start_daemon(config(60.0), "first.log");
    ASSERT_GT(port, 0) << daemon_->log();
    json st;
    const auto deadline = vvr::test::Clock::now() + scaled(30s);
    while (vvr::test::Clock::now() < deadline) {
        st = status(port);
        if (st.contains("recording") && st["recording"]["from_ms"].is_number() &&
            st["recording"]["to_ms"].get<std::int64_t>() -
                    st["recording"]["from_ms"].get<std::int64_t>() >=
                3000)
            break;
        std::this_thread::sleep_for(200ms);
    }
    ASSERT_TRUE(st.contains("recording")) << st.dump();
    const std::int64_t from = st["recording"]["from_ms"];
    ASSERT_GE(st["recording"]["to_ms"].get<std::int64_t>() - from, 3000) << st.dump();
    ASSERT_TRUE(daemon_->stop(SIGKILL, 5s));

    // Restarted, the daemon lists the cut segment (not in the index) and a new one.
    port = start_daemon(config(60.0), "second.log");
    ASSERT_GT(port, 0) << daemon_->log();
    const json list = json::parse(http_get(port, "/api/recordings?source=cam", kOperator).body);
    ASSERT_GE(list["segments"].size(), 1u) << list.dump();
    const json& cut = list["segments"][0];
    EXPECT_EQ(cut["from_ms"], from) << list.dump();
    EXPECT_FALSE(cut["writing"].get<bool>()) << list.dump();
    // Clusters are at most a second long: all but the last second is there.
    EXPECT_GE(cut["to_ms"].get<std::int64_t>() - from, 3000 - 1000) << list.dump();
    std::ifstream index(path("rec") + "/cam/index.jsonl");
    const std::string lines((std::istreambuf_iterator<char>(index)), {});
    EXPECT_NE(lines.find(cut["file"].get<std::string>()), std::string::npos)
        << "the restart wrote the cut segment into the index: " << lines;

    const auto clip = http_get(port,
                               "/api/recordings/cam/clip.mkv?from=" + std::to_string(from) +
                                   "&to=" + std::to_string(cut["to_ms"].get<std::int64_t>()),
                               kOperator);
    ASSERT_EQ(clip.status, 200) << clip.body.substr(0, 200);
    const auto [frames, alike] = play(clip.body);
    EXPECT_GE(frames, 2 * 25 - 3);
    EXPECT_EQ(alike, frames);

    // The same time as an input of vvr: each frame of it, rendered with its wall time.
    daemon_.reset();
    const std::string input = "'recordings:" + path("rec") +
                              "?source=cam&from=" + std::to_string(from) +
                              "&to=" + cut["to"].get<std::string>() + "'";
    const auto [rc, output] =
        run_vvr("process " + input + " --no-progress --out " + path("processed"));
    ASSERT_EQ(rc, 0) << output;
    std::ifstream summary_file(path("processed") + "/summary.json");
    const json summary = json::parse(summary_file, nullptr, false);
    ASSERT_FALSE(summary.is_discarded()) << output;
    EXPECT_NEAR(summary["frames"].get<int>(), frames, 3) << summary.dump();
    EXPECT_EQ(summary["width"], 320);
    EXPECT_EQ(summary["dropped"], 0);
    const auto rendered = run_vvr("render " + input + " --out " + path("recorded.png"));
    ASSERT_EQ(rendered.first, 0) << rendered.second;
    EXPECT_FALSE(cv::imread(path("recorded.png")).empty());
}

TEST_F(VvrdRecordings, AReviewShowsThePastInItsOwnRingWhileLiveGoesOn) {
    const int port = start_daemon(config(1.0), "vvrd.log");
    ASSERT_GT(port, 0) << daemon_->log();
    // Six seconds recorded: a review three seconds back is clear of live.
    const json st = wait_for_segments(port, 6, scaled(40s));
    ASSERT_TRUE(st.contains("recording")) << st.dump();
    const std::int64_t recorded_from = st["recording"]["from_ms"];
    auto live = WsClient::connect(port, "/ws?source=cam", "vvr.v1", kOperator);
    auto reviewer = WsClient::connect(port, "/ws?source=cam", "vvr.v1", kOperator);
    ASSERT_TRUE(live && reviewer);
    ASSERT_TRUE(next_image(*live, scaled(20s)));

    // The window that ends 3 s into the recording (3 bricks of 1 s: its first frame on).
    const std::int64_t at = recorded_from + 3000;
    reviewer->send_text(
        json{{"type", "playback"}, {"action", "review"}, {"time_ms", at}, {"id", 1}}.dump());
    const auto ack = next_of_type(*reviewer, "ack", scaled(20s));
    ASSERT_TRUE(ack);
    EXPECT_EQ((*ack)["id"], 1) << ack->dump();
    ASSERT_TRUE((*ack)["status"]["playback"].contains("review")) << ack->dump();
    EXPECT_EQ((*ack)["status"]["recording"]["state"], "recording") << ack->dump();
    const auto past = next_image_where(*reviewer, [&](const json& m) {
        return m["media_time_s"].get<double>() * 1000.0 >= static_cast<double>(at) - 100.0;
    });
    ASSERT_TRUE(past) << "the review reaches the time asked for";
    const double shown_ms = past->meta["media_time_s"].get<double>() * 1000.0;
    EXPECT_LT(shown_ms, static_cast<double>(at) + 2500.0) << "the past, not the live edge";
    const json reviewing =
        wait_for_review(*reviewer, [](const json& r) { return r["time_ms"].is_number(); });
    EXPECT_GE(reviewing["time_ms"].get<std::int64_t>(), at - 100) << reviewing.dump();

    // Meanwhile the other connection watches live: its newest frame is now's.
    const auto now_live = next_image_where(*live, [&](const json& m) {
        return m["media_time_s"].get<double>() * 1000.0 > shown_ms + 2500.0;
    });
    ASSERT_TRUE(now_live) << "live images go on beside the review";

    // Pause holds the review; live brings the reviewer back to the live ring.
    reviewer->send_text(R"({"type":"playback","action":"pause","id":2})");
    const auto paused = next_of_type(*reviewer, "ack", scaled(20s));
    ASSERT_TRUE(paused);
    EXPECT_TRUE((*paused)["status"]["playback"]["paused"].get<bool>()) << paused->dump();
    reviewer->send_text(R"({"type":"playback","action":"live","id":3})");
    const auto back = next_of_type(*reviewer, "ack", scaled(20s));
    ASSERT_TRUE(back);
    EXPECT_FALSE((*back)["status"]["playback"].contains("review")) << back->dump();
    EXPECT_TRUE(next_image_where(*reviewer, [&](const json& m) {
        return m["media_time_s"].get<double>() * 1000.0 > shown_ms + 2500.0;
    })) << "live again";
    // The live source was never paused by the review's pause.
    EXPECT_FALSE(status(port)["playback"]["paused"].get<bool>());
    // Nobody watches the review now: it stops rather than play on unseen.
    EXPECT_TRUE(vvr::test::eventually(
        [&] { return daemon_->log().find("source cam: end of recordings:") != std::string::npos; },
        scaled(10s)))
        << daemon_->log();
}

TEST_F(VvrdRecordings, AV4l2CamerasImagesAreRecordedAsTheyCameOrEncoded) {
    // MJPEG: the camera's own images; YUYV: each frame encoded to JPEG.
    for (const std::string format : {"MJPG", "YUYV"}) {
        SCOPED_TRACE(format);
        json cfg = config(1.0);
        cfg["sources"][0]["input"] = std::string("v4l2:") + vvr::test::kFakeCamera;
        cfg["sources"][0]["capture"] = {
            {"width", 320}, {"height", 240}, {"formats", json::array({format})}};
        cfg["recordings"]["dir"] = path("rec-" + format);
        const int port = start_daemon(
            cfg, "v4l2.log", fake_camera_env("width=320;height=240;fps=25;formats=" + format));
        ASSERT_GT(port, 0) << daemon_->log();
        const json st = wait_for_segments(port, 2, scaled(30s));
        ASSERT_TRUE(st.contains("recording")) << st.dump() << daemon_->log();
        EXPECT_EQ(st["recording"]["state"], "recording");
        const json list = json::parse(http_get(port, "/api/recordings?source=cam", kOperator).body);
        ASSERT_GE(list["segments"].size(), 3u) << list.dump();
        const json& first = list["segments"][0];
        const json& second = list["segments"][1];
        // A frame of 40 ms each: every frame is a keyframe, so segments are 1 s.
        EXPECT_NEAR(first["to_ms"].get<double>() - first["from_ms"].get<double>(), 1000.0, 120.0)
            << first.dump();
        const auto clip = http_get(port,
                                   "/api/recordings/cam/clip.mkv?from=" +
                                       std::to_string(first["from_ms"].get<std::int64_t>()) +
                                       "&to=" + std::to_string(second["to_ms"].get<std::int64_t>()),
                                   kOperator);
        ASSERT_EQ(clip.status, 200) << clip.body.substr(0, 200);
        const std::string file = path("v4l2.mkv");
        std::ofstream(file, std::ios::binary) << clip.body;
        cv::VideoCapture in(file, cv::CAP_FFMPEG);
        int frames = 0;
        cv::Mat f;
        while (in.read(f)) {
            ++frames;
            EXPECT_EQ(f.size(), cv::Size(320, 240));
            cv::Scalar mean, spread;
            cv::meanStdDev(f, mean, spread);
            EXPECT_GT(spread[0], 5.0) << "frame " << frames << " is blank";
        }
        // Two seconds at 25 fps.
        EXPECT_GE(frames, 2 * 25 - 4);
        EXPECT_LE(frames, 2 * 25 + 4);
        daemon_->stop(SIGTERM, scaled(5s));
    }
}

TEST_F(VvrdRecordings, RecordingASourceWithoutEncodedVideoIsAConfigError) {
    json cfg = config(60.0);
    cfg["sources"][0]["input"] = "synthetic:left-box";
    std::ofstream(path("rec.json")) << cfg;
    DaemonProcess d(VVRD_EXE, std::vector<std::string>{"--config", path("rec.json")},
                    std::vector<std::string>{}, path("bad.log"));
    const auto code = d.wait(scaled(20s));
    ASSERT_TRUE(code);
    EXPECT_EQ(*code, 2);
    EXPECT_NE(d.log().find("/sources/0/record/enabled: synthetic:left-box gives no encoded video"),
              std::string::npos)
        << d.log();
}

}  // namespace
}  // namespace vvr::test::vvrd
