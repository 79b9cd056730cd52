// vvr process: the pipeline over one input, summarised per brick.

#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <mutex>

#include <spdlog/spdlog.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "command_support.hpp"
#include "commands.hpp"
#include "vvr/pipeline/flow/estimator.hpp"
#include "vvr/pipeline/flow/flow_io.hpp"
#include "vvr/pipeline/volume/pipeline.hpp"

namespace vvr::app {
namespace {

using pipeline::BrickPtr;

// A one-line progress bar on stderr, redrawn at most ten times a second.
class ProgressBar {
  public:
    ProgressBar(bool enabled, std::optional<std::int64_t> total)
        : enabled_(enabled && total && *total > 0), total_(total.value_or(0)) {}

    void update(std::int64_t done) {
        if (!enabled_) return;
        const auto now = std::chrono::steady_clock::now();
        if (done < total_ && now - last_ < std::chrono::milliseconds(100)) return;
        last_ = now;
        const double f = std::min(1.0, static_cast<double>(done) / static_cast<double>(total_));
        const int width = 40;
        const int filled = static_cast<int>(f * width);
        std::string bar(static_cast<std::size_t>(filled), '=');
        bar.resize(width, ' ');
        std::fprintf(stderr, "\r[%s] %3d%% %lld/%lld frames", bar.c_str(),
                     static_cast<int>(f * 100.0), static_cast<long long>(done),
                     static_cast<long long>(total_));
        std::fflush(stderr);
    }

    void finish() {
        if (enabled_) std::fprintf(stderr, "\n");
    }

