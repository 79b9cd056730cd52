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

#include "vvr/pipeline/analysis/events.hpp"
#include "vvr/pipeline/analysis/object_field.hpp"
#include "vvr/pipeline/source/synthetic.hpp"

namespace vvr::pipeline {
namespace {

std::vector<Event> detect(const std::string& spec) {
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
        f.t = static_cast<double>(t) / fps;
        f.colour = bgr.clone();
        f.grey = grey.clone();
        f.moving = masks.moving;
        f.stationary = masks.stationary;
        for (const EventUpdate& u : detector.update(f)) {
            if (u.phase == EventPhase::opened) {
                events.push_back(u.event);
            } else {
                for (Event& e : events) {
                    if (e.id == u.event.id) e = u.event;
                }
            }
        }
    }
    return events;
}

struct Truth {
    EventType type;
    double t;
};

// The scenes' stories (synthetic.hpp) at the default rules: stopped_after_s 3,
// empty_after_s 5, abandoned_after_s 30 (the left-bag carrier is 0.15 of the
// width away 1.3 s after the bag is down); a thing is left behind when its
// owner walks off (left-box 14.40, left-bag 8.56).
std::vector<Truth> truth(const std::string& scene) {
    using T = EventType;
    if (scene == "left-box") {
        return {{T::entered, 4.24},      {T::stopped, 7.16},     {T::stopped, 11.28},
                {T::left_behind, 14.40}, {T::left_scene, 18.88}, {T::scene_empty, 18.88}};
    }
    if (scene == "fall") {
        return {
            {T::entered, 2.12}, {T::fell, 5.92}, {T::left_scene, 23.72}, {T::scene_empty, 23.72}};
    }
    if (scene == "crowd-start") {
        return {{T::left_scene, 2.08}, {T::left_scene, 4.48}, {T::left_scene, 6.60},
                {T::left_scene, 7.12}, {T::entered, 11.04},   {T::left_scene, 18.20}};
    }
    if (scene == "lights") {
        return {{T::entered, 0.56},    {T::entered, 7.04},     {T::entered, 14.04},
                {T::left_scene, 7.72}, {T::left_scene, 14.20}, {T::left_scene, 21.20}};
    }
    if (scene == "left-bag") {
        return {{T::entered, 1.04},     {T::entered, 3.76},     {T::entered, 14.04},
                {T::entered, 20.56},    {T::entered, 30.04},    {T::left_scene, 8.20},
                {T::left_scene, 13.48}, {T::left_scene, 21.20}, {T::left_scene, 29.80},
                {T::left_scene, 37.20}, {T::left_behind, 8.56}, {T::removed, 23.88},
                {T::abandoned, 39.34},  {T::scene_empty, 37.20}};
    }
    return {};  // translate, rotate: nothing happens to an operator
}

struct Score {
    int found = 0;
    int missed = 0;
    int extra = 0;
};

// Each true event matched to one detected event of its type within ±1 s.
Score score(const std::string& scene, const std::vector<Event>& events) {
    Score s;
    std::vector<bool> used(events.size(), false);
    for (const Truth& t : truth(scene)) {
        bool hit = false;
        for (std::size_t i = 0; i < events.size() && !hit; ++i) {
            if (!used[i] && events[i].type == t.type && std::abs(events[i].start_s - t.t) <= 1.0) {
                used[i] = hit = true;
            }
        }
        if (hit) {
            ++s.found;
        } else {
            ++s.missed;
            std::printf("  missed %s at %.2f\n", to_string(t.type), t.t);
        }
    }
    for (std::size_t i = 0; i < events.size(); ++i) {
        if (used[i]) continue;
        ++s.extra;
        std::printf("  extra  %s at %.2f (track %lld)\n", to_string(events[i].type),
                    events[i].start_s, static_cast<long long>(events[i].track));
    }
    return s;
}

// Every scene scored: fall, crowd-start and left-bag in full, and all of them
// above the floor measured when detection came in (recall 0.86, precision
// 0.91 over all scenes; left-box misses its second stop and tells the box
// twice, lights follows one walker through a crossing at the border as the
// other, translate makes a track of texture): a change that loses events fails here.
TEST(EventScenes, TrueEventsAreFoundOnEveryScene) {
    Score all;
    for (const std::string scene :
         {"left-box", "fall", "crowd-start", "lights", "left-bag", "translate", "rotate"}) {
        const Score s = score(scene, detect(scene));
        std::printf("%s: %d of %zu true events found, %d extra\n", scene.c_str(), s.found,
                    truth(scene).size(), s.extra);
        if (scene == "fall" || scene == "crowd-start" || scene == "left-bag") {
            EXPECT_EQ(s.missed, 0) << scene;
            EXPECT_EQ(s.extra, 0) << scene;
        }
        all.found += s.found;
        all.missed += s.missed;
        all.extra += s.extra;
    }
    const double recall = double(all.found) / (all.found + all.missed);
    const double precision = double(all.found) / std::max(1, all.found + all.extra);
    std::printf("all scenes: recall %.2f, precision %.2f\n", recall, precision);
    EXPECT_GE(recall, 0.85);
    EXPECT_GE(precision, 0.9);
}

}  // namespace
}  // namespace vvr::pipeline
