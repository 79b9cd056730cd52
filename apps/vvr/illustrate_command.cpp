// vvr illustrate: a plain volume's iso-surface as an illustration (SPEC §4),
// toon shaded, outlined, hatched, as an image.

#include <chrono>
#include <cstdio>
#include <iostream>

#include <spdlog/spdlog.h>
#include <nlohmann/json.hpp>

#include "command_support.hpp"
#include "commands.hpp"
#include "vvr/config/names.hpp"
#include "vvr/pipeline/illustration/curvature.hpp"
#include "vvr/pipeline/illustration/hatching.hpp"
#include "vvr/pipeline/illustration/scalar_volume.hpp"
#include "vvr/render/illustration_renderer.hpp"

namespace vvr::app {
namespace {

using Clock = std::chrono::steady_clock;

double ms_since(Clock::time_point t) {
    return std::chrono::duration<double, std::milli>(Clock::now() - t).count();
}

Result<pipeline::Volume> load(const IllustrateArgs& a) {
    std::array<int, 3> dims{0, 0, 0};
    if (a.dims) {
        auto d = pipeline::parse_dims(*a.dims);
        if (!d) return d.error();
        dims = *d;
    }
    auto type = pipeline::parse_voxel_type(a.type);
    if (!type) return type.error();
    return pipeline::open_volume(a.volume, dims, *type, a.synthetic_size);
}

}  // namespace

int run_illustrate(const IllustrateArgs& a) {
    const auto fail = [](const Error& e) {
        spdlog::error("{}", e.message);
        return exit_code(e);
    };
    config::IllustrationSettings s;
    const auto unknown = static_cast<config::IllustrationMode>(-1);
    s.mode = config::value_of(config::kIllustrationModeNames, a.mode, unknown);
    if (s.mode == unknown) return fail(usage_error("--mode " + a.mode + ": unknown"));
    auto size = parse_image_size(a.size);
    if (!size) return fail(size.error());
    s.iso = a.iso;
    s.toon_offset = a.toon_offset;
    s.silhouette = a.silhouette;
    s.cross_hatch_deg = a.cross_angle;
    s.stroke_width = a.stroke_width;

    const auto t_load = Clock::now();
    auto volume = load(a);
    if (!volume) return fail(volume.error());
    const double load_ms = ms_since(t_load);
    auto reference = pipeline::parse_reference_field(a.reference, volume->dims);
    if (!reference) return fail(reference.error());

    // The presmoothed field is what is drawn and hatched: strokes lie in front
    // of the very surface the rays find.
    const auto t_smooth = Clock::now();
    const pipeline::Volume shown = pipeline::gaussian_smooth(*volume, a.smooth);
    const double smooth_ms = ms_since(t_smooth);
    const bool hatching = s.mode == config::IllustrationMode::hatching ||
                          s.mode == config::IllustrationMode::hatching_surface;
    nlohmann::json summary = {
        {"volume", a.volume},
        {"dims", volume->dims},
        {"iso", a.iso},
        {"mode", a.mode},
        {"timing", {{"load_ms", load_ms}, {"smooth_ms", smooth_ms}}},
    };
    pipeline::Strokes strokes;
    if (hatching) {
        // Preprocessing (gradients, curvature, pyramid), then seeds and strokes.
        const auto t_pre = Clock::now();
        pipeline::CurvatureSettings cs;
        cs.presmooth_sigma = 0.0f;  // done above
        const pipeline::CurvatureField field = pipeline::compute_curvature(shown, cs);
        const pipeline::Pyramid pyramid = pipeline::build_pyramid(field);
        const double pre_ms = smooth_ms + ms_since(t_pre);
        const auto t_strokes = Clock::now();
        pipeline::SeedingSettings seeding;
        seeding.iso = a.iso;
        seeding.density = a.density;
        seeding.random_seed = a.seed;
        pipeline::SeedingStats seed_stats;
        const auto seeds = pipeline::place_seeds(field, pyramid, seeding, &seed_stats);
        pipeline::StrokeSettings ss;
        ss.iso = a.iso;
        ss.max_length = a.stroke_length;
        ss.max_angle_deg = a.stroke_angle;
        ss.cross_hatches = a.cross_hatch;
        ss.reference = *reference;
        pipeline::StrokeStats stroke_stats;
        strokes = pipeline::trace_strokes(field, seeds, ss, &stroke_stats);
        const std::size_t packed = pipeline::pack_strokes(strokes, volume->dims).bytes();
        const double stroke_ms = ms_since(t_strokes);
        spdlog::info(
            "{}: {} seeds, {} strokes of {} points ({:.1f} KiB packed; the volume {:.1f} "
            "KiB) in {:.0f} ms after {:.0f} ms of preprocessing",
            a.volume, seeds.size(), strokes.strokes.size(), strokes.points.size(), packed / 1024.0,
            volume->voxels() * sizeof(float) / 1024.0, stroke_ms, pre_ms);
        if (strokes.strokes.empty()) {
            spdlog::warn("{}: no strokes at iso {} (is the value inside the volume's range?)",
                         a.volume, a.iso);
        }
        summary["seeds"] = seeds.size();
        summary["strokes"] = strokes.strokes.size();
        summary["points"] = strokes.points.size();
        summary["stroke_bytes"] = packed;
        summary["volume_bytes"] = volume->voxels() * sizeof(float);
        summary["umbilics"] = field.umbilics;
        summary["timing"]["preprocess_ms"] = pre_ms;
        summary["timing"]["strokes_ms"] = stroke_ms;
    }

    auto context = make_context(a.egl);
    if (!context) return fail(context.error());
    auto renderer = render::IllustrationRenderer::create();
    if (!renderer) return fail(renderer.error());
    if (Status st = renderer->set_volume(shown); !st) return fail(st.error());
    if (Status st = renderer->set_strokes(strokes); !st) return fail(st.error());
    config::CameraSettings camera;
    if (a.azimuth) camera.azimuth_deg = *a.azimuth;
    if (a.elevation) camera.elevation_deg = *a.elevation;
    if (a.distance) camera.distance = *a.distance;
    auto image = renderer->render(s, camera, size->width, size->height);
    if (!image) return fail(image.error());
    summary["timing"]["render_ms"] = renderer->last().render_ms;
    if (int rc = write_image(a.out, *image); rc != 0) return rc;
    spdlog::info("{}: {} {}x{} in {:.1f} ms", a.out, a.mode, size->width, size->height,
                 renderer->last().render_ms);
    if (a.json) std::cout << summary.dump(2) << '\n';
    return 0;
}

}  // namespace vvr::app
