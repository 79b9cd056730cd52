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
#include <utility>

extern "C" {
#include <libavcodec/avcodec.h>
#include <libavformat/avformat.h>
}

#include <spdlog/spdlog.h>

namespace vvr::pipeline {
namespace {

namespace fs = std::filesystem;

double unix_now() {
    return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch())
        .count();
}

// Index lines: one per closed segment, appended as it closes; replaced whole
// (through a temporary file and a rename) when segments are deleted.
void append_index(const fs::path& dir, const Segment& s) {
    std::ofstream index(dir / kIndexFile, std::ios::app);
    index << index_line(s) << '\n';
    index.flush();
}

void rewrite_index(const fs::path& dir, const std::vector<Segment>& segments) {
    const fs::path temp = dir / (std::string(kIndexFile) + ".tmp");
    {
        std::ofstream index(temp, std::ios::trunc);
        for (const Segment& s : segments) index << index_line(s) << '\n';
    }
    std::error_code ec;
    fs::rename(temp, dir / kIndexFile, ec);
}

std::uint64_t total_bytes(const std::vector<Segment>& segments) {
    std::uint64_t total = 0;
    for (const Segment& s : segments) total += s.bytes;
    return total;
}

}  // namespace

struct RecordingBudget::Shared {
    std::uint64_t bytes = 0;
    std::mutex mu;
    std::vector<Recorder::State*> members;  // guarded by mu

    // Oldest first across the members while together over the budget.
    void enforce();
};

RecordingBudget::RecordingBudget(std::uint64_t bytes) : shared_(std::make_unique<Shared>()) {
    shared_->bytes = bytes;
}
RecordingBudget::~RecordingBudget() = default;
std::uint64_t RecordingBudget::bytes() const { return shared_->bytes; }

struct Recorder::State {
    RecordOptions options;
    mutable std::mutex mu;
    std::condition_variable wake;
    std::deque<EncodedPacket> queue;
    bool stop = false;
    RecorderStats stats;
    std::chrono::steady_clock::time_point stopped_at;  // guarded by mu
    std::thread writer;

    // What the folder holds, read by stats and the budget: the closed
    // segments, oldest first, and the open one. The index file is written
    // under it too. Taken after a budget's mutex, never before.
    mutable std::mutex segments_mu;
    std::vector<Segment> segments;  // guarded by segments_mu
    Segment current;                // guarded by segments_mu (written by the writer only)

