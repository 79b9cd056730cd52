#pragma once

// The vvrd test fixture: a daemon started on a free loopback port with a
// small synthetic scene, and helpers to take its images (e2e tests).

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <thread>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "daemon_process.hpp"
#include "fake_camera.hpp"
#include "net_client.hpp"

namespace vvr::test::vvrd {

// What the tests use besides the fixture; `using namespace vvr::test::vvrd`
// brings these too.
namespace fs = std::filesystem;
using namespace std::chrono_literals;
using nlohmann::json;
using vvr::test::DaemonProcess;
using vvr::test::fake_camera_env;
using vvr::test::http_get;
using vvr::test::WsClient;

constexpr int kWidth = 480;
constexpr int kHeight = 360;

// Small images and 1 s bricks keep the tests quick; the live edge at 4 Hz. Test
// clients answer pings only while they read: a long keepalive spares those
// that wait on another client for a while.
inline const char* kConfig = R"({
  "server": {"port": 0, "max_message_bytes": 1024, "keepalive_s": 120},
  "stream": {"live_edge_hz": 4},
  "sources": [{"id": "test", "input": "synthetic:left-box"}],
  "pipeline": {"brick_seconds": 1.0},
  "render": {"width": 480, "height": 360, "bricks": 4}
})";

// A config whose one source, "cam", is the fake camera at 320x240 (its
// default device), "no-signal" after `no_signal_s` without a frame.
inline json camera_config(double no_signal_s) {
    const json cam = {{"id", "cam"},
                      {"input", std::string("v4l2:") + vvr::test::kFakeCamera},
                      {"capture", {{"width", 320}, {"height", 240}, {"no_signal_s", no_signal_s}}}};
    return {{"server", {{"port", 0}}},
            {"sources", json::array({cam})},
            {"render", {{"width", 480}, {"height", 360}, {"bricks", 4}}}};
}

// Sanitizer builds run several times slower; their test presets say by how
// much (VVR_TEST_TIME_SCALE), and time limits stretch by that factor.
inline double time_scale() {
    const char* s = std::getenv("VVR_TEST_TIME_SCALE");
    return s && std::atof(s) >= 1.0 ? std::atof(s) : 1.0;
}

inline std::chrono::milliseconds scaled(std::chrono::milliseconds t) {
    return std::chrono::milliseconds(
        static_cast<long>(static_cast<double>(t.count()) * time_scale()));
}

inline cv::Mat decode(const std::string& bytes) {
    std::vector<unsigned char> buf(bytes.begin(), bytes.end());
    return cv::imdecode(buf, cv::IMREAD_COLOR);
}

inline double mean_abs_diff(const cv::Mat& a, const cv::Mat& b) {
    cv::Mat d;
    cv::absdiff(a, b, d);
    const cv::Scalar m = cv::mean(d);
    return (m[0] + m[1] + m[2]) / 3.0;
}

// A source's entry in /api/status; state "missing" when it has none.
inline json source_status(int port, const std::string& id) {
    const json st = json::parse(http_get(port, "/api/status").body);
    for (const json& s : st.at("sources")) {
        if (s.at("id") == id) return s;
    }
    return {{"id", id}, {"state", "missing"}};  // readable in a failure message
}

// Polls the source's status until `done` says so or `limit` passes; the last status.
inline json wait_for_status(int port, const std::string& id, std::chrono::milliseconds limit,
                            const std::function<bool(const json&)>& done) {
    const auto deadline = vvr::test::Clock::now() + limit;
    json st = source_status(port, id);
    const auto finished = [&] { return st["state"] != "missing" && done(st); };
    while (!finished() && vvr::test::Clock::now() < deadline) {
        std::this_thread::sleep_for(50ms);
        st = source_status(port, id);
    }
    return st;
}

struct Image {
    json meta;
    cv::Mat pixels;
};

class Vvrd : public ::testing::Test {
  protected:
    void SetUp() override {
        dir_ = fs::temp_directory_path() /
               (std::string("vvrd_test_") +
                ::testing::UnitTest::GetInstance()->current_test_info()->name());
        fs::remove_all(dir_);
        fs::create_directories(dir_);
        std::ofstream(path("vvrd.json")) << kConfig;
    }
    void TearDown() override {
        if (HasFailure() && daemon_)
            std::cerr << "vvrd log (" << path("vvrd.log") << "):\n" << daemon_->log();
        daemon_.reset();
        fs::remove_all(dir_);
    }

