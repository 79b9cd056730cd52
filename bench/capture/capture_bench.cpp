// Camera capture cost (pipeline/source/src/v4l2_device.cpp) against the fake V4L2 driver,
// which this executable preloads into itself: for YUYV and MJPEG at 640×480,
// 30 fps, the latency from the driver's timestamp to a BGR frame in memory
// (poll wake-up, DQBUF, conversion, QBUF) and the capture thread's CPU time
// per frame. The fake's own work (rendering and encoding the frames, a
// camera's job) runs on its thread and is not counted.
//
// Network cameras (pipeline/source/src/network_source.cpp) against GStreamer's
// RTSP server on loopback (tests/common/rtsp_server.py; x264 at zero latency,
// a keyframe a second): the latency from the frame's capture time (the
// server's clock, from its RTCP sender reports) to a BGR frame in memory
// (encoding, RTP over TCP, depacketising, H.264 decoding, conversion) where
// the server's reports came, and from the arrival of the frame's last packet
// (decoding and conversion) for the frames before; this process's CPU time per
// frame; beside it, as the reference, OpenCV's FFmpeg
// backend reading the same stream (cv::VideoCapture, CPU per frame only: it
// gives no capture time).
//
//   capture/<format>/640x480/30fps
//   source/<format>[+record]/640x480/30fps: through the Source, without and with recording
//   capture/rtsp-h264/640x480/30fps, capture/rtsp-h264-opencv/640x480/30fps

#include <benchmark/benchmark.h>

#include <linux/videodev2.h>
#include <time.h>

#include <algorithm>
#include <string>
#include <vector>

extern "C" {
#include <libavcodec/avcodec.h>
}

#include <opencv2/core.hpp>
#include <opencv2/videoio.hpp>

#include "fake_camera.hpp"
#include "stream_servers.hpp"
#include "vvr/pipeline/source/network.hpp"
#include "vvr/pipeline/source/synthetic.hpp"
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

// The same camera through the whole Source (open_v4l2_source): the capture
// thread's CPU per frame without and with recording (MJPEG: the camera's image
// copied into a packet; YUYV: each frame encoded to JPEG), the packets counted.
void BM_source(benchmark::State& state, const char* format, bool record) {
    vvr::test::configure_fake_camera(std::string("formats=") + format +
                                     ";width=640;height=480;fps=30");
    vvr::config::CaptureSettings settings;
    settings.formats = {format};
    auto source = open_v4l2_source(vvr::test::kFakeCamera, settings);
    if (!source) {
        state.SkipWithError(source.error().message.c_str());
        return;
    }
    std::uint64_t packets = 0;
    std::uint64_t bytes = 0;
    if (record) {
        (*source)->set_packet_sink([&](const EncodedPacket& p) {
            ++packets;
            bytes += static_cast<std::uint64_t>(p.packet->size);
        });
    }
    double cpu_s = 0.0;
    for (auto _ : state) {
        const double cpu0 = now_s(CLOCK_THREAD_CPUTIME_ID);
        auto frame = (*source)->next();
        cpu_s += now_s(CLOCK_THREAD_CPUTIME_ID) - cpu0;
        if (!frame || !*frame) {
            state.SkipWithError("no frame from the fake camera");
            return;
        }
    }
    const double per_frame_ms = 1e3 * cpu_s / static_cast<double>(state.iterations());
    state.counters["cpu_ms_per_frame"] = per_frame_ms;
    state.counters["core_percent_at_30fps"] = per_frame_ms * 30.0 / 10.0;
    if (record) {
        state.counters["packets"] = static_cast<double>(packets);
        state.counters["kB_per_frame"] = static_cast<double>(bytes) / 1e3 /
                                         static_cast<double>(std::max<std::uint64_t>(1, packets));
    }
}

// The RTSP server, started once for both readers: 640x480 frames of a synthetic scene at 30 fps.
vvr::test::RtspServer& rtsp_server() {
    static vvr::test::RtspServer server(
        vvr::test::scene_frames("rotate?width=640&height=480&fps=30&seconds=4"),
        30);  // stopped at exit
    static const bool started = server.start();
    if (!started) std::fprintf(stderr, "capture_bench: the RTSP server did not start\n");
    return server;
}

