#include "vvr/server/control.hpp"

#include "vvr/config/config.hpp"
#include "vvr/config/json_reader.hpp"
#include "vvr/config/names.hpp"

namespace vvr::server {
namespace {

using config::ObjectReader;
using config::Range;

// Reads `key` into `out` only when the message has it.
template <typename T, typename Read>
void optional_field(const nlohmann::json& msg, std::string_view key, std::optional<T>& out,
                    Read read) {
    if (!msg.contains(key)) return;
    T value{};
    read(value);
    out = value;
}

ViewChange read_view(const nlohmann::json& msg, ObjectReader& r) {
    ViewChange v;
    optional_field(msg, "azimuth", v.azimuth_deg, [&](float& x) {
        r.number("azimuth", x, {-360.0, 360.0});
    });
    optional_field(msg, "elevation", v.elevation_deg, [&](float& x) {
        r.number("elevation", x, {-90.0, 90.0});
    });
    optional_field(msg, "distance", v.distance, [&](float& x) {
        r.number("distance", x, {0.0, 10000.0});
    });
    r.boolean("interactive", v.interactive);
    return v;
}

RenderChange read_render(const nlohmann::json& msg, ObjectReader& r) {
    using config::Layout;
    using config::RenderField;
    using config::SpanMode;
    RenderChange c;
    optional_field(msg, "mode", c.mode,
                   [&](config::RenderMode& x) { r.choice("mode", x, config::kRenderModeNames); });
    optional_field(msg, "layout", c.layout,
                   [&](Layout& x) { r.choice("layout", x, config::kLayoutNames); });
    optional_field(msg, "field", c.field,
                   [&](RenderField& x) { r.choice("field", x, config::kFieldNames); });
    optional_field(msg, "transfer_function", c.transfer_function,
                   [&](config::TransferFunctionSettings& x) {
                       auto tf = r.object("transfer_function");
                       read_transfer_function_settings(tf, x);
                   });
    optional_field(msg, "span", c.span,
                   [&](SpanMode& x) { r.choice("span", x, config::kSpanNames); });
    optional_field(msg, "glyphs", c.glyphs, [&](bool& x) { r.boolean("glyphs", x); });
    optional_field(msg, "glyph_scale", c.glyph_scale, [&](float& x) {
        r.number("glyph_scale", x, {0.0, 100.0, true, false});
    });
    optional_field(msg, "streamline_steps", c.streamline_steps, [&](int& x) {
        r.integer("streamline_steps", x, {0, 10000});
    });
    optional_field(msg, "streamline_dt", c.streamline_dt, [&](float& x) {
        r.number("streamline_dt", x, {0.0, 100.0, true, false});
    });
    optional_field(msg, "trace_texture", c.trace_texture,
                   [&](bool& x) { r.boolean("trace_texture", x); });
    optional_field(msg, "seeds", c.seeds, [&](config::SeedSelectionSettings& x) {
        std::string text;
        r.string("seeds", text);
        if (!msg["seeds"].is_string()) return;
        if (auto pick = config::parse_seed_selection(text); !pick) {
            r.error("seeds", pick.error().message);
        } else {
            x = *pick;
        }
    });
    optional_field(msg, "vt", c.vt, [&](float& x) { r.number("vt", x, {-100.0, 100.0}); });
    optional_field(msg, "animate", c.animate, [&](bool& x) { r.boolean("animate", x); });
    optional_field(msg, "illustration", c.illustration, [&](config::IllustrationMode& x) {
        r.choice("illustration", x, config::kIllustrationModeNames);
    });
    optional_field(msg, "iso", c.iso, [&](float& x) { r.number("iso", x, {0.0, 1.0}); });
    return c;
}

PlaybackChange read_playback(const nlohmann::json& msg, ObjectReader& r) {
    using Action = PlaybackChange::Action;
    PlaybackChange p;
    if (!msg.contains("action"))
        r.error("action", "missing: expected pause, resume, seek, speed, review or live");
    r.choice("action", p.action,
             {{"pause", Action::pause},
              {"resume", Action::resume},
              {"seek", Action::seek},
              {"speed", Action::speed},
              {"review", Action::review},
              {"live", Action::live}});
    r.number("position_s", p.position_s, {0.0, 1e9});
    r.number("speed", p.speed, {0.0, 16.0});
    double time_ms = 0.0;
    r.number("time_ms", time_ms, {0.0, 1e14});
    p.time_ms = static_cast<std::int64_t>(time_ms);
    if (p.action == Action::review && !msg.contains("time_ms")) {
        r.error("time_ms", "missing: review needs a wall time in Unix milliseconds");
    }
    if (p.action == Action::seek && !msg.contains("position_s")) {
        r.error("position_s", "missing: seek needs a position in seconds");
    }
    if (p.action == Action::speed && !msg.contains("speed")) {
        r.error("speed", "missing: expected a speed in [0, 16] (0: as fast as possible)");
    }
    if (p.action == Action::speed && msg.contains("speed") && p.speed > 0.0 && p.speed < 0.05) {
        r.error("speed", "must be 0 (as fast as possible) or at least 0.05");
    }
    return p;
}

}  // namespace

void RenderChange::apply(config::RenderSettings& render, bool& animate_lines) const {
    if (mode) config::apply_render_mode(render, *mode);
    if (layout) render.layout = *layout;
    if (field) render.field = *field;
    if (transfer_function) {
        render.transfer_function = *transfer_function;
    } else if (field && render.transfer_function.points.empty()) {
        render.transfer_function.preset = config::default_preset(*field);
    }
    if (span) render.span = *span;
    if (glyphs) render.glyphs.enabled = *glyphs;
    if (glyph_scale) render.glyphs.scale = *glyph_scale;
    if (streamline_steps) render.streamlines.steps = *streamline_steps;
    if (streamline_dt) render.streamlines.dt = *streamline_dt;
    if (trace_texture) render.streamlines.texture = *trace_texture;
    if (seeds) render.seeds = *seeds;
    if (vt) render.vt = *vt;
    if (animate) animate_lines = *animate;
    if (illustration) render.illustration.mode = *illustration;
    if (iso) render.illustration.iso = *iso;
}

std::variant<ControlMessage, ControlError> parse_control(std::string_view text) {
    nlohmann::json msg = nlohmann::json::parse(text, nullptr, false);
    if (msg.is_discarded()) return ControlError{nullptr, "/", "not valid JSON"};
    if (!msg.is_object()) {
        return ControlError{nullptr, "/",
                            "expected a JSON object, got " + config::describe_json(msg)};
    }
    nlohmann::json id = nullptr;
    if (auto it = msg.find("id"); it != msg.end()) {
        if (!it->is_number() && !it->is_string()) {
            return ControlError{nullptr, "/id",
                                "expected a number or a string, got " + config::describe_json(*it)};
        }
        id = *it;
        msg.erase("id");
    }
    auto type_it = msg.find("type");
    if (type_it == msg.end() || !type_it->is_string()) {
        return ControlError{id, "/type", "expected \"view\", \"render\" or \"playback\""};
    }
    const std::string type = *type_it;
    config::ErrorList errors;
    ObjectReader r(msg, "", errors);
    std::string ignored;
    r.string("type", ignored);
    ControlMessage out{id, ViewChange{}};
    if (type == "view") {
        out.change = read_view(msg, r);
    } else if (type == "render") {
        out.change = read_render(msg, r);
    } else if (type == "playback") {
        out.change = read_playback(msg, r);
    } else {
        return ControlError{
            id, "/type",
            "unknown message type \"" + type + "\"; expected \"view\", \"render\" or \"playback\""};
    }
    r.finish();
    if (!errors.empty()) {
        const auto& first = errors.entries().front();
        std::string message = first.message;
        for (std::size_t i = 1; i < errors.entries().size(); ++i) {
            message += "; " + errors.entries()[i].pointer + ": " + errors.entries()[i].message;
        }
        return ControlError{id, first.pointer, message};
    }
    return out;
}

std::string error_reply(const ControlError& error, std::string_view code) {
    nlohmann::json j = {{"type", "error"}, {"field", error.field}, {"message", error.message}};
    if (!error.id.is_null()) j["id"] = error.id;
    if (!code.empty()) j["error"] = code;
    // A message quoting what the client sent must not fail on its bytes.
    return j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

std::string ack_reply(const nlohmann::json& id, std::string_view type) {
    nlohmann::json j = {{"type", "ack"}, {"of", type}};
    if (!id.is_null()) j["id"] = id;
    return j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

std::string_view layout_name(config::Layout layout) {
    return config::name_of(config::kLayoutNames, layout);
}

std::string_view field_name(config::RenderField field) {
    return config::name_of(config::kFieldNames, field);
}

std::string_view span_name(config::SpanMode span) {
    return config::name_of(config::kSpanNames, span);
}

}  // namespace vvr::server
