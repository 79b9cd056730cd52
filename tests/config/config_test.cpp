#include <gtest/gtest.h>

#include <fstream>
#include <string>

#include "config_test_support.hpp"
#include "vvr/config/config.hpp"

namespace vvr::config {
namespace {

Result<VvrConfig> parse(const std::string& text) { return parse_config(text, "test.json"); }

std::string errors_of(const std::string& text) { return testing::errors_of(parse, text); }

TEST(Config, EmptyObjectGivesDefaults) {
    auto result = parse("{}");
    ASSERT_TRUE(result.ok()) << result.error().message;
    EXPECT_EQ(*result, VvrConfig{});
}

TEST(Config, DocumentedFileEqualsBuiltInDefaults) {
    auto result = load_config_file(VVR_SOURCE_DIR "/config/vvr.json");
    ASSERT_TRUE(result.ok()) << result.error().message;
    EXPECT_EQ(*result, VvrConfig{});
}

TEST(Config, ReadsEveryKind) {
    auto result = parse(R"({
        "input": {"loop": true, "pace": "realtime", "fallback_fps": 30},
        "pipeline": {
            "max_width": 640, "presmooth_sigma": 0, "brick_seconds": 2.5,
            "object_field": {"reference": "running-average", "adapt_rate": 0.1, "model": "knn",
                             "short_history_s": 2, "stationary_after_s": 8,
                             "long_history_s": 120, "min_blob_area": 12, "model_scale": 1,
                             "shadows": "foreground", "normalise_lighting": false},
            "flow": {"method": "hs", "input": "object", "alpha2": 50, "iterations": 7,
                     "pyramid": {"warps": 1, "median": 3}},
            "seeds": {"grid": 4, "min_flow": 1.25, "select": "random", "count": 10,
                      "random_seed": 18446744073709551615}
        }
    })");
    ASSERT_TRUE(result.ok()) << result.error().message;
    const VvrConfig& c = *result;
    EXPECT_TRUE(c.input.loop);
    EXPECT_EQ(c.input.pace, Pacing::realtime);
    EXPECT_DOUBLE_EQ(c.input.fallback_fps, 30.0);
    EXPECT_EQ(c.pipeline.max_width, 640);
    EXPECT_EQ(c.pipeline.max_height, 288);  // untouched default
    EXPECT_FLOAT_EQ(c.pipeline.presmooth_sigma, 0.0f);
    EXPECT_DOUBLE_EQ(c.pipeline.brick_seconds, 2.5);
    EXPECT_EQ(c.pipeline.object_field.reference, ReferenceMode::running_average);
    EXPECT_FLOAT_EQ(c.pipeline.object_field.adapt_rate, 0.1f);
    EXPECT_EQ(c.pipeline.object_field.model, BackgroundKind::knn);
    EXPECT_DOUBLE_EQ(c.pipeline.object_field.short_history_s, 2.0);
    EXPECT_DOUBLE_EQ(c.pipeline.object_field.stationary_after_s, 8.0);
    EXPECT_DOUBLE_EQ(c.pipeline.object_field.long_history_s, 120.0);
    EXPECT_EQ(c.pipeline.object_field.min_blob_area, 12);
    EXPECT_DOUBLE_EQ(c.pipeline.object_field.model_scale, 1.0);
    EXPECT_EQ(c.pipeline.object_field.shadows, ShadowMode::foreground);
    EXPECT_FALSE(c.pipeline.object_field.normalise_lighting);
    EXPECT_EQ(c.pipeline.flow.method, FlowMethod::hs);
    EXPECT_EQ(c.pipeline.flow.input, FlowInput::object);
    EXPECT_FLOAT_EQ(c.pipeline.flow.alpha2, 50.0f);
    EXPECT_EQ(c.pipeline.flow.iterations, 7);
    EXPECT_EQ(c.pipeline.flow.pyramid.warps, 1);
    EXPECT_EQ(c.pipeline.flow.pyramid.median, 3);
    EXPECT_EQ(c.pipeline.seeds.grid, 4);
    EXPECT_FLOAT_EQ(c.pipeline.seeds.min_flow, 1.25f);
    EXPECT_EQ(c.pipeline.seeds.select, SeedSelection::random);
    EXPECT_EQ(c.pipeline.seeds.count, 10);
    EXPECT_EQ(c.pipeline.seeds.random_seed, 18446744073709551615ULL);
}

TEST(Config, OutOfRangeNamesPointerRangeAndValue) {
    EXPECT_EQ(errors_of(R"({"pipeline": {"flow": {"iterations": 0}}})"),
              "test.json: invalid config:\n"
              "/pipeline/flow/iterations: must be in [1, 10000], got 0");
    EXPECT_NE(errors_of(R"({"pipeline": {"brick_seconds": 0}})")
                  .find("/pipeline/brick_seconds: must be in (0, 3600], got 0"),
              std::string::npos);
    EXPECT_NE(errors_of(R"({"pipeline": {"workers": 99999999999}})")
                  .find("/pipeline/workers: must be in [1, 64], got 99999999999"),
              std::string::npos);
}

TEST(Config, NetworkCameraSettingsAreReadAndChecked) {
    auto result = parse(R"({"input": {"network": {"transport": "udp", "open_timeout_s": 2,
        "read_timeout_s": 8, "password_file": "/etc/vvr/cam.password", "hwaccel": "vaapi"}}})");
    ASSERT_TRUE(result) << result.error().message;
    const config::NetworkSettings& n = result->input.network;
    EXPECT_EQ(n.transport, config::NetworkTransport::udp);
    EXPECT_EQ(n.open_timeout_s, 2.0);
    EXPECT_EQ(n.read_timeout_s, 8.0);
    EXPECT_EQ(n.password_file, "/etc/vvr/cam.password");
    EXPECT_EQ(n.hwaccel, "vaapi");
    const std::string errors = errors_of(R"({"input": {"network": {"transport": "quic",
        "open_timeout_s": 0, "hwaccel": "", "user": "x"}}})");
    EXPECT_NE(errors.find("/input/network/transport: expected one of"), std::string::npos)
        << errors;
    EXPECT_NE(errors.find("/input/network/open_timeout_s: must be in (0, 600], got 0"),
              std::string::npos)
        << errors;
    EXPECT_NE(errors.find("/input/network/hwaccel: expected auto, none"), std::string::npos)
        << errors;
    EXPECT_NE(errors.find("/input/network/user"), std::string::npos) << errors;
}

