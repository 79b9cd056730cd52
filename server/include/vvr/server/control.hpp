#pragma once

// The control messages of the vvr.v1 WebSocket protocol (README "WebSocket protocol `vvr.v1`"),
// validated at the boundary: every message is a JSON object with a "type";
// a bad one becomes a ControlError naming the field (a JSON pointer), and the
// connection stays open.
//
//   {"type":"view", "azimuth":deg, "elevation":deg, "distance":d, "interactive":bool}
//   {"type":"render", "mode":..., "layout":..., "field":..., "transfer_function":{...},
//    "span":..., "glyphs":bool, "glyph_scale":s, "streamline_steps":n, "streamline_dt":dt,
//    "trace_texture":bool, "seeds":"all|first:N|random:N", "vt":v, "animate":bool,
//    "illustration":"none|toon|silhouette|toon+silhouette|hatching|hatching+surface", "iso":v}
//   {"type":"playback", "action":"pause|resume|seek|speed|review|live", "position_s":t,
//    "speed":s, "time_ms":unix_ms}
//
// An optional "id" (number or string) is echoed in the reply.

#include <cstdint>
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

struct RenderChange {
    std::optional<config::RenderMode> mode;  // first, so the fields below refine it
    std::optional<config::Layout> layout;
    std::optional<config::RenderField> field;
    std::optional<config::TransferFunctionSettings> transfer_function;
    std::optional<config::SpanMode> span;
    std::optional<bool> glyphs;
    std::optional<float> glyph_scale;
    std::optional<int> streamline_steps;
    std::optional<float> streamline_dt;
    std::optional<bool> trace_texture;
    std::optional<config::SeedSelectionSettings> seeds;
    std::optional<float> vt;
    std::optional<bool> animate;
    std::optional<config::IllustrationMode> illustration;  // the iso-surface instead of the volume
    std::optional<float> iso;

    // Applies the change; a field without a transfer function gets the
    // function made for it (as `vvr render --field` does). `animate` is the
    // source's trace-line animation, which is not a render setting.
    void apply(config::RenderSettings& render, bool& animate) const;
};

struct PlaybackChange {
    // review: a recorded live source's past from time_ms on, in a ring of its
    // own (the connection watches it until live); live: back to the live ring.
    enum class Action { pause, resume, seek, speed, review, live } action = Action::pause;
    double position_s = 0.0;   // seek
    double speed = 1.0;        // speed; 0: as fast as the pipeline allows
    std::int64_t time_ms = 0;  // review: Unix milliseconds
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
// `code` names a kind of refusal for clients ("rate", "role"), as "error".
std::string error_reply(const ControlError& error, std::string_view code = {});
std::string ack_reply(const nlohmann::json& id, std::string_view type);

// Names used on the wire and in status (as in the config files).
std::string_view layout_name(config::Layout layout);
std::string_view field_name(config::RenderField field);
std::string_view span_name(config::SpanMode span);

}  // namespace vvr::server
