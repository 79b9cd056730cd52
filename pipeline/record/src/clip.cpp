// A recording's time range remuxed into one Matroska file as it is read (clip.hpp).

#include "vvr/pipeline/record/clip.hpp"

#include <algorithm>
#include <climits>
#include <cstring>

extern "C" {
#include <libavcodec/avcodec.h>
#include <libavformat/avformat.h>
}

#include <spdlog/spdlog.h>

namespace vvr::pipeline {
namespace {

namespace fs = std::filesystem;

constexpr int kIoBuffer = 64 * 1024;
constexpr AVRational kMs{1, 1000};

bool same_stream(const AVCodecParameters* a, const AVCodecParameters* b) {
    return a->codec_id == b->codec_id && a->width == b->width && a->height == b->height &&
           a->extradata_size == b->extradata_size &&
           (a->extradata_size == 0 ||
            std::memcmp(a->extradata, b->extradata, static_cast<std::size_t>(a->extradata_size)) ==
                0);
}

}  // namespace

struct ClipReader::State {
    fs::path dir;
    std::vector<Segment> segments;  // those that overlap the range, oldest first
    std::int64_t from_ms = 0;
    std::int64_t to_ms = 0;
    std::size_t next = 0;  // the next segment to open

    AVFormatContext* in = nullptr;
    int video = -1;
    std::int64_t segment_start_ms = 0;
    AVCodecParameters* format = nullptr;  // the clip's stream, from its first segment

    AVFormatContext* out = nullptr;
    AVIOContext* io = nullptr;
    std::string pending;  // written by the muxer, not yet read

    std::vector<AVPacket*> group;  // from the last keyframe, until `from` is reached
    bool started = false;
    std::int64_t clip_start_ms = 0;
    std::int64_t last_dts = INT64_MIN;
    bool done = false;
    std::uint64_t packets = 0;

