// Background modelling for the adaptive object field (SPEC §2's reference R
// learnt per pixel): time per frame of OpenCV's MOG2 and KNN subtractors
// (shadow detection on) alone, of the whole background model of the object
// field (analysis/background_model.hpp: two models, the lighting fit, the
// cleaning, with MOG2 or KNN), all on the left-box scene's colour frames, and,
// as the reference in the same run, DIS-medium flow on the same frames' grey
// pairs. Benchmarks are background/<method>/<W>x<H>; compare a method with
// background/dis-medium-reference at the same size.
//
//   vvr_bench --benchmark_filter=background/

#include <benchmark/benchmark.h>

#include <string>
#include <vector>

#include <opencv2/imgproc.hpp>
#include <opencv2/video/background_segm.hpp>
#include <opencv2/video/tracking.hpp>

#include "bench_support.hpp"
#include "vvr/pipeline/analysis/background_model.hpp"
#include "vvr/pipeline/source/synthetic.hpp"

namespace {

using vvr::bench::take;

// 100 frames of the figure walking in and stopping, in colour, rendered once per size.
const std::vector<cv::Mat>& frames(cv::Size size) {
    static std::vector<std::vector<cv::Mat>> cache;
    static std::vector<cv::Size> sizes;
    for (std::size_t i = 0; i < sizes.size(); ++i) {
        if (sizes[i] == size) return cache[i];
    }
    vvr::pipeline::SceneParams params;
    params.width = size.width;
    params.height = size.height;
    params.noise = 2.0;  // a camera's grain
    const auto scene = take(vvr::pipeline::make_synthetic_scene("left-box", params));
    std::vector<cv::Mat> out(100);
    for (std::int64_t t = 0; t < 100; ++t) scene->render(100 + t, out[static_cast<std::size_t>(t)]);
    sizes.push_back(size);
    cache.push_back(std::move(out));
    return cache.back();
}

void run_subtractor(benchmark::State& state, cv::Size size, bool knn) {
    const auto& f = frames(size);
    cv::Ptr<cv::BackgroundSubtractor> model =
        knn ? cv::Ptr<cv::BackgroundSubtractor>(cv::createBackgroundSubtractorKNN(75, 400, true))
            : cv::Ptr<cv::BackgroundSubtractor>(cv::createBackgroundSubtractorMOG2(75, 16, true));
    cv::Mat mask;
    std::size_t i = 0;
    for (auto _ : state) {
        model->apply(f[i++ % f.size()], mask);
        benchmark::DoNotOptimize(mask.data);
    }
}

void run_model(benchmark::State& state, cv::Size size, vvr::config::BackgroundKind kind) {
    const auto& f = frames(size);
    std::vector<cv::Mat> grey(f.size());
    for (std::size_t i = 0; i < f.size(); ++i) cv::cvtColor(f[i], grey[i], cv::COLOR_BGR2GRAY);
    vvr::config::ObjectFieldSettings settings;
    settings.model = kind;
    auto model = take(vvr::pipeline::BackgroundModel::create(settings, size, 25.0));
    std::size_t i = 0;
    for (auto _ : state) {
        const std::size_t k = i++ % f.size();
        auto masks = model.update(f[k], grey[k], {});
        benchmark::DoNotOptimize(masks.moving.data);
    }
}

// The default object field over a whole scene: the fraction of voxels (frame
// pixels over all frames) the objects transfer function does not leave
// empty, per field, as counters; the time is the scene's.
void run_occupancy(benchmark::State& state, const std::string& name) {
    const auto scene = take(vvr::pipeline::parse_synthetic_scene(name));
    const cv::Size size(scene->params().width, scene->params().height);
    std::vector<cv::Mat> colour(static_cast<std::size_t>(scene->frame_count()));
    std::vector<cv::Mat> grey(colour.size());
    for (std::size_t t = 0; t < colour.size(); ++t) {
        scene->render(static_cast<std::int64_t>(t), colour[t]);
        cv::cvtColor(colour[t], grey[t], cv::COLOR_BGR2GRAY);
        cv::GaussianBlur(grey[t], grey[t], {0, 0}, 1.0, 0, cv::BORDER_REPLICATE);
    }
    double moving = 0;
    double stationary = 0;
    for (auto _ : state) {
        auto model = take(vvr::pipeline::BackgroundModel::create({}, size, scene->params().fps));
        moving = 0;
        stationary = 0;
        for (std::size_t t = 0; t < colour.size(); ++t) {
            const auto masks = model.update(colour[t], grey[t], {});
            // The objects function is transparent below 0.1 of the range.
            moving += cv::countNonZero(masks.moving > 25);
            stationary += cv::countNonZero(masks.stationary > 25);
        }
    }
    const double voxels = static_cast<double>(size.area()) * static_cast<double>(colour.size());
    state.counters["moving_voxels"] = moving / voxels;
    state.counters["stationary_voxels"] = stationary / voxels;
    state.counters["non_empty_voxels"] = (moving + stationary) / voxels;
}

void run_dis(benchmark::State& state, cv::Size size) {
    const auto& f = frames(size);
    std::vector<cv::Mat> grey(f.size());
    for (std::size_t i = 0; i < f.size(); ++i) cv::cvtColor(f[i], grey[i], cv::COLOR_BGR2GRAY);
    auto dis = cv::DISOpticalFlow::create(cv::DISOpticalFlow::PRESET_MEDIUM);
    cv::Mat flow;
    std::size_t i = 0;
    for (auto _ : state) {
        const std::size_t k = i++ % (grey.size() - 1);
        dis->calc(grey[k], grey[k + 1], flow);
        benchmark::DoNotOptimize(flow.data);
    }
}

const bool registered = [] {
    for (const cv::Size size : {cv::Size(384, 288), cv::Size(768, 576)}) {
        const std::string wh = std::to_string(size.width) + "x" + std::to_string(size.height);
        benchmark::RegisterBenchmark(
            ("background/mog2/" + wh).c_str(),
            [size](benchmark::State& s) { run_subtractor(s, size, false); })
            ->Unit(benchmark::kMillisecond)
            ->UseRealTime();
        benchmark::RegisterBenchmark(("background/knn/" + wh).c_str(),
                                     [size](benchmark::State& s) { run_subtractor(s, size, true); })
            ->Unit(benchmark::kMillisecond)
            ->UseRealTime();
        benchmark::RegisterBenchmark(
            ("background/object-field-mog2/" + wh).c_str(),
            [size](benchmark::State& s) { run_model(s, size, vvr::config::BackgroundKind::mog2); })
            ->Unit(benchmark::kMillisecond)
            ->UseRealTime();
        benchmark::RegisterBenchmark(
            ("background/object-field-knn/" + wh).c_str(),
            [size](benchmark::State& s) { run_model(s, size, vvr::config::BackgroundKind::knn); })
            ->Unit(benchmark::kMillisecond)
            ->UseRealTime();
        benchmark::RegisterBenchmark(("background/dis-medium-reference/" + wh).c_str(),
                                     [size](benchmark::State& s) { run_dis(s, size); })
            ->Unit(benchmark::kMillisecond)
            ->UseRealTime();
    }
    for (const char* scene : {"crowd-start", "lights", "left-bag", "left-box", "fall"}) {
        benchmark::RegisterBenchmark((std::string("background/occupancy/") + scene).c_str(),
                                     [scene](benchmark::State& s) { run_occupancy(s, scene); })
            ->Unit(benchmark::kMillisecond)
            ->Iterations(1);
    }
    return true;
}();

}  // namespace
