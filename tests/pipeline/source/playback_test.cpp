// Replay control: seeking sources, refill frames at once, pause, speed and
// cancellation.

#include <gtest/gtest.h>

#include <atomic>
#include <mutex>
#include <thread>
#include <vector>

#include <opencv2/core.hpp>

#include "vvr/pipeline/source/playback.hpp"
#include "vvr/pipeline/source/source.hpp"
#include "vvr/pipeline/volume/pipeline.hpp"

namespace {

using namespace vvr::pipeline;
using namespace std::chrono_literals;

std::unique_ptr<Source> scene(bool loop = false) {
    vvr::config::InputSettings settings;
    settings.loop = loop;
    auto s = open_synthetic_source("left-box", settings);
    EXPECT_TRUE(s) << (s ? "" : s.error().message);
    return std::move(s).value();
}

double diff(const cv::Mat& a, const cv::Mat& b) { return cv::norm(a, b, cv::NORM_L1); }

TEST(Seek, ASceneSeeksToTheFrameItWouldReachByReading) {
    auto reader = scene();
    cv::Mat at_300;
    for (int i = 0; i <= 300; ++i) {
        auto f = reader->next();
        ASSERT_TRUE(f && f->has_value());
        if (i == 300) at_300 = (*f)->colour;
    }
    auto seeker = scene();
    ASSERT_TRUE(seeker->info().seekable);
    ASSERT_EQ(seeker->info().pass_frames, 1000);
    ASSERT_TRUE(seeker->seek(300));
    auto f = seeker->next();
    ASSERT_TRUE(f && f->has_value());
    EXPECT_EQ((*f)->seq, 300);
    EXPECT_DOUBLE_EQ((*f)->timestamp_s, 12.0);
    EXPECT_EQ(diff((*f)->colour, at_300), 0.0);
    EXPECT_FALSE(seeker->seek(1000)) << "past the end";
    EXPECT_FALSE(seeker->seek(-1));
}

TEST(Seek, LoopingScenesKnowTheirPassLength) {
    auto s = scene(true);
    EXPECT_FALSE(s->info().frame_count);
    EXPECT_EQ(s->info().pass_frames, 1000);
}

TEST(Playback, RefillFramesComeAtOnceThenPlayPacesAtSpeed) {
    auto control = std::make_shared<PlaybackControl>(1.0);
    auto src = scene();
    ASSERT_TRUE(src->seek(100));
    PlaybackSource playback(std::move(src), control, 50);
    const auto t0 = Clock::now();
    for (int i = 0; i < 50; ++i) ASSERT_TRUE(playback.next());
    const auto refill = Clock::now() - t0;
    // Then 11 paced frames at 25 fps: 10 frame periods = 400 ms of media time.
    const auto t1 = Clock::now();
    for (int i = 0; i < 11; ++i) ASSERT_TRUE(playback.next());
    const auto paced = Clock::now() - t1;
    EXPECT_GE(paced, 390ms);
    EXPECT_LT(refill, 2s) << "the refill (2 s of media time) is not paced";

    control->set_speed(4.0);
    const auto t2 = Clock::now();
    for (int i = 0; i < 11; ++i) ASSERT_TRUE(playback.next());
    const auto fast = Clock::now() - t2;
    EXPECT_GE(fast, 95ms) << "four times faster: 100 ms";
    EXPECT_LT(fast, paced);
}

TEST(Playback, PauseHoldsFramesUntilResume) {
    auto control = std::make_shared<PlaybackControl>(1.0);
    PlaybackSource playback(scene(), control);
    ASSERT_TRUE(playback.next());
    control->pause();
    std::atomic<bool> got{false};
    std::thread reader([&] {
        auto f = playback.next();
        got = f && f->has_value();
    });
    std::this_thread::sleep_for(200ms);
    EXPECT_FALSE(got) << "no frame while paused";
    EXPECT_TRUE(control->paused());
    control->resume();
    reader.join();
    EXPECT_TRUE(got);
}

TEST(Playback, CancelEndsAWaitingStreamAndRearmLetsItPlay) {
    auto control = std::make_shared<PlaybackControl>(1.0);
    PlaybackSource playback(scene(), control);
    ASSERT_TRUE(playback.next()) << "the first frame goes at once";
    control->pause();
    std::optional<bool> ended;
    std::thread reader([&] {
        auto f = playback.next();
        ended = f && !f->has_value();
    });
    std::this_thread::sleep_for(50ms);
    control->cancel();
    reader.join();
    ASSERT_TRUE(ended);
    EXPECT_TRUE(*ended) << "a cancelled wait ends the stream";
    control->rearm();
    control->resume();
    auto f = playback.next();
    ASSERT_TRUE(f && f->has_value());
}

// The pipeline finishes frame t once it has frame t+1: a paused replay must
// hand over the frame after the position too, or the window stops short of it.
TEST(Playback, PausedAfterASeekTheFrameAfterTheWindowGoesTooThenNoMore) {
    auto control = std::make_shared<PlaybackControl>(1.0);
    control->pause();
    auto src = scene();
    ASSERT_TRUE(src->seek(101));
    PlaybackSource playback(std::move(src), control, 100);  // frames 101..200
    std::atomic<std::int64_t> last{-1};
    std::atomic<int> delivered{0};
    std::thread reader([&] {
        for (;;) {
            auto f = playback.next();
            if (!f || !f->has_value()) return;
            last = (*f)->seq;
            ++delivered;
        }
    });
    const auto deadline = Clock::now() + 10s;
    while (delivered < 101 && Clock::now() < deadline) std::this_thread::sleep_for(10ms);
    std::this_thread::sleep_for(300ms);
    EXPECT_EQ(delivered, 101) << "the window and the frame after it at once, then nothing";
    EXPECT_EQ(last, 201);
    control->cancel();
    reader.join();
}

// The same through a pipeline: the ring's newest complete brick ends at the
// position, while paused.
TEST(Playback, APausedSeekShowsTheWindowEndingAtThePosition) {
    auto control = std::make_shared<PlaybackControl>(1.0);
    control->pause();
    auto src = scene();
    ASSERT_TRUE(src->seek(101));
    PipelineOptions options;
    options.pipeline.brick_seconds = 1.0;  // 25 frames: the window is 4 bricks
    options.pipeline.flow.method = vvr::config::FlowMethod::hs;
    options.pipeline.flow.iterations = 5;
    auto pipe =
        Pipeline::create(std::make_unique<PlaybackSource>(std::move(src), control, 100), options);
    ASSERT_TRUE(pipe.ok());
    std::mutex mu;
    std::vector<BrickPtr> bricks;
    (*pipe)->start();
    std::thread reader([&] {
        while (auto b = (*pipe)->next_brick()) {
            std::lock_guard lock(mu);
            bricks.push_back(*b);
        }
    });
    const auto deadline = Clock::now() + 10s;
    const auto newest = [&] {
        std::lock_guard lock(mu);
        return bricks.empty() ? std::int64_t{-1} : bricks.back()->frames.back()->frame->seq;
    };
    while (newest() < 200 && Clock::now() < deadline) std::this_thread::sleep_for(20ms);
    std::this_thread::sleep_for(300ms);
    const std::vector<BrickPtr> seen = [&] {
        std::lock_guard lock(mu);
        return bricks;
    }();
    EXPECT_TRUE(control->paused());
    control->cancel();
    reader.join();
    (*pipe)->stop();
    ASSERT_EQ(seen.size(), 4u);
    EXPECT_EQ(seen.front()->frames.front()->frame->seq, 101);
    EXPECT_EQ(seen.back()->frames.back()->frame->seq, 200) << "the position is shown";
    EXPECT_FALSE(seen.back()->partial);
}

TEST(Playback, SpeedZeroIsAsFastAsPossible) {
    auto control = std::make_shared<PlaybackControl>(0.0);
    PlaybackSource playback(scene(), control);
    const auto t0 = Clock::now();
    for (int i = 0; i < 50; ++i) ASSERT_TRUE(playback.next());
    EXPECT_LT(Clock::now() - t0, 1900ms) << "50 frames are 2 s of media time";
}

}  // namespace
