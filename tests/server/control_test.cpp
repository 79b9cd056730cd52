// The vvr.v1 control messages: what is accepted, and errors that name the field.

#include <gtest/gtest.h>

#include "vvr/config/config.hpp"
#include "vvr/config/names.hpp"
#include "vvr/server/control.hpp"

namespace {

using namespace vvr::server;

ControlError error_of(std::string_view text) {
    auto parsed = parse_control(text);
    EXPECT_TRUE(std::holds_alternative<ControlError>(parsed)) << text;
    return std::holds_alternative<ControlError>(parsed) ? std::get<ControlError>(parsed)
                                                        : ControlError{};
}

ControlMessage message_of(std::string_view text) {
    auto parsed = parse_control(text);
    if (auto* e = std::get_if<ControlError>(&parsed)) {
        ADD_FAILURE() << text << ": " << e->field << ": " << e->message;
        return {};
    }
    return std::get<ControlMessage>(parsed);
}

// Found by the control fuzzer: a reply quoting a string cut inside a UTF-8
// sequence made the reply's JSON dump throw.
TEST(Control, RepliesQuotingCutUtf8StayValid) {
    const ControlError e =
        error_of("{\"type\":\"view\",\"azimuth\":\"" + std::string(39, 'a') + "\xc3\xa9\"}");
    EXPECT_EQ(e.field, "/azimuth");
    const std::string reply = error_reply(e);
    const auto parsed = nlohmann::json::parse(reply, nullptr, false);
    ASSERT_FALSE(parsed.is_discarded()) << reply;
    EXPECT_EQ(parsed["type"], "error");
    // Invalid bytes from a client that is not validated are replaced, not thrown on.
    EXPECT_NO_THROW(error_reply({nullptr, "/", std::string("bad \xff byte")}));
}

TEST(Control, ViewKeepsWhatIsNotGiven) {
    const auto m = message_of(R"({"type":"view","azimuth":-120.5,"interactive":true,"id":3})");
    const auto& v = std::get<ViewChange>(m.change);
    EXPECT_FLOAT_EQ(*v.azimuth_deg, -120.5f);
    EXPECT_FALSE(v.elevation_deg);
    EXPECT_FALSE(v.distance);
    EXPECT_TRUE(v.interactive);
    EXPECT_EQ(m.id, 3);
}

TEST(Control, RenderChangesApplyToTheSettings) {
    const auto m = message_of(
        R"({"type":"render","layout":"box","field":"flow","span":"dynamic","glyphs":true,)"
        R"("streamline_steps":30,"seeds":"random:100","vt":0.5,"animate":true})");
    const auto& c = std::get<RenderChange>(m.change);
    vvr::config::RenderSettings render;
    bool animate = false;
    c.apply(render, animate);
    EXPECT_EQ(render.layout, vvr::config::Layout::box);
    EXPECT_EQ(render.field, vvr::config::RenderField::flow);
    EXPECT_EQ(render.transfer_function.preset, "heat") << "the flow field's own function";
    EXPECT_EQ(render.span, vvr::config::SpanMode::dynamic);
    EXPECT_TRUE(render.glyphs.enabled);
    EXPECT_EQ(render.streamlines.steps, 30);
    EXPECT_EQ(render.seeds.select, vvr::config::SeedSelection::random);
    EXPECT_EQ(render.seeds.count, 100);
    EXPECT_EQ(vvr::config::seed_selection_name(render.seeds), "random:100");
    EXPECT_FLOAT_EQ(render.vt, 0.5f);
    EXPECT_TRUE(animate);
    // Untouched: the camera and the sizes.
    EXPECT_EQ(render.width, 800);
    EXPECT_EQ(render.camera, vvr::config::CameraSettings{});
}

// The paper's render modes set span and flow geometry; fields given with the
// mode refine it.
TEST(Control, RenderModesSetSpanAndGeometry) {
    using vvr::config::SpanMode;
    bool animate = false;
    vvr::config::RenderSettings render;
    std::get<RenderChange>(message_of(R"({"type":"render","mode":"volume+span+geometry"})").change)
        .apply(render, animate);
    EXPECT_EQ(render.span, SpanMode::fixed);
    EXPECT_TRUE(render.glyphs.enabled);
    EXPECT_EQ(render.streamlines.steps, vvr::config::kModeStreamlineSteps);
    EXPECT_FALSE(render.streamlines.texture);
    std::get<RenderChange>(
        message_of(R"({"type":"render","mode":"all","streamline_steps":12})").change)
        .apply(render, animate);
    EXPECT_EQ(render.span, SpanMode::dynamic);
    EXPECT_TRUE(render.streamlines.texture);
    EXPECT_EQ(render.streamlines.steps, 12);
    std::get<RenderChange>(message_of(R"({"type":"render","mode":"volume"})").change)
        .apply(render, animate);
    EXPECT_EQ(render.span, SpanMode::none);
    EXPECT_FALSE(render.glyphs.enabled);
    EXPECT_EQ(render.streamlines.steps, 0);
    EXPECT_EQ(error_of(R"({"type":"render","mode":"everything"})").field, "/mode");
    EXPECT_EQ(error_of(R"({"type":"render","trace_texture":1})").field, "/trace_texture");
}

// The iso-surface modes (SPEC §4) and their iso-value.
TEST(Control, IllustrationModesAndIso) {
    bool animate = false;
    vvr::config::RenderSettings render;
    std::get<RenderChange>(
        message_of(R"({"type":"render","illustration":"toon+silhouette","iso":0.3})").change)
        .apply(render, animate);
    EXPECT_EQ(render.illustration.mode, vvr::config::IllustrationMode::toon_silhouette);
    EXPECT_FLOAT_EQ(render.illustration.iso, 0.3f);
    EXPECT_EQ(render.span, vvr::config::SpanMode::fixed) << "the span stays";
    std::get<RenderChange>(message_of(R"({"type":"render","illustration":"none"})").change)
        .apply(render, animate);
    EXPECT_EQ(render.illustration.mode, vvr::config::IllustrationMode::none);
    std::get<RenderChange>(
        message_of(R"({"type":"render","illustration":"hatching+surface"})").change)
        .apply(render, animate);
    EXPECT_EQ(render.illustration.mode, vvr::config::IllustrationMode::hatching_surface);
    EXPECT_EQ(error_of(R"({"type":"render","illustration":"sketch"})").field, "/illustration");
    EXPECT_EQ(error_of(R"({"type":"render","iso":1.5})").field, "/iso");
}

TEST(Control, ControlPointsReplaceThePreset) {
    const auto m = message_of(
        R"({"type":"render","transfer_function":{"points":[)"
        R"({"value":0,"r":0,"g":0,"b":0,"a":0},{"value":1,"r":1,"g":0.5,"b":0,"a":0.8}]}})");
    vvr::config::RenderSettings render;
    bool animate = false;
    std::get<RenderChange>(m.change).apply(render, animate);
    ASSERT_EQ(render.transfer_function.points.size(), 2u);
    EXPECT_FLOAT_EQ(render.transfer_function.points[1].a, 0.8f);
}

TEST(Control, Playback) {
    using Action = PlaybackChange::Action;
    EXPECT_EQ(std::get<PlaybackChange>(message_of(R"({"type":"playback","action":"pause"})").change)
                  .action,
              Action::pause);
    const auto seek = std::get<PlaybackChange>(
        message_of(R"({"type":"playback","action":"seek","position_s":12.5})").change);
    EXPECT_EQ(seek.action, Action::seek);
    EXPECT_DOUBLE_EQ(seek.position_s, 12.5);
    const auto fast = std::get<PlaybackChange>(
        message_of(R"({"type":"playback","action":"speed","speed":0})").change);
    EXPECT_DOUBLE_EQ(fast.speed, 0.0);
    const auto review = std::get<PlaybackChange>(
        message_of(R"({"type":"playback","action":"review","time_ms":1798156617123})").change);
    EXPECT_EQ(review.action, Action::review);
    EXPECT_EQ(review.time_ms, 1798156617123);
    EXPECT_EQ(std::get<PlaybackChange>(message_of(R"({"type":"playback","action":"live"})").change)
                  .action,
              Action::live);
}

TEST(Control, ErrorsNameTheField) {
    EXPECT_EQ(error_of("{").field, "/");
    EXPECT_EQ(error_of("42").field, "/");
    EXPECT_EQ(error_of(R"({"type":5})").field, "/type");
    EXPECT_EQ(error_of(R"({"type":"fly"})").field, "/type");
    EXPECT_EQ(error_of(R"({"type":"view","elevation":91})").field, "/elevation");
    EXPECT_EQ(error_of(R"({"type":"view","distance":-1})").field, "/distance");
    EXPECT_EQ(error_of(R"({"type":"view","interactive":"yes"})").field, "/interactive");
    EXPECT_EQ(error_of(R"({"type":"view","azimuth":1,"tilt":2})").field, "/tilt");
    EXPECT_EQ(error_of(R"({"type":"render","field":"colour"})").field, "/field");
    EXPECT_EQ(error_of(R"({"type":"render","transfer_function":{"preset":"rainbow"}})").field,
              "/transfer_function/preset");
    EXPECT_EQ(error_of(R"({"type":"render","streamline_steps":1.5})").field, "/streamline_steps");
    EXPECT_EQ(error_of(R"({"type":"render","seeds":"first:0"})").field, "/seeds");
    EXPECT_EQ(error_of(R"({"type":"playback"})").field, "/action");
    EXPECT_EQ(error_of(R"({"type":"playback","action":"speed","speed":20})").field, "/speed");
    EXPECT_EQ(error_of(R"({"type":"playback","action":"speed","speed":0.01})").field, "/speed");
    EXPECT_EQ(error_of(R"({"type":"playback","action":"review"})").field, "/time_ms");
    EXPECT_EQ(error_of(R"({"type":"playback","action":"review","time_ms":-5})").field, "/time_ms");
    EXPECT_EQ(error_of(R"({"type":"playback","action":"rewind"})").field, "/action");
    EXPECT_EQ(error_of(R"({"type":"view","id":{}})").field, "/id");
    const auto e = error_of(R"({"type":"view","azimuth":500,"id":"a"})");
    EXPECT_EQ(e.id, "a") << "the id comes back with the error";
    EXPECT_NE(e.message.find("500"), std::string::npos) << e.message;
}

TEST(Control, RepliesAreJson) {
    const auto err = nlohmann::json::parse(error_reply({9, "/azimuth", "too far"}));
    EXPECT_EQ(err["type"], "error");
    EXPECT_EQ(err["field"], "/azimuth");
    EXPECT_EQ(err["message"], "too far");
    EXPECT_EQ(err["id"], 9);
    const auto ack = nlohmann::json::parse(ack_reply(nullptr, "view"));
    EXPECT_EQ(ack["type"], "ack");
    EXPECT_EQ(ack["of"], "view");
    EXPECT_FALSE(ack.contains("id"));
}

}  // namespace
