// Optical flow: time per frame and accuracy of our Horn–Schunck (SPEC §2),
// hs-pyramid, and OpenCV's DIS (three presets) and Farnebäck, on the same
// frames. Benchmarks are flow/<method>/<W>x<H>, all cores (OpenCV uses its
// thread pool, ours the estimator's); flow-1thread/<method>/<W>x<H> are ours on
// one thread; flow-isa/hs-<isa>/<W>x<H> is Horn–Schunck on all cores with one
// kernel copy forced (the portable build picks the best at run time). Counters, mean endpoint
// errors (px) over the valid pixels, all frames presmoothed with σ = 1 as in the pipeline:
//   epe_warp       the timed pair: a natural-looking texture warped by a smooth
//                  field of up to 3 px/frame (6 at 768×576);
//   epe_translate  the synthetic translation at 2 px/frame;
//   epe_rotate     the rotating disc at 0.05 rad/frame;
//   epe_noisy      the translation with Gaussian noise of 2 grey levels;
//   epe_layered    two textured objects (a turning ellipse moving 4.7 px/frame,
//                  a small square moving 7.6) in front of the warped
//                  background, whose top quarter is almost flat: motion
//                  boundaries; occluded pixels are not scored;
//   epe_hard       the layered pair with noise of 3 grey levels and a
//                  brightness and contrast change (next = 1.03 · next + 4);
//   epe_bright     the warped texture with noise of 2 and the same change;
//   epe_mean       the mean of the seven.
// Motions scale with the width (reference 384).
//
//   vvr_bench --benchmark_filter=flow/ --benchmark_repetitions=5
//             --benchmark_report_aggregates_only=true

#include <benchmark/benchmark.h>

#include <cmath>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

#include "bench_support.hpp"
#include "vvr/pipeline/flow/estimator.hpp"
#include "vvr/pipeline/flow/flow_io.hpp"
#include "vvr/pipeline/flow/horn_schunck.hpp"
#include "vvr/pipeline/source/synthetic.hpp"

