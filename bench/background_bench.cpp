// Background modelling ahead of the adaptive object field (SPEC §2's reference
// R learnt per pixel): time per frame of OpenCV's MOG2 and KNN subtractors
// (shadow detection on) on the left-box scene's colour frames, and, as the
// reference in the same run, DIS-medium flow on the same frames' grey pairs.
// Benchmarks are background/<method>/<W>x<H>; compare a method with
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
        benchmark::RegisterBenchmark(("background/dis-medium-reference/" + wh).c_str(),
                                     [size](benchmark::State& s) { run_dis(s, size); })
            ->Unit(benchmark::kMillisecond)
            ->UseRealTime();
    }
    return true;
}();

}  // namespace