void BM_rtsp(benchmark::State& state) {
    vvr::config::InputSettings settings;
    auto source = open_network_source(rtsp_server().url(), settings);
    if (!source) {
        state.SkipWithError(source.error().message.c_str());
        return;
    }
    std::vector<double> latency_ms;  // from the camera's clock
    std::vector<double> arrival_ms;  // from the packet's arrival
    double cpu_s = 0.0;
    for (auto _ : state) {
        const double cpu0 = now_s(CLOCK_PROCESS_CPUTIME_ID);
        auto frame = (*source)->next();
        cpu_s += now_s(CLOCK_PROCESS_CPUTIME_ID) - cpu0;
        if (!frame || !*frame) {
            state.SkipWithError("no frame from the RTSP server");
            return;
        }
        // Frames before the server's first sender report carry their arrival time.
        const double ms = 1e3 * (now_s(CLOCK_REALTIME) - (**frame).timestamp_s);
        ((**frame).camera_clock ? latency_ms : arrival_ms).push_back(ms);
    }
    const auto report = [&](std::vector<double>& v, const std::string& name) {
        if (v.empty()) return;
        std::sort(v.begin(), v.end());
        state.counters[name + "_median"] = v[v.size() / 2];
        state.counters[name + "_p90"] = v[v.size() * 9 / 10];
    };
    report(latency_ms, "latency_ms");
    report(arrival_ms, "from_arrival_ms");
    state.counters["camera_clock_frames"] = static_cast<double>(latency_ms.size());
    state.counters["cpu_ms_per_frame"] = 1e3 * cpu_s / static_cast<double>(state.iterations());
}

void BM_rtsp_opencv(benchmark::State& state) {
    ::setenv("OPENCV_FFMPEG_CAPTURE_OPTIONS", "rtsp_transport;tcp", 1);
    cv::VideoCapture capture(rtsp_server().url(), cv::CAP_FFMPEG);
    if (!capture.isOpened()) {
        state.SkipWithError("OpenCV cannot open the RTSP stream");
        return;
    }
    cv::Mat bgr;
    double cpu_s = 0.0;
    for (auto _ : state) {
        const double cpu0 = now_s(CLOCK_PROCESS_CPUTIME_ID);
        const bool ok = capture.read(bgr);
        cpu_s += now_s(CLOCK_PROCESS_CPUTIME_ID) - cpu0;
        if (!ok) {
            state.SkipWithError("no frame from OpenCV");
            return;
        }
    }
    state.counters["cpu_ms_per_frame"] = 1e3 * cpu_s / static_cast<double>(state.iterations());
}

const int registered = [] {
    for (const char* format : {"YUYV", "MJPG"}) {
        benchmark::RegisterBenchmark((std::string("capture/") + format + "/640x480/30fps").c_str(),
                                     BM_capture, format)
            ->Iterations(150)
            ->Unit(benchmark::kMillisecond)
            ->UseRealTime();
    }
    for (const char* format : {"YUYV", "MJPG"}) {
        for (const bool record : {false, true}) {
            benchmark::RegisterBenchmark(
                (std::string("source/") + format + (record ? "+record" : "") + "/640x480/30fps")
                    .c_str(),
                BM_source, format, record)
                ->Iterations(150)
                ->Unit(benchmark::kMillisecond)
                ->UseRealTime();
        }
    }
    // 300 frames: the server's first sender report comes within a few seconds.
    benchmark::RegisterBenchmark("capture/rtsp-h264/640x480/30fps", BM_rtsp)
        ->Iterations(300)
        ->Unit(benchmark::kMillisecond)
        ->UseRealTime();
    benchmark::RegisterBenchmark("capture/rtsp-h264-opencv/640x480/30fps", BM_rtsp_opencv)
        ->Iterations(300)
        ->Unit(benchmark::kMillisecond)
        ->UseRealTime();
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
