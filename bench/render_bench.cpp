// Renderer throughput (SPEC §3; the paper's Table 1): frames per second of
// the horseshoe and the box for the left-box scene at 384×288, k = 5 bricks of
// 75 frames, in the default view and a close view that fills about three
// quarters of the image, and the time from "brick complete" to "image read
// back". Each benchmark's label names the GL renderer that ran it.
//
//   render/<layout>/<mode>/<W>x<H>[/close][/preview]
//   render/<layout>/cost-of-<mode>/800x600[/close]: span alone and with the
//     *-1k mode's geometry, rendered in turn, and the ratio of their times
//   render/brick-update/<W>x<H>, render/live-edge/<W>x<H>
//
// Modes: volume (object field, `objects`), volume-grey (intensity, `grey`),
// span and dynamic-span (volume + video span), the paper's geometry
// (volume + span + glyphs + streamlines of 20 steps) and all (dynamic span,
// glyphs, textured streamlines), and geometry-1k (span + about 1000 glyphs
// and 1000 streamlines: the cost of flow geometry against `span`), with
// glyphs-1k and lines-1k, each alone. The geometry is
// built once (it is kept per brick); what is timed is drawing it. /preview
// casts rays at half the size and scales the image up, as while the user
// drags the view.

#include <benchmark/benchmark.h>

#include <chrono>
#include <cmath>
#include <map>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "bench_support.hpp"
#include "vvr/config/names.hpp"
#include "vvr/pipeline/volume/pipeline.hpp"
#include "vvr/render/brick_ring.hpp"
#include "vvr/render/flow_geometry.hpp"
#include "vvr/render/gl/egl_context.hpp"
#include "vvr/render/volume_renderer.hpp"

namespace {

using namespace vvr;
using vvr::bench::check;
using vvr::bench::take;
using Clock = std::chrono::steady_clock;

constexpr int kBricks = 5;
constexpr int kPoolBricks = 7;  // bricks 0..6 of left-box: the whole story and the left box

// The GL context, the scene's bricks and one ring per field, made once on the
// benchmark thread (which is then the render thread).
struct Scene {
    render::EglContext context;
    std::vector<pipeline::BrickPtr> pool;
    int frames_per_brick = 0;
    cv::Size frame_size;
    std::map<config::RenderField, render::BrickRing> rings;
    std::optional<render::VolumeRenderer> renderer;

    static Scene& get() {
        static Scene scene = make();
        return scene;
    }

    render::RingSettings ring_settings(config::RenderField field) const {
        render::RingSettings r;
        r.bricks = kBricks;
        r.frames_per_brick = frames_per_brick;
        r.span_stride = render::span_stride_for(frames_per_brick, 25);  // 1 s at 25 fps
        r.field = field;
        return r;
    }