namespace {

using vvr::bench::take;
using vvr::config::FlowMethod;

using vvr::pipeline::FlowPair;

FlowPair presmoothed(FlowPair p) {  // as the pipeline does (presmooth_sigma = 1)
    cv::GaussianBlur(p.prev, p.prev, {0, 0}, 1.0, 0, cv::BORDER_REPLICATE);
    cv::GaussianBlur(p.next, p.next, {0, 0}, 1.0, 0, cv::BORDER_REPLICATE);
    return p;
}

FlowPair scene(cv::Size size, const std::string& name, std::map<std::string, double> extra,
               double noise = 0.0) {
    vvr::pipeline::SceneParams params;
    params.width = size.width;
    params.height = size.height;
    params.noise = noise;
    params.extra = std::move(extra);
    const auto s = take(vvr::pipeline::make_synthetic_scene(name, params));
    return presmoothed(vvr::pipeline::scene_flow_pair(*s, 1));
}

// The timed pair and the accuracy proxies, made once per size.
struct Pairs {
    FlowPair warp, translate, rotate, noisy, layered, hard, bright;
};

const Pairs& pairs(cv::Size size) {
    static std::map<int, Pairs> cache;
    auto it = cache.find(size.width);
    if (it == cache.end()) {
        Pairs p;
        p.warp = presmoothed(vvr::pipeline::warped_texture_pair(size, 3.0 * size.width / 384.0));
        p.translate = scene(size, "translate", {{"vx", 1.732}, {"vy", 1.0}});
        p.rotate = scene(size, "rotate", {{"omega", 0.05}});
        p.noisy = scene(size, "translate", {{"vx", 1.732}, {"vy", 1.0}}, 2.0);
        const double k = size.width / 384.0;
        vvr::pipeline::LayeredPairParams lp;
        lp.amplitude *= k;
        lp.shift *= k;
        lp.square_shift *= k;
        const FlowPair layered = vvr::pipeline::layered_texture_pair(size, lp);
        p.hard = presmoothed(vvr::pipeline::degraded(layered, 3.0, 1.03, 4.0));
        p.layered = presmoothed(layered);  // last: smooths the frames in place
        p.bright = presmoothed(vvr::pipeline::degraded(
            vvr::pipeline::warped_texture_pair(size, 3.0 * k), 2.0, 1.03, 4.0));
        it = cache.emplace(size.width, std::move(p)).first;
    }
    return it->second;
}

using Compute = std::function<void(const cv::Mat&, const cv::Mat&, cv::Mat&)>;

void run(benchmark::State& state, cv::Size size, const Compute& compute) {
    const Pairs& p = pairs(size);
    cv::Mat flow;
    double sum = 0.0;
    int count = 0;
    for (const auto& [name, pair] :
         {std::pair{"epe_translate", &p.translate}, std::pair{"epe_rotate", &p.rotate},
          std::pair{"epe_noisy", &p.noisy}, std::pair{"epe_warp", &p.warp},
          std::pair{"epe_layered", &p.layered}, std::pair{"epe_hard", &p.hard},
          std::pair{"epe_bright", &p.bright}}) {
        compute(pair->prev, pair->next, flow);
        const double epe = vvr::pipeline::mean_endpoint_error(flow, pair->truth, pair->valid);
        state.counters[name] = epe;
        sum += epe;
        ++count;
    }
    state.counters["epe_mean"] = sum / count;
    for (auto _ : state) {
        compute(p.warp.prev, p.warp.next, flow);
        benchmark::DoNotOptimize(flow.data);
        benchmark::ClobberMemory();
    }
}

Compute ours(FlowMethod method, int threads) {
    vvr::config::FlowSettings s;
    s.method = method;
    s.threads = threads;
    std::shared_ptr<vvr::pipeline::FlowEstimator> e = vvr::pipeline::make_flow_estimator(s);
    return [e](const cv::Mat& a, const cv::Mat& b, cv::Mat& f) { e->compute(a, b, f); };
}

// The paper's Horn–Schunck with one kernel copy forced, for CPUs without AVX-512.
Compute hs_isa(vvr::pipeline::HsIsa isa) {
    auto workspace = std::make_shared<vvr::pipeline::HornSchunckWorkspace>(0);
    vvr::pipeline::HornSchunckParams params;
    params.isa = isa;
    return [workspace, params](const cv::Mat& a, const cv::Mat& b, cv::Mat& f) {
        vvr::pipeline::horn_schunck(a, b, f, params, *workspace);
    };
}

Compute dis(int preset) {
    cv::Ptr<cv::DISOpticalFlow> d = cv::DISOpticalFlow::create(preset);
    return [d](const cv::Mat& a, const cv::Mat& b, cv::Mat& f) {
        f.release();  // no initial flow
        d->calc(a, b, f);
    };
}

Compute farneback() {
    return [](const cv::Mat& a, const cv::Mat& b, cv::Mat& f) {
        cv::calcOpticalFlowFarneback(a, b, f, 0.5, 3, 15, 3, 5, 1.2, 0);
    };
}

void register_all() {
    for (const cv::Size size : {cv::Size(384, 288), cv::Size(768, 576)}) {
        const std::string wh = std::to_string(size.width) + "x" + std::to_string(size.height);
        const std::pair<std::string, std::function<Compute()>> methods[] = {
            {"flow/hs/", [] { return ours(FlowMethod::hs, 0); }},
            {"flow/hs-pyramid/", [] { return ours(FlowMethod::hs_pyramid, 0); }},
            {"flow/dis-ultrafast/", [] { return dis(cv::DISOpticalFlow::PRESET_ULTRAFAST); }},
            {"flow/dis-fast/", [] { return dis(cv::DISOpticalFlow::PRESET_FAST); }},
            {"flow/dis-medium/", [] { return dis(cv::DISOpticalFlow::PRESET_MEDIUM); }},
            {"flow/farneback/", [] { return farneback(); }},
            {"flow-1thread/hs/", [] { return ours(FlowMethod::hs, 1); }},
            {"flow-1thread/hs-pyramid/", [] { return ours(FlowMethod::hs_pyramid, 1); }},
        };
        std::vector<std::pair<std::string, std::function<Compute()>>> all(std::begin(methods),
                                                                          std::end(methods));
        using vvr::pipeline::HsIsa;
        for (const HsIsa isa : {HsIsa::generic, HsIsa::avx2, HsIsa::avx512}) {
            if (!vvr::pipeline::hs_isa_supported(isa)) continue;
            all.emplace_back(std::string("flow-isa/hs-") + vvr::pipeline::to_string(isa) + "/",
                             [isa] { return hs_isa(isa); });
        }
        for (const auto& [name, make] : all) {
            benchmark::RegisterBenchmark(
                (name + wh).c_str(),
                [size, make](benchmark::State& state) { run(state, size, make()); })
                ->Unit(benchmark::kMillisecond)
                ->UseRealTime();
        }
    }
}

const int registered = (register_all(), 0);

}  // namespace
