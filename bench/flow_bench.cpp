// Optical flow: time per frame and accuracy of our Horn–Schunck (SPEC §2),
// hs-pyramid, and OpenCV's DIS (three presets) and Farnebäck, on the same
// frames. Benchmarks are flow/<method>/<W>x<H>, all cores (OpenCV uses its
// thread pool, ours the estimator's); flow-1thread/<method>/<W>x<H> are ours on
// one thread. Counters, mean endpoint errors (px) over the valid pixels:
// epe_warp on the timed pair, a natural-looking texture warped by a smooth
// field of up to 3 px/frame (6 at 768×576); epe_translate, the synthetic
// translation at 2 px/frame; epe_rotate, the rotating disc at 0.05 rad/frame;
// epe_noisy, the translation with Gaussian noise of 2 grey levels.
//
//   vvr_bench --benchmark_filter=flow --benchmark_repetitions=5
//             --benchmark_report_aggregates_only=true

#include <benchmark/benchmark.h>

#include <cmath>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <utility>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

#include "vvr/pipeline/flow.hpp"
#include "vvr/pipeline/synthetic.hpp"

namespace {

using vvr::config::FlowMethod;

struct Pair {
    cv::Mat prev, next, truth, valid;
};

void presmooth(Pair& p) {  // as the pipeline does (presmooth_sigma = 1)
    cv::GaussianBlur(p.prev, p.prev, {0, 0}, 1.0, 0, cv::BORDER_REPLICATE);
    cv::GaussianBlur(p.next, p.next, {0, 0}, 1.0, 0, cv::BORDER_REPLICATE);
}

// prev(p) = T(p + w(p)), next = T for a 1/f-like texture T with soft-edged
// patches: the flow from prev to next is exactly w.
Pair warped_texture(cv::Size size, double amplitude) {
    cv::RNG rng(7);
    cv::Mat t = cv::Mat::zeros(size, CV_32F);
    const double scale = size.width / 384.0;
    for (int octave = 0; octave < 6; ++octave) {
        cv::Mat n(size, CV_32F);
        rng.fill(n, cv::RNG::NORMAL, 0.0, 1.0);
        cv::GaussianBlur(n, n, {0, 0}, scale * std::pow(2.0, octave), 0, cv::BORDER_REFLECT);
        cv::Scalar mean, sd;
        cv::meanStdDev(n, mean, sd);
        t += n * (std::pow(1.6, octave) / sd[0]);
    }
    cv::Scalar mean, sd;
    cv::meanStdDev(t, mean, sd);
    t = (t - mean[0]) * (25.0 / sd[0]);
    cv::Mat patches = cv::Mat::zeros(size, CV_32F);
    for (int i = 0; i < 25; ++i) {
        const cv::Point c(rng.uniform(0, size.width), rng.uniform(0, size.height));
        const int r = rng.uniform(8, size.width / 8);
        const float v = rng.uniform(-50.f, 50.f);
        if (i % 2) {
            cv::circle(patches, c, r, v, cv::FILLED, cv::LINE_AA);
        } else {
            cv::rectangle(patches, cv::Rect(c.x - r, c.y - r / 2, 2 * r, r), v, cv::FILLED);
        }
    }
    cv::GaussianBlur(patches, patches, {0, 0}, scale);
    t += patches + 128.0;

    Pair p;
    p.truth.create(size, CV_32FC2);
    cv::Mat map(size, CV_32FC2);
    for (int y = 0; y < size.height; ++y) {
        for (int x = 0; x < size.width; ++x) {
            const double X = (x - size.width / 2.0) / size.width;
            const double Y = (y - size.height / 2.0) / size.height;
            const double u = amplitude * (0.6 * std::sin(2 * CV_PI * (0.7 * X + 0.3 * Y) + 0.4) +
                                          0.4 * std::cos(2 * CV_PI * 1.3 * Y));
            const double v = amplitude * (0.5 * std::cos(2 * CV_PI * (0.5 * X - 0.8 * Y) + 1.1) +
                                          0.5 * std::sin(2 * CV_PI * 1.1 * X));
            p.truth.at<cv::Vec2f>(y, x) = {static_cast<float>(u), static_cast<float>(v)};
            map.at<cv::Vec2f>(y, x) = {static_cast<float>(x + u), static_cast<float>(y + v)};
        }
    }
    cv::Mat warped;
    cv::remap(t, warped, map, cv::noArray(), cv::INTER_CUBIC, cv::BORDER_REFLECT);
    warped.convertTo(p.prev, CV_8U);
    t.convertTo(p.next, CV_8U);
    p.valid = cv::Mat::zeros(size, CV_8U);
    const int margin = static_cast<int>(std::ceil(amplitude)) + 4;
    for (int y = margin; y < size.height - margin; ++y) {
        for (int x = margin; x < size.width - margin; ++x) {
            const auto f = p.truth.at<cv::Vec2f>(y, x);
            if (x + f[0] >= 2 && x + f[0] <= size.width - 3 && y + f[1] >= 2 &&
                y + f[1] <= size.height - 3) {
                p.valid.at<std::uint8_t>(y, x) = 255;
            }
        }
    }
    presmooth(p);
    return p;
}

Pair scene(cv::Size size, const std::string& name, std::map<std::string, double> extra,
           double noise = 0.0) {
    vvr::pipeline::SceneParams params;
    params.width = size.width;
    params.height = size.height;
    params.noise = noise;
    params.extra = std::move(extra);
    auto s = vvr::pipeline::make_synthetic_scene(name, params);
    if (!s) throw std::runtime_error(s.error().message);
    Pair p;
    cv::Mat bgr;
    (*s)->render(1, bgr);
    cv::cvtColor(bgr, p.prev, cv::COLOR_BGR2GRAY);
    (*s)->render(2, bgr);
    cv::cvtColor(bgr, p.next, cv::COLOR_BGR2GRAY);
    (*s)->true_flow(1, p.truth);
    (*s)->valid_mask(1, p.valid);
    presmooth(p);
    return p;
}

// The timed pair and the accuracy proxies, made once per size.
struct Pairs {
    Pair warp, translate, rotate, noisy;
};

const Pairs& pairs(cv::Size size) {
    static std::map<int, Pairs> cache;
    auto it = cache.find(size.width);
    if (it == cache.end()) {
        Pairs p;
        p.warp = warped_texture(size, 3.0 * size.width / 384.0);
        p.translate = scene(size, "translate", {{"vx", 1.732}, {"vy", 1.0}});
        p.rotate = scene(size, "rotate", {{"omega", 0.05}});
        p.noisy = scene(size, "translate", {{"vx", 1.732}, {"vy", 1.0}}, 2.0);
        it = cache.emplace(size.width, std::move(p)).first;
    }
    return it->second;
}

double epe(const cv::Mat& flow, const Pair& p) {
    cv::Mat channels[2];
    cv::split(flow - p.truth, channels);
    cv::Mat mag;
    cv::magnitude(channels[0], channels[1], mag);
    return cv::mean(mag, p.valid)[0];
}

using Compute = std::function<void(const cv::Mat&, const cv::Mat&, cv::Mat&)>;

void run(benchmark::State& state, cv::Size size, const Compute& compute) {
    const Pairs& p = pairs(size);
    cv::Mat flow;
    for (const auto& [name, pair] :
         {std::pair{"epe_translate", &p.translate}, std::pair{"epe_rotate", &p.rotate},
          std::pair{"epe_noisy", &p.noisy}, std::pair{"epe_warp", &p.warp}}) {
        compute(pair->prev, pair->next, flow);
        state.counters[name] = epe(flow, *pair);
    }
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
        for (const auto& [name, make] : methods) {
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