  private:
    static Scene make() {
        Scene s{take(render::EglContext::create()), {}, 0, {}, {}, {}};
        auto source = take(pipeline::open_source("synthetic:left-box", {}));
        pipeline::PipelineOptions options;
        // The volume shows the object field and intensity; the flow geometry needs flow and seeds.
        auto pipe = take(pipeline::Pipeline::create(std::move(source), options));
        s.frames_per_brick = pipe->frames_per_brick();
        s.frame_size = pipe->working_size();
        options.max_frames = static_cast<std::int64_t>(kPoolBricks) * s.frames_per_brick;
        pipe = take(pipeline::Pipeline::create(
            take(pipeline::open_source("synthetic:left-box", {})), options));
        pipe->start();
        while (auto brick = pipe->next_brick()) s.pool.push_back(*brick);
        pipe->stop();
        check(pipe->status());
        if (static_cast<int>(s.pool.size()) < kPoolBricks)
            throw std::runtime_error("left-box gave fewer bricks than the benchmark needs");
        for (const auto field : {config::RenderField::object, config::RenderField::intensity}) {
            auto ring = take(render::BrickRing::create(s.frame_size, s.ring_settings(field)));
            // Bricks 1..5: from the figure's entrance to the box left behind.
            for (int j = 1; j <= kBricks; ++j)
                check(ring.push(s.pool[static_cast<std::size_t>(j)]));
            s.rings.emplace(field, std::move(ring));
        }
        s.renderer.emplace(take(render::VolumeRenderer::create()));
        return s;
    }
};

enum class Mode {
    volume,
    volume_grey,
    span,
    dynamic_span,
    geometry,
    all,
    geometry_1k,
    glyphs_1k,
    lines_1k
};

// The seeds per frame (first:N) that give about `lines` streamlines over the ring.
int seeds_for_lines(const render::BrickRing& ring, config::RenderSettings s, int lines) {
    for (int n = 1; n < 10000; ++n) {
        s.seeds = {config::SeedSelection::first, n, 1};
        render::FlowGeometryCache cache;
        if (static_cast<int>(cache.update(ring.resident(), render::FlowGeometryParams::from(s))
                                 .line_first.size()) >= lines)
            return n;
    }
    return 10000;
}

config::RenderSettings settings_for(config::Layout layout, Mode mode, int width, int height) {
    config::RenderSettings s;
    s.layout = layout;
    s.width = width;
    s.height = height;
    s.bricks = kBricks;
    s.field =
        mode == Mode::volume_grey ? config::RenderField::intensity : config::RenderField::object;
    s.transfer_function.preset = mode == Mode::volume_grey ? "grey" : "objects";
    s.span = mode == Mode::span           ? config::SpanMode::fixed
             : mode == Mode::dynamic_span ? config::SpanMode::dynamic
                                          : config::SpanMode::none;
    if (mode == Mode::geometry || mode == Mode::geometry_1k || mode == Mode::glyphs_1k ||
        mode == Mode::lines_1k) {
        config::apply_render_mode(s, config::RenderMode::volume_span_geometry);
        if (mode == Mode::glyphs_1k) s.streamlines.steps = 0;
        if (mode == Mode::lines_1k) s.glyphs.enabled = false;
    } else if (mode == Mode::all) {
        config::apply_render_mode(s, config::RenderMode::all);
    }
    return s;
}

// Fraction of the image the volume covers: rendered with an opaque function.
double coverage(Scene& scene, config::RenderSettings s) {
    s.transfer_function.preset.clear();
    s.transfer_function.points = {{0.0f, 1, 1, 1, 1.0f}, {1.0f, 1, 1, 1, 1.0f}};
    s.span = config::SpanMode::none;
    s.background = {0.0f, 0.0f, 0.0f};
    const auto image =
        take(scene.renderer->render(scene.rings.at(config::RenderField::intensity), s));
    cv::Mat grey;
    cv::extractChannel(image, grey, 1);
    return static_cast<double>(cv::countNonZero(grey)) / static_cast<double>(grey.total());
}

// The close view: the camera distance at which the volume covers ~75% of the
// image, by bisection between the automatic fit and a tenth of it.
float close_distance(Scene& scene, config::Layout layout, int width, int height) {
    static std::map<std::tuple<config::Layout, int, int>, float> cache;
    const auto key = std::make_tuple(layout, width, height);
    if (auto it = cache.find(key); it != cache.end()) return it->second;
    config::RenderSettings s = settings_for(layout, Mode::volume_grey, width / 4, height / 4);
    coverage(scene, s);
    const render::Camera& fit = scene.renderer->camera();
    float far = glm::length(fit.eye - fit.target);
    float near = 0.1f * far;
    for (int i = 0; i < 20; ++i) {
        s.camera.distance = 0.5f * (near + far);
        (coverage(scene, s) > 0.75 ? near : far) = s.camera.distance;
    }
    return cache[key] = 0.5f * (near + far);
}

Scene* scene_or_skip(benchmark::State& state) {
    try {
        return &Scene::get();
    } catch (const std::exception& e) {
        state.SkipWithError(e.what());
        return nullptr;
    }
}

// Frames per second over wall time: llvmpipe renders on its own threads.
void report(benchmark::State& state, const Scene& scene, Clock::duration wall) {
    const double seconds = std::chrono::duration<double>(wall).count();
    state.counters["fps"] = static_cast<double>(state.iterations()) / seconds;
    state.counters["ms"] = 1e3 * seconds / static_cast<double>(state.iterations());
    state.SetLabel(scene.context.info().gl_renderer);
}

void BM_render(benchmark::State& state, config::Layout layout, Mode mode, int width, int height,
               bool close, bool preview) {
    Scene* scene = scene_or_skip(state);
    if (scene == nullptr) return;
    config::RenderSettings s = settings_for(layout, mode, width, height);
    try {
        if (close) s.camera.distance = close_distance(*scene, layout, width, height);
        state.counters["coverage"] = coverage(*scene, s);
    } catch (const std::exception& e) {
        state.SkipWithError(e.what());
        return;
    }
    const render::BrickRing& ring = scene->rings.at(s.field);
    if (mode == Mode::geometry_1k || mode == Mode::glyphs_1k || mode == Mode::lines_1k) {
        config::RenderSettings lines = s;
        lines.streamlines.steps = config::kModeStreamlineSteps;
        s.seeds = {config::SeedSelection::first, seeds_for_lines(ring, lines, 1000), 1};
    }
    const float scale = preview ? 0.5f : 1.0f;
    if (!scene->renderer->render(ring, s, std::nullopt, scale)) {  // warm: targets, distances
        state.SkipWithError("render failed");
        return;
    }
    const auto t0 = Clock::now();
    for (auto _ : state) {
        auto image = scene->renderer->render(ring, s, std::nullopt, scale);
        if (!image) {
            state.SkipWithError(image.error().message.c_str());
            return;
        }
        benchmark::DoNotOptimize(image->data);
    }
    report(state, *scene, Clock::now() - t0);
    state.counters["readback_ms"] = scene->renderer->last().readback_ms;
    if (scene->renderer->last().glyphs > 0 || scene->renderer->last().lines > 0) {
        state.counters["glyphs"] = scene->renderer->last().glyphs;
        state.counters["lines"] = scene->renderer->last().lines;
    }
    state.counters["skipping"] = scene->renderer->last().skipped_empty_space ? 1 : 0;
}

// The cost of flow geometry, paired: each iteration renders the same view
// with the video span alone and with `with` (one of the *-1k modes), so both
// see the same machine load; counters give both times and their ratio.
void BM_geometry_cost(benchmark::State& state, config::Layout layout, Mode with, bool close) {
    Scene* scene = scene_or_skip(state);
    if (scene == nullptr) return;
    config::RenderSettings plain = settings_for(layout, Mode::span, 800, 600);
    config::RenderSettings geometry = settings_for(layout, with, 800, 600);
    const render::BrickRing& ring = scene->rings.at(plain.field);
    try {
        if (close) plain.camera.distance = close_distance(*scene, layout, 800, 600);
    } catch (const std::exception& e) {
        state.SkipWithError(e.what());
        return;
    }
    geometry.camera = plain.camera;
    config::RenderSettings lines = geometry;
    lines.streamlines.steps = config::kModeStreamlineSteps;
    geometry.seeds = {config::SeedSelection::first, seeds_for_lines(ring, lines, 1000), 1};
    double plain_ms = 0.0;
    double geometry_ms = 0.0;
    for (const auto* s : {&plain, &geometry}) {  // warm: targets, distances, geometry built
        if (!scene->renderer->render(ring, *s)) {
            state.SkipWithError("render failed");
            return;
        }
    }
    for (auto _ : state) {
        for (const auto* s : {&plain, &geometry}) {
            const auto t0 = Clock::now();
            auto image = scene->renderer->render(ring, *s);
            if (!image) {
                state.SkipWithError(image.error().message.c_str());
                return;
            }
            benchmark::DoNotOptimize(image->data);
            (s == &plain ? plain_ms : geometry_ms) +=
                std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
        }
    }
    const auto n = static_cast<double>(state.iterations());
    state.counters["span_ms"] = plain_ms / n;
    state.counters["with_ms"] = geometry_ms / n;
    state.counters["ratio"] = geometry_ms / plain_ms;
    state.counters["glyphs"] = scene->renderer->last().glyphs;
    state.counters["lines"] = scene->renderer->last().lines;
    state.SetLabel(scene->context.info().gl_renderer);
}

// New frames reach the ring and the view is rendered and read back, in the
// default view with the object field. `step` 0: a brick completes (one slot
// upload, macro-cells); otherwise the live edge: the newest brick grows by
// `step` frames per image (8 frames: 3 images/s of a 25 fps source).
void BM_ring_update(benchmark::State& state, int width, int height, int step) {
    Scene* scene = scene_or_skip(state);
    if (scene == nullptr) return;
    auto made = render::BrickRing::create(scene->frame_size,
                                          scene->ring_settings(config::RenderField::object));
    if (!made) {
        state.SkipWithError(made.error().message.c_str());
        return;
    }
    render::BrickRing ring = std::move(made).value();
    const int m = scene->frames_per_brick;
    std::int64_t index = 0;
    int count = 0;  // frames of brick `index` in the ring
    auto push_next = [&] {
        count = step == 0 ? m : std::min(m, count + step);
        const pipeline::Brick& from = *scene->pool[static_cast<std::size_t>(index % kPoolBricks)];
        auto brick = std::make_shared<pipeline::Brick>(from);
        brick->index = index;
        brick->first_frame = index * m;
        brick->frame_count = count;
        brick->partial = brick->growing = count < m;
        brick->frames.resize(static_cast<std::size_t>(count));
        if (count == m) {
            ++index;
            count = 0;
        }
        return ring.push(brick);
    };
    for (int j = 0; j < kBricks; ++j) {
        Status st = push_next();
        while (st && count != 0) st = push_next();
        if (!st) {
            state.SkipWithError(st.error().message.c_str());
            return;
        }
    }
    const config::RenderSettings s =
        settings_for(config::Layout::horseshoe, Mode::volume, width, height);
    const auto t0 = Clock::now();
    for (auto _ : state) {
        Status pushed = push_next();
        auto image = pushed ? scene->renderer->render(ring, s) : Result<cv::Mat>(pushed.error());
        if (!image) {
            state.SkipWithError(image.error().message.c_str());
            return;
        }
        benchmark::DoNotOptimize(image->data);
    }
    report(state, *scene, Clock::now() - t0);
    if (step == 0) state.counters.erase("fps");  // not a frame rate: bricks come every 3 s
}

const char* mode_name(Mode mode) {
    switch (mode) {
        case Mode::volume:
            return "volume";
        case Mode::volume_grey:
            return "volume-grey";
        case Mode::span:
            return "span";
        case Mode::dynamic_span:
            return "dynamic-span";
        case Mode::geometry:
            return "geometry";
        case Mode::all:
            return "all";
        case Mode::geometry_1k:
            return "geometry-1k";
        case Mode::glyphs_1k:
            return "glyphs-1k";
        case Mode::lines_1k:
            return "lines-1k";
    }
    return "";
}

const int registered = [] {
    const std::pair<int, int> sizes[] = {{800, 600}, {1024, 768}, {1280, 1024}};
    for (const auto layout : {config::Layout::horseshoe, config::Layout::box}) {
        const std::string l = layout == config::Layout::box ? "box" : "horseshoe";
        for (const auto mode :
             {Mode::volume, Mode::volume_grey, Mode::span, Mode::dynamic_span, Mode::geometry,
              Mode::all, Mode::geometry_1k, Mode::glyphs_1k, Mode::lines_1k}) {
            for (const auto& [w, h] : sizes) {
                for (const bool close : {false, true}) {
                    std::string name = "render/" + l + "/" + mode_name(mode) + "/" +
                                       std::to_string(w) + "x" + std::to_string(h) +
                                       (close ? "/close" : "");
                    benchmark::RegisterBenchmark(name.c_str(), BM_render, layout, mode, w, h, close,
                                                 false)
                        ->Unit(benchmark::kMillisecond)
                        ->UseRealTime();
                    if (w == 800) {
                        benchmark::RegisterBenchmark((name + "/preview").c_str(), BM_render, layout,
                                                     mode, w, h, close, true)
                            ->Unit(benchmark::kMillisecond)
                            ->UseRealTime();
                    }
                }
            }
        }
    }
    for (const auto layout : {config::Layout::horseshoe, config::Layout::box}) {
        const std::string l = layout == config::Layout::box ? "box" : "horseshoe";
        for (const auto with : {Mode::geometry_1k, Mode::glyphs_1k, Mode::lines_1k}) {
            for (const bool close : {false, true}) {
                const std::string name = "render/" + l + "/cost-of-" + mode_name(with) +
                                         "/800x600" + (close ? "/close" : "");
                benchmark::RegisterBenchmark(name.c_str(), BM_geometry_cost, layout, with, close)
                    ->Unit(benchmark::kMillisecond)
                    ->UseRealTime();
            }
        }
    }
    benchmark::RegisterBenchmark("render/brick-update/800x600", BM_ring_update, 800, 600, 0)
        ->Unit(benchmark::kMillisecond)
        ->UseRealTime();
    benchmark::RegisterBenchmark("render/live-edge/800x600", BM_ring_update, 800, 600, 8)
        ->Unit(benchmark::kMillisecond)
        ->UseRealTime();
    return 0;
}();

}  // namespace
