// Event detection scored on the synthetic scenes' stories: each true event
// found with its type within ±1 s, and no other events.

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <spdlog/spdlog.h>
#include <opencv2/imgproc.hpp>

#include "vvr/pipeline/analysis/event_score.hpp"
#include "vvr/pipeline/analysis/events.hpp"
#include "vvr/pipeline/analysis/object_field.hpp"
#include "vvr/pipeline/source/synthetic.hpp"

namespace vvr::pipeline {
namespace {

// `t0`: the time of the first frame (a camera's clock does not start at 0).
std::vector<Event> detect(const std::string& spec, double t0 = 0.0) {
    if (std::getenv("VVR_TRACE_EVENTS")) spdlog::set_level(spdlog::level::trace);
    auto scene = parse_synthetic_scene(spec);
    EXPECT_TRUE(scene.ok()) << scene.error().message;
    const cv::Size size((*scene)->params().width, (*scene)->params().height);
    const double fps = (*scene)->params().fps;
    config::ObjectFieldSettings settings;
    auto field = ObjectField::create(settings, 1.0f, size, fps);
    EXPECT_TRUE(field.ok());
    EventDetector detector({}, settings.stationary_after_s, size, size, fps, spec);
    std::vector<Event> events;
    cv::Mat bgr;
    cv::Mat grey;
    for (std::int64_t t = 0; t < (*scene)->frame_count(); ++t) {
        (*scene)->render(t, bgr);
        cv::cvtColor(bgr, grey, cv::COLOR_BGR2GRAY);
        cv::GaussianBlur(grey, grey, {0, 0}, 1.0, 0, cv::BORDER_REPLICATE);
        const ObjectMasks masks = field->update(grey, bgr);
        EventFrame f;
        f.index = t;
        f.t = t0 + static_cast<double>(t) / fps;
        f.colour = bgr.clone();
        f.grey = grey.clone();
        f.moving = masks.moving;
        f.stationary = masks.stationary;
        for (const EventUpdate& u : detector.update(f)) {
            if (u.phase == EventPhase::opened) {
                events.push_back(u.event);
            } else {
                // Scored by its box as it was told first, with its end.
                for (Event& e : events) {
                    if (e.id != u.event.id) continue;
                    e.end_s = u.event.end_s;
                    e.last_frame = u.event.last_frame;
                }
            }
        }
    }
    return events;
}

// The scene's story (SyntheticScene::true_events) at the default rules.
std::vector<ExpectedEvent> truth(const std::string& spec, double t0 = 0.0) {
    auto scene = parse_synthetic_scene(spec);
    EXPECT_TRUE(scene.ok());
    std::vector<ExpectedEvent> out;
    for (const TrueEvent& e : (*scene)->true_events()) {
        const auto type = parse_event_type(e.type);
        EXPECT_TRUE(type.has_value()) << e.type;
        if (type) out.push_back({*type, t0 + e.t, e.box});
    }
    return out;
}

// Every scene scored (event_score.hpp: type, ±1 s, box IoU ≥ 0.3): every
// true event found and nothing else, on all seven scenes (lights: walkers
// that cross at the border; translate: the camera moving; left-box: a figure
// standing 7 s while it sets a box down).
TEST(EventScenes, TrueEventsAreFoundOnEveryScene) {
    EventScores all;
    for (const std::string scene :
         {"left-box", "fall", "crowd-start", "lights", "left-bag", "translate", "rotate"}) {
        const auto expected = truth(scene);
        const EventScores s = score_events(expected, detect(scene));
        std::printf("%s: %d of %zu true events found, %d extra\n", scene.c_str(), s.all.found,
                    expected.size(), s.all.extra);
        for (const std::string& note : s.notes) std::printf("  %s\n", note.c_str());
        EXPECT_EQ(s.all.missed, 0) << scene;
        EXPECT_EQ(s.all.extra, 0) << scene;
        all += s;
    }
    for (const auto& [type, c] : all.by_type) {
        std::printf("%-12s recall %.2f precision %.2f (%d found, %d missed, %d extra)\n",
                    to_string(type), c.recall(), c.precision(), c.found, c.missed, c.extra);
    }
    std::printf("all scenes: recall %.2f, precision %.2f\n", all.all.recall(), all.all.precision());
    EXPECT_EQ(all.all.recall(), 1.0);
    EXPECT_EQ(all.all.precision(), 1.0);
}

// A live camera's frames carry its clock (Unix seconds for a network camera,
// uptime for V4L2), and each reconnection starts a new detector with the
// people already in view: the same events as from 0, none "entered" for
// those present from the first frame.
TEST(EventScenes, ACamerasClockFindsTheSameEvents) {
    constexpr double kUnix = 1798156617.0;  // 2026-12-24T23:56:57Z
    for (const std::string scene : {"crowd-start", "left-box"}) {
        const auto expected = truth(scene, kUnix);
        const EventScores s = score_events(expected, detect(scene, kUnix));
        for (const std::string& note : s.notes) std::printf("  %s\n", note.c_str());
        EXPECT_EQ(s.all.missed, 0) << scene;
        EXPECT_EQ(s.all.extra, 0) << scene;
    }
}

}  // namespace
}  // namespace vvr::pipeline
