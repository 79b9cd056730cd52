// Network cameras (network.hpp) against real servers on loopback: GStreamer's
// RTSP server sending H.264, an HTTP MJPEG server, one that never answers.

#include <gtest/gtest.h>

#include <chrono>
#include <fstream>

#include <opencv2/imgproc.hpp>

#include "stream_servers.hpp"
#include "vvr/pipeline/source/network.hpp"

namespace vvr::pipeline {
namespace {

using namespace std::chrono_literals;
using test::MjpegServer;
using test::RtspServer;
using Steady = std::chrono::steady_clock;

// Two seconds of a rotating textured disc: every frame differs from the next.
std::vector<cv::Mat> scene_frames() {
    return test::scene_frames("rotate?width=320&height=240&fps=25&seconds=2");
}

double unix_now() {
    return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch())
        .count();
}

// The scene frame a received one matches best, and the mean absolute grey difference to it.
std::pair<int, double> best_match(const cv::Mat& received, const std::vector<cv::Mat>& scene) {
    cv::Mat grey;
    cv::cvtColor(received, grey, cv::COLOR_BGR2GRAY);
    std::pair<int, double> best{-1, 1e9};
    for (std::size_t i = 0; i < scene.size(); ++i) {
        cv::Mat s;
        cv::cvtColor(scene[i], s, cv::COLOR_BGR2GRAY);
        const double mad = cv::mean(cv::abs(s - grey) + cv::abs(grey - s))[0];
        if (mad < best.second) best = {static_cast<int>(i), mad};
    }
    return best;
}

config::InputSettings quick() {
    config::InputSettings s;
    s.network.open_timeout_s = 10.0;
    s.network.read_timeout_s = 3.0;
    return s;
}

// Reads `n` frames and checks them against the scene: each close to one of
// its frames (within codec noise), in the scene's order, stamped with a
// capture time near now.
void expect_scene(Source& source, const std::vector<cv::Mat>& scene, int n, double max_mad) {
    int previous = -1;
    int in_order = 0;
    double last_time = 0.0;
    for (int i = 0; i < n; ++i) {
        auto frame = source.next();
        ASSERT_TRUE(frame) << frame.error().message;
        ASSERT_TRUE(frame->has_value()) << "the stream ended at frame " << i;
        const Frame& f = **frame;
        EXPECT_EQ(f.seq, i);
        ASSERT_EQ(f.colour.size(), scene[0].size());
        const auto [index, mad] = best_match(f.colour, scene);
        EXPECT_LT(mad, max_mad) << "frame " << i << " is like no frame of the scene";
        if (previous >= 0 && index == (previous + 1) % static_cast<int>(scene.size())) ++in_order;
        previous = index;
        EXPECT_NEAR(f.timestamp_s, unix_now(), 5.0) << "frame " << i;
        EXPECT_GE(f.timestamp_s, last_time) << "frame " << i;
        last_time = f.timestamp_s;
    }
    EXPECT_GE(in_order, n * 8 / 10) << "frames out of the scene's order";
}

// Reads until the stream ends or fails, or `limit` passes: the last result.
Result<std::optional<Frame>> read_to_end(Source& source, std::chrono::seconds limit = 10s) {
    const auto t0 = Steady::now();
    Result<std::optional<Frame>> frame = std::optional<Frame>{};
    do {
        frame = source.next();
    } while (frame && frame->has_value() && Steady::now() - t0 < limit);
    return frame;
}

TEST(NetworkInput, UrlsAreRecognisedAndTheirPasswordsMasked) {
    EXPECT_TRUE(is_network_input("rtsp://cam/live"));
    EXPECT_TRUE(is_network_input("RTSPS://cam/live"));
    EXPECT_TRUE(is_network_input("http://cam/video.mjpg"));
    EXPECT_TRUE(is_network_input("https://cam/video.mjpg"));
    EXPECT_FALSE(is_network_input("file:///x.mp4"));
    EXPECT_FALSE(is_network_input("clips/rtsp.mp4"));
    EXPECT_FALSE(is_network_input("synthetic:fall"));

    EXPECT_EQ(mask_url("rtsp://admin:s3cret@cam:554/live"), "rtsp://admin:***@cam:554/live");
    EXPECT_EQ(mask_url("rtsp://admin:p@ss@cam/live?x=a@b"), "rtsp://admin:***@cam/live?x=a@b");
    EXPECT_EQ(mask_url("rtsp://admin@cam/live"), "rtsp://admin@cam/live");
    EXPECT_EQ(mask_url("http://cam/video.mjpg"), "http://cam/video.mjpg");
    EXPECT_EQ(display_input("rtsp://u:pw@cam/x"), "rtsp://u:***@cam/x");
    EXPECT_EQ(display_input("clips/a:b@c.mp4"), "clips/a:b@c.mp4");
}

TEST(NetworkInput, BadUrlsAreRefusedByName) {
    config::NetworkSettings s;
    EXPECT_TRUE(check_network_input("rtsp://cam/live", s));
    const auto message = [&](std::string_view url) {
        Status st = check_network_input(url, s);
        return st ? std::string() : st.error().message;
    };
    EXPECT_NE(message("rtsp:///live").find("no host"), std::string::npos);
    EXPECT_NE(message("rtsp://cam/my live").find("space"), std::string::npos);
    s.password_file = "/etc/vvr/cam.password";
    EXPECT_NE(message("rtsp://cam/live").find("needs a user in the URL"), std::string::npos);
    const std::string both = message("rtsp://admin:pw@cam/live");
    EXPECT_NE(both.find("keep one"), std::string::npos);
    EXPECT_EQ(both.find("pw@"), std::string::npos) << both;
    EXPECT_TRUE(check_network_input("rtsp://admin@cam/live", s));
    // Live inputs are checked by kind.
    config::InputSettings input;
    EXPECT_TRUE(is_live_input("rtsp://cam/live"));
    EXPECT_TRUE(is_live_input("v4l2:/dev/video0"));
    EXPECT_FALSE(is_live_input("clip.mp4"));
    EXPECT_FALSE(check_live_input("rtsp:///live", input));
}

TEST(NetworkCamera, AnRtspStreamDeliversTheScenesFramesLive) {
    const auto scene = scene_frames();
    RtspServer server(scene);
    ASSERT_TRUE(server.start());
    auto source = open_network_source(server.url(), quick());
    ASSERT_TRUE(source) << source.error().message;
    const SourceInfo& info = (*source)->info();
    EXPECT_EQ(info.name, server.url());
    EXPECT_EQ(info.width, 320);
    EXPECT_EQ(info.height, 240);
    EXPECT_NEAR(info.fps, 25.0, 0.5);
    EXPECT_TRUE(info.live);
    EXPECT_FALSE(info.seekable);
    // Paced by the server like a camera: 50 frames take about 2 s.
    const auto t0 = Steady::now();
    expect_scene(**source, scene, 50, 8.0);
    EXPECT_GT(Steady::now() - t0, 1500ms);
}

TEST(NetworkCamera, RtspOverUdpToo) {
    const auto scene = scene_frames();
    RtspServer server(scene);
    ASSERT_TRUE(server.start());
    auto settings = quick();
    settings.network.transport = config::NetworkTransport::udp;
    auto source = open_network_source(server.url(), settings);
    ASSERT_TRUE(source) << source.error().message;
    expect_scene(**source, scene, 25, 8.0);
}

TEST(NetworkCamera, ProbeSaysWhatTheStreamOffers) {
    RtspServer server(scene_frames());
    ASSERT_TRUE(server.start());
    auto probe = probe_stream(server.url(), quick().network);
    ASSERT_TRUE(probe) << probe.error().message;
    EXPECT_EQ(probe->url, server.url());
    EXPECT_EQ(probe->format, "rtsp");
    EXPECT_EQ(probe->codec, "h264");
    EXPECT_EQ(probe->width, 320);
    EXPECT_EQ(probe->height, 240);
    EXPECT_NEAR(probe->fps, 25.0, 0.5);
    EXPECT_NE(probe->decoder.find("h264"), std::string::npos);
}

TEST(NetworkCamera, AWrongPasswordIsAClearErrorThatNeverShowsIt) {
    const auto scene = scene_frames();
    // A password that must be percent-encoded in the URL.
    RtspServer server(scene, 25, "viewer", "r@ight one:%/");
    ASSERT_TRUE(server.start());
    const std::string file = ::testing::TempDir() + "/vvr_camera.password";
    auto settings = quick();
    settings.network.password_file = file;

    std::ofstream(file) << "wrong-one\n";
    auto refused = open_network_source(server.url("viewer"), settings);
    ASSERT_FALSE(refused);
    const std::string& message = refused.error().message;
    EXPECT_EQ(refused.error().kind, ErrorKind::usage) << message;
    EXPECT_NE(message.find(server.url("viewer")), std::string::npos) << message;
    EXPECT_NE(message.find("access refused"), std::string::npos) << message;
    EXPECT_EQ(message.find("wrong-one"), std::string::npos) << message;

    // The password in the URL is masked in the error too.
    auto in_url = open_network_source(server.url("viewer:wrong-one"), quick());
    ASSERT_FALSE(in_url);
    EXPECT_NE(in_url.error().message.find(server.url("viewer:***")), std::string::npos)
        << in_url.error().message;
    EXPECT_EQ(in_url.error().message.find("wrong-one"), std::string::npos);

    std::ofstream(file) << "r@ight one:%/\n";
    auto admitted = open_network_source(server.url("viewer"), settings);
    ASSERT_TRUE(admitted) << admitted.error().message;
    EXPECT_EQ((*admitted)->info().name, server.url("viewer"));
    expect_scene(**admitted, scene, 10, 8.0);
}

TEST(NetworkCamera, AServerThatNeverAnswersTimesOut) {
    // A socket that listens (the kernel accepts) but never says a word.
    const auto [fd, listening] = test::listen_loopback();
    const std::string port = std::to_string(listening);
    for (const std::string& url :
         {"rtsp://127.0.0.1:" + port + "/live", "http://127.0.0.1:" + port + "/video.mjpg"}) {
        config::InputSettings settings;
        settings.network.open_timeout_s = 1.0;
        const auto t0 = Steady::now();
        auto source = open_network_source(url, settings);
        const auto took = Steady::now() - t0;
        ASSERT_FALSE(source) << url;
        EXPECT_EQ(source.error().kind, ErrorKind::input);
        EXPECT_NE(source.error().message.find(url + ": no answer within 1 s"), std::string::npos)
            << source.error().message;
        EXPECT_GE(took, 900ms) << url;
        EXPECT_LT(took, 3s) << url;
    }
    ::close(fd);
}

TEST(NetworkCamera, AStoppedServerEndsTheStreamWithItsReason) {
    RtspServer server(scene_frames());
    ASSERT_TRUE(server.start());
    auto settings = quick();
    settings.network.read_timeout_s = 2.0;
    auto source = open_network_source(server.url(), settings);
    ASSERT_TRUE(source) << source.error().message;
    for (int i = 0; i < 5; ++i) ASSERT_TRUE((*source)->next());
    server.stop();
    const auto t0 = Steady::now();
    const auto frame = read_to_end(**source);
    ASSERT_FALSE(frame) << "frames went on after the server stopped";
    EXPECT_NE(frame.error().message.find(server.url()), std::string::npos) << frame.error().message;
    EXPECT_LT(Steady::now() - t0, 4s);
}

TEST(NetworkCamera, AnHttpMjpegStreamDeliversTheScenesFrames) {
    const auto scene = scene_frames();
    MjpegServer server(scene);
    auto source = open_network_source(server.url(), quick());
    ASSERT_TRUE(source) << source.error().message;
    EXPECT_EQ((*source)->info().width, 320);
    EXPECT_TRUE((*source)->info().live);
    expect_scene(**source, scene, 30, 4.0);

    // A path the server does not have is an error naming the URL.
    auto missing = open_network_source(
        "http://127.0.0.1:" + std::to_string(server.port()) + "/nothing", quick());
    ASSERT_FALSE(missing);
    EXPECT_NE(missing.error().message.find("/nothing"), std::string::npos);
}

TEST(NetworkCamera, AFrozenServerIsNoSignalAfterTheReadTimeout) {
    RtspServer server(scene_frames());
    ASSERT_TRUE(server.start());
    auto settings = quick();
    settings.network.read_timeout_s = 1.5;
    auto source = open_network_source(server.url(), settings);
    ASSERT_TRUE(source) << source.error().message;
    ASSERT_TRUE((*source)->next());
    server.freeze();  // the connection stays open; nothing comes
    const auto t0 = Steady::now();
    const auto frame = read_to_end(**source);
    const auto took = Steady::now() - t0;
    ASSERT_FALSE(frame);
    EXPECT_EQ(frame.error().kind, ErrorKind::no_signal) << frame.error().message;
    EXPECT_NE(frame.error().message.find(server.url() + ": no frame for 1.5 s"), std::string::npos)
        << frame.error().message;
    EXPECT_GE(took, 1s);
    EXPECT_LT(took, 4s);
}

TEST(NetworkCamera, AStopRequestEndsAWaitForFrames) {
    RtspServer server(scene_frames());
    ASSERT_TRUE(server.start());
    auto settings = quick();
    settings.network.read_timeout_s = 30.0;
    auto source = open_network_source(server.url(), settings);
    ASSERT_TRUE(source) << source.error().message;
    server.freeze();
    std::atomic<bool> stop{false};
    std::thread stopper([&] {
        std::this_thread::sleep_for(300ms);
        stop = true;
    });
    SourceStopScope scope(stop);
    const auto t0 = Steady::now();
    const auto frame = read_to_end(**source, 60s);
    stopper.join();
    ASSERT_TRUE(frame) << frame.error().message;  // a clean end, not an error
    EXPECT_LT(Steady::now() - t0, 3s);
}

}  // namespace
}  // namespace vvr::pipeline
