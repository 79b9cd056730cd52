// Camera capture cost (pipeline/source/src/v4l2_device.cpp) against the fake V4L2 driver,
// which this executable preloads into itself: for YUYV and MJPEG at 640×480,
// 30 fps, the latency from the driver's timestamp to a BGR frame in memory
// (poll wake-up, DQBUF, conversion, QBUF) and the capture thread's CPU time
// per frame. The fake's own work (rendering and encoding the frames, a
// camera's job) runs on its thread and is not counted.
//
//   capture/<format>/640x480/30fps

#include <benchmark/benchmark.h>

#include <linux/videodev2.h>
#include <time.h>

#include <algorithm>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "fake_camera.hpp"
#include "vvr/pipeline/source/v4l2.hpp"

namespace {

using namespace vvr::pipeline;

double now_s(clockid_t clock) {
    timespec t{};
    clock_gettime(clock, &t);
    return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

void BM_capture(benchmark::State& state, const char* format) {
    vvr::test::configure_fake_camera(std::string("formats=") + format +
                                     ";width=640;height=480;fps=30");
    auto device = V4l2Device::open(vvr::test::kFakeCamera);
    if (!device) {
        state.SkipWithError(device.error().message.c_str());
        return;
    }
    auto f = device->configure({640, 480, 30, {fourcc_of(format)}, 4});
    if (!f || !device->start(4)) {
        state.SkipWithError("cannot configure or start the fake camera");
        return;
    }
    std::vector<double> latency_ms;
    double cpu_s = 0.0;
    cv::Mat bgr;
    for (auto _ : state) {
        for (;;) {
            auto b = device->dequeue(std::chrono::milliseconds(1000));
            if (!b || !*b) {
                state.SkipWithError("no frame from the fake camera");
                return;
            }
            const double cpu0 = now_s(CLOCK_THREAD_CPUTIME_ID);
            const vvr::Status s = convert_capture(*f, (*b)->data, (*b)->bytes, bgr);
            const vvr::Status q = device->requeue(**b);
            cpu_s += now_s(CLOCK_THREAD_CPUTIME_ID) - cpu0;
            // The fake stamps CLOCK_MONOTONIC, as drivers do.
            latency_ms.push_back(1e3 * (now_s(CLOCK_MONOTONIC) - (*b)->timestamp_s));
            if (!s || !q) {
                state.SkipWithError("conversion failed");
                return;
            }
            break;
        }
    }
    std::sort(latency_ms.begin(), latency_ms.end());
    state.counters["latency_ms_median"] = latency_ms[latency_ms.size() / 2];
    state.counters["latency_ms_p90"] = latency_ms[latency_ms.size() * 9 / 10];
    state.counters["cpu_ms_per_frame"] = 1e3 * cpu_s / static_cast<double>(latency_ms.size());
}

const int registered = [] {
    for (const char* format : {"YUYV", "MJPG"}) {
        benchmark::RegisterBenchmark((std::string("capture/") + format + "/640x480/30fps").c_str(),
                                     BM_capture, format)
            ->Iterations(150)
            ->Unit(benchmark::kMillisecond)
            ->UseRealTime();
    }
    return 0;
}();

}  // namespace

// Runs itself again with the fake camera preloaded, unless it already is.
int main(int argc, char** argv) {
    if (!vvr::test::preload_fake_camera(argv)) return 1;
    benchmark::Initialize(&argc, argv);
    benchmark::RunSpecifiedBenchmarks();
    benchmark::Shutdown();
    return 0;
}
