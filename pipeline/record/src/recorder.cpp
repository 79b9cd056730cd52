// Matroska segments of one source's packets (recorder.hpp).

#include "vvr/pipeline/record/recorder.hpp"

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <ctime>
#include <deque>
#include <fstream>
#include <mutex>
#include <thread>

extern "C" {
#include <libavcodec/avcodec.h>
#include <libavformat/avformat.h>
}

#include <spdlog/spdlog.h>
#include <nlohmann/json.hpp>

namespace vvr::pipeline {
namespace {

namespace fs = std::filesystem;

constexpr const char* kIndex = "index.jsonl";

std::string av_error(int code) {
    char text[AV_ERROR_MAX_STRING_SIZE] = {};
    av_strerror(code, text, sizeof text);
    return text;
}

double unix_now() {
    return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch())
        .count();
}

// 20261224T235657.123Z.mkv: sorts as it was recorded.
std::string segment_name(std::int64_t unix_ms) {
    const std::time_t t = static_cast<std::time_t>(unix_ms / 1000);
    std::tm tm{};
    gmtime_r(&t, &tm);
    char text[64];
    std::snprintf(text, sizeof text, "%04d%02d%02dT%02d%02d%02d.%03dZ.mkv", tm.tm_year + 1900,
                  tm.tm_mon + 1, tm.tm_mday, tm.tm_hour, tm.tm_min, tm.tm_sec,
                  static_cast<int>(unix_ms % 1000));
    return text;
}

// The start time a segment's name says; std::nullopt for other names.
std::optional<std::int64_t> start_of(const std::string& name) {
    std::tm tm{};
    int ms = 0;
    char z = 0;
    if (name.size() != 24 || !name.ends_with("Z.mkv") ||
        std::sscanf(name.c_str(), "%4d%2d%2dT%2d%2d%2d.%3d%c", &tm.tm_year, &tm.tm_mon, &tm.tm_mday,
                    &tm.tm_hour, &tm.tm_min, &tm.tm_sec, &ms, &z) != 8 ||
        z != 'Z') {
        return std::nullopt;
    }
    tm.tm_year -= 1900;
    tm.tm_mon -= 1;
    return static_cast<std::int64_t>(timegm(&tm)) * 1000 + ms;
}

nlohmann::json to_json(const Segment& s) {
    return {{"file", s.file},
            {"start_unix_ms", s.start_unix_ms},
            {"end_unix_ms", s.end_unix_ms},
            {"bytes", s.bytes},
            {"packets", s.packets}};
}

// The end of a segment the index does not know (cut short by a crash): its
// last packet that reads.
Segment scan_segment(const fs::path& path, std::int64_t start_ms) {
    Segment s;
    s.file = path.filename().string();
    s.start_unix_ms = start_ms;
    s.end_unix_ms = start_ms;
    std::error_code ec;
    s.bytes = fs::file_size(path, ec);
    AVFormatContext* in = nullptr;
    if (avformat_open_input(&in, path.c_str(), nullptr, nullptr) < 0) return s;
    AVPacket* pkt = av_packet_alloc();
    while (pkt && av_read_frame(in, pkt) >= 0) {
        const std::int64_t ts = pkt->pts != AV_NOPTS_VALUE ? pkt->pts : pkt->dts;
        if (ts != AV_NOPTS_VALUE) {
            const AVRational tb = in->streams[pkt->stream_index]->time_base;
            s.end_unix_ms =
                std::max(s.end_unix_ms, start_ms + av_rescale_q(ts + pkt->duration, tb, {1, 1000}));
        }
        ++s.packets;
        av_packet_unref(pkt);
    }
    av_packet_free(&pkt);
    avformat_close_input(&in);
    return s;
}

}  // namespace

std::vector<Segment> list_segments(const fs::path& dir) {
    std::vector<Segment> out;
    std::ifstream index(dir / kIndex);
    for (std::string line; std::getline(index, line);) {
        try {
            const auto j = nlohmann::json::parse(line);
            Segment s;
            s.file = j.at("file").get<std::string>();
            s.start_unix_ms = j.at("start_unix_ms").get<std::int64_t>();
            s.end_unix_ms = j.at("end_unix_ms").get<std::int64_t>();
            s.bytes = j.at("bytes").get<std::uint64_t>();
            s.packets = j.at("packets").get<std::uint64_t>();
            if (start_of(s.file) && fs::exists(dir / s.file)) out.push_back(std::move(s));
        } catch (const nlohmann::json::exception&) {
            // A line cut short by a crash: the segment is found again below.
        }
    }
    std::error_code ec;
    for (const auto& entry : fs::directory_iterator(dir, ec)) {
        const std::string name = entry.path().filename().string();
        const auto start = start_of(name);
        if (!start ||
            std::any_of(out.begin(), out.end(), [&](const Segment& s) { return s.file == name; })) {
            continue;
        }
        out.push_back(scan_segment(entry.path(), *start));
    }
    std::sort(out.begin(), out.end(),
              [](const Segment& a, const Segment& b) { return a.file < b.file; });
    return out;
}

