// vvrd_capacity VVRD [--max-sources 8] [--seconds 20] [--budget 480] [--memory-sources 4]:
// what one source costs the daemon at the defaults (384×288 synthetic scenes
// paced at 25 fps, 5 bricks of 3 s, events on), and how many sources one
// machine carries in real time.
//
// Memory: vvrd with 1 source and with --memory-sources, each measured once
// its rings are full ((k+1)·3 s and a margin): the daemon's resident memory
// (VmRSS), and per source the difference over the sources added — beside the
// daemon's own account in /api/status (each ring's GPU bytes, its resident
// frames' bytes). On a software rasteriser the "GPU" textures are in the
// process's memory too, so the CPU side is the resident memory per source
// less the GPU bytes.
//
// Capacity: N = 1, 2, … sources, each run SECONDS after a warm-up, in three
// series: nobody watching; the wall open (one /ws/wall client reading every
// tile, at the default 1 tile/s per source); and one WebSocket viewer per
// source reading every image (the single-source view at the daemon's image
// rate). Each run: the frames the sources dropped (/api/status, over the
// window), the daemon's CPU in % of one core, and images (tiles) per second
// per source. A run keeps up when no frame was dropped and each source's
// images still came at 90% of the rate one source gets. Each series stops at
// the first N that does not keep up, or when its budget of seconds is spent. Reported: the most
// sources that kept up, and what one more source costs in % of a core (the least-squares slope of
// CPU over N, runs that kept up). Exit status 1 if vvrd did not start.

#include <unistd.h>

#include <atomic>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "daemon_process.hpp"
#include "net_client.hpp"
#include "process_stats.hpp"

namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;
using nlohmann::json;
using vvr::test::Clock;

// The synthetic stories of the demo, in turn.
const std::vector<std::string> kScenes = {"left-box", "fall", "left-bag", "crowd-start"};
constexpr double kWarmupS = 8.0;
constexpr double kRingFullS = 6 * 3.0 + 4.0;  // (k+1) bricks of 3 s, and a margin
constexpr double kKeptRate = 0.9;             // of one watched source's images per second

struct Options {
    std::string vvrd;
    int max_sources = 8;
    int seconds = 20;
    int budget = 480;
    int memory_sources = 4;
};

std::optional<Options> parse(int argc, char** argv) {
    if (argc < 2) return std::nullopt;
    Options o;
    o.vvrd = argv[1];
    for (int i = 2; i < argc; ++i) {
        const std::string arg = argv[i];
        int* target = arg == "--max-sources"      ? &o.max_sources
                      : arg == "--seconds"        ? &o.seconds
                      : arg == "--budget"         ? &o.budget
                      : arg == "--memory-sources" ? &o.memory_sources
                                                  : nullptr;
        if (!target || i + 1 >= argc) return std::nullopt;
        *target = std::atoi(argv[++i]);
        if (*target < 1) return std::nullopt;
    }
    if (o.memory_sources < 2) return std::nullopt;
    return o;
}

json config(int sources) {
    json list = json::array();
    for (int i = 0; i < sources; ++i) {
        list.push_back(
            {{"id", "cam-" + std::to_string(i + 1)},
             {"input", "synthetic:" + kScenes[static_cast<std::size_t>(i) % kScenes.size()]},
             {"loop", true},
             {"pace", "realtime"}});
    }
    return {{"server", {{"port", 0}, {"max_clients", 64}}}, {"sources", list}};
}

std::uint64_t rss_bytes(pid_t pid) {
    std::ifstream in("/proc/" + std::to_string(pid) + "/status");
    std::string line;
    while (std::getline(in, line)) {
        if (line.rfind("VmRSS:", 0) == 0) return std::stoull(line.substr(6)) * 1024;
    }
    return 0;
}

// A running daemon on `sources` sources.
class Daemon {
  public:
    explicit Daemon(const Options& o, int sources)
        : dir_(fs::temp_directory_path() /
               ("vvrd_capacity." + std::to_string(::getpid()) + "." + std::to_string(sources))) {
        fs::create_directories(dir_);
        std::ofstream(dir_ / "vvrd.json") << config(sources).dump(2);
        process_.emplace(o.vvrd,
                         std::vector<std::string>{"--config", (dir_ / "vvrd.json").string(),
                                                  "--log-level", "warn"},
                         std::vector<std::string>{}, (dir_ / "vvrd.log").string());
        if (auto url = process_->wait_for_url()) port_ = vvr::test::DaemonProcess::port_of(*url);
    }
    ~Daemon() {
        if (process_) process_->stop(SIGTERM, 5000ms);
        process_.reset();
        std::error_code ec;
        fs::remove_all(dir_, ec);
    }
    Daemon(const Daemon&) = delete;
    Daemon& operator=(const Daemon&) = delete;

