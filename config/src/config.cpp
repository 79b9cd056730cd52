#include "vvr/config/config.hpp"

#include <algorithm>
#include <charconv>
#include <fstream>
#include <functional>
#include <sstream>
#include <string>

#include <nlohmann/json.hpp>

#include "vvr/config/json_reader.hpp"
#include "vvr/config/names.hpp"

namespace vvr::config {
namespace {

void read_object_field(ObjectReader r, ObjectFieldSettings& out) {
    r.choice("reference", out.reference,
             {{"background", ReferenceMode::background},
              {"first-frame", ReferenceMode::first_frame},
              {"image", ReferenceMode::image},
              {"running-average", ReferenceMode::running_average}});
    r.string("reference_image", out.reference_image);
    r.number("adapt_rate", out.adapt_rate, {0.0, 1.0, true, false});
    r.string("ignore_mask", out.ignore_mask);
    r.choice("model", out.model,
             {{"mog2", BackgroundKind::mog2},
              {"opencv-mog2", BackgroundKind::opencv_mog2},
              {"knn", BackgroundKind::knn}});
    r.number("short_history_s", out.short_history_s, {0.0, 3600.0, true, false});
    r.number("long_history_s", out.long_history_s, {0.0, 86400.0, true, false});
    r.number("stationary_after_s", out.stationary_after_s, {0.0, 3600.0, true, false});
    r.integer("min_blob_area", out.min_blob_area, {0, 1000000});
    r.number("model_scale", out.model_scale, {0.1, 1.0});
    r.choice("shadows", out.shadows,
             {{"ignore", ShadowMode::ignore},
              {"foreground", ShadowMode::foreground},
              {"off", ShadowMode::off}});
    r.boolean("normalise_lighting", out.normalise_lighting);
    if (out.reference == ReferenceMode::image && out.reference_image.empty()) {
        r.error("reference_image", "required when reference is \"image\"");
    }
    if (out.stationary_after_s < out.short_history_s) {
        r.error("stationary_after_s", "must be at least short_history_s (" +
                                          std::to_string(out.short_history_s) + "), got " +
                                          std::to_string(out.stationary_after_s));
    }
    if (out.long_history_s <= out.stationary_after_s) {
        r.error("long_history_s", "must be longer than stationary_after_s (" +
                                      std::to_string(out.stationary_after_s) + "), got " +
                                      std::to_string(out.long_history_s));
    }
    r.finish();
}

void read_pyramid(ObjectReader r, HsPyramidSettings& out) {
    r.integer("levels", out.levels, {0, 12});
    r.integer("min_size", out.min_size, {4, 1024});
    r.integer("max_size", out.max_size, {0, 100000});
    r.integer("warps", out.warps, {1, 10});
    r.integer("finest_warps", out.finest_warps, {1, 10});
    r.integer("iterations", out.iterations, {1, 10000});
    r.integer("finest_iterations", out.finest_iterations, {0, 10000});
    r.number("alpha2", out.alpha2, {0.0, 1e6, true, false});
    r.number("finest_alpha2", out.finest_alpha2, {0.0, 1e6, true, false});
    r.integer("wide_median", out.wide_median, {0, 15});
    if (out.wide_median != 0 && (out.wide_median < 3 || out.wide_median % 2 == 0)) {
        r.error("wide_median",
                "must be 0 (off) or odd, 3..15, got " + std::to_string(out.wide_median));
    }
    r.integer("median", out.median, {0, 5});
    if (out.median != 0 && out.median != 3 && out.median != 5) {
        r.error("median", "must be 0 (off), 3 or 5, got " + std::to_string(out.median));
    }
    r.number("highpass_sigma", out.highpass_sigma, {0.0, 3.0});
    r.number("data_eps", out.data_eps, {0.0, 255.0});
    r.number("edge_kappa", out.edge_kappa, {0.0, 255.0});
    r.number("flow_eps", out.flow_eps, {0.0, 100.0});
    r.finish();
}

void read_flow(ObjectReader r, FlowSettings& out) {
    r.choice("method", out.method,
             {{"hs", FlowMethod::hs},
              {"hs-pyramid", FlowMethod::hs_pyramid},
              {"dis", FlowMethod::dis},
              {"farneback", FlowMethod::farneback}});
    r.choice("input", out.input,
             {{"intensity", FlowInput::intensity}, {"object", FlowInput::object}});
    r.number("alpha2", out.alpha2, {0.0, 1e6, true, false});
    r.integer("iterations", out.iterations, {1, 10000});
    r.integer("threads", out.threads, {0, 256});
    read_pyramid(r.object("pyramid"), out.pyramid);
    r.finish();
}

void read_seeds(ObjectReader r, SeedSettings& out) {
    r.integer("grid", out.grid, {1, 1024});
    r.number("min_flow", out.min_flow, {0.0, 1000.0});
    r.choice("select", out.select, kSeedSelectionNames);
    r.integer("count", out.count, {1, 1000000});
    r.unsigned64("random_seed", out.random_seed);
    r.finish();
}

void read_horseshoe(ObjectReader r, HorseshoeSettings& out) {
    r.number("r_min", out.r_min, {0.0, 1000.0, true, false});
    r.number("r_max", out.r_max, {0.0, 1000.0, true, false});
    r.number("y_s", out.y_s, {0.0, 1000.0});
    if (!(out.r_max > out.r_min)) {
        r.error("r_max", "must be greater than r_min (" + std::to_string(out.r_min) + "), got " +
                             std::to_string(out.r_max));
    }
    r.finish();
}

void read_camera(ObjectReader r, CameraSettings& out) {
    r.number("azimuth_deg", out.azimuth_deg, {-360.0, 360.0});
    r.number("elevation_deg", out.elevation_deg, {-90.0, 90.0});
    r.number("distance", out.distance, {0.0, 10000.0});
    r.number("fov_deg", out.fov_deg, {1.0, 170.0});
    r.numbers("target", out.target, {-100.0, 100.0});
    r.finish();
}

// Control points of a transfer function, if `key` is given: 2..256 of them, values increasing.
void read_points(ObjectReader& r, std::string_view key, std::vector<ControlPoint>& out) {
    std::vector<ControlPoint> points;
    const bool given = r.objects(key, 2, 256, [&points](ObjectReader& p) {
        ControlPoint c;
        const Range unit{0.0, 1.0};
        p.number("value", c.value, unit);
        p.number("r", c.r, unit);
        p.number("g", c.g, unit);
        p.number("b", c.b, unit);
        p.number("a", c.a, unit);
        points.push_back(c);
    });
    if (!given) return;
    for (std::size_t i = 1; i < points.size(); ++i) {
        if (!(points[i].value > points[i - 1].value)) {
            r.errors().add(
                r.pointer() + "/" + std::string(key) + "/" + std::to_string(i) + "/value",
                "control point values must increase, got " + std::to_string(points[i].value) +
                    " after " + std::to_string(points[i - 1].value));
        }
    }
    out = std::move(points);
}

}  // namespace

void read_transfer_function_settings(ObjectReader& r, TransferFunctionSettings& out) {
    r.choice("preset", out.preset,
             {{"grey", std::string("grey")},
              {"objects", std::string("objects")},
              {"heat", std::string("heat")}});
    read_points(r, "points", out.points);
    read_points(r, "stationary_points", out.stationary_points);
    r.finish();
}

void read_render_settings(ObjectReader& r, RenderSettings& out) {
    r.integer("width", out.width, {16, 8192});
    r.integer("height", out.height, {16, 8192});
    r.integer("bricks", out.bricks, {1, 64});
    r.choice("layout", out.layout, kLayoutNames);
    r.choice("field", out.field, kFieldNames);
    r.number("flow_max", out.flow_max, {0.0, 1000.0, true, false});
    auto tf = r.object("transfer_function");
    read_transfer_function_settings(tf, out.transfer_function);
    r.choice("span", out.span, kSpanNames);
    r.number("span_interval_s", out.span_interval_s, {0.0, 3600.0, true, false});
    read_horseshoe(r.object("horseshoe"), out.horseshoe);
    read_camera(r.object("camera"), out.camera);
    r.numbers("background", out.background, {0.0, 1.0});
    r.number("samples_per_voxel", out.samples_per_voxel, {0.0, 16.0, true, false});
    r.number("early_termination", out.early_termination, {0.0, 1.0, true, false});
    r.boolean("empty_space_skipping", out.empty_space_skipping);
    auto glyphs = r.object("glyphs");
    glyphs.boolean("enabled", out.glyphs.enabled);
    glyphs.number("scale", out.glyphs.scale, {0.0, 100.0, true, false});
    glyphs.integer("every", out.glyphs.every, {1, 10000});
    glyphs.integer("max_per_brick", out.glyphs.max_per_brick, {1, 10000000});
    glyphs.choice("colour", out.glyphs.colour, kColourNames);
    glyphs.finish();
    auto lines = r.object("streamlines");
    lines.integer("steps", out.streamlines.steps, {0, 10000});
    lines.number("dt", out.streamlines.dt, {0.0, 100.0, true, false});
    lines.number("min_flow", out.streamlines.min_flow, {0.0, 1000.0});
    lines.integer("every", out.streamlines.every, {1, 10000});
    lines.number("width", out.streamlines.width, {0.0, 64.0, true, false});
    lines.choice("colour", out.streamlines.colour, kColourNames);
    lines.boolean("texture", out.streamlines.texture);
    lines.number("stripes", out.streamlines.stripes, {0.0, 1000.0, true, false});
    lines.number("phase", out.streamlines.phase, {-1e6, 1e6});
    lines.integer("max_vertices", out.streamlines.max_vertices, {2, 100000000});
    lines.finish();
    auto seeds = r.object("seeds");
    seeds.choice("select", out.seeds.select, kSeedSelectionNames);
    seeds.integer("count", out.seeds.count, {1, 1000000});
    seeds.unsigned64("random_seed", out.seeds.random_seed);
    seeds.finish();
    r.number("vt", out.vt, {-100.0, 100.0});
    auto ill = r.object("illustration");
    read_illustration_settings(ill, out.illustration);
    r.finish();
}

void read_illustration_settings(ObjectReader& r, IllustrationSettings& out) {
    const Range unit{0.0, 1.0};
    r.choice("mode", out.mode, kIllustrationModeNames);
    r.number("iso", out.iso, unit);
    r.numbers("tone_light", out.tone_light, unit);
    r.numbers("tone_dark", out.tone_dark, unit);
    r.number("toon_offset", out.toon_offset, {-1.5, 0.5});
    r.number("silhouette", out.silhouette, unit);
    r.numbers("ink_front", out.ink_front, unit);
    r.numbers("ink_back", out.ink_back, unit);
    r.numbers("paper", out.paper, unit);
    r.number("cross_hatch_deg", out.cross_hatch_deg, {0.0, 180.0});
    r.number("stroke_width", out.stroke_width, {1.0, 16.0});
    r.finish();
}

void apply_render_mode(RenderSettings& s, RenderMode mode) {
    const bool geometry = mode == RenderMode::volume_span_geometry || mode == RenderMode::all;
    s.span = mode == RenderMode::volume ? SpanMode::none
             : mode == RenderMode::all  ? SpanMode::dynamic
                                        : SpanMode::fixed;
    s.glyphs.enabled = geometry;
    if (!geometry) {
        s.streamlines.steps = 0;
    } else if (s.streamlines.steps == 0) {
        s.streamlines.steps = kModeStreamlineSteps;
    }
    s.streamlines.texture = mode == RenderMode::all;
}

Result<SeedSelectionSettings> parse_seed_selection(std::string_view text) {
    SeedSelectionSettings out;
    if (text == "all") return out;
    for (const auto& [name, select] : kSeedSelectionNames) {
        if (select == SeedSelection::all || !text.starts_with(name) ||
            text.substr(name.size(), 1) != ":") {
            continue;
        }
        const std::string_view n = text.substr(name.size() + 1);
        int value = 0;
        const auto [end, ec] = std::from_chars(n.data(), n.data() + n.size(), value);
        if (ec == std::errc() && end == n.data() + n.size() && value >= 1 && value <= 1000000) {
            out.select = select;
            out.count = value;
            return out;
        }
    }
    return usage_error("expected all, first:N or random:N (1 <= N <= 1000000), got \"" +
                       std::string(text) + "\"");
}

std::string seed_selection_name(const SeedSelectionSettings& s) {
    if (s.select == SeedSelection::all) return "all";
    return std::string(name_of(kSeedSelectionNames, s.select)) + ":" + std::to_string(s.count);
}

void read_input_fields(ObjectReader& r, InputSettings& out) {
    r.boolean("loop", out.loop);
    r.choice("pace", out.pace, {{"fast", Pacing::fast}, {"realtime", Pacing::realtime}});
    r.number("fallback_fps", out.fallback_fps, {0.0, 1000.0, true, false});
    auto c = r.object("capture");
    c.integer("width", out.capture.width, {16, 8192});
    c.integer("height", out.capture.height, {16, 8192});
    c.number("fps", out.capture.fps, {0.0, 1000.0, true, false});
    std::vector<std::string> formats;
    if (c.strings("formats", formats)) {
        static constexpr std::string_view kFormats[] = {"MJPG", "YUYV", "NV12", "GREY"};
        for (std::size_t i = 0; i < formats.size(); ++i) {
            if (std::find(std::begin(kFormats), std::end(kFormats), formats[i]) ==
                std::end(kFormats)) {
                c.errors().add(c.pointer() + "/formats/" + std::to_string(i),
                               "expected MJPG, YUYV, NV12 or GREY, got \"" + formats[i] + "\"");
            }
        }
        if (formats.empty())
            c.errors().add(c.pointer() + "/formats", "expected at least one format");
        out.capture.formats = std::move(formats);
    }
    c.integer("buffers", out.capture.buffers, {2, 32});
    c.number("no_signal_s", out.capture.no_signal_s, {0.0, 3600.0, true, false});
    c.finish();
    auto n = r.object("network");
    n.choice("transport", out.network.transport,
             {{"tcp", NetworkTransport::tcp}, {"udp", NetworkTransport::udp}});
    n.number("open_timeout_s", out.network.open_timeout_s, {0.0, 600.0, true, false});
    n.number("read_timeout_s", out.network.read_timeout_s, {0.0, 3600.0, true, false});
    n.string("password_file", out.network.password_file);
    n.string("hwaccel", out.network.hwaccel);
    if (out.network.hwaccel.empty()) {
        n.error("hwaccel", "expected auto, none or an FFmpeg device type (cuda, vaapi, ...)");
    }
    n.finish();
}

void read_input_settings(ObjectReader& r, InputSettings& out) {
    read_input_fields(r, out);
    r.finish();
}

void read_pipeline_settings(ObjectReader& r, PipelineSettings& out) {
    r.integer("max_width", out.max_width, {0, 8192});
    r.integer("max_height", out.max_height, {0, 8192});
    r.number("presmooth_sigma", out.presmooth_sigma, {0.0, 20.0});
    r.number("brick_seconds", out.brick_seconds, {0.0, 3600.0, true, false});
    r.integer("workers", out.workers, {1, 64});
    r.integer("queue_capacity", out.queue_capacity, {1, 4096});
    read_object_field(r.object("object_field"), out.object_field);
    read_flow(r.object("flow"), out.flow);
    read_seeds(r.object("seeds"), out.seeds);
    r.finish();
}

void read_event_rule_fields(ObjectReader& r, EventRuleSettings& out) {
    r.boolean("enabled", out.enabled);
    r.number("min_track_s", out.min_track_s, {0.0, 60.0});
    r.number("stopped_after_s", out.stopped_after_s, {0.0, 3600.0, true, false});
    r.number("abandoned_after_s", out.abandoned_after_s, {0.0, 86400.0, true, false});
    r.number("attended_radius", out.attended_radius, {0.0, 1.0});
    r.number("empty_after_s", out.empty_after_s, {0.0, 3600.0, true, false});
    r.number("fell_ratio", out.fell_ratio, {0.0, 1.0, true, false});
    r.number("fell_within_s", out.fell_within_s, {0.0, 60.0, true, false});
    r.number("border", out.border, {0.0, 0.5});
    r.integer("min_area", out.min_area, {1, 1000000});
}

Result<nlohmann::json> parse_json_text(std::string_view text, std::string_view origin) {
    try {
        return nlohmann::json::parse(text.begin(), text.end());
    } catch (const nlohmann::json::parse_error& e) {
        // nlohmann reports a byte offset; people want a line and a column.
        std::size_t line = 1;
        std::size_t column = 1;
        const std::size_t end = std::min<std::size_t>(e.byte == 0 ? 0 : e.byte - 1, text.size());
        for (std::size_t i = 0; i < end; ++i) {
            if (text[i] == '\n') {
                ++line;
                column = 1;
            } else {
                ++column;
            }
        }
        std::string what = e.what();
        // Drop nlohmann's "[json.exception.parse_error.101] parse error at line 1, column 2: ".
        if (const auto pos = what.find(": "); pos != std::string::npos) what = what.substr(pos + 2);
        return usage_error(std::string(origin) + ":" + std::to_string(line) + ":" +
                           std::to_string(column) + ": invalid JSON: " + what);
    } catch (const nlohmann::json::exception& e) {
        // A number beyond a double (1e400) is out_of_range, not a parse_error.
        std::string what = e.what();
        if (const auto pos = what.find("] "); pos != std::string::npos) what = what.substr(pos + 2);
        return usage_error(std::string(origin) + ": invalid JSON: " + what);
    }
}

Result<std::string> read_text_file(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    if (!in) return input_error(path + ": cannot open file");
    std::ostringstream buffer;
    buffer << in.rdbuf();
    if (in.bad()) return input_error(path + ": read error");
    return buffer.str();
}

Result<std::string> read_password_file(const std::string& path, std::string_view key_path) {
    auto text = read_text_file(path);
    if (!text) return usage_error(std::string(key_path) + ": " + text.error().message);
    std::string password = text->substr(0, text->find_first_of("\r\n"));
    if (password.empty()) {
        return usage_error(std::string(key_path) + ": " + path + " holds no password");
    }
    return password;
}

Status read_config_json(std::string_view text, std::string_view origin,
                        const std::function<void(ObjectReader& root)>& read) {
    auto json = parse_json_text(text, origin);
    if (!json) return json.error();
    ErrorList errors;
    ObjectReader root(*json, "", errors);
    read(root);
    root.finish();
    if (!errors.empty()) {
        return usage_error(std::string(origin) + ": invalid config:\n" + errors.joined());
    }
    return {};
}

void read_common_sections(ObjectReader& root, InputSettings& input, PipelineSettings& pipeline,
                          RenderSettings& render) {
    auto i = root.object("input");
    read_input_settings(i, input);
    auto p = root.object("pipeline");
    read_pipeline_settings(p, pipeline);
    auto r = root.object("render");
    read_render_settings(r, render);
}

Result<VvrConfig> parse_config(std::string_view text, std::string_view origin) {
    VvrConfig config;
    const Status read = read_config_json(text, origin, [&config](ObjectReader& root) {
        read_common_sections(root, config.input, config.pipeline, config.render);
        auto e = root.object("events");
        read_event_rule_fields(e, config.events);
        e.finish();
    });
    if (!read) return read.error();
    return config;
}

Result<VvrConfig> load_config_file(const std::string& path) {
    auto text = read_text_file(path);
    if (!text) return text.error();
    return parse_config(*text, path);
}

}  // namespace vvr::config