struct Recorder::State {
    RecordOptions options;
    mutable std::mutex mu;
    std::condition_variable wake;
    std::deque<EncodedPacket> queue;
    bool stop = false;
    RecorderStats stats;
    std::thread writer;

    // The writer thread's own.
    std::vector<Segment> segments;  // closed, oldest first
    AVFormatContext* out = nullptr;
    AVStream* stream = nullptr;
    Segment current;
    const AVCodecParameters* parameters = nullptr;  // of the open segment
    std::int64_t first_ts = AV_NOPTS_VALUE;         // the segment's first timestamp, input units
    std::int64_t last_dts = AV_NOPTS_VALUE;         // in the segment's time base

    void fail(const std::string& reason) {
        std::lock_guard lock(mu);
        stop_locked(reason);
    }

    // Recording stops once, with its first reason; mu held.
    void stop_locked(const std::string& reason) {
        if (!stats.recording) return;
        stats.recording = false;
        stats.reason = reason;
        spdlog::error("recording {}: {}; recording stopped", options.dir.string(), reason);
    }

    bool recording() const {
        std::lock_guard lock(mu);
        return stats.recording;
    }

    void run() {
        for (;;) {
            EncodedPacket p;
            {
                std::unique_lock lock(mu);
                wake.wait(lock, [&] { return stop || !queue.empty(); });
                if (queue.empty()) break;  // stopping, all written
                p = std::move(queue.front());
                queue.pop_front();
            }
            if (recording()) write(p);
        }
        close_segment();
    }

    void write(const EncodedPacket& p) {
        const double elapsed_s =
            static_cast<double>(static_cast<std::int64_t>(p.arrival_unix_s * 1000.0) -
                                current.start_unix_ms) /
            1000.0;
        const bool new_stream = out && p.parameters.get() != parameters;
        if (!out || new_stream || (p.keyframe && elapsed_s >= options.segment_s)) {
            // A segment starts where decoding can.
            if (!p.keyframe) {
                if (new_stream) close_segment();
                return;
            }
            close_segment();
            if (!open_segment(p)) return;
        }
        AVPacket* pkt = av_packet_clone(p.packet.get());
        if (!pkt) return fail("out of memory");
        std::int64_t ts = pkt->pts != AV_NOPTS_VALUE ? pkt->pts : pkt->dts;
        if (ts == AV_NOPTS_VALUE) {
            // No timestamp from the stream: its arrival, in the input's units.
            const auto since_ms =
                static_cast<std::int64_t>(p.arrival_unix_s * 1000.0) - current.start_unix_ms;
            ts = (first_ts == AV_NOPTS_VALUE ? 0 : first_ts) +
                 av_rescale_q(since_ms, {1, 1000}, {p.time_base_num, p.time_base_den});
        }
        if (first_ts == AV_NOPTS_VALUE) first_ts = ts;
        const AVRational in_tb{p.time_base_num, p.time_base_den};
        pkt->pts = av_rescale_q(ts - first_ts, in_tb, stream->time_base);
        pkt->dts = pkt->dts != AV_NOPTS_VALUE
                       ? av_rescale_q(pkt->dts - first_ts, in_tb, stream->time_base)
                       : pkt->pts;
        if (last_dts != AV_NOPTS_VALUE && pkt->dts <= last_dts) pkt->dts = last_dts + 1;
        pkt->pts = std::max(pkt->pts, pkt->dts);
        last_dts = pkt->dts;
        pkt->duration = av_rescale_q(pkt->duration, in_tb, stream->time_base);
        pkt->stream_index = 0;
        pkt->pos = -1;
        const std::int64_t end_ms =
            current.start_unix_ms +
            av_rescale_q(pkt->pts + pkt->duration, stream->time_base, {1, 1000});
        const int rc = av_write_frame(out, pkt);
        av_packet_free(&pkt);
        if (rc < 0) {
            const std::string file = current.file;
            close_segment();
            return fail((options.dir / file).string() + ": write failed: " + av_error(rc));
        }
        ++current.packets;
        current.end_unix_ms = std::max(current.end_unix_ms, end_ms);
        std::lock_guard lock(mu);
        ++stats.packets_written;
    }

