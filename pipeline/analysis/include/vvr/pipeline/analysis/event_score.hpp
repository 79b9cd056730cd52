#pragma once

// Detected events scored against true ones (a synthetic scene's story,
// SyntheticScene::true_events, or a labelled clip): each true event is
// matched to one detected event of its type that starts within `within_s` of
// it and whose box overlaps the true box by at least `min_iou` (intersection
// over union), the pairs nearest in time first (then the better overlap).
// What no true event takes is extra. Counts by type and over all.
//
// Thread: any (pure).

#include <map>
#include <string>
#include <vector>

#include <opencv2/core/types.hpp>

#include "vvr/pipeline/analysis/event.hpp"

namespace vvr::pipeline {

struct ExpectedEvent {
    EventType type = EventType::entered;
    double start_s = 0.0;
    cv::Rect bbox;  // input-frame pixels
};

struct EventMatchRules {
    double within_s = 1.0;
    double min_iou = 0.3;
};

struct EventCount {
    int found = 0;
    int missed = 0;
    int extra = 0;

    double recall() const;     // 1 when there was nothing to find
    double precision() const;  // 1 when nothing was reported
    EventCount& operator+=(const EventCount& other);
};

struct EventScores {
    std::map<EventType, EventCount> by_type;  // every type that occurs in either list
    EventCount all;
    // One line per miss and per extra: "missed fell at 5.92 s [x, y, w, h]
    // (nearest fell: 6.10 s, IoU 0.12)", "extra stopped at 3.40 s, track 7".
    std::vector<std::string> notes;

    EventScores& operator+=(const EventScores& other);
};

double iou(const cv::Rect& a, const cv::Rect& b);

EventScores score_events(const std::vector<ExpectedEvent>& truth,
                         const std::vector<Event>& detected, const EventMatchRules& rules = {});

}  // namespace vvr::pipeline
