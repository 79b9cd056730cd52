// Network cameras through libavformat and libavcodec (network.hpp).

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <mutex>

extern "C" {
#include <libavcodec/avcodec.h>
#include <libavformat/avformat.h>
#include <libavutil/hwcontext.h>
#include <libavutil/pixdesc.h>
#include <libswscale/swscale.h>
}

#include <spdlog/spdlog.h>
#include <opencv2/imgproc.hpp>

#include "vvr/config/config.hpp"
#include "vvr/pipeline/source/network.hpp"

namespace vvr::pipeline {
namespace {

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

std::string av_error(int code) {
    char text[AV_ERROR_MAX_STRING_SIZE] = {};
    av_strerror(code, text, sizeof text);
    return text;
}

std::string lower(std::string_view s) {
    std::string out(s);
    std::transform(out.begin(), out.end(), out.begin(),
                   [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    return out;
}

// The parts of scheme://[user[:password]@]host[:port][/path...].
struct UrlParts {
    std::string scheme;  // lower case
    std::string user;
    std::optional<std::string> password;
    std::string rest;  // host, port, path and query
};

std::optional<UrlParts> split_url(std::string_view url) {
    const std::size_t colon = url.find("://");
    if (colon == std::string_view::npos || colon == 0) return std::nullopt;
    UrlParts p;
    p.scheme = lower(url.substr(0, colon));
    std::string_view after = url.substr(colon + 3);
    // The user part ends at the last '@' before the path: a password may hold '@'.
    const std::size_t path = after.find_first_of("/?#");
    const std::string_view authority = after.substr(0, path);
    const std::size_t at = authority.rfind('@');
    if (at != std::string_view::npos) {
        const std::string_view userinfo = authority.substr(0, at);
        const std::size_t sep = userinfo.find(':');
        p.user = std::string(userinfo.substr(0, sep));
        if (sep != std::string_view::npos) p.password = std::string(userinfo.substr(sep + 1));
        after.remove_prefix(at + 1);
    }
    p.rest = std::string(after);
    return p;
}

// RFC 3986 percent-encoding of everything but the unreserved characters.
std::string percent_encode(std::string_view s) {
    static constexpr char kHex[] = "0123456789ABCDEF";
    std::string out;
    for (const unsigned char c : s) {
        if (std::isalnum(c) || c == '-' || c == '.' || c == '_' || c == '~') {
            out += static_cast<char>(c);
        } else {
            out += '%';
            out += kHex[c >> 4];
            out += kHex[c & 15];
        }
    }
    return out;
}

// Each URL in free text (a token with "://") masked.
std::string mask_urls_in(std::string text) {
    static constexpr const char* kSeparators = " \t\"'<>";
    for (std::size_t s = text.find("://"); s != std::string::npos;) {
        const std::size_t before = text.find_last_of(kSeparators, s);
        const std::size_t begin = before == std::string::npos ? 0 : before + 1;
        const std::size_t end = std::min(text.find_first_of(kSeparators, s), text.size());
        const std::string masked = mask_url(std::string_view(text).substr(begin, end - begin));
        text.replace(begin, end - begin, masked);
        s = text.find("://", begin + masked.size());
    }
    return text;
}

// FFmpeg's messages go to our logger, at debug level (what matters reaches
// the user as our own errors), with any password in a URL masked.
void log_from_ffmpeg(void* avcl, int level, const char* format, va_list args) {
    if (level > av_log_get_level()) return;
    char line[1024];
    int print_prefix = 1;
    av_log_format_line2(avcl, level, format, args, line, sizeof line, &print_prefix);
    std::string text = line;
    while (!text.empty() && (text.back() == '\n' || text.back() == '\r')) text.pop_back();
    text = mask_urls_in(text);
    if (!text.empty()) spdlog::debug("ffmpeg: {}", text);
}

void init_ffmpeg() {
    static std::once_flag once;
    std::call_once(once, [] {
        avformat_network_init();
        av_log_set_level(AV_LOG_WARNING);
        av_log_set_callback(log_from_ffmpeg);
    });
}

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

std::string seconds_text(double s) {
    char text[32];
    std::snprintf(text, sizeof text, "%g", s);
    return text;
}

bool is_auth_error(int code) {
    return code == AVERROR_HTTP_UNAUTHORIZED || code == AVERROR_HTTP_FORBIDDEN ||
           code == AVERROR(EACCES) || code == AVERROR(EPERM);
}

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
    };
    Result<std::optional<Decoded>> next(std::atomic<std::uint64_t>& corrupt) {
        const auto no_frame_since = Clock::now();
        for (;;) {
            const int got = avcodec_receive_frame(decoder_.get(), frame_.get());
            if (got == 0) {
                auto bgr = convert();
                av_frame_unref(frame_.get());
                if (!bgr) return bgr.error();
                Decoded d{std::move(*bgr), arrival_unix_s_, false};
                if (const auto camera = camera_time()) {
                    d.capture_unix_s = *camera;
                    d.camera_clock = true;
                }
                return std::optional<Decoded>(std::move(d));
            }
            if (got != AVERROR(EAGAIN)) {
                return input_error(name_ + ": decoder: " + av_error(got));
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
                if (read == AVERROR_EOF) return input_error(name_ + ": the stream ended");
                return input_error(name_ + ": " + av_error(read));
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
                spdlog::warn("{}: packet skipped: {} ({} so far)", name_, av_error(sent), n);
            }
        }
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

    Status connect(const std::string& url) {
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
        // Low latency: no buffering beyond what the demuxer needs to find the
        // stream's parameters.
        av_dict_set(&options, "fflags", "nobuffer", 0);
        av_dict_set_int(&options, "probesize", 256 * 1024, 0);
        av_dict_set_int(&options, "analyzeduration", 1000000, 0);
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
            return usage_error(name_ + ": " + what + ": access refused (" + av_error(code) +
                               "): check the user and password (/input/network/password_file)");
        }
        return input_error(name_ + ": " + what + ": " + av_error(code));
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
            return input_error(name_ + ": decoder parameters: " + av_error(rc));
        }
        ctx->pkt_timebase = video()->time_base;
        // Slices, not frames, in parallel: frame threads hold frames back.
        ctx->flags |= AV_CODEC_FLAG_LOW_DELAY;
        ctx->thread_type = FF_THREAD_SLICE;
        ctx->thread_count = 0;
        try_hardware(ctx);
        if (int rc = avcodec_open2(ctx, codec_, nullptr); rc < 0) {
            return input_error(name_ + ": cannot open the " + codec_->name +
                               " decoder: " + av_error(rc));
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
                return input_error(name_ + ": copy from " + hardware_ + ": " + av_error(rc));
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
    std::optional<double> camera_time() {
        const std::int64_t pts = frame_->best_effort_timestamp;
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
    bool warned_clock_ = false;
    bool told_clock_ = false;
};

// The URL to open (password from the file when one is set) and its masked name.
Result<std::pair<std::string, std::string>> resolve(std::string_view url,
                                                    const config::NetworkSettings& settings) {
    if (Status s = check_network_input(url, settings); !s) return s.error();
    std::string open(url);
    if (!settings.password_file.empty()) {
        auto password =
            config::read_password_file(settings.password_file, "/input/network/password_file");
        if (!password) return password.error();
        const auto parts = split_url(url);
        open = parts->scheme + "://" + parts->user + ":" + percent_encode(*password) + "@" +
               parts->rest;
    }
    return std::pair{std::move(open), mask_url(url)};
}

class NetworkSource final : public Source {
  public:
    NetworkSource(std::unique_ptr<Stream> stream, double fallback_fps)
        : stream_(std::move(stream)) {
        info_.name = stream_->name();
        info_.width = stream_->decoder()->width;
        info_.height = stream_->decoder()->height;
        info_.fps = stream_->fps() > 0.0 ? stream_->fps() : fallback_fps;
        info_.live = true;
    }

    const SourceInfo& info() const override { return info_; }

    Result<std::optional<Frame>> next() override {
        auto decoded = stream_->next(corrupt_);
        if (!decoded) return decoded.error();
        if (!*decoded) return std::optional<Frame>{};
        Frame frame;
        frame.colour = std::move((*decoded)->bgr);
        cv::cvtColor(frame.colour, frame.grey, cv::COLOR_BGR2GRAY);
        frame.seq = seq_++;
        frame.timestamp_s = (*decoded)->capture_unix_s;
        frame.camera_clock = (*decoded)->camera_clock;
        frame.ingest = Clock::now();
        return std::optional<Frame>(std::move(frame));
    }

    std::uint64_t corrupt_frames() const override { return corrupt_.load(); }

    bool set_packet_sink(PacketSink sink) override {
        stream_->set_packet_sink(std::move(sink));
        return true;
    }

  private:
    std::unique_ptr<Stream> stream_;
    SourceInfo info_;
    std::int64_t seq_ = 0;
    std::atomic<std::uint64_t> corrupt_{0};
};

}  // namespace

bool is_network_input(std::string_view input) {
    const std::size_t colon = input.find("://");
    if (colon == std::string_view::npos) return false;
    const std::string scheme = lower(input.substr(0, colon));
    return scheme == "rtsp" || scheme == "rtsps" || scheme == "http" || scheme == "https";
}

std::string mask_url(std::string_view url) {
    const auto parts = split_url(url);
    if (!parts || !parts->password) return std::string(url);
    const std::size_t colon = url.find("://");
    return std::string(url.substr(0, colon)) + "://" + parts->user + ":***@" + parts->rest;
}

Status check_network_input(std::string_view url, const config::NetworkSettings& settings) {
    const auto parts = split_url(url);
    const std::string name = mask_url(url);
    if (!parts || !is_network_input(url)) {
        return usage_error(name + ": expected rtsp://, rtsps://, http:// or https://HOST/...");
    }
    for (const unsigned char c : url) {
        if (c <= ' ' || c == 0x7f) {
            return usage_error(name +
                               ": a space or control character in the URL (percent-encode it)");
        }
    }
    const std::string host = parts->rest.substr(0, parts->rest.find_first_of(":/?#"));
    if (host.empty() && !parts->rest.starts_with('[')) {
        return usage_error(name + ": no host after " + parts->scheme + "://");
    }
    if (!settings.password_file.empty()) {
        if (parts->user.empty()) {
            return usage_error(name + ": /input/network/password_file needs a user in the URL (" +
                               parts->scheme + "://USER@" + parts->rest + ")");
        }
        if (parts->password) {
            return usage_error(name +
                               ": a password in the URL and in /input/network/password_file; "
                               "keep one");
        }
    }
    return {};
}

Result<StreamProbe> probe_stream(std::string_view url, const config::NetworkSettings& settings) {
    auto target = resolve(url, settings);
    if (!target) return target.error();
    auto stream = Stream::open(target->first, target->second, settings);
    if (!stream) return stream.error();
    const Stream& s = **stream;
    StreamProbe p;
    p.url = target->second;
    p.format = s.format()->iformat->name;
    p.codec = avcodec_get_name(s.video()->codecpar->codec_id);
    if (const char* profile =
            avcodec_profile_name(s.video()->codecpar->codec_id, s.video()->codecpar->profile)) {
        p.profile = profile;
    }
    p.width = s.decoder()->width;
    p.height = s.decoder()->height;
    p.fps = s.fps();
    p.decoder = std::string(s.decoder()->codec->name) +
                (s.hardware().empty() ? " (software)" : " (" + s.hardware() + ")");
    p.wall_clock = s.format()->start_time_realtime != AV_NOPTS_VALUE;
    return p;
}

Result<std::unique_ptr<Source>> open_network_source(std::string_view url,
                                                    const config::InputSettings& settings) {
    auto target = resolve(url, settings.network);
    if (!target) return target.error();
    auto stream = Stream::open(target->first, target->second, settings.network);
    if (!stream) return stream.error();
    const Stream& s = **stream;
    spdlog::info("{}: {} {}x{} at {:.1f} fps, {} decoder{}", s.name(),
                 avcodec_get_name(s.video()->codecpar->codec_id), s.decoder()->width,
                 s.decoder()->height, s.fps(), s.decoder()->codec->name,
                 s.hardware().empty() ? " (software)" : " on " + s.hardware());
    std::unique_ptr<Source> source =
        std::make_unique<NetworkSource>(std::move(stream).value(), settings.fallback_fps);
    return source;
}

}  // namespace vvr::pipeline