    bool ok() const { return port_ > 0; }
    int port() const { return port_; }
    pid_t pid() const { return process_->pid(); }
    std::string log() const { return process_->log(); }
    std::optional<json> status() const {
        const auto r = vvr::test::http_get(port_, "/api/status");
        if (r.status != 200) return std::nullopt;
        return json::parse(r.body, nullptr, false);
    }

  private:
    fs::path dir_;
    std::optional<vvr::test::DaemonProcess> process_;
    int port_ = 0;
};

struct Totals {
    std::uint64_t frames = 0;
    std::uint64_t dropped = 0;
    std::uint64_t gpu_bytes = 0;
    std::uint64_t frame_bytes = 0;
};

Totals totals(const json& status) {
    Totals t;
    for (const auto& s : status["sources"]) {
        t.frames += s.value("frames", std::uint64_t{0});
        t.dropped += s.value("dropped", std::uint64_t{0});
        t.gpu_bytes += s["memory"].value("gpu_bytes", std::uint64_t{0});
        t.frame_bytes += s["memory"].value("frame_bytes", std::uint64_t{0});
    }
    return t;
}

struct Memory {
    std::uint64_t rss = 0;
    Totals account;
};

std::optional<Memory> measure_memory(const Options& o, int sources) {
    Daemon d(o, sources);
    if (!d.ok()) {
        std::fprintf(stderr, "vvrd did not start:\n%s", d.log().c_str());
        return std::nullopt;
    }
    std::this_thread::sleep_for(std::chrono::duration<double>(kRingFullS));
    const auto status = d.status();
    if (!status) return std::nullopt;
    return Memory{rss_bytes(d.pid()), totals(*status)};
}

enum class Watch { nobody, wall, viewers };
const char* watch_name(Watch w) {
    return w == Watch::nobody ? "unwatched" : w == Watch::wall ? "wall" : "watched";
}

struct Run {
    int sources = 0;
    double cpu_percent = 0.0;
    std::uint64_t frames = 0;
    std::uint64_t dropped = 0;
    double images_per_viewer_s = 0.0;
};

std::optional<Run> run(const Options& o, int sources, Watch watch) {
    Daemon d(o, sources);
    if (!d.ok()) {
        std::fprintf(stderr, "vvrd did not start:\n%s", d.log().c_str());
        return std::nullopt;
    }
    std::atomic<bool> done{false};
    std::atomic<std::uint64_t> images{0};
    std::atomic<bool> counting{false};
    std::vector<std::thread> viewers;
    if (watch == Watch::wall) {
        viewers.emplace_back([&] {
            auto ws = vvr::test::WsClient::connect(d.port(), "/ws/wall");
            if (!ws) return;
            bool tile = false;  // a tile's metadata came: its two images follow
            int parts = 0;
            while (!done) {
                auto m = ws->receive(200ms);
                if (!m) continue;
                if (!m->binary) {
                    tile = m->data.find("\"type\":\"tile\"") != std::string::npos;
                    parts = 0;
                } else if (tile && ++parts == 2 && counting) {
                    ++images;
                }
            }
        });
    }
    if (watch == Watch::viewers) {
        for (int i = 0; i < sources; ++i) {
            viewers.emplace_back([&, i] {
                auto ws = vvr::test::WsClient::connect(d.port(),
                                                       "/ws?source=cam-" + std::to_string(i + 1));
                if (!ws) return;
                while (!done) {
                    auto m = ws->receive(200ms);
                    if (m && m->binary && counting) ++images;
                }
            });
        }
    }
    std::this_thread::sleep_for(std::chrono::duration<double>(kWarmupS));
    const auto before = d.status();
    const double cpu0 = vvr::bench::cpu_seconds(d.pid());
    const auto t0 = Clock::now();
    counting = true;
    std::this_thread::sleep_for(std::chrono::seconds(o.seconds));
    counting = false;
    const double seconds = std::chrono::duration<double>(Clock::now() - t0).count();
    const double cpu = vvr::bench::cpu_seconds(d.pid()) - cpu0;
    const auto after = d.status();
    done = true;
    for (auto& t : viewers) t.join();
    if (!before || !after) return std::nullopt;
    const Totals a = totals(*before);
    const Totals b = totals(*after);
    Run r;
    r.sources = sources;
    r.cpu_percent = 100.0 * cpu / seconds;
    r.frames = b.frames - a.frames;
    r.dropped = b.dropped - a.dropped;
    r.images_per_viewer_s =
        watch == Watch::nobody ? 0.0 : static_cast<double>(images.load()) / seconds / sources;
    return r;
}

