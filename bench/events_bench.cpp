// Event detection (analysis/events.hpp) per frame at 384×288, on fields made
// once by the default object field: the left-bag scene and real footage
// (vtest.avi, $VVR_VTEST or Debian's opencv-doc), beside the object field
// itself on the same frames as the reference (events/object-field-*); and
// how well it finds the synthetic scenes' true events (events/scores:
// recall and precision per type over all scenes, event_score.hpp's matching,
// printed as a table and as counters); and on real labelled falls
// (events/real-falls: GMDCSA24 clips and their CSVs in $VVR_FALL_CLIPS, each
// clip through the pipeline as `vvr events` runs it, `fell` scored against the
// labelled onset (from 1 s before it to 2 s after: the fall is told once the
// person is down), the clips of daily activity for false falls,
// and every other event counted: one person in view from the first frame
// enters and leaves nothing).
//
//   vvr_bench --benchmark_filter=events/
//   VVR_FALL_CLIPS=DIR vvr_bench --benchmark_filter=events/real-falls

#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <regex>
#include <string>
#include <vector>

#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "bench_support.hpp"
#include "vvr/pipeline/analysis/event_score.hpp"
#include "vvr/pipeline/analysis/events.hpp"
#include "vvr/pipeline/analysis/object_field.hpp"
#include "vvr/pipeline/source/synthetic.hpp"
#include "vvr/pipeline/volume/pipeline.hpp"

