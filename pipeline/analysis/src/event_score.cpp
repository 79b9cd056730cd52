#include "vvr/pipeline/analysis/event_score.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <optional>

namespace vvr::pipeline {
namespace {

std::string box_text(const cv::Rect& b) {
    char out[96];
    std::snprintf(out, sizeof out, "[%d, %d, %d, %d]", b.x, b.y, b.width, b.height);
    return out;
}

}  // namespace

double EventCount::recall() const {
    return found + missed == 0 ? 1.0 : static_cast<double>(found) / (found + missed);
}

double EventCount::precision() const {
    return found + extra == 0 ? 1.0 : static_cast<double>(found) / (found + extra);
}

EventCount& EventCount::operator+=(const EventCount& o) {
    found += o.found;
    missed += o.missed;
    extra += o.extra;
    return *this;
}

EventScores& EventScores::operator+=(const EventScores& o) {
    for (const auto& [type, count] : o.by_type) by_type[type] += count;
    all += o.all;
    notes.insert(notes.end(), o.notes.begin(), o.notes.end());
    return *this;
}

double iou(const cv::Rect& a, const cv::Rect& b) {
    const double both = (a & b).area();
    const double either = static_cast<double>(a.area()) + b.area() - both;
    return either <= 0.0 ? 0.0 : both / either;
}

EventScores score_events(const std::vector<ExpectedEvent>& truth,
                         const std::vector<Event>& detected, const EventMatchRules& rules) {
    // Every pair that may match, the nearest in time first (then the better
    // overlap), taken while both are free: one true event next to two close
    // detections then takes the closer and leaves the other for its neighbour.
    struct Pair {
        double dt;
        double overlap;
        std::size_t truth;
        std::size_t found;
    };
    std::vector<Pair> pairs;
    for (std::size_t i = 0; i < truth.size(); ++i) {
        for (std::size_t j = 0; j < detected.size(); ++j) {
            if (detected[j].type != truth[i].type) continue;
            const double dt = std::abs(detected[j].start_s - truth[i].start_s);
            const double o = iou(detected[j].bbox, truth[i].bbox);
            if (dt <= rules.within_s && o >= rules.min_iou) pairs.push_back({dt, o, i, j});
        }
    }
    std::sort(pairs.begin(), pairs.end(), [](const Pair& a, const Pair& b) {
        return a.dt != b.dt ? a.dt < b.dt : a.overlap > b.overlap;
    });
    std::vector<bool> matched(truth.size(), false);
    std::vector<bool> used(detected.size(), false);
    for (const Pair& p : pairs) {
        if (matched[p.truth] || used[p.found]) continue;
        matched[p.truth] = used[p.found] = true;
    }

    EventScores s;
    char line[256];
    for (std::size_t i = 0; i < truth.size(); ++i) {
        const ExpectedEvent& t = truth[i];
        EventCount& c = s.by_type[t.type];
        if (matched[i]) {
            ++c.found;
            continue;
        }
        ++c.missed;
        std::snprintf(line, sizeof line, "missed %s at %.2f s %s", to_string(t.type), t.start_s,
                      box_text(t.bbox).c_str());
        std::string note = line;
        std::optional<std::size_t> nearest;  // of its type and free
        for (std::size_t j = 0; j < detected.size(); ++j) {
            if (used[j] || detected[j].type != t.type) continue;
            if (!nearest || std::abs(detected[j].start_s - t.start_s) <
                                std::abs(detected[*nearest].start_s - t.start_s)) {
                nearest = j;
            }
        }
        if (nearest) {
            const Event& e = detected[*nearest];
            std::snprintf(line, sizeof line, " (nearest %s: %.2f s %s, IoU %.2f)",
                          to_string(e.type), e.start_s, box_text(e.bbox).c_str(),
                          iou(e.bbox, t.bbox));
            note += line;
        }
        s.notes.push_back(std::move(note));
    }
    for (std::size_t j = 0; j < detected.size(); ++j) {
        if (used[j]) continue;
        const Event& e = detected[j];
        ++s.by_type[e.type].extra;
        std::snprintf(line, sizeof line, "extra %s at %.2f s %s, track %lld", to_string(e.type),
                      e.start_s, box_text(e.bbox).c_str(), static_cast<long long>(e.track));
        s.notes.emplace_back(line);
    }
    for (const auto& [type, count] : s.by_type) s.all += count;
    return s;
}

}  // namespace vvr::pipeline