    bool open_segment(const EncodedPacket& p) {
        current = {};
        current.start_unix_ms = static_cast<std::int64_t>(p.arrival_unix_s * 1000.0);
        current.end_unix_ms = current.start_unix_ms;
        current.file = segment_name(current.start_unix_ms);
        const std::string path = (options.dir / current.file).string();
        if (avformat_alloc_output_context2(&out, nullptr, "matroska", path.c_str()) < 0 || !out) {
            fail(path + ": cannot make a Matroska file");
            return false;
        }
        stream = avformat_new_stream(out, nullptr);
        if (!stream || avcodec_parameters_copy(stream->codecpar, p.parameters.get()) < 0) {
            close_failed(path + ": cannot describe the stream");
            return false;
        }
        stream->codecpar->codec_tag = 0;
        stream->time_base = {1, 1000};
        if (int rc = avio_open(&out->pb, path.c_str(), AVIO_FLAG_WRITE); rc < 0) {
            close_failed(path + ": cannot open: " + av_error(rc));
            return false;
        }
        // Every packet to the file at once, in clusters of at most a second:
        // a crash loses at most the cluster being written.
        out->flags |= AVFMT_FLAG_FLUSH_PACKETS;
        AVDictionary* opts = nullptr;
        av_dict_set(&opts, "cluster_time_limit", "1000", 0);
        av_dict_set(&opts, "cluster_size_limit", "4194304", 0);
        const int rc = avformat_write_header(out, &opts);
        av_dict_free(&opts);
        if (rc < 0) {
            close_failed(path + ": cannot write the header: " + av_error(rc));
            return false;
        }
        parameters = p.parameters.get();
        first_ts = AV_NOPTS_VALUE;
        last_dts = AV_NOPTS_VALUE;
        return true;
    }

    void close_failed(const std::string& reason) {
        if (out) {
            if (out->pb) avio_closep(&out->pb);
            avformat_free_context(out);
            out = nullptr;
        }
        fail(reason);
    }

    void close_segment() {
        if (!out) return;
        av_write_trailer(out);
        avio_closep(&out->pb);
        avformat_free_context(out);
        out = nullptr;
        parameters = nullptr;
        std::error_code ec;
        current.bytes = fs::file_size(options.dir / current.file, ec);
        if (current.packets == 0) {
            fs::remove(options.dir / current.file, ec);
            return;
        }
        std::ofstream index(options.dir / kIndex, std::ios::app);
        index << to_json(current).dump() << '\n';
        index.flush();
        segments.push_back(current);
        {
            std::lock_guard lock(mu);
            ++stats.segments;
            stats.bytes_written += current.bytes;
        }
        retain();
    }

    // Oldest first while too old or, together, too large (the newest kept).
    void retain() {
        const auto now_ms = static_cast<std::int64_t>(unix_now() * 1000.0);
        const auto max_age_ms = static_cast<std::int64_t>(options.retain_hours * 3600e3);
        std::uint64_t total = 0;
        for (const Segment& s : segments) total += s.bytes;
        std::size_t drop = 0;
        while (drop + 1 < segments.size() &&
               (now_ms - segments[drop].end_unix_ms > max_age_ms ||
                (options.retain_bytes > 0 && total > options.retain_bytes))) {
            std::error_code ec;
            fs::remove(options.dir / segments[drop].file, ec);
            total -= segments[drop].bytes;
            ++drop;
        }
        if (drop == 0) return;
        segments.erase(segments.begin(), segments.begin() + static_cast<std::ptrdiff_t>(drop));
        // The index without them, replaced whole.
        const fs::path temp = options.dir / (std::string(kIndex) + ".tmp");
        {
            std::ofstream index(temp, std::ios::trunc);
            for (const Segment& s : segments) index << to_json(s).dump() << '\n';
        }
        std::error_code ec;
        fs::rename(temp, options.dir / kIndex, ec);
        std::lock_guard lock(mu);
        stats.deleted += drop;
    }
};

Recorder::Recorder(std::unique_ptr<State> state) : state_(std::move(state)) {}

Result<std::unique_ptr<Recorder>> Recorder::start(RecordOptions options) {
    std::error_code ec;
    fs::create_directories(options.dir, ec);
    if (ec) return input_error(options.dir.string() + ": cannot make the folder: " + ec.message());
    const fs::path probe = options.dir / ".write-test";
    if (!std::ofstream(probe)) return input_error(options.dir.string() + ": cannot write there");
    fs::remove(probe, ec);
    auto state = std::make_unique<State>();
    state->options = std::move(options);
    state->stats.recording = true;
    state->segments = list_segments(state->options.dir);
    State* s = state.get();
    state->writer = std::thread([s] { s->run(); });
    return std::unique_ptr<Recorder>(new Recorder(std::move(state)));
}

Recorder::~Recorder() {
    {
        std::lock_guard lock(state_->mu);
        state_->stop = true;
    }
    state_->wake.notify_all();
    state_->writer.join();
}

void Recorder::push(const EncodedPacket& packet) {
    {
        std::lock_guard lock(state_->mu);
        if (!state_->stats.recording) {
            ++state_->stats.packets_dropped;
            return;
        }
        if (state_->queue.size() >= static_cast<std::size_t>(state_->options.queue)) {
            // The disk does not keep up: stop rather than write a segment with holes.
            state_->stop_locked("the disk does not keep up (" +
                                std::to_string(state_->options.queue) + " packets waiting)");
            ++state_->stats.packets_dropped;
            return;
        }
        state_->queue.push_back(packet);
    }
    state_->wake.notify_one();
}

RecorderStats Recorder::stats() const {
    std::lock_guard lock(state_->mu);
    return state_->stats;
}

}  // namespace vvr::pipeline
