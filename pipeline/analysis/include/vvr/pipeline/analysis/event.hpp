#pragma once

// What happened in a source, as the event detector (events.hpp) reports it:
// typed, with its time span, its place and the track it came from. An event
// opens, may be updated (its box, its end so far) and closes; every update
// carries the whole event. JSON as in events.json, the HTTP API and MQTT.

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

#include <nlohmann/json_fwd.hpp>
#include <opencv2/core/mat.hpp>

#include "vvr/config/result.hpp"

namespace vvr::pipeline {

enum class EventType {
    entered,      // a new track appeared and lasted
    left_scene,   // a track ended at the border or faded out
    stopped,      // a moving track has been still for stopped_after_s
    left_behind,  // a stationary thing appeared where a track was, and the track moved away
    abandoned,    // a left-behind thing unattended for abandoned_after_s
    removed,      // a thing that was there is gone
    fell,         // a person-sized track dropped low fast and stays low and still
    scene_empty,  // no moving track for empty_after_s after there were some
};

inline constexpr EventType kEventTypes[] = {
    EventType::entered,   EventType::left_scene, EventType::stopped, EventType::left_behind,
    EventType::abandoned, EventType::removed,    EventType::fell,    EventType::scene_empty};

const char* to_string(EventType type);
std::optional<EventType> parse_event_type(std::string_view name);

enum class EventPhase { opened, updated, closed };
const char* to_string(EventPhase phase);

struct Event {
    std::string id;  // unique: source, start and a sequence number
    std::string source;
    EventType type = EventType::entered;
    double start_s = 0.0;          // media time from the input's start
    std::optional<double> end_s;   // none while open
    std::int64_t first_frame = 0;  // frame numbers as in summary.json
    std::int64_t last_frame = 0;
    std::optional<double> wall_start;  // Unix seconds, live sources
    std::optional<double> wall_end;
    cv::Rect bbox;            // input-frame pixels
    std::int64_t track = -1;  // the track it came from (-1: none, scene_empty)
    double score = 0.0;       // how clearly the rule held, in [0, 1]

    bool open() const { return !end_s.has_value(); }
    bool operator==(const Event&) const = default;
};

// One change of an event, as the detector hands it on: the event as it now
// is and, for an opened event, the frame cropped around its box (BGR, input
// resolution; empty for scene_empty).
struct EventUpdate {
    EventPhase phase = EventPhase::opened;
    Event event;
    cv::Mat thumbnail;
};

// How many tracks are in view now, as MQTT's retained state shows it.
struct TrackCounts {
    int moving = 0;
    int stationary = 0;
    bool operator==(const TrackCounts&) const = default;
};

// {"id", "source", "type", "start_s", "end_s", "first_frame", "last_frame",
//  "wall_start", "wall_end" (ISO 8601 UTC with milliseconds, or null), "bbox": [x, y, w, h],
//  "track", "score"}
nlohmann::json to_json(const Event& event);
// The inverse, for stored events; an error names the field.
Result<Event> event_from_json(const nlohmann::json& j);

// "2026-12-17T14:03:27.250Z"
std::string iso8601_utc(double unix_seconds);

}  // namespace vvr::pipeline
