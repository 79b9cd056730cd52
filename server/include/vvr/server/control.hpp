#pragma once

// The control messages of the vvr.v1 WebSocket protocol (README "Protocol"),
// validated at the boundary: every message is a JSON object with a "type";
// a bad one becomes a ControlError naming the field (a JSON pointer), and the
// connection stays open.
//
//   {"type":"view", "azimuth":deg, "elevation":deg, "distance":d, "interactive":bool}
//   {"type":"render", "layout":..., "field":..., "transfer_function":{...}, "span":...,
//    "glyphs":bool, "glyph_scale":s, "streamline_steps":n, "streamline_dt":dt,
//    "seeds":"all|first:N|random:N", "vt":v, "animate":bool}
//   {"type":"playback", "action":"pause|resume|seek|speed", "position_s":t, "speed":s}
//
// An optional "id" (number or string) is echoed in the reply.

#include <optional>
#include <string>
#include <string_view>
#include <variant>

#include <nlohmann/json.hpp>

#include "vvr/config/settings.hpp"

namespace vvr::server {

struct ViewChange {
    std::optional<float> azimuth_deg;
    std::optional<float> elevation_deg;
    std::optional<float> distance;
    bool interactive = false;  // more changes follow (a drag): a preview is enough
};

// The flow-geometry parameters a client can set. Glyphs are drawn (they set
// /render/glyphs); streamlines, seeds, v_t and animation are kept and
// reported until the renderer draws trace lines.
struct GeometryView {
    bool glyphs = false;
    float glyph_scale = 1.0f;
    int streamline_steps = 0;  // 0: no streamlines
    float streamline_dt = 1.0f;
    std::string seeds = "all";  // all, first:N, random:N
    float vt = 0.0f;            // v_t, the time component of space-time flow
    bool animate = false;       // animate trace lines

    bool operator==(const GeometryView&) const = default;
};

struct RenderChange {
    std::optional<config::Layout> layout;
    std::optional<config::RenderField> field;
    std::optional<config::TransferFunctionSettings> transfer_function;
    std::optional<config::SpanMode> span;
    std::optional<bool> glyphs;
    std::optional<float> glyph_scale;
    std::optional<int> streamline_steps;
    std::optional<float> streamline_dt;
    std::optional<std::string> seeds;
    std::optional<float> vt;
    std::optional<bool> animate;

    // Applies the change; a field without a transfer function gets the
    // function made for it (as `vvr render --field` does).
    void apply(config::RenderSettings& render, GeometryView& geometry) const;
};

struct PlaybackChange {
    enum class Action { pause, resume, seek, speed } action = Action::pause;
    double position_s = 0.0;  // seek
    double speed = 1.0;       // speed; 0: as fast as the pipeline allows
};

struct ControlMessage {
    nlohmann::json id;  // null when not given
    std::variant<ViewChange, RenderChange, PlaybackChange> change;
};

struct ControlError {
    nlohmann::json id;
    std::string field;  // JSON pointer of the offending field, "/" for the message
    std::string message;
};

std::variant<ControlMessage, ControlError> parse_control(std::string_view text);

// The protocol's reply texts.
std::string error_reply(const ControlError& error);
std::string ack_reply(const nlohmann::json& id, std::string_view type);

// Names used on the wire and in status (as in the config files).
std::string_view layout_name(config::Layout layout);
std::string_view field_name(config::RenderField field);
std::string_view span_name(config::SpanMode span);

}  // namespace vvr::server
