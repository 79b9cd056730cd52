// Flow geometry building per brick (SPEC §3; render/flow_geometry.hpp): the
// time to build one new brick's glyphs and streamlines as the ring advances,
// for about 1K and 10K seeds per brick. Frames are the spinning disc with
// its exact flow (a field that moves everywhere, so every trace runs its
// full length) at 384×288, bricks of 75 frames, k = 5.
//
//   geometry/brick/<seeds per brick>/<steps>

#include <benchmark/benchmark.h>

#include <algorithm>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "vvr/pipeline/source/synthetic.hpp"
#include "vvr/pipeline/volume/seeds.hpp"
#include "vvr/render/flow_geometry.hpp"

namespace {

using namespace vvr;

constexpr int kFramesPerBrick = 75;
constexpr int kBricks = 5;

// One brick's frames of the rotate scene, every frame seeded on a 4-px grid
// (in importance order, as the pipeline leaves them).
const std::vector<pipeline::FieldFramePtr>& base_frames() {
    static const std::vector<pipeline::FieldFramePtr> frames = [] {
        auto scene = pipeline::parse_synthetic_scene("rotate?width=384&height=288");
        if (!scene) throw std::runtime_error(scene.error().message);
        config::SeedSettings seeds;
        seeds.grid = 4;
        seeds.min_flow = 0.1f;
        std::vector<pipeline::FieldFramePtr> out;
        for (int i = 0; i < kFramesPerBrick; ++i) {
            pipeline::FrameFields f;
            auto frame = std::make_shared<pipeline::Frame>();
            frame->grey = cv::Mat::zeros(288, 384, CV_8UC1);
            f.frame = std::move(frame);
            f.index = i;
            (*scene)->true_flow(i, f.flow);
            f.seeds = pipeline::generate_seeds(f.flow, seeds);
            out.push_back(pipeline::pack(f, false));
        }
        return out;
    }();
    return frames;
}

// Brick j: the base frames, numbered as the j-th brick of the stream.
pipeline::BrickPtr make_brick(int j) {
    auto b = std::make_shared<pipeline::Brick>();
    b->index = j;
    b->first_frame = static_cast<std::int64_t>(j) * kFramesPerBrick;
    b->frame_count = kFramesPerBrick;
    for (const auto& f : base_frames()) {
        auto copy = std::make_shared<pipeline::FieldFrame>(*f);  // shares the flow
        copy->index += b->first_frame;
        b->frames.push_back(copy);
    }
    return b;
}

void BM_geometry_brick(benchmark::State& state, int seeds_per_brick, int steps) {
    render::FlowGeometryParams params;
    params.glyphs = true;
    params.glyph_every = 1;
    params.line_every = 1;
    params.lines.steps = steps;
    params.seeds = {config::SeedSelection::first, seeds_per_brick / kFramesPerBrick, 1};
    render::FlowGeometryCache cache;
    std::vector<pipeline::BrickPtr> resident;
    for (int j = 0; j < kBricks; ++j) resident.push_back(make_brick(j));
    cache.update(resident, params);  // the first k bricks
    const std::uint64_t built = cache.stats().bricks_built;
    int next = kBricks;
    double build_ms = 0.0;
    for (auto _ : state) {
        state.PauseTiming();
        resident.erase(resident.begin());
        resident.push_back(make_brick(next++));
        state.ResumeTiming();
        // The ring advanced by one brick: one built, one dropped, k − 1 kept.
        const render::FlowGeometry& g = cache.update(resident, params);
        benchmark::DoNotOptimize(g.vertices.data());
        build_ms += cache.stats().last_build_ms;
    }
    const double bricks_built = static_cast<double>(cache.stats().bricks_built - built);
    state.counters["bricks_built"] = bricks_built;
    state.counters["build_ms"] = build_ms / std::max(bricks_built, 1.0);
    state.counters["seeds"] = static_cast<double>(cache.stats().seed_uses) / kBricks;
    state.counters["shared_points"] = static_cast<double>(cache.seeds().points_in_use());
    state.counters["vertices"] =
        static_cast<double>(cache.update(resident, params).vertices.size()) / kBricks;
}

const int registered = [] {
    for (const int seeds : {1000, 10000}) {
        for (const int steps : {20}) {
            const std::string name =
                "geometry/brick/" + std::to_string(seeds) + "/" + std::to_string(steps);
            benchmark::RegisterBenchmark(name.c_str(), BM_geometry_brick, seeds, steps)
                ->Unit(benchmark::kMillisecond);
        }
    }
    return 0;
}();

}  // namespace
