// End-to-end throughput of the pipeline (decode, preprocess, flow, seeds,
// object fields, bricks) over a video file, as `vvr process` runs it: a
// synthetic scene written losslessly, and real footage (vtest.avi from
// OpenCV's samples, scaled to 384×288 and written as 25 fps MJPEG, as a
// camera's recording would be). Reports frames/s and the multiple of real
// time. The real-footage runs compare the default background model, with and
// without event detection, with the first-frame reference on the same file; run it with
// --benchmark_repetitions=N --benchmark_enable_random_interleaving=true so
// both see the same machine.

#include <benchmark/benchmark.h>

#include <cstdlib>
#include <filesystem>

#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "bench_support.hpp"
#include "vvr/pipeline/source/synthetic.hpp"
#include "vvr/pipeline/volume/pipeline.hpp"

namespace {

namespace fs = std::filesystem;
using namespace vvr;
using vvr::bench::take;

// left-box, 384×288 at 25 fps, written once per process as lossless FFV1.
const std::string& left_box_file(int seconds) {
    static const std::string path = [seconds] {
        const fs::path p = fs::temp_directory_path() / "vvr_bench_left_box.mkv";
        const auto scene =
            take(pipeline::parse_synthetic_scene("left-box?seconds=" + std::to_string(seconds)));
        cv::VideoWriter writer(p.string(), cv::VideoWriter::fourcc('F', 'F', 'V', '1'),
                               scene->params().fps,
                               {scene->params().width, scene->params().height});
        if (!writer.isOpened()) throw std::runtime_error(p.string() + ": cannot write");
        cv::Mat frame;
        for (std::int64_t t = 0; t < scene->frame_count(); ++t) {
            scene->render(t, frame);
            writer.write(frame);
        }
        return p.string();
    }();
    return path;
}

// vtest.avi (bench_support.hpp's vtest_path) at half size
// as 25 fps MJPEG, written once per process; empty when the clip is missing.
const std::string& vtest_384_file() {
    static const std::string path = []() -> std::string {
        cv::VideoCapture capture(vvr::bench::vtest_path());
        if (!capture.isOpened()) return {};
        const fs::path p = fs::temp_directory_path() / "vvr_bench_vtest_384.avi";
        cv::VideoWriter writer(p.string(), cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 25.0,
                               {384, 288});
        if (!writer.isOpened()) throw std::runtime_error(p.string() + ": cannot write");
        cv::Mat frame;
        cv::Mat half;
        while (capture.read(frame)) {
            cv::resize(frame, half, {384, 288}, 0, 0, cv::INTER_AREA);
            writer.write(half);
        }
        return p.string();
    }();
    return path;
}

void run_pipeline(benchmark::State& state, const std::string& input,
                  const config::PipelineSettings& settings, bool events = false) {
    std::int64_t frames = 0;
    double fps = 0.0;
    for (auto _ : state) {
        auto source = pipeline::open_source(input, {});
        if (!source.ok()) {
            state.SkipWithError(source.error().message.c_str());
            return;
        }
        pipeline::PipelineOptions options;
        options.pipeline = settings;
        std::size_t updates = 0;
        if (events) options.on_event = [&updates](const pipeline::EventUpdate&) { ++updates; };
        auto pipe = pipeline::Pipeline::create(std::move(source).value(), options);
        if (!pipe.ok()) {
            state.SkipWithError(pipe.error().message.c_str());
            return;
        }
        fps = (*pipe)->source_info().fps;
        (*pipe)->start();
        while (auto brick = (*pipe)->next_brick()) frames += (*brick)->frame_count;
        (*pipe)->stop();
    }
    state.counters["frames_per_s"] =
        benchmark::Counter(static_cast<double>(frames), benchmark::Counter::kIsRate);
    state.counters["x_realtime"] =
        benchmark::Counter(static_cast<double>(frames) / fps, benchmark::Counter::kIsRate);
}

config::PipelineSettings with_flow(config::FlowMethod method) {
    config::PipelineSettings settings;
    settings.flow.method = method;
    return settings;
}

void BM_PipelineFile(benchmark::State& state, config::FlowMethod method) {
    run_pipeline(state, left_box_file(20), with_flow(method));
}

void BM_PipelineSynthetic(benchmark::State& state) {
    run_pipeline(state, "synthetic:left-box?seconds=20", with_flow(config::FlowMethod::hs_pyramid));
}

void BM_PipelineRealFootage(benchmark::State& state, config::ReferenceMode reference, bool events) {
    const std::string& file = vtest_384_file();
    if (file.empty()) {
        state.SkipWithError(vvr::bench::kNoVtest);
        return;
    }
    config::PipelineSettings settings;
    settings.object_field.reference = reference;
    run_pipeline(state, file, settings, events);
}

BENCHMARK_CAPTURE(BM_PipelineFile, hs_pyramid, config::FlowMethod::hs_pyramid)
    ->Name("pipeline/file-hs-pyramid/384x288")
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->Iterations(2);
BENCHMARK_CAPTURE(BM_PipelineFile, hs, config::FlowMethod::hs)
    ->Name("pipeline/file-hs/384x288")
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->Iterations(2);
BENCHMARK(BM_PipelineSynthetic)
    ->Name("pipeline/synthetic-hs-pyramid/384x288")
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->Iterations(2);
BENCHMARK_CAPTURE(BM_PipelineRealFootage, background_events, config::ReferenceMode::background,
                  true)
    ->Name("pipeline/vtest-mjpeg-background-events/384x288")
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->Iterations(1);
BENCHMARK_CAPTURE(BM_PipelineRealFootage, background, config::ReferenceMode::background, false)
    ->Name("pipeline/vtest-mjpeg-background/384x288")
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->Iterations(1);
BENCHMARK_CAPTURE(BM_PipelineRealFootage, first_frame, config::ReferenceMode::first_frame, false)
    ->Name("pipeline/vtest-mjpeg-first-frame/384x288")
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->Iterations(1);

}  // namespace