namespace {

using namespace vvr::pipeline;
using vvr::bench::take;

const cv::Size kSize(384, 288);

double ms_since(std::chrono::steady_clock::time_point t0) {
    return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

struct Footage {
    std::vector<cv::Mat> colour;
    std::vector<cv::Mat> grey;  // presmoothed, as the pipeline's
    std::vector<ObjectMasks> masks;

    // Frame i as the pipeline hands it to the detector.
    EventFrame frame(std::size_t i, double fps) const {
        EventFrame e;
        e.index = static_cast<std::int64_t>(i);
        e.t = static_cast<double>(i) / fps;
        e.colour = colour[i];
        e.grey = grey[i];
        e.moving = masks[i].moving;
        e.stationary = masks[i].stationary;
        return e;
    }
};

Footage load(const std::string& which) {
    Footage out;
    if (which != "vtest") {
        const auto scene = take(parse_synthetic_scene(which));
        for (std::int64_t t = 0; t < scene->frame_count(); ++t) {
            cv::Mat f;
            scene->render(t, f);
            out.colour.push_back(f);
        }
    } else {
        cv::VideoCapture capture(vvr::bench::vtest_path());
        cv::Mat f;
        while (capture.isOpened() && capture.read(f)) {
            cv::Mat scaled;
            cv::resize(f, scaled, kSize, 0, 0, cv::INTER_AREA);
            out.colour.push_back(scaled);
        }
    }
    auto field = take(ObjectField::create({}, 1.0f, kSize, 25.0));
    for (const cv::Mat& c : out.colour) {
        cv::Mat g;
        cv::cvtColor(c, g, cv::COLOR_BGR2GRAY);
        cv::GaussianBlur(g, g, {0, 0}, 1.0, 0, cv::BORDER_REPLICATE);
        out.grey.push_back(g);
        out.masks.push_back(field.update(g, c));
    }
    return out;
}

const Footage& footage(const std::string& which) {
    static const Footage bag = load("left-bag");
    static const Footage vtest = load("vtest");
    return which == "left-bag" ? bag : vtest;
}

void run_detector(benchmark::State& state, const std::string& which) {
    const Footage& f = footage(which);
    if (f.colour.empty()) {
        state.SkipWithError(vvr::bench::kNoVtest);
        return;
    }
    std::int64_t frames = 0;
    std::size_t events = 0;
    const auto t0 = std::chrono::steady_clock::now();
    for (auto _ : state) {
        EventDetector detector({}, 5.0, kSize, kSize, 25.0, which);
        for (std::size_t i = 0; i < f.colour.size(); ++i) {
            events += detector.update(f.frame(i, 25.0)).size();
        }
        frames += static_cast<std::int64_t>(f.colour.size());
    }
    state.counters["ms_per_frame"] = ms_since(t0) / static_cast<double>(frames);
    state.counters["updates"] =
        static_cast<double>(events) / static_cast<double>(state.iterations());
}

void run_field(benchmark::State& state, const std::string& which) {
    const Footage& f = footage(which);
    if (f.colour.empty()) {
        state.SkipWithError(vvr::bench::kNoVtest);
        return;
    }
    std::int64_t frames = 0;
    const auto t0 = std::chrono::steady_clock::now();
    for (auto _ : state) {
        auto field = take(ObjectField::create({}, 1.0f, kSize, 25.0));
        for (std::size_t i = 0; i < f.colour.size(); ++i) {
            benchmark::DoNotOptimize(field.update(f.grey[i], f.colour[i]).moving.data);
        }
        frames += static_cast<std::int64_t>(f.colour.size());
    }
    state.counters["ms_per_frame"] = ms_since(t0) / static_cast<double>(frames);
}

// Every scene's events against its story, summed by type.
void run_scores(benchmark::State& state) {
    const char* scenes[] = {"left-box", "fall",      "crowd-start", "lights",
                            "left-bag", "translate", "rotate"};
    std::vector<Footage> all;
    for (const char* scene : scenes) all.push_back(load(scene));
    EventScores scores;
    for (auto _ : state) {
        scores = {};
        for (std::size_t k = 0; k < all.size(); ++k) {
            const Footage& f = all[k];
            const auto scene = take(parse_synthetic_scene(scenes[k]));
            EventDetector detector({}, 5.0, kSize, kSize, scene->params().fps, scenes[k]);
            std::vector<Event> found;
            for (std::size_t i = 0; i < f.colour.size(); ++i) {
                for (const EventUpdate& u : detector.update(f.frame(i, scene->params().fps))) {
                    if (u.phase == EventPhase::opened) found.push_back(u.event);
                }
            }
            std::vector<ExpectedEvent> truth;
            for (const TrueEvent& t : scene->true_events()) {
                truth.push_back({*parse_event_type(t.type), t.t, t.box});
            }
            scores += score_events(truth, found);
        }
    }
    std::printf("%-12s %6s %9s %5s %6s %5s\n", "type", "recall", "precision", "found", "missed",
                "extra");
    for (const auto& [type, c] : scores.by_type) {
        std::printf("%-12s %6.2f %9.2f %5d %6d %5d\n", to_string(type), c.recall(), c.precision(),
                    c.found, c.missed, c.extra);
        state.counters[std::string("recall_") + to_string(type)] = c.recall();
        state.counters[std::string("precision_") + to_string(type)] = c.precision();
    }
    std::printf("%-12s %6.2f %9.2f %5d %6d %5d\n", "all", scores.all.recall(),
                scores.all.precision(), scores.all.found, scores.all.missed, scores.all.extra);
    state.counters["recall"] = scores.all.recall();
    state.counters["precision"] = scores.all.precision();
}

// A clip's labelled fall onset from its subject's CSV ("S1_Fall_13.mp4" -> the
// row "13.mp4" of S1_Fall.csv, "Falling (BW)[0.4 to 4]" -> 0.4); none for ADL
// clips or a clip without a row.
std::optional<double> fall_onset(const std::filesystem::path& clip) {
    static const std::regex name(R"((S\d+)_(Fall|ADL)_(\d+)\.mp4)");
    std::smatch m;
    const std::string file = clip.filename().string();
    if (!std::regex_match(file, m, name) || m[2] != "Fall") return std::nullopt;
    std::ifstream csv(clip.parent_path() / (m[1].str() + "_Fall.csv"));
    static const std::regex falling(R"(Falling[^\[]*\[\s*([0-9.]+)\s*to)");
    for (std::string line; std::getline(csv, line);) {
        const std::string row = line.substr(0, line.find(','));
        if (row != m[3].str() + ".mp4" && row != "0" + m[3].str() + ".mp4") continue;
        std::smatch f;
        if (std::regex_search(line, f, falling)) return std::stod(f[1]);
    }
    return std::nullopt;
}

std::vector<Event> pipeline_events(const std::string& input) {
    auto source = take(open_source(input, {}));
    PipelineOptions options;
    std::vector<Event> events;
    options.on_event = [&events](const EventUpdate& u) {
        if (u.phase == EventPhase::opened) events.push_back(u.event);
    };
    auto pipe = take(Pipeline::create(std::move(source), options));
    pipe->start();
    while (pipe->next_brick()) {
    }
    pipe->stop();
    return events;
}

void run_real_falls(benchmark::State& state) {
    const char* dir = std::getenv("VVR_FALL_CLIPS");
    if (!dir || !std::filesystem::is_directory(dir)) {
        state.SkipWithError("set VVR_FALL_CLIPS to a folder of GMDCSA24 clips with their CSVs");
        return;
    }
    std::vector<std::filesystem::path> clips;
    for (const auto& e : std::filesystem::directory_iterator(dir)) {
        if (e.path().extension() == ".mp4") clips.push_back(e.path());
    }
    std::sort(clips.begin(), clips.end());
    EventCount falls;
    int others = 0;
    for (auto _ : state) {
        falls = {};
        others = 0;
        std::printf("%-16s %6s  %-22s %s\n", "clip", "onset", "fell at", "other events");
        for (const auto& clip : clips) {
            const std::vector<Event> events = pipeline_events(clip.string());
            std::vector<Event> fell;
            std::map<std::string, int> rest;
            for (const Event& e : events) {
                if (e.type == EventType::fell) {
                    fell.push_back(e);
                } else {
                    ++rest[to_string(e.type)];
                    ++others;
                }
            }
            std::vector<ExpectedEvent> truth;
            const auto onset = fall_onset(clip);
            // A fall is told once the person is down and stays low: from 1 s
            // before the labelled onset (losing balance) to 2 s after it.
            if (onset) truth.push_back({EventType::fell, *onset + 0.5, {}});
            falls += score_events(truth, fell, {1.5, 0.0}).all;
            std::string at;
            for (const Event& e : fell)
                at += (at.empty() ? "" : ", ") + std::to_string(e.start_s).substr(0, 5);
            std::string counts;
            for (const auto& [type, n] : rest) counts += type + " " + std::to_string(n) + "  ";
            std::printf("%-16s %6s  %-22s %s\n", clip.filename().string().c_str(),
                        onset ? std::to_string(*onset).substr(0, 4).c_str() : "-",
                        at.empty() ? "-" : at.c_str(), counts.c_str());
        }
    }
    std::printf(
        "fell: recall %.2f precision %.2f (%d found, %d missed, %d false); %d other events "
        "in %zu clips\n",
        falls.recall(), falls.precision(), falls.found, falls.missed, falls.extra, others,
        clips.size());
    state.counters["fell_recall"] = falls.recall();
    state.counters["fell_precision"] = falls.precision();
    state.counters["other_events_per_clip"] =
        clips.empty() ? 0.0 : static_cast<double>(others) / static_cast<double>(clips.size());
}

const bool registered = [] {
    benchmark::RegisterBenchmark("events/real-falls", run_real_falls)
        ->Unit(benchmark::kMillisecond)
        ->UseRealTime()
        ->Iterations(1);
    benchmark::RegisterBenchmark("events/scores/all-scenes", run_scores)
        ->Unit(benchmark::kMillisecond)
        ->UseRealTime()
        ->Iterations(1);
    for (const std::string which : {"left-bag", "vtest"}) {
        benchmark::RegisterBenchmark(("events/detector-" + which + "/384x288").c_str(),
                                     [which](benchmark::State& s) { run_detector(s, which); })
            ->Unit(benchmark::kMillisecond)
            ->UseRealTime()
            ->Iterations(2);
        benchmark::RegisterBenchmark(("events/object-field-" + which + "/384x288").c_str(),
                                     [which](benchmark::State& s) { run_field(s, which); })
            ->Unit(benchmark::kMillisecond)
            ->UseRealTime()
            ->Iterations(2);
    }
    return true;
}();

}  // namespace
