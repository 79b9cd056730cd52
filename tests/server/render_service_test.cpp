// The render thread's handling of failures: a source whose images cannot be
// made is in error with the reason and is tried again with a backoff, never
// in a tight loop, while other sources go on.

#include "vvr/server/render_service.hpp"

#include <sys/resource.h>

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <thread>

#include "../render/render_test_support.hpp"
#include "vvr/render/time_labels.hpp"

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

namespace vvr::server {
namespace {

using namespace std::chrono_literals;

std::unique_ptr<RenderService> start_service(const config::RenderSettings& render,
                                             std::atomic<int>& images) {
    auto service = RenderService::start({"good", "bad"}, render, config::StreamSettings{}, {},
                                        [&images](std::size_t) { ++images; });
    EXPECT_TRUE(service.ok()) << (service.ok() ? "" : service.error().message);
    return service.ok() ? std::move(service).value() : nullptr;
}

pipeline::BrickPtr brick(std::int64_t index, cv::Size size) {
    return render::testing::make_brick(
        index, 5, size, [](std::int64_t, int x, int) -> std::uint8_t { return x < 8 ? 220 : 10; });
}

// A ring the GPU cannot hold (wider than its largest texture) for one
// source; the other source's images go on.
TEST(RenderService, ASourceWhoseRingCannotBeMadeIsInErrorAndBacksOff) {
    config::RenderSettings render;
    render.width = 160;
    render.height = 120;
    render.bricks = 2;
    std::atomic<int> images{0};
    auto service = start_service(render, images);
    ASSERT_TRUE(service);
    const cv::Size fine(32, 24);
    const cv::Size huge(70000, 2);  // beyond any GPU's 3D texture width
    service->begin_stream(0, {1, fine, 5, 25.0});
    service->begin_stream(1, {1, huge, 5, 25.0});
    service->watch(0, +1);
    service->watch(1, +1);
    const auto t0 = std::chrono::steady_clock::now();
    for (int i = 0; i < 40; ++i) {  // a brick every 50 ms for both, for 2 s
        service->submit(0, 1, brick(i, fine), 0);
        service->submit(1, 1, brick(i, huge), 0);
        std::this_thread::sleep_for(50ms);
    }
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const RenderStats good = service->stats(0);
    const RenderStats bad = service->stats(1);
    EXPECT_GE(good.images, 5u) << "the other source goes on";
    EXPECT_TRUE(good.error.empty()) << good.error;
    EXPECT_EQ(bad.images, 0u);
    EXPECT_NE(bad.error.find("GPU ring"), std::string::npos) << bad.error;
    // 40 bricks in about 2 s: with the backoff (0.5 s, doubling) only a few tries.
    EXPECT_GE(bad.failures, 1u);
    EXPECT_LE(bad.failures, 4u) << "tries in " << seconds << " s";
    EXPECT_FALSE(service->latest(1));
    EXPECT_TRUE(service->latest(0));
    // What the source costs: its ring of 3 bricks of 5 frames (R8G8 volume,
    // 3 · 5 / 5 + 1 colour layers), and the packed frames of the 3 resident bricks.
    EXPECT_EQ(good.gpu_bytes, 32u * 24u * (2u * 15u + 4u * 4u));
    EXPECT_GT(good.frame_bytes, 15u * 32u * 24u / 4u) << "at least the grey of 15 frames";
    EXPECT_LT(good.frame_bytes, 15u * 32u * 24u * 8u) << "not the full frames";
    EXPECT_EQ(bad.gpu_bytes, 0u) << "no ring";
}

// Images of a size the GPU cannot render: every render fails; it is tried
// again after a backoff, not at every new brick.
TEST(RenderService, AFailingRenderIsTriedAgainWithBackoff) {
    config::RenderSettings render;
    render.width = 70000;  // beyond any GPU's framebuffer
    render.height = 8;
    render.bricks = 2;
    std::atomic<int> images{0};
    auto service = start_service(render, images);
    ASSERT_TRUE(service);
    const cv::Size size(32, 24);
    service->begin_stream(0, {1, size, 5, 25.0});
    service->watch(0, +1);
    for (int i = 0; i < 40; ++i) {
        service->submit(0, 1, brick(i, size), 0);
        std::this_thread::sleep_for(50ms);
    }
    const RenderStats s = service->stats(0);
    EXPECT_EQ(s.images, 0u);
    EXPECT_NE(s.error.find("render"), std::string::npos) << s.error;
    EXPECT_GE(s.failures, 1u);
    EXPECT_LE(s.failures, 4u);
    EXPECT_EQ(images.load(), 0);
}

// A source that gets no new brick (paused, ended) and fails to render is
// still tried again with the backoff, and the render thread sleeps between
// the tries: it once marked a failed image as rendered, so nothing was due
// and it woke at the past retry time over and over, using a whole core.
TEST(RenderService, AFailedRenderOfAStillRingIsRetriedAndTheThreadSleepsMeanwhile) {
    config::RenderSettings render;
    render.width = 70000;  // beyond any GPU's framebuffer
    render.height = 8;
    render.bricks = 2;
    std::atomic<int> images{0};
    auto service = start_service(render, images);
    ASSERT_TRUE(service);
    const cv::Size size(32, 24);
    service->begin_stream(0, {1, size, 5, 25.0});
    service->watch(0, +1);
    service->submit(0, 1, brick(0, size), 0);  // one brick, then nothing
    const auto cpu_seconds = [] {
        rusage u{};
        getrusage(RUSAGE_SELF, &u);
        return static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
               static_cast<double>(u.ru_utime.tv_usec + u.ru_stime.tv_usec) * 1e-6;
    };
    for (int i = 0; i < 100 && service->stats(0).failures == 0; ++i) {
        std::this_thread::sleep_for(50ms);
    }
    ASSERT_EQ(service->stats(0).failures, 1u) << "the first try";
    const double cpu0 = cpu_seconds();
    std::this_thread::sleep_for(2500ms);  // retries 0.5 s and 1.5 s after it; the next at 3.5 s
    const double cpu = cpu_seconds() - cpu0;
    const RenderStats s = service->stats(0);
    EXPECT_GE(s.failures, 3u) << "tried again without a new brick";
    EXPECT_LE(s.failures, 4u) << "with the backoff";
    EXPECT_NE(s.error.find("render"), std::string::npos) << s.error;
    EXPECT_LT(cpu, 1.0) << "CPU seconds in 2.5 s while backing off (a busy loop takes ~2.5)";
}

// Each image's metadata carries its time labels in the sent image's pixels:
// media time for files and scenes, the wall clock for live sources.
TEST(RenderService, TheImageMetadataCarriesTheTimeLabels) {
    config::RenderSettings render;
    render.width = 320;
    render.height = 240;
    render.bricks = 2;
    std::atomic<int> images{0};
    auto service = start_service(render, images);
    ASSERT_TRUE(service);
    const cv::Size size(32, 24);
    service->begin_stream(0, {1, size, 5, 25.0});
    service->begin_stream(1, {1, size, 5, 25.0, true});  // a camera
    service->watch(0, +1);
    service->watch(1, +1);
    for (int i = 0; i < 4; ++i) {
        service->submit(0, 1, brick(i, size), 0);
        service->submit(1, 1, brick(i, size), 0);
    }
    const auto labelled = [&](std::size_t source) {
        for (int i = 0; i < 200; ++i) {
            if (auto img = service->latest(source)) {
                nlohmann::json meta = nlohmann::json::parse(img->metadata);
                if (meta["newest_frame"] == 19) return meta;
            }
            std::this_thread::sleep_for(20ms);
        }
        return nlohmann::json();
    };
    const nlohmann::json media = labelled(0);
    ASSERT_TRUE(media.is_object()) << "no image of frames up to 19";
    EXPECT_EQ(media["frames"], nlohmann::json::array({10, 20})) << "k·m frames ending at 19";
    ASSERT_TRUE(media["labels"].is_array()) << media.dump();
    ASSERT_FALSE(media["labels"].empty()) << media.dump();
    EXPECT_EQ(media["labels"][0]["frame"], 19) << "the newest comes first";
    EXPECT_EQ(media["labels"][0]["text"], "00:00.8");  // frame 19 at 25 fps
    for (const auto& l : media["labels"]) {
        const auto f = l["frame"].get<std::int64_t>();
        EXPECT_TRUE(f == 19 || f % 5 == 0) << "the newest or a brick's first frame: " << l;
        EXPECT_GE(f, 10);
        EXPECT_EQ(l["text"], render::format_media_time(static_cast<double>(f) / 25.0));
        EXPECT_GE(l["x"].get<double>(), 0.0);
        EXPECT_LT(l["x"].get<double>(), 320.0);
        EXPECT_GE(l["y"].get<double>(), 0.0);
        EXPECT_LT(l["y"].get<double>(), 240.0);
    }
    EXPECT_GT(media["label_px"].get<double>(), 0.0);
    const nlohmann::json live = labelled(1);
    ASSERT_TRUE(live.is_object());
    ASSERT_FALSE(live["labels"].empty()) << live.dump();
    const std::string text = live["labels"][0]["text"];
    ASSERT_EQ(text.size(), 8u) << text;  // hh:mm:ss, today
    EXPECT_EQ(text[2], ':');
    EXPECT_EQ(text[5], ':');
}

}  // namespace
}  // namespace vvr::server