// Found by the config fuzzer: both threw out of the reader.
TEST(Config, NumbersBeyondADoubleAndCutUtf8AreErrorsNotExceptions) {
    const std::string huge = errors_of(R"({"pipeline": {"brick_seconds": 1e400}})");
    EXPECT_NE(huge.find("test.json: invalid JSON"), std::string::npos) << huge;
    // A wrong-typed string quoted in the message is cut to 40 bytes: between
    // UTF-8 sequences, so the message stays valid text.
    const std::string text = "{\"input\": {\"loop\": \"" + std::string(39, 'a') + "\xc3\xa9\"}}";
    const std::string cut = errors_of(text);
    EXPECT_NE(cut.find("/input/loop: expected true or false, got string \"" + std::string(39, 'a') +
                       "...\""),
              std::string::npos)
        << cut;
}

TEST(Config, WrongTypesAreErrors) {
    const std::string e = errors_of(R"({"pipeline": {"flow": {"iterations": "60", "alpha2": true},
                                        "seeds": {"grid": 2.5, "random_seed": -1}},
                                        "input": {"loop": 1}})");
    EXPECT_NE(e.find("/pipeline/flow/iterations: expected an integer, got string \"60\""),
              std::string::npos)
        << e;
    EXPECT_NE(e.find("/pipeline/flow/alpha2: expected a number, got boolean true"),
              std::string::npos)
        << e;
    EXPECT_NE(e.find("/pipeline/seeds/grid: expected an integer, got 2.5"), std::string::npos) << e;
    EXPECT_NE(e.find("/pipeline/seeds/random_seed: expected a non-negative integer, got -1"),
              std::string::npos)
        << e;
    EXPECT_NE(e.find("/input/loop: expected true or false, got 1"), std::string::npos) << e;
    EXPECT_NE(errors_of(R"({"pipeline": []})").find("/pipeline: expected an object, got an array"),
              std::string::npos);
    EXPECT_NE(errors_of("[1, 2]").find("/: expected an object"), std::string::npos);
}

