#include "vvr/pipeline/analysis/event.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

namespace vvr::pipeline {
namespace {

Event sample() {
    Event e;
    e.id = "cam1-000042-3";
    e.source = "cam1";
    e.type = EventType::left_behind;
    e.start_s = 12.5;
    e.end_s = 40.25;
    e.first_frame = 312;
    e.last_frame = 1006;
    e.wall_start = 1797512607.25;
    e.bbox = {10, 20, 30, 40};
    e.track = 7;
    e.score = 0.75;
    return e;
}

TEST(Event, JsonRoundTripsWithIsoTimesAndNulls) {
    const Event e = sample();
    const nlohmann::json j = to_json(e);
    EXPECT_EQ(j["type"], "left_behind");
    EXPECT_EQ(j["wall_start"], "2026-12-17T13:03:27.250Z");
    EXPECT_TRUE(j["wall_end"].is_null());
    EXPECT_EQ(j["bbox"], nlohmann::json::array({10, 20, 30, 40}));
    auto back = event_from_json(j);
    ASSERT_TRUE(back.ok()) << back.error().message;
    EXPECT_EQ(*back, e);

    Event open = e;
    open.end_s.reset();
    EXPECT_TRUE(open.open());
    EXPECT_TRUE(to_json(open)["end_s"].is_null());
}

TEST(Event, ABadFieldIsNamed) {
    nlohmann::json j = to_json(sample());
    j["bbox"] = {1, 2, 3};
    auto r = event_from_json(j);
    ASSERT_FALSE(r.ok());
    EXPECT_NE(r.error().message.find("\"bbox\""), std::string::npos) << r.error().message;
    j = to_json(sample());
    j["type"] = "exploded";
    r = event_from_json(j);
    ASSERT_FALSE(r.ok());
    EXPECT_NE(r.error().message.find("\"type\""), std::string::npos);
    j = to_json(sample());
    j["wall_start"] = "yesterday";
    EXPECT_FALSE(event_from_json(j).ok());
}

TEST(Event, TypesHaveNamesBothWays) {
    for (const EventType t : kEventTypes) EXPECT_EQ(parse_event_type(to_string(t)), t);
    EXPECT_FALSE(parse_event_type("nothing").has_value());
}

}  // namespace
}  // namespace vvr::pipeline