    ~State() {
        clear_group();
        close_in();
        if (out) avformat_free_context(out);
        if (io) {
            av_freep(&io->buffer);
            avio_context_free(&io);
        }
        avcodec_parameters_free(&format);
    }

#if LIBAVFORMAT_VERSION_MAJOR >= 61
    static int write_out(void* opaque, const std::uint8_t* data, int size){
#else
    static int write_out(void* opaque, std::uint8_t* data, int size) {
#endif
        static_cast<State*>(opaque)->pending.append(reinterpret_cast<const char*>(data),
                                                    static_cast<std::size_t>(size));
    return size;
}

    void clear_group() {
    for (AVPacket*& p : group) av_packet_free(&p);
    group.clear();
}

void close_in() {
    if (in) avformat_close_input(&in);
    in = nullptr;
    video = -1;
}

// Opens segments[next]; false (with a warning) when it does not read.
bool open_segment(const Segment& s) {
    const std::string path = (dir / s.file).string();
    if (int rc = avformat_open_input(&in, path.c_str(), nullptr, nullptr); rc < 0) {
        spdlog::warn("clip: {}: skipped: {}", path, ffmpeg_error(rc));
        in = nullptr;
        return false;
    }
    video = av_find_best_stream(in, AVMEDIA_TYPE_VIDEO, -1, -1, nullptr, 0);
    if (video < 0) {
        spdlog::warn("clip: {}: skipped: no video stream", path);
        close_in();
        return false;
    }
    segment_start_ms = s.start_unix_ms;
    return true;
}

Status start_output() {
    if (avformat_alloc_output_context2(&out, nullptr, "matroska", nullptr) < 0 || !out)
        return runtime_error("clip: cannot make a Matroska muxer");
    auto* buffer = static_cast<unsigned char*>(av_malloc(kIoBuffer));
    if (!buffer) return runtime_error("clip: out of memory");
    io = avio_alloc_context(buffer, kIoBuffer, 1, this, nullptr, &State::write_out, nullptr);
    if (!io) {
        av_free(buffer);
        return runtime_error("clip: out of memory");
    }
    out->pb = io;
    out->flags |= AVFMT_FLAG_CUSTOM_IO;
    AVStream* stream = avformat_new_stream(out, nullptr);
    if (!stream || avcodec_parameters_copy(stream->codecpar, format) < 0)
        return runtime_error("clip: cannot describe the stream");
    stream->codecpar->codec_tag = 0;
    stream->time_base = kMs;
    if (int rc = avformat_write_header(out, nullptr); rc < 0)
        return runtime_error("clip: cannot write the header: " + ffmpeg_error(rc));
    avio_flush(io);
    return {};
}

Status write(AVPacket* pkt) {
    const AVRational tb = out->streams[0]->time_base;
    std::int64_t dts = pkt->dts - clip_start_ms;
    if (last_dts != INT64_MIN && dts <= last_dts) dts = last_dts + 1;
    last_dts = dts;
    pkt->dts = av_rescale_q(dts, kMs, tb);
    pkt->pts = av_rescale_q(std::max(pkt->pts - clip_start_ms, dts), kMs, tb);
    pkt->duration = av_rescale_q(pkt->duration, kMs, tb);
    pkt->stream_index = 0;
    pkt->pos = -1;
    const int rc = av_write_frame(out, pkt);
    av_packet_free(&pkt);
    if (rc < 0) return runtime_error("clip: write failed: " + ffmpeg_error(rc));
    ++packets;
    return {};
}

Status write_group() {
    if (group.empty()) return {};
    started = true;
    clip_start_ms = group.front()->dts;
    for (AVPacket*& p : group) {
        AVPacket* q = std::exchange(p, nullptr);
        if (Status s = write(q); !s) return s;
    }
    group.clear();
    return {};
}

Status finish() {
    if (!started) {
        if (Status s = write_group(); !s) return s;
    }
    close_in();
    av_write_trailer(out);
    avio_flush(io);
    done = true;
    return {};
}

// One step: a segment opened, or one packet read (and kept or written).
Status step() {
    if (!in) {
        if (next >= segments.size()) return finish();
        const Segment& s = segments[next++];
        if (!open_segment(s)) return {};
        if (!same_stream(in->streams[video]->codecpar, format)) {
            spdlog::info("clip: {} has another stream format; the clip ends before it", s.file);
            return finish();
        }
        return {};
    }
    AVPacket* pkt = av_packet_alloc();
    if (!pkt) return runtime_error("clip: out of memory");
    // The end of a segment, or the cut of one a crash left.
    if (av_read_frame(in, pkt) < 0) {
        av_packet_free(&pkt);
        close_in();
        return {};
    }
    const std::int64_t ts = pkt->pts != AV_NOPTS_VALUE ? pkt->pts : pkt->dts;
    if (pkt->stream_index != video || ts == AV_NOPTS_VALUE) {
        av_packet_free(&pkt);
        return {};
    }
    // Timestamps in wall-clock milliseconds from here on.
    const AVRational tb = in->streams[video]->time_base;
    pkt->pts = segment_start_ms + av_rescale_q(ts, tb, kMs);
    pkt->dts =
        pkt->dts != AV_NOPTS_VALUE ? segment_start_ms + av_rescale_q(pkt->dts, tb, kMs) : pkt->pts;
    pkt->duration = av_rescale_q(pkt->duration, tb, kMs);
    if (pkt->pts > to_ms) {
        av_packet_free(&pkt);
        return finish();
    }
    if (started) return write(pkt);
    const bool key = (pkt->flags & AV_PKT_FLAG_KEY) != 0;
    if (key) clear_group();
    if (group.empty() && !key) {
        av_packet_free(&pkt);  // nothing decodes before the first keyframe
        return {};
    }
    group.push_back(pkt);
    if (pkt->pts >= from_ms) return write_group();
    return {};
}
};  // namespace vvr::pipeline

ClipReader::ClipReader(std::unique_ptr<State> state) : state_(std::move(state)) {}
ClipReader::~ClipReader() = default;

Result<std::unique_ptr<ClipReader>> ClipReader::open(const fs::path& dir,
                                                     const std::vector<Segment>& segments,
                                                     std::int64_t from_unix_ms,
                                                     std::int64_t to_unix_ms) {
    auto state = std::make_unique<State>();
    state->dir = dir;
    state->from_ms = from_unix_ms;
    state->to_ms = to_unix_ms;
    for (const Segment& s : segments) {
        if (s.end_unix_ms >= from_unix_ms && s.start_unix_ms <= to_unix_ms)
            state->segments.push_back(s);
    }
    if (state->segments.empty()) {
        return usage_error("no recording between " + format_wall_time(from_unix_ms) + " and " +
                           format_wall_time(to_unix_ms));
    }
    // The clip's format is its first readable segment's.
    while (state->next < state->segments.size() && !state->in) {
        state->open_segment(state->segments[state->next++]);
    }
    if (!state->in) {
        return input_error(dir.string() + ": no segment between " + format_wall_time(from_unix_ms) +
                           " and " + format_wall_time(to_unix_ms) + " reads");
    }
    state->format = avcodec_parameters_alloc();
    if (!state->format ||
        avcodec_parameters_copy(state->format, state->in->streams[state->video]->codecpar) < 0) {
        return runtime_error("clip: out of memory");
    }
    if (Status s = state->start_output(); !s) return s.error();
    return std::unique_ptr<ClipReader>(new ClipReader(std::move(state)));
}

Result<bool> ClipReader::read(std::string& out, std::size_t want) {
    State& s = *state_;
    while (!s.done && s.pending.size() < want) {
        if (Status st = s.step(); !st) {
            s.done = true;
            return st.error();
        }
        avio_flush(s.io);
    }
    out.append(s.pending);
    s.pending.clear();
    return !s.done;
}

std::int64_t ClipReader::start_unix_ms() const { return state_->clip_start_ms; }
std::uint64_t ClipReader::packets() const { return state_->packets; }

}  // namespace vvr::pipeline