  private:
    bool enabled_;
    std::int64_t total_;
    std::chrono::steady_clock::time_point last_{};
};

// The middle frame's flow on the colour wheel, with its seeds as dots.
cv::Mat brick_image(const pipeline::Brick& brick) {
    const auto& frame = *brick.frames[brick.frames.size() / 2];
    cv::Mat image = pipeline::flow_to_colour(frame.flow.unpack());
    for (const auto& s : frame.seeds) {
        cv::circle(image, {s.x, s.y}, 2, cv::Scalar(0, 0, 0), cv::FILLED, cv::LINE_AA);
        cv::circle(image, {s.x, s.y}, 1, cv::Scalar(255, 255, 255), cv::FILLED, cv::LINE_AA);
    }
    return image;
}

// A brick's masks as DIR/{moving,stationary}/NNNNNN.png, numbered by frame
// as summary.json numbers them.
Status write_masks(const pipeline::Brick& brick, const std::string& dir) {
    for (const auto& f : brick.frames) {
        char name[32];
        std::snprintf(name, sizeof name, "%06lld.png", static_cast<long long>(f->index));
        for (const auto& [kind, mask] :
             {std::pair<const char*, cv::Mat>{"moving", f->moving.unpack()},
              {"stationary", f->stationary.unpack()}}) {
            const std::string path = (std::filesystem::path(dir) / kind / name).string();
            cv::Mat out;
            cv::threshold(mask, out, 0, 255, cv::THRESH_BINARY);  // |I − R| modes are graded
            if (!cv::imwrite(path, out)) return runtime_error(path + ": cannot write image");
        }
    }
    return {};
}

// DIR/events.json ({"events": [...]}) and DIR/events/ID.jpg, the frame around each event's box.
Status write_events(const nlohmann::json& events, const std::map<std::string, cv::Mat>& thumbnails,
                    const std::string& dir) {
    const std::filesystem::path root(dir);
    std::error_code ec;
    std::filesystem::create_directories(root / "events", ec);
    if (ec) return runtime_error((root / "events").string() + ": cannot create directory");
    for (const auto& [id, image] : thumbnails) {
        const std::string path = (root / "events" / (id + ".jpg")).string();
        if (!cv::imwrite(path, image)) return runtime_error(path + ": cannot write image");
    }
    const std::string path = (root / "events.json").string();
    std::ofstream out(path);
    out << nlohmann::json{{"events", events}}.dump(2) << '\n';
    if (!out) return runtime_error(path + ": cannot write");
    return {};
}

void print_events(const std::string& input, const std::vector<pipeline::Event>& events) {
    std::printf("%s: %zu events\n", input.c_str(), events.size());
    std::printf("%-12s %9s %9s %7s %7s %-20s %6s %5s\n", "type", "start_s", "end_s", "first",
                "last", "bbox", "track", "score");
    for (const auto& e : events) {
        char end[16] = "open";
        if (e.end_s) std::snprintf(end, sizeof end, "%.2f", *e.end_s);
        char box[48];
        std::snprintf(box, sizeof box, "%d,%d %dx%d", e.bbox.x, e.bbox.y, e.bbox.width,
                      e.bbox.height);
        std::printf("%-12s %9.2f %9s %7lld %7lld %-20s %6lld %5.2f\n", pipeline::to_string(e.type),
                    e.start_s, end, static_cast<long long>(e.first_frame),
                    static_cast<long long>(e.last_frame), box, static_cast<long long>(e.track),
                    e.score);
    }
}

Result<config::VvrConfig> effective_config(const ProcessArgs& args) {
    auto config = load_config(args.config_path);
    if (!config) return config;
    if (args.brick_seconds) config->pipeline.brick_seconds = *args.brick_seconds;
    if (args.flow) {
        auto method = pipeline::parse_flow_method(*args.flow);
        if (!method) return method.error();
        config->pipeline.flow.method = *method;
    }
    if (args.pace) {
        config->input.pace =
            *args.pace == "realtime" ? config::Pacing::realtime : config::Pacing::fast;
    }
    if (args.loop) config->input.loop = true;
    return config;
}

}  // namespace

int run_process(const ProcessArgs& args) {
    auto config = effective_config(args);
    if (!config) {
        spdlog::error("{}", config.error().message);
        return exit_code(config.error());
    }
    std::vector<std::pair<const char*, std::filesystem::path>> dirs;
    if (!args.out_dir.empty()) dirs.emplace_back("--out", args.out_dir);
    if (!args.masks_dir.empty()) {
        dirs.emplace_back("--masks", std::filesystem::path(args.masks_dir) / "moving");
        dirs.emplace_back("--masks", std::filesystem::path(args.masks_dir) / "stationary");
    }
    for (const auto& [flag, dir] : dirs) {
        std::error_code ec;
        std::filesystem::create_directories(dir, ec);
        if (ec) {
            spdlog::error("{} {}: cannot create directory: {}", flag, dir.string(), ec.message());
            return 1;
        }
    }

    pipeline::PipelineOptions options;
    options.pipeline = config->pipeline;
    options.pace = config->input.pace;
    options.max_frames = args.max_frames.value_or(0);
    // Events: each one as it is now, in the order they opened, with the
    // thumbnail of its opening (on the pipeline's event thread; read after stop()).
    std::mutex events_mu;
    std::vector<pipeline::Event> events;             // guarded by events_mu
    std::map<std::string, std::size_t> event_index;  // guarded by events_mu
    std::map<std::string, cv::Mat> thumbnails;       // guarded by events_mu
    options.events = config->events;
    // Event ids (and their thumbnails' file names) carry the input's short name.
    options.source_id = pipeline::input_id(args.input);
    if (options.source_id.empty()) options.source_id = "input";
    options.on_event = [&](const pipeline::EventUpdate& u) {
        std::lock_guard lock(events_mu);
        const auto [it, added] = event_index.emplace(u.event.id, events.size());
        if (added) {
            events.push_back(u.event);
        } else {
            events[it->second] = u.event;
        }
        if (!u.thumbnail.empty()) thumbnails[u.event.id] = u.thumbnail;
    };
    auto created = open_pipeline(args.input, config->input, options);
    if (!created) {
        spdlog::error("{}", created.error().message);
        return exit_code(created.error());
    }
    pipeline::Pipeline& pipe = **created;
    const pipeline::SourceInfo info = pipe.source_info();
    const cv::Size size = pipe.working_size();
    spdlog::info("{}: {}x{} at {:.3g} fps, working size {}x{}, {} frames per brick, flow {}",
                 info.name, info.width, info.height, info.fps, size.width, size.height,
                 pipe.frames_per_brick(), pipeline::to_string(config->pipeline.flow.method));

    std::optional<std::int64_t> total = info.frame_count;
    if (args.max_frames && (!total || *args.max_frames < *total)) total = args.max_frames;
    ProgressBar progress(args.progress, total);

    nlohmann::json bricks = nlohmann::json::array();
    const auto t0 = std::chrono::steady_clock::now();
    pipe.start();
    std::int64_t frames = 0;
    while (auto next = pipe.next_brick()) {
        const BrickPtr& brick = *next;
        frames += brick->frame_count;
        nlohmann::json frame_seeds = nlohmann::json::array();
        for (const auto& f : brick->frames) frame_seeds.push_back(f->seeds.size());
        bricks.push_back({{"index", brick->index},
                          {"first_frame", brick->first_frame},
                          {"frame_count", brick->frame_count},
                          {"partial", brick->partial},
                          {"seeds", brick->seed_count()},
                          {"mean_flow", brick->mean_flow()},
                          {"frame_seeds", std::move(frame_seeds)}});
        if (!args.masks_dir.empty()) {
            if (Status st = write_masks(*brick, args.masks_dir); !st) {
                spdlog::error("{}", st.error().message);
                return 1;
            }
        }
        if (!args.out_dir.empty()) {
            char name[32];
            std::snprintf(name, sizeof name, "brick_%04lld.png",
                          static_cast<long long>(brick->index));
            const std::string path = (std::filesystem::path(args.out_dir) / name).string();
            if (!cv::imwrite(path, brick_image(*brick))) {
                spdlog::error("{}: cannot write image", path);
                return 1;
            }
        }
        progress.update(frames);
    }
    progress.finish();
    pipe.stop();
    const double total_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (Status status = pipe.status(); !status) return exit_code(status.error());

    const pipeline::PipelineStats stats = pipe.stats();
    std::lock_guard events_lock(events_mu);  // the event thread has ended
    std::stable_sort(events.begin(), events.end(),
                     [](const auto& a, const auto& b) { return a.start_s < b.start_s; });
    nlohmann::json events_json = nlohmann::json::array();
    for (const auto& e : events) events_json.push_back(pipeline::to_json(e));
    if (!args.out_dir.empty()) {
        if (Status st = write_events(events_json, thumbnails, args.out_dir); !st) {
            spdlog::error("{}", st.error().message);
            return 1;
        }
    }
    nlohmann::json summary = {
        {"input", info.name},
        {"width", size.width},
        {"height", size.height},
        {"fps", info.fps},
        {"frames", stats.frames_out},
        {"dropped", stats.dropped},
        {"corrupt", stats.corrupt},
        {"bricks", bricks},
        {"timing",
         {{"flow_ms_per_frame", stats.flow_ms_per_frame},
          {"brick_latency_ms", stats.brick_latency_ms},
          {"total_s", total_s}}},
    };
    if (!args.out_dir.empty()) {
        const std::string path = (std::filesystem::path(args.out_dir) / "summary.json").string();
        std::ofstream out(path);
        out << summary.dump(2) << '\n';
        if (!out) {
            spdlog::error("{}: cannot write", path);
            return 1;
        }
    }
    if (args.json) {
        summary["events"] = events_json;
        std::cout << summary.dump(2) << '\n';
        return 0;
    }
    if (args.events_table) {
        print_events(info.name, events);
        return 0;
    }
    std::printf(
        "%s: %lld frames (%llu dropped, %llu corrupt) in %zu bricks of %d frames, %dx%d at "
        "%.3g fps\n",
        info.name.c_str(), static_cast<long long>(stats.frames_out),
        static_cast<unsigned long long>(stats.dropped),
        static_cast<unsigned long long>(stats.corrupt), bricks.size(), pipe.frames_per_brick(),
        size.width, size.height, info.fps);
    std::printf("%6s %12s %7s %8s %7s %10s\n", "brick", "first_frame", "frames", "partial", "seeds",
                "mean_flow");
    for (const auto& b : bricks) {
        std::printf("%6lld %12lld %7d %8s %7zu %10.3f\n", b["index"].get<long long>(),
                    b["first_frame"].get<long long>(), b["frame_count"].get<int>(),
                    b["partial"].get<bool>() ? "yes" : "no", b["seeds"].get<std::size_t>(),
                    b["mean_flow"].get<double>());
    }
    std::printf("flow %.2f ms/frame, %.2f s in all (%.1f frames/s, %.1fx real time)\n",
                stats.flow_ms_per_frame, total_s, static_cast<double>(frames) / total_s,
                static_cast<double>(frames) / total_s / info.fps);
    return 0;
}

}  // namespace vvr::app