TEST(Config, UnknownKeysAreErrorsAndListTheKnownOnes) {
    const std::string e = errors_of(R"({"pipeline": {"flow": {"iteratons": 60}}, "extra": 1})");
    EXPECT_NE(e.find("/pipeline/flow/iteratons: unknown key (known keys: method, input, alpha2, "
                     "iterations, threads, pyramid)"),
              std::string::npos)
        << e;
    EXPECT_NE(e.find("/extra: unknown key"), std::string::npos) << e;
    // Pointer escaping (RFC 6901) for keys with '/' or '~'.
    EXPECT_NE(errors_of(R"({"a/b~c": 1})").find("/a~1b~0c: unknown key"), std::string::npos);
}

TEST(Config, BadChoicesListTheChoices) {
    const std::string e = errors_of(R"({"pipeline": {"flow": {"method": "lucas-kanade"}}})");
    EXPECT_NE(e.find("/pipeline/flow/method: expected one of \"hs\", \"hs-pyramid\", \"dis\", "
                     "\"farneback\", got string \"lucas-kanade\""),
              std::string::npos)
        << e;
}

TEST(Config, CrossFieldRules) {
    EXPECT_NE(errors_of(R"({"pipeline": {"object_field": {"reference": "image"}}})")
                  .find("/pipeline/object_field/reference_image: required when reference is "
                        "\"image\""),
              std::string::npos);
    EXPECT_NE(errors_of(R"({"pipeline": {"object_field": {"stationary_after_s": 2}}})")
                  .find("/pipeline/object_field/stationary_after_s: must be at least "
                        "short_history_s"),
              std::string::npos);
    EXPECT_NE(errors_of(R"({"pipeline": {"object_field": {"long_history_s": 4}}})")
                  .find("/pipeline/object_field/long_history_s: must be longer than "
                        "stationary_after_s"),
              std::string::npos);
    EXPECT_NE(errors_of(R"({"pipeline": {"object_field": {"model": "gmg"}}})")
                  .find("/pipeline/object_field/model"),
              std::string::npos);
    EXPECT_NE(errors_of(R"({"render": {"transfer_function": {"stationary_points": [
                  {"value": 0.5}, {"value": 0.2}]}}})")
                  .find("/render/transfer_function/stationary_points/1/value"),
              std::string::npos);
    EXPECT_NE(errors_of(R"({"pipeline": {"flow": {"pyramid": {"median": 4}}}})")
                  .find("/pipeline/flow/pyramid/median: must be 0 (off), 3 or 5, got 4"),
              std::string::npos);
}

TEST(Config, AllErrorsAreReportedAtOnce) {
    auto result = parse(R"({"pipeline": {"workers": 0, "flow": {"iterations": -3}, "bogus": 1},
                           "input": {"pace": "slow"}})");
    ASSERT_FALSE(result.ok());
    const std::string& e = result.error().message;
    for (const char* pointer :
         {"/pipeline/workers:", "/pipeline/flow/iterations:", "/pipeline/bogus:", "/input/pace:"}) {
        EXPECT_NE(e.find(pointer), std::string::npos) << pointer << " missing in\n" << e;
    }
}

TEST(Config, SyntaxErrorsNameFileLineAndColumn) {
    auto result = parse("{\n  \"pipeline\": {\n    \"workers\": 2,\n  }\n}");
    ASSERT_FALSE(result.ok());
    EXPECT_EQ(result.error().kind, ErrorKind::usage);
    EXPECT_EQ(result.error().message.rfind("test.json:4:3: invalid JSON", 0), 0u)
        << result.error().message;
}