    // The writer thread's own.
    AVFormatContext* out = nullptr;
    AVStream* stream = nullptr;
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
        stopped_at = std::chrono::steady_clock::now();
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
            if (recording()) {
                write(p);
            } else {
                // Queued before recording stopped: the segment ends where it did.
                close_segment();
                std::lock_guard lock(mu);
                ++stats.packets_dropped;
            }
        }
        close_segment();
    }

    std::int64_t current_start_ms() const {
        std::lock_guard lock(segments_mu);
        return current.start_unix_ms;
    }

    void write(const EncodedPacket& p) {
        const std::int64_t start_ms = current_start_ms();
        const double elapsed_s =
            static_cast<double>(static_cast<std::int64_t>(p.arrival_unix_s * 1000.0) - start_ms) /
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
                static_cast<std::int64_t>(p.arrival_unix_s * 1000.0) - current_start_ms();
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
        const std::int64_t end_ms = current_start_ms() + av_rescale_q(pkt->pts + pkt->duration,
                                                                      stream->time_base, {1, 1000});
        const int rc = av_write_frame(out, pkt);
        av_packet_free(&pkt);
        if (rc < 0) {
            const std::string file = segment_file_name(current_start_ms());
            close_segment();
            return fail((options.dir / file).string() + ": write failed: " + ffmpeg_error(rc));
        }
        const std::int64_t at = avio_tell(out->pb);
        {
            std::lock_guard lock(segments_mu);
            ++current.packets;
            current.end_unix_ms = std::max(current.end_unix_ms, end_ms);
            if (at > 0) current.bytes = static_cast<std::uint64_t>(at);
        }
        std::lock_guard lock(mu);
        ++stats.packets_written;
    }

    bool open_segment(const EncodedPacket& p) {
        Segment s;
        s.start_unix_ms = static_cast<std::int64_t>(p.arrival_unix_s * 1000.0);
        s.end_unix_ms = s.start_unix_ms;
        s.file = segment_file_name(s.start_unix_ms);
        // Never over an older segment (a clock set back, two starts in one millisecond).
        for (std::error_code ec; fs::exists(options.dir / s.file, ec);)
            s.file = segment_file_name(++s.start_unix_ms);
        s.end_unix_ms = s.start_unix_ms;
        s.writing = true;
        const std::string path = (options.dir / s.file).string();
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
            close_failed(path + ": cannot open: " + ffmpeg_error(rc));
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
            close_failed(path + ": cannot write the header: " + ffmpeg_error(rc));
            return false;
        }
        {
            std::lock_guard lock(segments_mu);
            current = std::move(s);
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
        {
            std::lock_guard lock(segments_mu);
            Segment closed = std::exchange(current, Segment{});
            closed.writing = false;
            std::error_code ec;
            closed.bytes = fs::file_size(options.dir / closed.file, ec);
            if (closed.packets == 0) {
                fs::remove(options.dir / closed.file, ec);
                return;
            }
            append_index(options.dir, closed);
            segments.push_back(closed);
            retain_locked();
            std::lock_guard stats_lock(mu);
            ++stats.segments;
            stats.bytes_written += closed.bytes;
        }
        if (options.budget) options.budget->shared().enforce();
    }

    // Oldest first while too old or, together, too large (the newest kept);
    // segments_mu held.
    void retain_locked() {
        const auto now_ms = static_cast<std::int64_t>(unix_now() * 1000.0);
        const auto max_age_ms = static_cast<std::int64_t>(options.retain_hours * 3600e3);
        std::uint64_t total = total_bytes(segments);
        std::size_t drop = 0;
        while (drop + 1 < segments.size() &&
               (now_ms - segments[drop].end_unix_ms > max_age_ms ||
                (options.retain_bytes > 0 && total > options.retain_bytes))) {
            total -= segments[drop].bytes;
            ++drop;
        }
        delete_oldest_locked(drop);
    }

    // Deletes the `n` oldest closed segments and their index lines; segments_mu held.
    void delete_oldest_locked(std::size_t n) {
        if (n == 0) return;
        for (std::size_t i = 0; i < n; ++i) {
            std::error_code ec;
            fs::remove(options.dir / segments[i].file, ec);
        }
        segments.erase(segments.begin(), segments.begin() + static_cast<std::ptrdiff_t>(n));
        rewrite_index(options.dir, segments);
        std::lock_guard lock(mu);
        stats.deleted += n;
    }
};

void RecordingBudget::Shared::enforce() {
    std::lock_guard lock(mu);
    for (;;) {
        std::uint64_t total = 0;
        Recorder::State* oldest = nullptr;
        std::string oldest_file;
        for (Recorder::State* m : members) {
            std::lock_guard segments_lock(m->segments_mu);
            total += total_bytes(m->segments) + m->current.bytes;
            // Each member keeps its newest closed segment.
            if (m->segments.size() >= 2 && (!oldest || m->segments.front().file < oldest_file)) {
                oldest = m;
                oldest_file = m->segments.front().file;
            }
        }
        if (total <= bytes || !oldest) return;
        std::lock_guard segments_lock(oldest->segments_mu);
        oldest->delete_oldest_locked(1);
    }
}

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
    // What the folder holds, segments a crash left out of the index included:
    // the index is written anew with them.
    state->segments = list_segments(state->options.dir);
    rewrite_index(state->options.dir, state->segments);
    State* s = state.get();
    if (s->options.budget) {
        RecordingBudget::Shared& b = s->options.budget->shared();
        std::lock_guard lock(b.mu);
        b.members.push_back(s);
    }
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
    if (state_->options.budget) {
        RecordingBudget::Shared& b = state_->options.budget->shared();
        std::lock_guard lock(b.mu);
        std::erase(b.members, state_.get());
    }
}

void Recorder::push(const EncodedPacket& packet) {
    {
        std::lock_guard lock(state_->mu);
        RecorderStats& stats = state_->stats;
        if (!stats.recording) {
            const auto since = std::chrono::steady_clock::now() - state_->stopped_at;
            if (since < std::chrono::duration<double>(state_->options.resume_after_s)) {
                ++stats.packets_dropped;
                return;
            }
            stats.recording = true;
            ++stats.resumed;
            spdlog::info("recording {}: trying again after: {}", state_->options.dir.string(),
                         stats.reason);
            stats.reason.clear();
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

std::vector<Segment> Recorder::segments() const {
    std::lock_guard lock(state_->segments_mu);
    std::vector<Segment> out = state_->segments;
    if (state_->current.writing) out.push_back(state_->current);
    return out;
}

}  // namespace vvr::pipeline
