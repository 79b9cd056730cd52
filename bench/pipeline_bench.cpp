// End-to-end throughput of the pipeline (decode, preprocess, flow, seeds,
// bricks) over a synthetic scene written to a video file, as `vvr process`
// runs it. Reports frames/s and the multiple of real time.

#include <benchmark/benchmark.h>

#include <filesystem>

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

void run_pipeline(benchmark::State& state, const std::string& input, config::FlowMethod method) {
    std::int64_t frames = 0;
    double fps = 0.0;
    for (auto _ : state) {
        auto source = pipeline::open_source(input, {});
        if (!source.ok()) {
            state.SkipWithError(source.error().message.c_str());
            return;
        }
        pipeline::PipelineOptions options;
        options.pipeline.flow.method = method;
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

void BM_PipelineFile(benchmark::State& state, config::FlowMethod method) {
    run_pipeline(state, left_box_file(20), method);
}

void BM_PipelineSynthetic(benchmark::State& state) {
    run_pipeline(state, "synthetic:left-box?seconds=20", config::FlowMethod::hs_pyramid);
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

}  // namespace