    std::string path(const std::string& name) const { return (dir_ / name).string(); }

    // Starts vvrd with the test config and these extra arguments; the port.
    int start(std::vector<std::string> args = {}, std::vector<std::string> env = {}) {
        args.insert(args.begin(), {"--config", path("vvrd.json"), "--log-level", "debug"});
        daemon_ = std::make_unique<DaemonProcess>(VVRD_EXE, args, env, path("vvrd.log"));
        const auto url = daemon_->wait_for_url();
        if (!url) {
            ADD_FAILURE() << "vvrd printed no URL";
            return 0;
        }
        EXPECT_EQ(url->rfind("http://127.0.0.1:", 0), 0u) << *url;
        return DaemonProcess::port_of(*url);
    }

    // The next text message of `type`, skipping others (status, images).
    static std::optional<json> next_of_type(WsClient& ws, const std::string& type,
                                            std::chrono::milliseconds timeout = 20s) {
        const auto deadline = vvr::test::Clock::now() + timeout;
        while (vvr::test::Clock::now() < deadline) {
            auto m = ws.receive(std::chrono::duration_cast<std::chrono::milliseconds>(
                deadline - vvr::test::Clock::now()));
            if (!m) return std::nullopt;
            if (m->binary) continue;
            json j = json::parse(m->data);
            if (j["type"] == type) return j;
        }
        return std::nullopt;
    }

    // The next image: its metadata and the JPEG message right after it.
    static std::optional<Image> next_image(WsClient& ws, std::chrono::milliseconds timeout = 20s) {
        auto meta = next_of_type(ws, "image", timeout);
        if (!meta) return std::nullopt;
        auto jpeg = ws.receive(timeout);
        EXPECT_TRUE(jpeg && jpeg->binary) << "an image message is followed by its JPEG";
        if (!jpeg || !jpeg->binary) return std::nullopt;
        EXPECT_EQ(jpeg->data.size(), (*meta)["bytes"].get<std::size_t>());
        return Image{*meta, decode(jpeg->data)};
    }

    static std::optional<Image> next_image_where(WsClient& ws, auto predicate,
                                                 std::chrono::milliseconds timeout = 30s) {
        const auto deadline = vvr::test::Clock::now() + timeout;
        while (vvr::test::Clock::now() < deadline) {
            auto img = next_image(ws, scaled(20s));
            if (!img) return std::nullopt;
            if (predicate(img->meta)) return img;
        }
        return std::nullopt;
    }

    // The image the daemon settles on: the last full-size one before it has been quiet for
    // `quiet` (paused, nothing animates; hatching strokes arrive in a few images; frames read
    // before a pause still reach the ring, under a sanitizer long after the ack), waiting up to
    // `first` for the first. Times are scaled; none when no full-size image came.
    static std::optional<Image> settled(WsClient& ws, std::chrono::milliseconds quiet = 2000ms,
                                        std::chrono::milliseconds first = 30s,
                                        std::optional<Image> last = std::nullopt) {
        const auto deadline = vvr::test::Clock::now() + scaled(90s);
        while (vvr::test::Clock::now() < deadline) {
            auto img = next_image(ws, last ? scaled(quiet) : scaled(first));
            if (!img) break;
            if (!img->meta["preview"].get<bool>()) last = std::move(img);
        }
        return last;
    }

    // SIGTERM: the daemon must exit with 0 within `limit` (scaled).
    void expect_stops_within(std::chrono::milliseconds limit) {
        std::chrono::milliseconds took{};
        const auto rc = daemon_->stop(SIGTERM, scaled(15s), &took);
        ASSERT_TRUE(rc) << "vvrd did not stop";
        EXPECT_EQ(*rc, 0);
        EXPECT_LT(took.count(), scaled(limit).count()) << "stopped after " << took.count() << " ms";
    }

    fs::path dir_;
    std::unique_ptr<DaemonProcess> daemon_;
};

}  // namespace vvr::test::vvrd
