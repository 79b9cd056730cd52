// vvr render: the horseshoe (or box) of an input's frames, as an image.

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <mutex>
#include <string>
#include <vector>

#include <spdlog/spdlog.h>
#include <opencv2/imgproc.hpp>

#include "command_support.hpp"
#include "commands.hpp"
#include "vvr/config/config.hpp"
#include "vvr/config/names.hpp"
#include "vvr/pipeline/flow/estimator.hpp"
#include "vvr/pipeline/volume/pipeline.hpp"
#include "vvr/render/brick_ring.hpp"
#include "vvr/render/gl/egl_context.hpp"
#include "vvr/render/time_labels.hpp"
#include "vvr/render/volume_renderer.hpp"

namespace vvr::app {
namespace {

// Draws the labels as the viewer does: light text with a dark outline, on
// its side of a dot at the anchor (the box LabelLayout gives).
void draw_labels(cv::Mat& bgr, const std::vector<render::TimeLabel>& labels,
                 const render::LabelLayout& layout) {
    constexpr int kFont = cv::FONT_HERSHEY_SIMPLEX;
    int baseline = 0;
    const double scale = layout.font_px / cv::getTextSize("0", kFont, 1.0, 1, &baseline).height;
    const int thickness = std::max(1, static_cast<int>(std::lround(layout.font_px / 12.0f)));
    const cv::Scalar ink(255, 255, 255);
    const cv::Scalar outline(0, 0, 0);
    for (const render::TimeLabel& l : labels) {
        const cv::Size text = cv::getTextSize(l.text, kFont, scale, thickness, &baseline);
        const cv::Point at(static_cast<int>(std::lround(l.x)), static_cast<int>(std::lround(l.y)));
        // The text's own width, centred in the layout's box (its estimate of the width).
        const cv::Rect2f box = layout.box(l);
        const cv::Point origin(
            static_cast<int>(std::lround(box.x + 0.5f * box.width)) - text.width / 2,
            static_cast<int>(std::lround(box.y + 0.5f * box.height)) + text.height / 2);
        cv::circle(bgr, at, 2 + thickness, outline, cv::FILLED, cv::LINE_AA);
        cv::circle(bgr, at, 1 + thickness / 2, ink, cv::FILLED, cv::LINE_AA);
        cv::putText(bgr, l.text, origin, kFont, scale, outline, thickness + 2, cv::LINE_AA);
        cv::putText(bgr, l.text, origin, kFont, scale, ink, thickness, cv::LINE_AA);
    }
}

// An event type's colour, as the viewer's (BGR).
cv::Scalar event_colour(const std::string& type) {
    if (type == "entered") return {80, 175, 76};
    if (type == "left_scene") return {158, 158, 158};
    if (type == "stopped") return {0, 179, 255};
    if (type == "left_behind") return {255, 140, 59};
    if (type == "abandoned") return {59, 59, 255};
    if (type == "removed") return {255, 107, 179};
    if (type == "fell") return {0, 109, 255};
    return {139, 125, 96};
}

// Draws the event markers as the viewer does: a ring in the type's colour
// at the event's place, its type beside it.
void draw_markers(cv::Mat& bgr, const std::vector<render::EventMarker>& markers,
                  const render::LabelLayout& layout) {
    constexpr int kFont = cv::FONT_HERSHEY_SIMPLEX;
    int baseline = 0;
    const double scale =
        0.8 * layout.font_px / cv::getTextSize("0", kFont, 1.0, 1, &baseline).height;
    const int r = std::max(5, static_cast<int>(std::lround(0.6 * layout.font_px)));
    for (const render::EventMarker& m : markers) {
        const cv::Point at(static_cast<int>(std::lround(m.x)), static_cast<int>(std::lround(m.y)));
        const cv::Scalar colour = event_colour(m.type);
        cv::circle(bgr, at, r + 1, {0, 0, 0}, 3, cv::LINE_AA);
        cv::circle(bgr, at, r, colour, 2, cv::LINE_AA);
        std::string text = m.type;
        std::replace(text.begin(), text.end(), '_', ' ');
        const cv::Point origin(at.x + r + 3, at.y + r / 2);
        cv::putText(bgr, text, origin, kFont, scale, {0, 0, 0}, 3, cv::LINE_AA);
        cv::putText(bgr, text, origin, kFont, scale, colour, 1, cv::LINE_AA);
    }
}

Result<config::VvrConfig> effective_config(const RenderArgs& a) {
    auto config = load_config(a.config_path);
    if (!config) return config;
    config::RenderSettings& r = config->render;
    if (a.size) {
        auto size = parse_image_size(*a.size);
        if (!size) return size.error();
        r.width = size->width;
        r.height = size->height;
    }
    // main.cpp has checked the names; unknown ones keep the setting.
    if (a.layout) r.layout = config::value_of(config::kLayoutNames, *a.layout, r.layout);
    if (a.field) r.field = config::value_of(config::kFieldNames, *a.field, r.field);
    if (a.tf) {
        r.transfer_function.preset = *a.tf;
        r.transfer_function.points.clear();
    } else if (a.field && r.transfer_function.points.empty()) {
        // A field without a function: the one made for it.
        r.transfer_function.preset = config::default_preset(r.field);
    }
    // A mode first: the options below refine it. The illustration modes
    // draw the field's iso-surface instead of the volume, span and geometry kept.
    if (a.mode) {
        const auto unknown = static_cast<config::IllustrationMode>(-1);
        const auto ill = config::value_of(config::kIllustrationModeNames, *a.mode, unknown);
        if (ill == unknown) {
            config::apply_render_mode(r, config::value_of(config::kRenderModeNames, *a.mode,
                                                          config::RenderMode::volume_span));
            r.illustration.mode = config::IllustrationMode::none;
        } else {
            r.illustration.mode = ill;
        }
    }
    if (a.iso) r.illustration.iso = *a.iso;
    if (a.span) r.span = config::value_of(config::kSpanNames, *a.span, r.span);
    if (a.azimuth) r.camera.azimuth_deg = *a.azimuth;
    if (a.elevation) r.camera.elevation_deg = *a.elevation;
    if (a.distance) r.camera.distance = *a.distance;
    if (a.bricks) r.bricks = *a.bricks;
    if (a.glyphs) r.glyphs.enabled = true;
    if (a.glyph_scale) r.glyphs.scale = *a.glyph_scale;
    if (a.streamlines) r.streamlines.steps = *a.streamlines;
    if (a.dt) r.streamlines.dt = *a.dt;
    if (a.trace_texture) r.streamlines.texture = true;
    if (a.phase) r.streamlines.phase = *a.phase;
    if (a.vt) r.vt = *a.vt;
    if (a.seeds) {
        auto pick = config::parse_seed_selection(*a.seeds);
        if (!pick) return usage_error("--seeds: " + pick.error().message);
        r.seeds = *pick;
    }
    if (a.grid) config->pipeline.seeds.grid = *a.grid;
    if (a.min_flow) config->pipeline.seeds.min_flow = *a.min_flow;
    if (a.flow) {
        auto method = pipeline::parse_flow_method(*a.flow);
        if (!method) return method.error();
        config->pipeline.flow.method = *method;
    }
    return config;
}

}  // namespace

int run_render(const RenderArgs& args) {
    auto config = effective_config(args);
    if (!config) {
        spdlog::error("{}", config.error().message);
        return exit_code(config.error());
    }
    if (args.info) {
        auto context = make_context(args.egl);
        if (!context) {
            spdlog::error("{}", context.error().message);
            return 1;
        }
        std::printf("%s\n", context->describe().c_str());
        return 0;
    }
    const std::string ext = std::filesystem::path(args.out).extension().string();
    if (ext != ".png" && ext != ".jpg" && ext != ".jpeg") {
        spdlog::error("--out {}: expected a .png, .jpg or .jpeg file", args.out);
        return 2;
    }
    if (args.from && args.to && *args.to <= *args.from) {
        spdlog::error("--from {} --to {}: the range is empty", *args.from, *args.to);
        return 2;
    }
    const config::RenderSettings& rs = config->render;

    pipeline::PipelineOptions options;
    options.pipeline = config->pipeline;
    options.pace = config::Pacing::fast;  // a still image: every frame, as fast as possible
    options.compute_flow =
        rs.field == config::RenderField::flow || render::FlowGeometryParams::from(rs).any();
    if (args.to) options.max_frames = *args.to;
    options.span_interval_s = rs.span_interval_s;  // the ring's colour frames, as below
    // The events of the frames shown are marked on the volume (as the viewer does).
    std::mutex events_mu;
    std::map<std::string, pipeline::Event> events;  // by id, as each is now; guarded by events_mu
    options.events = config->events;
    if (args.no_markers) options.events.enabled = false;
    options.on_event = [&](const pipeline::EventUpdate& u) {
        std::lock_guard lock(events_mu);
        events[u.event.id] = u.event;
    };
    auto created = open_pipeline(args.input, config->input, options);
    if (!created) {
        spdlog::error("{}", created.error().message);
        return exit_code(created.error());
    }
    pipeline::Pipeline& pipe = **created;
    const int m = pipe.frames_per_brick();
    const int ring_frames = rs.bricks * m;
    if (args.from && args.to && *args.to - *args.from > ring_frames) {
        spdlog::error(
            "--from {} --to {}: {} frames do not fit the ring of {} bricks of {} frames "
            "(raise --bricks or /render/bricks)",
            *args.from, *args.to, *args.to - *args.from, rs.bricks, m);
        return 2;
    }

    auto context = make_context(args.egl);
    if (!context) {
        spdlog::error("{}", context.error().message);
        return 1;
    }
    spdlog::info("renderer: {} ({})", context->info().gl_renderer, context->info().platform);
    render::RingSettings ring_settings;
    ring_settings.bricks = rs.bricks;
    ring_settings.frames_per_brick = m;
    ring_settings.span_stride = render::span_stride_for(
        m, static_cast<int>(std::lround(rs.span_interval_s * pipe.source_info().fps)));
    ring_settings.field = rs.field;
    ring_settings.flow_max = rs.flow_max;
    auto ring = render::BrickRing::create(pipe.working_size(), ring_settings);
    if (!ring) {
        spdlog::error("{}", ring.error().message);
        return 1;
    }

    pipe.start();
    while (auto brick = pipe.next_brick()) {
        if (Status s = ring->push(*brick); !s) {
            spdlog::error("{}", s.error().message);
            return 1;
        }
    }
    pipe.stop();
    if (Status s = pipe.status(); !s) return exit_code(s.error());
    if (ring->end_frame() == 0) {
        spdlog::error("{}: no frames", pipeline::display_input(args.input));
        return 1;
    }

    render::FrameWindow window = render::default_window(*ring);
    // A camera's frames the pipeline had no room for are dropped, not in the
    // volume: its window ends where its frames do.
    const std::int64_t dropped = static_cast<std::int64_t>(pipe.stats().dropped);
    std::optional<std::int64_t> to = args.to;
    if (to && *to > ring->end_frame() && pipe.source_info().live && dropped > 0) {
        spdlog::warn(
            "--to {}: {} frames of {} were dropped (the pipeline fell behind the "
            "camera); the volume ends at frame {}",
            *to, dropped, pipeline::display_input(args.input), ring->end_frame());
        to = ring->end_frame();
    }
    if (to) {
        if (*to > ring->end_frame()) {
            spdlog::error("--to {}: {} has only {} frames", *args.to,
                          pipeline::display_input(args.input), ring->end_frame());
            return 2;
        }
        window.end = *to;
    }
    if (args.from)
        window.first = *args.from;
    else if (to)
        window.first = std::max(ring->first_frame(), window.end - ring_frames);
    if (window.first < ring->first_frame() || window.first >= window.end) {
        spdlog::error("--from {}: frames [{}, {}) are not all in the ring, which holds [{}, {})",
                      window.first, window.first, window.end, ring->first_frame(),
                      ring->end_frame());
        return 2;
    }

    auto renderer = render::VolumeRenderer::create();
    if (!renderer) {
        spdlog::error("{}", renderer.error().message);
        return 1;
    }
    auto image = renderer->render(*ring, rs, window);
    if (!image) {
        spdlog::error("{}", image.error().message);
        return exit_code(image.error());
    }
    std::size_t labelled = 0;
    if (!args.no_labels) {
        const cv::Size size = image->size();
        const auto labels = render::time_labels(
            *ring, *renderer, size,
            pipe.source_info().live ? render::LabelClock::wall : render::LabelClock::media);
        draw_labels(*image, labels, render::LabelLayout::for_image(size));
        labelled = labels.size();
    }
    std::size_t marked = 0;
    if (!args.no_markers) {
        const pipeline::SourceInfo info = pipe.source_info();
        std::vector<render::EventMarker> markers;
        {
            std::lock_guard lock(events_mu);  // the pipeline has stopped; for the record
            for (const auto& [id, e] : events) {
                if (e.type == pipeline::EventType::scene_empty || info.width <= 0) continue;
                render::EventMarker marker;
                marker.id = id;
                marker.type = pipeline::to_string(e.type);
                marker.frame = e.first_frame;
                marker.centre = {
                    (e.bbox.x + 0.5f * e.bbox.width) / static_cast<float>(info.width),
                    (e.bbox.y + 0.5f * e.bbox.height) / static_cast<float>(info.height)};
                markers.push_back(std::move(marker));
            }
        }
        const auto placed =
            render::place_markers(std::move(markers), renderer->window(), renderer->geometry(),
                                  renderer->camera(), image->size());
        draw_markers(*image, placed, render::LabelLayout::for_image(image->size()));
        marked = placed.size();
    }
    // Like `process --out`, the folder is made if it is not there.
    if (const auto dir = std::filesystem::path(args.out).parent_path(); !dir.empty()) {
        std::error_code ec;
        std::filesystem::create_directories(dir, ec);
        if (ec) {
            spdlog::error("{}: cannot create the folder: {}", dir.string(), ec.message());
            return 1;
        }
    }
    if (int rc = write_image(args.out, *image); rc != 0) return rc;
    const auto& stats = renderer->last();
    spdlog::info("{}: frames [{}, {}) as a {}x{} {}, {:.1f} ms{}, {} time labels, {} event markers",
                 args.out, window.first, window.end, rs.width, rs.height,
                 rs.layout == config::Layout::box ? "box" : "horseshoe", stats.render_ms,
                 stats.skipped_empty_space ? " (empty space skipped)" : "", labelled, marked);
    if (stats.glyphs > 0 || stats.lines > 0) {
        const auto& cache = renderer->geometry_cache();
        spdlog::info(
            "flow geometry: {} glyphs, {} streamlines ({} vertices) from {} seed points "
            "shared by {} seed uses; {:.1f} ms to build and upload",
            stats.glyphs, stats.lines, stats.line_vertices, cache.seeds().points_in_use(),
            cache.stats().seed_uses, stats.geometry_ms);
    }
    if (rs.illustration.mode == config::IllustrationMode::hatching ||
        rs.illustration.mode == config::IllustrationMode::hatching_surface) {
        spdlog::info("hatching: {} strokes at iso {}; {:.1f} ms to build and upload", stats.strokes,
                     rs.illustration.iso, stats.strokes_ms);
    }
    return 0;
}

}  // namespace vvr::app
