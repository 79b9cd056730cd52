#pragma once

// An event for the tests of what carries events (store, hub, HTTP, MQTT):
// the n-th of `source`, `seconds` apart (25 frames a second), with a box and
// score of its own.

#include <optional>
#include <string>

#include "vvr/pipeline/analysis/event.hpp"

namespace vvr::test {

inline pipeline::Event make_event(const std::string& source, int n,
                                  pipeline::EventType type = pipeline::EventType::entered,
                                  double seconds = 1.0, std::optional<double> wall = std::nullopt) {
    pipeline::Event e;
    e.id = source + "-" + std::to_string(n);
    e.source = source;
    e.type = type;
    e.start_s = seconds * n;
    e.first_frame = static_cast<std::int64_t>(25.0 * seconds * n);
    e.last_frame = e.first_frame;
    e.wall_start = wall;
    e.bbox = {n, 2 * n, 30, 40};
    e.track = n;
    e.score = 0.5;
    return e;
}

}  // namespace vvr::test
