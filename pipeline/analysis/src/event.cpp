#include "vvr/pipeline/analysis/event.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <ctime>

#include <nlohmann/json.hpp>

namespace vvr::pipeline {

const char* to_string(EventType type) {
    switch (type) {
        case EventType::entered:
            return "entered";
        case EventType::left_scene:
            return "left_scene";
        case EventType::stopped:
            return "stopped";
        case EventType::left_behind:
            return "left_behind";
        case EventType::abandoned:
            return "abandoned";
        case EventType::removed:
            return "removed";
        case EventType::fell:
            return "fell";
        case EventType::scene_empty:
            return "scene_empty";
    }
    return "?";
}

std::optional<EventType> parse_event_type(std::string_view name) {
    for (const EventType t : kEventTypes) {
        if (name == to_string(t)) return t;
    }
    return std::nullopt;
}

const char* to_string(EventPhase phase) {
    switch (phase) {
        case EventPhase::opened:
            return "opened";
        case EventPhase::updated:
            return "updated";
        case EventPhase::closed:
            return "closed";
    }
    return "?";
}

std::string iso8601_utc(double unix_seconds) {
    const double whole = std::floor(unix_seconds);
    const auto t = static_cast<std::time_t>(whole);
    int ms = static_cast<int>(std::lround((unix_seconds - whole) * 1000.0));
    std::time_t shown = t;
    if (ms == 1000) {
        ms = 0;
        ++shown;
    }
    std::tm tm{};
    gmtime_r(&shown, &tm);
    char out[96];
    std::snprintf(out, sizeof out, "%04d-%02d-%02dT%02d:%02d:%02d.%03dZ", tm.tm_year + 1900,
                  tm.tm_mon + 1, tm.tm_mday, tm.tm_hour, tm.tm_min, tm.tm_sec, ms);
    return out;
}

namespace {

// "2026-12-17T14:03:27.250Z" back to Unix seconds; none when malformed.
std::optional<double> parse_iso8601_utc(const std::string& text) {
    std::tm tm{};
    int ms = 0;
    char z = 0;
    if (std::sscanf(text.c_str(), "%4d-%2d-%2dT%2d:%2d:%2d.%3d%c", &tm.tm_year, &tm.tm_mon,
                    &tm.tm_mday, &tm.tm_hour, &tm.tm_min, &tm.tm_sec, &ms, &z) != 8 ||
        z != 'Z') {
        return std::nullopt;
    }
    tm.tm_year -= 1900;
    tm.tm_mon -= 1;
    return static_cast<double>(timegm(&tm)) + ms / 1000.0;
}

nlohmann::json optional_number(const std::optional<double>& v) {
    return v ? nlohmann::json(*v) : nlohmann::json(nullptr);
}

nlohmann::json optional_time(const std::optional<double>& v) {
    return v ? nlohmann::json(iso8601_utc(*v)) : nlohmann::json(nullptr);
}

}  // namespace

nlohmann::json to_json(const Event& e) {
    return {{"id", e.id},
            {"source", e.source},
            {"type", to_string(e.type)},
            {"start_s", e.start_s},
            {"end_s", optional_number(e.end_s)},
            {"first_frame", e.first_frame},
            {"last_frame", e.last_frame},
            {"wall_start", optional_time(e.wall_start)},
            {"wall_end", optional_time(e.wall_end)},
            {"bbox", {e.bbox.x, e.bbox.y, e.bbox.width, e.bbox.height}},
            {"track", e.track},
            {"score", e.score}};
}

Result<Event> event_from_json(const nlohmann::json& j) {
    auto bad = [](const std::string& field, const std::string& expected) {
        return input_error("event: \"" + field + "\" must be " + expected);
    };
    if (!j.is_object()) return input_error("event: must be an object");
    Event e;
    auto text = [&](const char* key, std::string& out) {
        if (!j.contains(key) || !j[key].is_string()) return false;
        out = j[key].get<std::string>();
        return true;
    };
    if (!text("id", e.id)) return bad("id", "a string");
    if (!text("source", e.source)) return bad("source", "a string");
    std::string type;
    if (!text("type", type) || !parse_event_type(type)) return bad("type", "an event type");
    e.type = *parse_event_type(type);
    if (!j.contains("start_s") || !j["start_s"].is_number()) return bad("start_s", "a number");
    e.start_s = j["start_s"].get<double>();
    if (j.contains("end_s") && !j["end_s"].is_null()) {
        if (!j["end_s"].is_number()) return bad("end_s", "a number or null");
        e.end_s = j["end_s"].get<double>();
    }
    for (const auto& [key, out] :
         {std::pair{"first_frame", &e.first_frame}, std::pair{"last_frame", &e.last_frame},
          std::pair{"track", &e.track}}) {
        if (!j.contains(key) || !j[key].is_number_integer()) return bad(key, "an integer");
        *out = j[key].get<std::int64_t>();
    }
    for (const auto& [key, out] :
         {std::pair{"wall_start", &e.wall_start}, std::pair{"wall_end", &e.wall_end}}) {
        if (!j.contains(key) || j[key].is_null()) continue;
        const auto t =
            j[key].is_string() ? parse_iso8601_utc(j[key].get<std::string>()) : std::nullopt;
        if (!t) return bad(key, "an ISO 8601 UTC time or null");
        *out = *t;
    }
    const auto& box = j.contains("bbox") ? j["bbox"] : nlohmann::json();
    if (!box.is_array() || box.size() != 4 ||
        !std::all_of(box.begin(), box.end(), [](const auto& v) { return v.is_number_integer(); })) {
        return bad("bbox", "[x, y, w, h] in integers");
    }
    e.bbox = {box[0].get<int>(), box[1].get<int>(), box[2].get<int>(), box[3].get<int>()};
    if (!j.contains("score") || !j["score"].is_number()) return bad("score", "a number");
    e.score = j["score"].get<double>();
    return e;
}

}  // namespace vvr::pipeline
