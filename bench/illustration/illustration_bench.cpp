// Illustration of a 256³ volume (SPEC §4), against the paper's figures:
// preprocessing (presmoothing, gradients, curvature, pyramid; paper ~1.3 min
// on a 2002 CPU), seeding and stroke generation for 20K–50K strokes (paper
// 0.5–4 s), and rendering at 600×600 with strokes (paper 4–8 fps) and toon
// shading with silhouettes (paper ~7 fps). The volume is the synthetic
// two-lobed molecule at iso 0.25.
//
//   illustration/preprocess/256
//   illustration/strokes/<thousands>k/256       (seed density picked for about that many)
//   illustration/render/<mode>/600x600
//
// Counters: strokes, points, bytes of the strokes as kept (packed, 16 a point)
// and their fraction of the volume's bytes (as 8-bit data and as the floats
// held), frames per second.

#include <benchmark/benchmark.h>

#include <optional>
#include <string>

#include "bench_support.hpp"
#include "vvr/config/names.hpp"
#include "vvr/pipeline/illustration/curvature.hpp"
#include "vvr/pipeline/illustration/hatching.hpp"
#include "vvr/pipeline/illustration/scalar_volume.hpp"
#include "vvr/render/gl/egl_context.hpp"
#include "vvr/render/illustration_renderer.hpp"

namespace {

using namespace vvr;
using vvr::bench::check;
using vvr::bench::take;

constexpr int kN = 256;
constexpr float kIso = 0.25f;

struct Data {
    pipeline::Volume volume;
    std::optional<pipeline::CurvatureField> field;
    std::optional<pipeline::Pyramid> pyramid;

    static Data& get() {
        static Data d = [] {
            Data data{take(pipeline::synthetic_volume("molecule", kN)), {}, {}};
            data.field.emplace(pipeline::compute_curvature(data.volume));
            data.pyramid.emplace(pipeline::build_pyramid(*data.field));
            return data;
        }();
        return d;
    }
};

pipeline::StrokeSettings stroke_settings(const pipeline::Volume& v) {
    pipeline::StrokeSettings s;
    s.iso = kIso;
    s.reference = take(pipeline::parse_reference_field("cylindrical:z", v.dims));
    return s;
}

// Seed density for about `thousands` K strokes on this volume (measured: 1.0 gives ~30K).
float density_for(int thousands) { return static_cast<float>(thousands) / 30.0f; }

void BM_Preprocess(benchmark::State& state) {
    const pipeline::Volume volume = take(pipeline::synthetic_volume("molecule", kN));
    for (auto _ : state) {
        const auto field = pipeline::compute_curvature(volume);
        const auto pyramid = pipeline::build_pyramid(field);
        benchmark::DoNotOptimize(pyramid.levels.data());
    }
    state.counters["voxels"] = static_cast<double>(volume.voxels());
}
BENCHMARK(BM_Preprocess)
    ->Name("illustration/preprocess/256")
    ->Unit(benchmark::kMillisecond)
    ->Iterations(2);

pipeline::Strokes make_strokes(int thousands) {
    Data& d = Data::get();
    pipeline::SeedingSettings seeding;
    seeding.iso = kIso;
    seeding.density = density_for(thousands);
    const auto seeds = pipeline::place_seeds(*d.field, *d.pyramid, seeding);
    return pipeline::trace_strokes(*d.field, seeds, stroke_settings(d.volume));
}

void BM_Strokes(benchmark::State& state) {
    Data& d = Data::get();
    const int thousands = static_cast<int>(state.range(0));
    pipeline::SeedingSettings seeding;
    seeding.iso = kIso;
    seeding.density = density_for(thousands);
    pipeline::Strokes strokes;
    pipeline::PackedStrokes packed;
    for (auto _ : state) {
        const auto seeds = pipeline::place_seeds(*d.field, *d.pyramid, seeding);
        strokes = pipeline::trace_strokes(*d.field, seeds, stroke_settings(d.volume));
        packed = pipeline::pack_strokes(strokes, d.volume.dims);  // what is kept
        benchmark::DoNotOptimize(packed.points.data());
    }
    const auto bytes = static_cast<double>(packed.bytes());
    state.counters["strokes"] = static_cast<double>(strokes.strokes.size());
    state.counters["points"] = static_cast<double>(strokes.points.size());
    state.counters["bytes"] = bytes;
    state.counters["of_u8_volume"] = bytes / static_cast<double>(d.volume.voxels());
    state.counters["of_float_volume"] =
        bytes / static_cast<double>(d.volume.voxels() * sizeof(float));
}
BENCHMARK(BM_Strokes)
    ->Name("illustration/strokes")
    ->Arg(20)
    ->Arg(50)
    ->Unit(benchmark::kMillisecond)
    ->Iterations(3);

struct Gl {
    render::EglContext context;
    std::optional<render::IllustrationRenderer> renderer;

    static Gl& get() {
        static Gl gl = [] {
            Gl g{take(render::EglContext::create()), {}};
            g.renderer.emplace(take(render::IllustrationRenderer::create()));
            check(g.renderer->set_volume(Data::get().volume));
            return g;
        }();
        return gl;
    }
};

void BM_Render(benchmark::State& state, config::IllustrationMode mode, int thousands) {
    Gl& gl = Gl::get();
    const pipeline::Strokes strokes = thousands > 0 ? make_strokes(thousands) : pipeline::Strokes{};
    check(gl.renderer->set_strokes(strokes));
    config::IllustrationSettings settings;
    settings.mode = mode;
    settings.iso = kIso;
    const config::CameraSettings camera;
    take(gl.renderer->render(settings, camera, 600, 600));  // warm: shaders compiled on first use
    for (auto _ : state) {
        auto image = take(gl.renderer->render(settings, camera, 600, 600));
        benchmark::DoNotOptimize(image.data);
    }
    state.counters["fps"] =
        benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
    state.counters["strokes"] = static_cast<double>(strokes.strokes.size());
}
BENCHMARK_CAPTURE(BM_Render, toon_silhouette, config::IllustrationMode::toon_silhouette, 0)
    ->Name("illustration/render/toon+silhouette/600x600")
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK_CAPTURE(BM_Render, hatching_50k, config::IllustrationMode::hatching, 50)
    ->Name("illustration/render/hatching-50k/600x600")
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK_CAPTURE(BM_Render, hatching_surface_50k, config::IllustrationMode::hatching_surface, 50)
    ->Name("illustration/render/hatching+surface-50k/600x600")
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