namespace vvr::server {
namespace {

// A wall watches: every source gets a tile at the tile size, with its newest
// frame, at most tile_hz a second, and no full image while no viewer watches.
TEST(RenderService, WallTilesComeSmallAtTheirRateWithTheNewestFrame) {
    config::RenderSettings render;
    render.width = 320;
    render.height = 240;
    render.bricks = 2;
    config::StreamSettings stream;
    stream.tile_width = 96;
    stream.tile_height = 72;
    stream.tile_hz = 4.0;
    std::atomic<int> images{0};
    auto started =
        RenderService::start({"a", "b"}, render, stream, {}, [&images](std::size_t) { ++images; });
    ASSERT_TRUE(started.ok()) << started.error().message;
    auto service = std::move(started).value();
    const cv::Size size(32, 24);
    service->begin_stream(0, {1, size, 5, 25.0});
    service->begin_stream(1, {1, size, 5, 25.0});
    service->watch_tiles(+1);
    const auto t0 = std::chrono::steady_clock::now();
    for (int i = 0; i < 40; ++i) {  // a brick every 50 ms, for 2 s
        service->submit(0, 1, brick(i, size), 0);
        service->submit(1, 1, brick(i, size), 0);
        std::this_thread::sleep_for(50ms);
    }
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    for (std::size_t s = 0; s < 2; ++s) {
        const StreamImagePtr tile = service->latest_tile(s);
        ASSERT_TRUE(tile) << "source " << s;
        EXPECT_EQ(tile->width, 96);
        EXPECT_EQ(tile->height, 72);
        const cv::Mat horseshoe = cv::imdecode(tile->jpeg, cv::IMREAD_COLOR);
        EXPECT_EQ(horseshoe.size(), cv::Size(96, 72));
        const cv::Mat frame = cv::imdecode(tile->frame_jpeg, cv::IMREAD_COLOR);
        EXPECT_EQ(frame.size(), size) << "the newest frame, no larger than the tile";
        const auto meta = nlohmann::json::parse(tile->metadata);
        EXPECT_EQ(meta["type"], "tile");
        EXPECT_EQ(meta["source"], s == 0 ? "a" : "b");
        EXPECT_GE(meta["newest_frame"].get<int>(), 5);
        const RenderStats stats = service->stats(s);
        EXPECT_GE(stats.tile_images, 2u) << "source " << s;
        // At most 4 a second, and one at the start.
        EXPECT_LE(static_cast<double>(stats.tile_images), 4.0 * seconds + 1.0) << "source " << s;
        EXPECT_EQ(stats.images, 0u) << "no viewer, no full image";
        EXPECT_FALSE(service->latest(s));
    }
    // The wall closes: no more tiles.
    service->watch_tiles(-1);
    std::this_thread::sleep_for(300ms);
    const auto before = service->stats(0).tile_images;
    for (int i = 40; i < 50; ++i) {
        service->submit(0, 1, brick(i, size), 0);
        std::this_thread::sleep_for(50ms);
    }
    EXPECT_EQ(service->stats(0).tile_images, before);
}

}  // namespace
}  // namespace vvr::server
