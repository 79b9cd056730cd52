#pragma once

// Reading encoded video through libavformat and decoding it through
// libavcodec: the network cameras' reader (network_source.cpp), also used for
// recorded segments (recording_source.cpp). Private to the source part.

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <memory>
#include <optional>
#include <string>
#include <string_view>

extern "C" {
#include <libavcodec/avcodec.h>
#include <libavformat/avformat.h>
#include <libavutil/hwcontext.h>
#include <libavutil/pixdesc.h>
#include <libswscale/swscale.h>
}

#include <spdlog/spdlog.h>
#include <opencv2/core/mat.hpp>

#include "vvr/config/result.hpp"
#include "vvr/config/settings.hpp"
#include "vvr/pipeline/source/packets.hpp"
#include "vvr/pipeline/source/source.hpp"

namespace vvr::pipeline::detail {

using Clock = std::chrono::steady_clock;

// A camera clock further than this from the arrival time is not believed:
// a camera whose clock is wrong should not move its frames to another time.
constexpr double kMaxClockSkewS = 600.0;

struct FormatCloser {
    void operator()(AVFormatContext* f) const { avformat_close_input(&f); }
};
struct CodecFreer {
    void operator()(AVCodecContext* c) const { avcodec_free_context(&c); }
};
struct PacketFreer {
    void operator()(AVPacket* p) const { av_packet_free(&p); }
};
struct FrameFreer {
    void operator()(AVFrame* f) const { av_frame_free(&f); }
};
struct SwsFreer {
    void operator()(SwsContext* s) const { sws_freeContext(s); }
};
struct BufferUnref {
    void operator()(AVBufferRef* b) const { av_buffer_unref(&b); }
};
struct DictFreer {
    void operator()(AVDictionary* d) const { av_dict_free(&d); }
};
using FormatPtr = std::unique_ptr<AVFormatContext, FormatCloser>;
using CodecPtr = std::unique_ptr<AVCodecContext, CodecFreer>;
using PacketPtr = std::unique_ptr<AVPacket, PacketFreer>;
using AvFramePtr = std::unique_ptr<AVFrame, FrameFreer>;
using SwsPtr = std::unique_ptr<SwsContext, SwsFreer>;
using BufferPtr = std::unique_ptr<AVBufferRef, BufferUnref>;

std::string lower(std::string_view s);
// FFmpeg's network layer and its log lines (to ours, URLs masked), once.
void init_ffmpeg();
std::string seconds_text(double s);
bool is_auth_error(int code);

// Blocking FFmpeg calls return when this says so: past the deadline (a
// camera that does not answer) or when the source's reader is asked to stop.
struct Deadline {
    Clock::time_point at = Clock::time_point::max();
    bool expired = false;
    bool stopped = false;

    void in(double seconds) {
        at = Clock::now() +
             std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(seconds));
        expired = false;
        stopped = false;
    }

    static int check(void* self) {
        auto* d = static_cast<Deadline*>(self);
        if (source_stop_requested()) {
            d->stopped = true;
            return 1;
        }
        if (Clock::now() >= d->at) {
            d->expired = true;
            return 1;
        }
        return 0;
    }
};

// An open stream: demuxer, the video stream's decoder, and the conversion to BGR.
class Stream {
  public:
    // Opens `url` (the password in it) as `name` (masked) within the open timeout.
    static Result<std::unique_ptr<Stream>> open(const std::string& url, const std::string& name,
                                                const config::NetworkSettings& settings) {
        init_ffmpeg();
        auto s = std::unique_ptr<Stream>(new Stream(name, settings));
        if (Status st = s->connect(url); !st) return st.error();
        if (Status st = s->open_decoder(); !st) return st.error();
        std::unique_ptr<Stream> out = std::move(s);
        return out;
    }

    const std::string& name() const { return name_; }
    AVFormatContext* format() const { return format_.get(); }
    const AVStream* video() const { return format_->streams[video_]; }
    const AVCodecContext* decoder() const { return decoder_.get(); }
    const std::string& hardware() const { return hardware_; }

