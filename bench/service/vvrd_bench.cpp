// vvrd_bench VVRD [SECONDS]: the daemon end to end, as its users see it.
//
// Starts vvrd (default config: 800x600, 3 s bricks, live edge at 3 Hz) on the
// synthetic left-box scene, connects 1 and then 20 WebSocket clients, and
// reports for each run: the latency from the newest frame's capture to the
// image's arrival at a local client (live-edge images and brick-completion
// images apart), images per second per client, and the daemon's CPU use
// (from /proc, user + system) — so the cost of 20 clients compares with 1 in
// the same run. Then the same with one client of an RTSP camera (GStreamer's
// RTSP server on loopback, H.264 at 640x480 and 25 fps): the latency from the
// camera's own capture clock (its RTCP sender reports) to the image, beside
// the synthetic scene's (whose frames are captured as they enter).

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <fstream>
#include <mutex>
#include <sstream>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "daemon_process.hpp"
#include "net_client.hpp"
#include "process_stats.hpp"
#include "stream_servers.hpp"

namespace {

using namespace std::chrono_literals;
using vvr::test::Clock;

double now_unix_ms() {
    return std::chrono::duration<double, std::milli>(
               std::chrono::system_clock::now().time_since_epoch())
        .count();
}

using vvr::bench::cpu_seconds;
using vvr::bench::percentile;

struct RunResult {
    std::vector<double> live_edge_ms;
    std::vector<double> brick_ms;
    std::uint64_t images = 0;  // over all clients
    double cpu_percent = 0.0;
    double seconds = 0.0;
};

RunResult run(int port, pid_t pid, int clients, std::chrono::seconds span) {
    std::vector<vvr::test::WsClient> ws;
    for (int i = 0; i < clients; ++i) {
        auto c = vvr::test::WsClient::connect(port, "/ws");
        if (!c) {
            std::fprintf(stderr, "client %d could not connect\n", i);
            std::exit(1);
        }
        ws.push_back(std::move(*c));
    }
    std::this_thread::sleep_for(2s);  // every client past its hello and first image
    RunResult r;
    std::mutex mu;
    std::atomic<bool> measuring{false};
    std::atomic<bool> done{false};
    std::vector<std::thread> threads;
    for (int i = 0; i < clients; ++i) {
        threads.emplace_back([&, i] {
            auto& c = ws[static_cast<std::size_t>(i)];
            std::optional<nlohmann::json> meta;
            while (!done) {
                auto m = c.receive(200ms);
                if (!m) continue;
                if (!m->binary) {
                    auto j = nlohmann::json::parse(m->data);
                    if (j["type"] == "image") meta = std::move(j);
                    continue;
                }
                if (!meta || !measuring) continue;
                const double latency = now_unix_ms() - (*meta)["capture_ms"].get<double>();
                std::lock_guard lock(mu);
                ++r.images;
                if (i == 0 && !(*meta)["preview"].get<bool>()) {
                    ((*meta)["growing"].get<bool>() ? r.live_edge_ms : r.brick_ms)
                        .push_back(latency);
                }
            }
        });
    }
    const double cpu0 = cpu_seconds(pid);
    const auto t0 = Clock::now();
    measuring = true;
    std::this_thread::sleep_for(span);
    measuring = false;
    r.seconds = std::chrono::duration<double>(Clock::now() - t0).count();
    r.cpu_percent = 100.0 * (cpu_seconds(pid) - cpu0) / r.seconds;
    done = true;
    for (auto& t : threads) t.join();
    return r;
}

void report(const char* name, int clients, const RunResult& r) {
    std::printf(
        "%-10s clients %2d  images/s per client %5.2f  live-edge latency median %6.1f ms p90 %6.1f "
        "(n=%zu)  brick latency median %6.1f ms (n=%zu)  daemon CPU %5.1f%%\n",
        name, clients, static_cast<double>(r.images) / r.seconds / clients,
        percentile(r.live_edge_ms, 0.5), percentile(r.live_edge_ms, 0.9), r.live_edge_ms.size(),
        percentile(r.brick_ms, 0.5), r.brick_ms.size(), r.cpu_percent);
}

}  // namespace

int main(int argc, char** argv) {
    if (argc < 2) {
        std::fprintf(stderr, "usage: %s VVRD [SECONDS]\n", argv[0]);
        return 2;
    }
    const auto span = std::chrono::seconds(argc > 2 ? std::atoi(argv[2]) : 15);
    vvr::test::DaemonProcess daemon(argv[1], {"--port", "0", "--log-level", "warn"}, {},
                                    "/tmp/vvrd_bench.log");
    const auto url = daemon.wait_for_url();
    if (!url) {
        std::fprintf(stderr, "vvrd did not start:\n%s", daemon.log().c_str());
        return 1;
    }
    const int port = vvr::test::DaemonProcess::port_of(*url);
    std::this_thread::sleep_for(4s);  // past the first brick
    const RunResult one = run(port, daemon.pid(), 1, span);
    report("1 client", 1, one);
    const RunResult twenty = run(port, daemon.pid(), 20, span);
    report("20 clients", 20, twenty);
    std::printf("CPU with 20 clients / with 1: %.2f\n",
                one.cpu_percent > 0 ? twenty.cpu_percent / one.cpu_percent : 0.0);
    daemon.stop(SIGTERM, 3000ms);

    // An RTSP camera: the same daemon defaults, the camera's clock as capture time.
    vvr::test::RtspServer camera(
        vvr::test::scene_frames("left-box?width=640&height=480&fps=25&seconds=10"), 25);
    if (!camera.start()) {
        std::fprintf(stderr, "the RTSP server did not start\n");
        return 1;
    }
    const std::string config = "/tmp/vvrd_bench_rtsp.json";
    std::ofstream(config) << nlohmann::json{
        {"server", {{"port", 0}}},
        {"sources", nlohmann::json::array({{{"id", "cam"}, {"input", camera.url()}}})}};
    vvr::test::DaemonProcess rtsp(argv[1], {"--config", config, "--log-level", "warn"}, {},
                                  "/tmp/vvrd_bench_rtsp.log");
    const auto rtsp_url = rtsp.wait_for_url();
    if (!rtsp_url) {
        std::fprintf(stderr, "vvrd did not start:\n%s", rtsp.log().c_str());
        return 1;
    }
    std::this_thread::sleep_for(6s);  // connected, past the first brick and sender report
    const RunResult cam = run(vvr::test::DaemonProcess::port_of(*rtsp_url), rtsp.pid(), 1, span);
    report("RTSP 1", 1, cam);
    const double ref = percentile(one.live_edge_ms, 0.5);
    std::printf("RTSP live-edge latency / synthetic scene's: %.2f\n",
                ref > 0 ? percentile(cam.live_edge_ms, 0.5) / ref : 0.0);
    rtsp.stop(SIGTERM, 3000ms);
    return 0;
}