// Least-squares slope of y over x.
double slope(const std::vector<std::pair<double, double>>& xy) {
    if (xy.size() < 2) return 0.0;
    double sx = 0, sy = 0, sxx = 0, sxy = 0;
    for (const auto& [x, y] : xy) {
        sx += x;
        sy += y;
        sxx += x * x;
        sxy += x * y;
    }
    const auto n = static_cast<double>(xy.size());
    const double d = n * sxx - sx * sx;
    return d == 0.0 ? 0.0 : (n * sxy - sx * sy) / d;
}

double mb(double bytes) { return bytes / 1e6; }

}  // namespace

int main(int argc, char** argv) {
    const auto options = parse(argc, argv);
    if (!options) {
        std::fprintf(stderr,
                     "usage: %s VVRD [--max-sources 8] [--seconds 20] [--budget 480] "
                     "[--memory-sources 4]\n",
                     argv[0]);
        return 2;
    }
    const Options& o = *options;
    std::string scenes;
    for (const auto& s : kScenes) scenes += (scenes.empty() ? "" : ", ") + s;
    std::printf("vvrd_capacity: %u cores; synthetic %s in turn, 384x288 at 25 fps; defaults\n",
                std::thread::hardware_concurrency(), scenes.c_str());

    const auto one = measure_memory(o, 1);
    const auto many = measure_memory(o, o.memory_sources);
    if (!one || !many) return 1;
    const double added = o.memory_sources - 1;
    const double rss_per = (static_cast<double>(many->rss) - static_cast<double>(one->rss)) / added;
    const double gpu_per = static_cast<double>(many->account.gpu_bytes) / o.memory_sources;
    const double frames_per = static_cast<double>(many->account.frame_bytes) / o.memory_sources;
    std::printf("memory: resident %.0f MB with 1 source, %.0f MB with %d\n", mb(one->rss),
                mb(many->rss), o.memory_sources);
    std::printf(
        "memory per source: resident %.0f MB = GPU ring %.0f MB (in the process on a software "
        "rasteriser) + CPU %.0f MB, of which resident frames %.0f MB\n",
        mb(rss_per), mb(gpu_per), mb(rss_per - gpu_per), mb(frames_per));

    const auto summary = [](const char* what, int most, bool behind, double cost) {
        std::printf("capacity %s: %s%d sources kept up, one more costs %.1f%% of a core\n", what,
                    behind ? "" : "at least ", most, cost);
    };
    for (const Watch watch : {Watch::nobody, Watch::wall, Watch::viewers}) {
        std::vector<std::pair<double, double>> cpu;
        int most = 0;
        bool behind = false;
        double one_rate = 0.0;  // one source's images per second
        const auto series_start = Clock::now();
        for (int n = 1; n <= o.max_sources; ++n) {
            const double spent = std::chrono::duration<double>(Clock::now() - series_start).count();
            if (spent + kWarmupS + o.seconds > o.budget) {
                std::printf("(budget of %d s spent)\n", o.budget);
                break;
            }
            const auto r = run(o, n, watch);
            if (!r) return 1;
            if (n == 1) one_rate = r->images_per_viewer_s;
            const bool real_time =
                r->dropped == 0 && r->images_per_viewer_s >= kKeptRate * one_rate;
            std::printf("%-9s sources %2d  CPU %6.1f%% of a core  frames %6llu  dropped %5llu%s",
                        watch_name(watch), n, r->cpu_percent,
                        static_cast<unsigned long long>(r->frames),
                        static_cast<unsigned long long>(r->dropped), real_time ? "" : "  (behind)");
            if (watch != Watch::nobody)
                std::printf("  %s/s per source %.2f", watch == Watch::wall ? "tiles" : "images",
                            r->images_per_viewer_s);
            std::printf("\n");
            std::fflush(stdout);
            if (!real_time) {
                behind = true;
                break;
            }
            cpu.emplace_back(n, r->cpu_percent);
            most = n;
        }
        summary(watch_name(watch), most, behind, slope(cpu));
    }
    return 0;
}