    double fps() const {
        const AVRational r =
            video()->avg_frame_rate.num > 0 ? video()->avg_frame_rate : video()->r_frame_rate;
        return r.num > 0 && r.den > 0 ? av_q2d(r) : 0.0;
    }

    // The next decoded frame in BGR, with its capture time (Unix seconds);
    // std::nullopt when the reader was asked to stop.
    struct Decoded {
        cv::Mat bgr;
        double capture_unix_s = 0.0;
        bool camera_clock = false;
        double media_s = 0.0;  // its presentation time in the stream
    };
    Result<std::optional<Decoded>> next(std::atomic<std::uint64_t>& corrupt) {
        const auto no_frame_since = Clock::now();
        for (;;) {
            const int got = avcodec_receive_frame(decoder_.get(), frame_.get());
            if (got == 0) {
                // Its times before the frame is released (which clears them).
                const std::int64_t pts = frame_->best_effort_timestamp;
                auto bgr = convert();
                av_frame_unref(frame_.get());
                if (!bgr) return bgr.error();
                Decoded d{std::move(*bgr), arrival_unix_s_, false, media_time(pts)};
                if (const auto camera = camera_time(pts)) {
                    d.capture_unix_s = *camera;
                    d.camera_clock = true;
                }
                return std::optional<Decoded>(std::move(d));
            }
            if (got == AVERROR_EOF && flushed_) return std::optional<Decoded>{};
            if (got != AVERROR(EAGAIN)) {
                return input_error(name_ + ": decoder: " + ffmpeg_error(got));
            }
            // The decoder wants more: read packets until one of the video stream.
            const double waited =
                std::chrono::duration<double>(Clock::now() - no_frame_since).count();
            deadline_.in(std::max(0.0, settings_.read_timeout_s - waited));
            const int read = av_read_frame(format_.get(), packet_.get());
            if (read < 0) {
                if (deadline_.stopped) return std::optional<Decoded>{};
                if (deadline_.expired) {
                    return Error{ErrorKind::no_signal, name_ + ": no frame for " +
                                                           seconds_text(settings_.read_timeout_s) +
                                                           " s (no signal)"};
                }
                if (read == AVERROR_EOF && file_) {
                    // The end of a file: the frames the decoder still holds, then the end.
                    avcodec_send_packet(decoder_.get(), nullptr);
                    flushed_ = true;
                    continue;
                }
                if (read == AVERROR_EOF) return input_error(name_ + ": the stream ended");
                return input_error(name_ + ": " + ffmpeg_error(read));
            }
            arrival_unix_s_ = unix_now();
            if (packet_->stream_index != video_) {
                av_packet_unref(packet_.get());
                continue;
            }
            if (sink_) hand_on();
            const int sent = avcodec_send_packet(decoder_.get(), packet_.get());
            av_packet_unref(packet_.get());
            if (sent < 0 && sent != AVERROR(EAGAIN)) {
                // A damaged packet (lost over UDP, cut by the camera) is skipped:
                // the decoder resynchronises at the next keyframe.
                const std::uint64_t n = ++corrupt;
                spdlog::warn("{}: packet skipped: {} ({} so far)", name_, ffmpeg_error(sent), n);
            }
        }
    }

    // A file: the next frame is at the keyframe at or before `media_s` (its
    // stream's time), where its index allows; false where it does not (the
    // file is read on from where it was).
    bool seek_before(double media_s) {
        const AVStream* v = video();
        const std::int64_t start = v->start_time != AV_NOPTS_VALUE ? v->start_time : 0;
        const std::int64_t ts = start + static_cast<std::int64_t>(media_s / av_q2d(v->time_base));
        if (av_seek_frame(format_.get(), video_, ts, AVSEEK_FLAG_BACKWARD) < 0) return false;
        avcodec_flush_buffers(decoder_.get());
        return true;
    }

