// Background modelling for the adaptive object field (SPEC §2's reference R
// learnt per pixel): time per frame of one subtractor alone — our Gaussian
// mixture (analysis/gaussian_mixture.hpp), OpenCV's MOG2 with the same model
// (three modes, shadow detection: the reference), OpenCV's KNN — and of the
// whole background model of the object field (analysis/background_model.hpp:
// two models at model_scale, the lighting fit, the cleaning, with our mixture
// or KNN), and, as a reference in the same run, DIS-medium flow on the same
// frames' grey pairs. Frames: the left-box scene with a camera's grain, and
// real footage (METHOD-vtest: vtest.avi from OpenCV's samples, $VVR_VTEST or
// Debian's opencv-doc; skipped with a message when missing). Benchmarks are
// background/<method>[-vtest]/<W>x<H>; compare a method with
// background/opencv-mog2 or background/dis-medium-reference at the same size
// and frames.
//
//   vvr_bench --benchmark_filter=background/

#include <benchmark/benchmark.h>

#include <cstdlib>
#include <functional>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include <opencv2/imgproc.hpp>
#include <opencv2/video/background_segm.hpp>
#include <opencv2/video/tracking.hpp>
#include <opencv2/videoio.hpp>

#include "bench_support.hpp"
#include "vvr/pipeline/analysis/background_model.hpp"
#include "vvr/pipeline/analysis/gaussian_mixture.hpp"
#include "vvr/pipeline/source/synthetic.hpp"

namespace {

using vvr::bench::take;

enum class Footage { synthetic, vtest };

// 100 frames of the figure walking in and stopping, or 200 of vtest.avi from
// its frame 100 (people walking through a hall), in colour, at `size`; made
// once per footage and size. Empty when vtest.avi is missing.
const std::vector<cv::Mat>& frames(Footage footage, cv::Size size) {
    static std::map<std::pair<Footage, std::pair<int, int>>, std::vector<cv::Mat>> cache;
    const auto key = std::pair{footage, std::pair{size.width, size.height}};
    if (auto it = cache.find(key); it != cache.end()) return it->second;
    std::vector<cv::Mat> out;
    if (footage == Footage::synthetic) {
        vvr::pipeline::SceneParams params;
        params.width = size.width;
        params.height = size.height;
        params.noise = 2.0;  // a camera's grain
        const auto scene = take(vvr::pipeline::make_synthetic_scene("left-box", params));
        out.resize(100);
        for (std::int64_t t = 0; t < 100; ++t)
            scene->render(100 + t, out[static_cast<std::size_t>(t)]);
    } else {
        cv::VideoCapture capture(vvr::bench::vtest_path());
        cv::Mat frame;
        for (int t = 0; capture.isOpened() && t < 300 && capture.read(frame); ++t) {
            if (t < 100) continue;
            cv::Mat scaled;
            cv::resize(frame, scaled, size, 0, 0, cv::INTER_AREA);
            out.push_back(scaled);
        }
    }
    return cache.emplace(key, std::move(out)).first->second;
}

// The frames, or a skip with the reason when there are none.
const std::vector<cv::Mat>* frames_or_skip(benchmark::State& state, Footage footage,
                                           cv::Size size) {
    const auto& f = frames(footage, size);
    if (f.empty()) {
        state.SkipWithError(vvr::bench::kNoVtest);
        return nullptr;
    }
    return &f;
}

enum class Subtractor { mixture, opencv_mog2, knn };

void run_subtractor(benchmark::State& state, Footage footage, cv::Size size, Subtractor kind) {
    const auto* f = frames_or_skip(state, footage, size);
    if (!f) return;
    cv::Ptr<cv::BackgroundSubtractor> model;
    if (kind == Subtractor::mixture) {
        model = cv::makePtr<vvr::pipeline::GaussianMixture>();
    } else if (kind == Subtractor::opencv_mog2) {
        auto mog2 = cv::createBackgroundSubtractorMOG2(500, 16, true);
        mog2->setNMixtures(vvr::pipeline::GaussianMixture::kModes);
        model = mog2;
    } else {
        model = cv::createBackgroundSubtractorKNN(500, 400, true);
    }
    // Learnt at the short model's rate (3 s at 25 fps), after a warm-up pass.
    cv::Mat mask;
    for (const auto& frame : *f) model->apply(frame, mask);
    std::size_t i = 0;
    for (auto _ : state) {
        model->apply((*f)[i++ % f->size()], mask, 0.0014);
        benchmark::DoNotOptimize(mask.data);
    }
}

void run_model(benchmark::State& state, Footage footage, cv::Size size,
               vvr::config::BackgroundKind kind) {
    const auto* f = frames_or_skip(state, footage, size);
    if (!f) return;
    std::vector<cv::Mat> grey(f->size());
    for (std::size_t i = 0; i < f->size(); ++i) cv::cvtColor((*f)[i], grey[i], cv::COLOR_BGR2GRAY);
    vvr::config::ObjectFieldSettings settings;
    settings.model = kind;
    auto model = take(vvr::pipeline::BackgroundModel::create(settings, size, 25.0));
    std::size_t i = 0;
    for (auto _ : state) {
        const std::size_t k = i++ % f->size();
        auto masks = model.update((*f)[k], grey[k], {});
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

void run_dis(benchmark::State& state, Footage footage, cv::Size size) {
    const auto* f = frames_or_skip(state, footage, size);
    if (!f) return;
    std::vector<cv::Mat> grey(f->size());
    for (std::size_t i = 0; i < f->size(); ++i) cv::cvtColor((*f)[i], grey[i], cv::COLOR_BGR2GRAY);
    auto dis = cv::DISOpticalFlow::create(cv::DISOpticalFlow::PRESET_MEDIUM);
    cv::Mat flow;
    std::size_t i = 0;
    for (auto _ : state) {
        const std::size_t k = i++ % (grey.size() - 1);
        dis->calc(grey[k], grey[k + 1], flow);
        benchmark::DoNotOptimize(flow.data);
    }
}

void add(const std::string& name, std::function<void(benchmark::State&)> fn) {
    benchmark::RegisterBenchmark(name.c_str(), std::move(fn))
        ->Unit(benchmark::kMillisecond)
        ->UseRealTime();
}

const bool registered = [] {
    using vvr::config::BackgroundKind;
    for (const Footage footage : {Footage::synthetic, Footage::vtest}) {
        const std::string from = footage == Footage::vtest ? "-vtest" : "";
        for (const cv::Size size : {cv::Size(384, 288), cv::Size(768, 576)}) {
            // (Appended, not "/" + ...: GCC 12's -Wrestrict misfires on that.)
            std::string wh = "/";
            wh += std::to_string(size.width) + "x" + std::to_string(size.height);
            for (const auto& [name, kind] : {std::pair{"mixture", Subtractor::mixture},
                                             std::pair{"opencv-mog2", Subtractor::opencv_mog2},
                                             std::pair{"knn", Subtractor::knn}}) {
                add("background/" + std::string(name) + from + wh,
                    [=](benchmark::State& s) { run_subtractor(s, footage, size, kind); });
            }
            for (const auto& [name, kind] :
                 {std::pair{"object-field-mog2", BackgroundKind::mog2},
                  std::pair{"object-field-opencv-mog2", BackgroundKind::opencv_mog2},
                  std::pair{"object-field-knn", BackgroundKind::knn}}) {
                add("background/" + std::string(name) + from + wh,
                    [=](benchmark::State& s) { run_model(s, footage, size, kind); });
            }
            add("background/dis-medium-reference" + from + wh,
                [=](benchmark::State& s) { run_dis(s, footage, size); });
        }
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
