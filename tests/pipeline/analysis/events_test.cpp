// The event detector on fields drawn by hand: one figure's box in the moving
// field, walking in, standing and shuffling, walking out. What the detector
// tells about it, phase by phase.

#include <cmath>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "vvr/pipeline/analysis/event_score.hpp"
#include "vvr/pipeline/analysis/events.hpp"

namespace vvr::pipeline {
namespace {

const cv::Size kSize(320, 240);
constexpr double kFps = 25.0;

// Frame t of a figure 30×90 px whose left edge is at `x(t)`.
EventFrame frame_at(std::int64_t t, int x) {
    EventFrame f;
    f.index = t;
    f.t = static_cast<double>(t) / kFps;
    f.colour = cv::Mat(kSize, CV_8UC3, cv::Scalar(90, 90, 90));
    f.grey = cv::Mat(kSize, CV_8UC1, cv::Scalar(90));
    f.moving = cv::Mat::zeros(kSize, CV_8UC1);
    f.stationary = cv::Mat::zeros(kSize, CV_8UC1);
    const cv::Rect body = cv::Rect(x, 120, 30, 90) & cv::Rect({}, kSize);
    if (body.area() > 0) {
        f.moving(body).setTo(255);
        f.colour(body).setTo(cv::Scalar(40, 40, 200));
        f.grey(body).setTo(60);
    }
    return f;
}

struct Told {
    EventPhase phase;
    Event event;
    std::int64_t frame;
};

// In from the left (4 px a frame), still for 4 s, shuffling right 1 px every
// 5 frames for 6 s (5 px/s: still to the rule, but 30 px in all), then out on
// the right.
std::vector<Told> shuffle_story() {
    EventDetector detector({}, 5.0, kSize, kSize, kFps, "cam");
    std::vector<Told> told;
    std::int64_t t = 0;
    const auto step = [&](int x) {
        for (EventUpdate& u : detector.update(frame_at(t, x))) {
            told.push_back({u.phase, std::move(u.event), t});
        }
        ++t;
    };
    for (int x = -30; x < 100; x += 4) step(x);
    for (int i = 0; i < 100; ++i) step(100);
    for (int i = 0; i < 150; ++i) step(100 + i / 5);
    for (int x = 130; x < 360; x += 4) step(x);
    for (int i = 0; i < 25; ++i) step(1000);  // out of view
    return told;
}

TEST(EventDetector, AShufflingStopIsUpdatedAsItsBoxMovesAndClosedWhenItWalksOff) {
    const std::vector<Told> told = shuffle_story();
    std::vector<const Told*> stopped;
    for (const Told& u : told) {
        if (u.event.type == EventType::stopped) stopped.push_back(&u);
    }
    ASSERT_GE(stopped.size(), 3u);
    EXPECT_EQ(stopped.front()->phase, EventPhase::opened);
    EXPECT_EQ(stopped.back()->phase, EventPhase::closed);
    const Event& first = stopped.front()->event;
    EXPECT_TRUE(first.open());
    // Still from about frame 33 (4 s of it): the stop starts there.
    EXPECT_NEAR(first.start_s, 33 / kFps, 0.8);
    EXPECT_NEAR(first.bbox.x, 100, 2);
    int updates = 0;
    int x = first.bbox.x;
    for (std::size_t i = 1; i + 1 < stopped.size(); ++i) {
        const Told& u = *stopped[i];
        ASSERT_EQ(u.phase, EventPhase::updated);
        ++updates;
        EXPECT_EQ(u.event.id, first.id);
        EXPECT_TRUE(u.event.open());
        EXPECT_EQ(u.event.start_s, first.start_s);
        // Told again only when it has moved: each box overlaps the last by under half.
        EXPECT_GT(u.event.bbox.x, x);
        EXPECT_LT(iou(u.event.bbox, cv::Rect(x, first.bbox.y, first.bbox.width, first.bbox.height)),
                  0.5);
        x = u.event.bbox.x;
        EXPECT_EQ(u.event.last_frame, u.frame);
    }
    // 30 px of shuffling on a box 30 px wide: told once or twice, not every frame.
    EXPECT_GE(updates, 1);
    EXPECT_LE(updates, 3);
    const Event& last = stopped.back()->event;
    EXPECT_EQ(last.id, first.id);
    ASSERT_TRUE(last.end_s.has_value());
    EXPECT_GT(*last.end_s, 250 / kFps);
    // entered and left_scene are moments: opened and closed at once, never updated.
    for (const Told& u : told) {
        if (u.event.type == EventType::entered || u.event.type == EventType::left_scene) {
            EXPECT_NE(u.phase, EventPhase::updated) << to_string(u.event.type);
        }
    }
}

}  // namespace
}  // namespace vvr::pipeline