    void set_packet_sink(PacketSink sink) {
        sink_ = std::move(sink);
        if (sink_ && !parameters_) {
            AVCodecParameters* p = avcodec_parameters_alloc();
            if (p && avcodec_parameters_copy(p, video()->codecpar) >= 0) {
                parameters_.reset(p, [](AVCodecParameters* q) { avcodec_parameters_free(&q); });
            } else {
                avcodec_parameters_free(&p);
            }
        }
    }

  private:
    // The packet just read, referenced (not copied) for the sink.
    void hand_on() {
        if (!parameters_) return;
        AVPacket* ref = av_packet_clone(packet_.get());
        if (!ref) return;
        EncodedPacket p;
        p.packet.reset(ref, [](AVPacket* q) { av_packet_free(&q); });
        p.parameters = parameters_;
        p.time_base_num = video()->time_base.num;
        p.time_base_den = video()->time_base.den;
        p.arrival_unix_s = arrival_unix_s_;
        p.keyframe = (ref->flags & AV_PKT_FLAG_KEY) != 0;
        sink_(p);
    }

    Stream(std::string name, const config::NetworkSettings& settings)
        : name_(std::move(name)),
          settings_(settings),
          packet_(av_packet_alloc()),
          frame_(av_frame_alloc()),
          sw_frame_(av_frame_alloc()) {}