TEST(Config, MissingFileIsAnInputErrorNamingIt) {
    auto result = load_config_file("/nonexistent/vvr.json");
    ASSERT_FALSE(result.ok());
    EXPECT_EQ(result.error().kind, ErrorKind::input);
    EXPECT_NE(result.error().message.find("/nonexistent/vvr.json"), std::string::npos);
}

}  // namespace
}  // namespace vvr::config

namespace vvr::config {
namespace {

TEST(RenderConfig, ReadsArraysAndControlPoints) {
    auto result = parse_config(R"({"render": {
        "layout": "box", "field": "flow", "span": "dynamic", "background": [1, 0.5, 0],
        "horseshoe": {"r_min": 0.5, "r_max": 3},
        "transfer_function": {"points": [{"value": 0, "a": 0},
                                         {"value": 0.5, "r": 1, "g": 0.5, "a": 0.25},
                                         {"value": 1, "r": 1, "g": 1, "b": 1, "a": 1}]}}})",
                               "t.json");
    ASSERT_TRUE(result.ok()) << result.error().message;
    const RenderSettings& r = result->render;
    EXPECT_EQ(r.layout, Layout::box);
    EXPECT_EQ(r.field, RenderField::flow);
    EXPECT_EQ(r.span, SpanMode::dynamic);
    EXPECT_EQ(r.background, (std::array<float, 3>{1.0f, 0.5f, 0.0f}));
    EXPECT_FLOAT_EQ(r.horseshoe.r_max, 3.0f);
    ASSERT_EQ(r.transfer_function.points.size(), 3u);
    EXPECT_FLOAT_EQ(r.transfer_function.points[1].g, 0.5f);
    EXPECT_FLOAT_EQ(r.transfer_function.points[1].a, 0.25f);
}

TEST(RenderConfig, ArrayAndCrossFieldErrorsNameTheElement) {
    auto result = parse_config(R"({"render": {
        "background": [1, 2],
        "horseshoe": {"r_min": 2, "r_max": 1},
        "camera": {"elevation_deg": 100},
        "transfer_function": {"preset": "rainbow",
                              "points": [{"value": 0.5}, {"value": 0.2, "a": 7}, {"vlue": 1}]}}})",
                               "t.json");
    ASSERT_FALSE(result.ok());
    const std::string& e = result.error().message;
    for (const char* expected : {
             "/render/background: expected an array of 3, got 2 elements",
             "/render/horseshoe/r_max: must be greater than r_min",
             "/render/camera/elevation_deg: must be in [-90, 90], got 100",
             "/render/transfer_function/preset: expected one of \"grey\", \"objects\", \"heat\"",
             "/render/transfer_function/points/1/a: must be in [0, 1], got 7",
             "/render/transfer_function/points/1/value: control point values must increase",
             "/render/transfer_function/points/2/vlue: unknown key",
         }) {
        EXPECT_NE(e.find(expected), std::string::npos) << expected << "\nnot in\n" << e;
    }
    auto wrong = parse_config(R"({"render": {"background": [0, "x", 1]}})", "t.json");
    ASSERT_FALSE(wrong.ok());
    EXPECT_NE(wrong.error().message.find("/render/background/1: expected a number, got string"),
              std::string::npos)
        << wrong.error().message;
}

}  // namespace
}  // namespace vvr::config

namespace vvr::config {
namespace {

TEST(Config, EventRulesAreReadAndBadOnesNamed) {
    auto ok = parse(R"({"events": {"stopped_after_s": 4.5, "min_area": 80, "enabled": false}})");
    ASSERT_TRUE(ok.ok()) << ok.error().message;
    EXPECT_EQ(ok->events.stopped_after_s, 4.5);
    EXPECT_EQ(ok->events.min_area, 80);
    EXPECT_FALSE(ok->events.enabled);
    auto bad = parse(R"({"events": {"stopped_after_s": -1, "store": {}}})");
    ASSERT_FALSE(bad.ok());
    EXPECT_NE(bad.error().message.find("/events/stopped_after_s"), std::string::npos)
        << bad.error().message;
    // The store is the daemon's: an unknown key for vvr.
    EXPECT_NE(bad.error().message.find("/events/store"), std::string::npos) << bad.error().message;
}

}  // namespace
}  // namespace vvr::config