    static double unix_now() {
        return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch())
            .count();
    }

    double media_time(std::int64_t pts) const {
        if (pts == AV_NOPTS_VALUE) return 0.0;
        const std::int64_t start = video()->start_time != AV_NOPTS_VALUE ? video()->start_time : 0;
        return static_cast<double>(pts - start) * av_q2d(video()->time_base);
    }

    Status connect(const std::string& url) {
        file_ = url.find("://") == std::string::npos;
        AVFormatContext* raw = avformat_alloc_context();
        if (!raw) return runtime_error(name_ + ": out of memory");
        raw->interrupt_callback = {&Deadline::check, &deadline_};
        AVDictionary* options = nullptr;
        const std::string scheme = lower(std::string_view(url).substr(0, url.find(':')));
        if (scheme == "rtsp" || scheme == "rtsps") {
            av_dict_set(&options, "rtsp_transport",
                        settings_.transport == config::NetworkTransport::udp ? "udp" : "tcp", 0);
            // Socket I/O timeout in µs, beside our deadline for the calls that do not poll it.
            av_dict_set_int(&options, "timeout",
                            static_cast<std::int64_t>(settings_.read_timeout_s * 1e6), 0);
            // UDP reordering: wait at most 100 ms for a late packet.
            av_dict_set_int(&options, "max_delay", 100000, 0);
        } else {
            av_dict_set_int(&options, "rw_timeout",
                            static_cast<std::int64_t>(settings_.read_timeout_s * 1e6), 0);
            av_dict_set(&options, "reconnect", "0", 0);
        }
        if (!file_) {
            // Low latency: no buffering beyond what the demuxer needs to find
            // the stream's parameters. (A file keeps what that reads: its
            // first frames.)
            av_dict_set(&options, "fflags", "nobuffer", 0);
            av_dict_set_int(&options, "probesize", 256 * 1024, 0);
            av_dict_set_int(&options, "analyzeduration", 1000000, 0);
        }
        deadline_.in(settings_.open_timeout_s);
        int rc = avformat_open_input(&raw, url.c_str(), nullptr, &options);
        std::unique_ptr<AVDictionary, DictFreer> left(options);
        if (rc < 0) return open_error("cannot open", rc);
        format_.reset(raw);
        rc = avformat_find_stream_info(format_.get(), nullptr);
        if (rc < 0) return open_error("cannot read the stream's parameters", rc);
        const AVCodec* codec = nullptr;
        video_ = av_find_best_stream(format_.get(), AVMEDIA_TYPE_VIDEO, -1, -1, &codec, 0);
        if (video_ < 0) {
            return input_error(
                name_ + ": no video stream" +
                (video_ == AVERROR_DECODER_NOT_FOUND ? " that FFmpeg can decode" : ""));
        }
        codec_ = codec;
        for (unsigned i = 0; i < format_->nb_streams; ++i) {
            if (static_cast<int>(i) != video_) format_->streams[i]->discard = AVDISCARD_ALL;
        }
        return {};
    }

    Error open_error(const char* what, int code) const {
        if (deadline_.expired) {
            return input_error(name_ + ": no answer within " +
                               seconds_text(settings_.open_timeout_s) +
                               " s (/input/network/open_timeout_s)");
        }
        if (is_auth_error(code)) {
            return usage_error(name_ + ": " + what + ": access refused (" + ffmpeg_error(code) +
                               "): check the user and password (/input/network/password_file)");
        }
        return input_error(name_ + ": " + what + ": " + ffmpeg_error(code));
    }

    static AVPixelFormat pick_hw_format(AVCodecContext* ctx, const AVPixelFormat* offered) {
        const auto* self = static_cast<const Stream*>(ctx->opaque);
        for (const AVPixelFormat* f = offered; *f != AV_PIX_FMT_NONE; ++f) {
            if (*f == self->hw_format_) return *f;
        }
        // The hardware cannot take this stream: the first software format.
        for (const AVPixelFormat* f = offered; *f != AV_PIX_FMT_NONE; ++f) {
            if (!(av_pix_fmt_desc_get(*f)->flags & AV_PIX_FMT_FLAG_HWACCEL)) return *f;
        }
        return AV_PIX_FMT_NONE;
    }

    // A hardware device for the decoder as settings.hwaccel asks, when one opens.
    void try_hardware(AVCodecContext* ctx) {
        if (settings_.hwaccel == "none") return;
        const AVHWDeviceType wanted =
            settings_.hwaccel == "auto" ? AV_HWDEVICE_TYPE_NONE
                                        : av_hwdevice_find_type_by_name(settings_.hwaccel.c_str());
        if (settings_.hwaccel != "auto" && wanted == AV_HWDEVICE_TYPE_NONE) {
            spdlog::warn("{}: FFmpeg knows no hardware device \"{}\"; decoding in software", name_,
                         settings_.hwaccel);
            return;
        }
        for (int i = 0;; ++i) {
            const AVCodecHWConfig* config = avcodec_get_hw_config(codec_, i);
            if (!config) break;
            if (!(config->methods & AV_CODEC_HW_CONFIG_METHOD_HW_DEVICE_CTX)) continue;
            if (wanted != AV_HWDEVICE_TYPE_NONE && config->device_type != wanted) continue;
            AVBufferRef* device = nullptr;
            if (av_hwdevice_ctx_create(&device, config->device_type, nullptr, nullptr, 0) < 0) {
                continue;
            }
            hw_device_.reset(device);
            hw_format_ = config->pix_fmt;
            ctx->hw_device_ctx = av_buffer_ref(device);
            ctx->opaque = this;
            ctx->get_format = &Stream::pick_hw_format;
            hardware_ = av_hwdevice_get_type_name(config->device_type);
            return;
        }
        if (settings_.hwaccel != "auto") {
            spdlog::warn("{}: no {} device opens for {}; decoding in software", name_,
                         settings_.hwaccel, codec_->name);
        }
    }

    Status open_decoder() {
        decoder_.reset(avcodec_alloc_context3(codec_));
        if (!decoder_) return runtime_error(name_ + ": out of memory");
        AVCodecContext* ctx = decoder_.get();
        if (int rc = avcodec_parameters_to_context(ctx, video()->codecpar); rc < 0) {
            return input_error(name_ + ": decoder parameters: " + ffmpeg_error(rc));
        }
        ctx->pkt_timebase = video()->time_base;
        // Slices, not frames, in parallel: frame threads hold frames back.
        ctx->flags |= AV_CODEC_FLAG_LOW_DELAY;
        ctx->thread_type = FF_THREAD_SLICE;
        ctx->thread_count = 0;
        try_hardware(ctx);
        if (int rc = avcodec_open2(ctx, codec_, nullptr); rc < 0) {
            return input_error(name_ + ": cannot open the " + codec_->name +
                               " decoder: " + ffmpeg_error(rc));
        }
        if (ctx->width <= 0 || ctx->height <= 0) {
            return input_error(name_ + ": the stream does not say its frame size");
        }
        width_ = ctx->width;
        height_ = ctx->height;
        return {};
    }

    Result<cv::Mat> convert() {
        AVFrame* src = frame_.get();
        if (hw_device_ && src->format == hw_format_) {
            av_frame_unref(sw_frame_.get());
            if (int rc = av_hwframe_transfer_data(sw_frame_.get(), src, 0); rc < 0) {
                return input_error(name_ + ": copy from " + hardware_ + ": " + ffmpeg_error(rc));
            }
            src = sw_frame_.get();
        }
        if (src->width != width_ || src->height != height_) {
            return input_error(name_ + ": the frame size changed from " + std::to_string(width_) +
                               "x" + std::to_string(height_) + " to " + std::to_string(src->width) +
                               "x" + std::to_string(src->height));
        }
        sws_.reset(sws_getCachedContext(sws_.release(), src->width, src->height,
                                        static_cast<AVPixelFormat>(src->format), width_, height_,
                                        AV_PIX_FMT_BGR24, SWS_BILINEAR, nullptr, nullptr, nullptr));
        if (!sws_) {
            return input_error(name_ + ": cannot convert from " +
                               av_get_pix_fmt_name(static_cast<AVPixelFormat>(src->format)));
        }
        cv::Mat bgr(height_, width_, CV_8UC3);
        std::uint8_t* planes[1] = {bgr.data};
        const int strides[1] = {static_cast<int>(bgr.step)};
        sws_scale(sws_.get(), src->data, src->linesize, 0, src->height, planes, strides);
        if (hw_device_) av_frame_unref(sw_frame_.get());
        return bgr;
    }

    // The camera's clock where the stream carries it (RTSP: from its sender
    // reports, "pts 0 was captured at start_time_realtime"); none before the
    // first report, or when that clock is far from ours.
    std::optional<double> camera_time(std::int64_t pts) {
        if (format_->start_time_realtime == AV_NOPTS_VALUE || pts == AV_NOPTS_VALUE) {
            return std::nullopt;
        }
        const double camera = static_cast<double>(format_->start_time_realtime) / 1e6 +
                              static_cast<double>(pts) * av_q2d(video()->time_base);
        const double offset = camera - arrival_unix_s_;
        if (std::abs(offset) > kMaxClockSkewS) {
            if (!warned_clock_) {
                spdlog::warn("{}: the camera's clock is {:.0f} s off; using arrival times", name_,
                             offset);
                warned_clock_ = true;
            }
            return std::nullopt;
        }
        if (!told_clock_) {
            spdlog::debug("{}: capture times from the camera's clock ({:+.1f} ms from arrival)",
                          name_, 1e3 * offset);
            told_clock_ = true;
        }
        return camera;
    }

    std::string name_;
    config::NetworkSettings settings_;
    Deadline deadline_;
    FormatPtr format_;
    CodecPtr decoder_;
    const AVCodec* codec_ = nullptr;
    int video_ = -1;
    int width_ = 0;
    int height_ = 0;
    BufferPtr hw_device_;
    AVPixelFormat hw_format_ = AV_PIX_FMT_NONE;
    std::string hardware_;
    PacketPtr packet_;
    AvFramePtr frame_;
    AvFramePtr sw_frame_;
    SwsPtr sws_;
    double arrival_unix_s_ = 0.0;
    PacketSink sink_;
    std::shared_ptr<const AVCodecParameters> parameters_;
    bool file_ = false;     // a file, not a stream: it ends
    bool flushed_ = false;  // its end reached, the decoder drained
    bool warned_clock_ = false;
    bool told_clock_ = false;
};

}  // namespace vvr::pipeline::detail
