// A V4L2 camera as a pipeline Source (v4l2.hpp).

#include <linux/videodev2.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstring>
#include <memory>

extern "C" {
#include <libavcodec/avcodec.h>
}

#include <spdlog/spdlog.h>
#include <turbojpeg.h>
#include <opencv2/imgproc.hpp>

#include "vvr/pipeline/source/v4l2.hpp"

namespace vvr::pipeline {
namespace {

constexpr std::chrono::milliseconds kWaitSlice{100};
// Raw frames are recorded as JPEG images of this quality.
constexpr int kRecordQuality = 85;

struct TjFree {
    void operator()(void* h) const { tjDestroy(h); }
};

double unix_now() {
    return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch())
        .count();
}

class V4l2Source final : public Source {
  public:
    V4l2Source(V4l2Device device, const CaptureFormat& format, std::string name,
               double fallback_fps, double no_signal_s)
        : device_(std::move(device)), format_(format), no_signal_s_(no_signal_s) {
        info_.name = std::move(name);
        info_.width = format.width;
        info_.height = format.height;
        info_.fps = format.fps > 0.0 ? format.fps : fallback_fps;
        info_.live = true;
    }

    const SourceInfo& info() const override { return info_; }

    Result<std::optional<Frame>> next() override {
        using Clock = std::chrono::steady_clock;
        const auto deadline = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                                 std::chrono::duration<double>(no_signal_s_));
        for (;;) {
            // Waits in short slices: a pipeline that stops ends the wait
            // within one, however long no_signal_s is.
            if (source_stop_requested()) return std::optional<Frame>{};
            const auto left =
                std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now());
            if (left.count() <= 0) {
                return Error{ErrorKind::no_signal, info_.name + ": no frame for " +
                                                       seconds(no_signal_s_) + " s (no signal)"};
            }
            auto buffer = device_.dequeue(std::min(left, kWaitSlice));
            if (!buffer) return Error{buffer.error().kind, "v4l2:" + buffer.error().message};
            if (!*buffer) continue;
            const V4l2Buffer b = **buffer;
            Frame frame;
            Status converted = b.error ? input_error("the driver flagged the buffer")
                                       : convert_capture(format_, b.data, b.bytes, frame.colour);
            // An MJPEG camera's image goes to the recording as it came, before
            // its buffer goes back to the driver.
            if (sink_ && converted && format_.fourcc == V4L2_PIX_FMT_MJPEG)
                hand_on(b.data, b.bytes, b.timestamp_s);
            if (Status s = device_.requeue(b); !s) {
                return Error{s.error().kind, "v4l2:" + s.error().message};
            }
            if (!converted) {
                // A bad frame (a corrupt MJPEG image, a short buffer) is skipped and counted.
                const std::uint64_t corrupt = ++corrupt_;
                spdlog::warn("{}: frame {} skipped: {} ({} so far)", info_.name, b.sequence,
                             converted.error().message, corrupt);
                continue;
            }
            if (sink_ && format_.fourcc != V4L2_PIX_FMT_MJPEG)
                record_raw(frame.colour, b.timestamp_s);
            cv::cvtColor(frame.colour, frame.grey, cv::COLOR_BGR2GRAY);
            frame.seq = seq_++;
            frame.timestamp_s = b.timestamp_s;
            frame.ingest = Clock::now();
            return std::optional<Frame>(std::move(frame));
        }
    }

    std::uint64_t corrupt_frames() const override { return corrupt_.load(); }

    // Recording (README "Recordings"): MJPEG images as the camera sent them,
    // raw frames encoded to JPEG here; each a keyframe, stamped with the
    // driver's timestamp in microseconds.
    bool set_packet_sink(PacketSink sink) override {
        AVCodecParameters* p = avcodec_parameters_alloc();
        if (!p) return false;
        p->codec_type = AVMEDIA_TYPE_VIDEO;
        p->codec_id = AV_CODEC_ID_MJPEG;
        p->width = info_.width;
        p->height = info_.height;
        p->format = AV_PIX_FMT_YUVJ420P;
        parameters_.reset(p, [](AVCodecParameters* q) { avcodec_parameters_free(&q); });
        sink_ = std::move(sink);
        return true;
    }

  private:
    void hand_on(const std::uint8_t* data, std::size_t bytes, double timestamp_s) {
        AVPacket* pkt = av_packet_alloc();
        if (!pkt || av_new_packet(pkt, static_cast<int>(bytes)) < 0) {
            av_packet_free(&pkt);
            return;
        }
        std::memcpy(pkt->data, data, bytes);
        pkt->pts = pkt->dts = std::llround(timestamp_s * 1e6);
        pkt->flags |= AV_PKT_FLAG_KEY;
        EncodedPacket p;
        p.packet.reset(pkt, [](AVPacket* q) { av_packet_free(&q); });
        p.parameters = parameters_;
        p.time_base_num = 1;
        p.time_base_den = 1000000;
        p.arrival_unix_s = unix_now();
        p.keyframe = true;
        sink_(p);
    }

    void record_raw(const cv::Mat& bgr, double timestamp_s) {
        if (!encoder_) encoder_.reset(tjInitCompress());
        if (!encoder_) return;
        unsigned char* jpeg = nullptr;
        unsigned long size = 0;
        if (tjCompress2(encoder_.get(), bgr.data, bgr.cols, static_cast<int>(bgr.step), bgr.rows,
                        TJPF_BGR, &jpeg, &size, TJSAMP_420, kRecordQuality, TJFLAG_FASTDCT) == 0) {
            hand_on(jpeg, size, timestamp_s);
        }
        tjFree(jpeg);
    }

    static std::string seconds(double s) {
        char text[32];
        std::snprintf(text, sizeof text, "%.1f", s);
        return text;
    }

    V4l2Device device_;
    CaptureFormat format_;
    double no_signal_s_;
    SourceInfo info_;
    std::int64_t seq_ = 0;
    std::atomic<std::uint64_t> corrupt_{0};
    PacketSink sink_;
    std::shared_ptr<const AVCodecParameters> parameters_;
    std::unique_ptr<void, TjFree> encoder_;
};

Result<V4l2Device> open_auto() {
    std::string tried;
    for (const std::string& path : capture_device_candidates()) {
        auto d = V4l2Device::open(path);
        if (d) return d;
        if (d.error().message.find("no such device") == std::string::npos) {
            tried += (tried.empty() ? "" : "; ") + d.error().message;
        }
    }
    return input_error("v4l2:auto: no capture device among /dev/video0..63" +
                       (tried.empty() ? std::string() : " (" + tried + ")"));
}

}  // namespace

Result<std::unique_ptr<Source>> open_v4l2_source(std::string_view device,
                                                 const config::CaptureSettings& settings) {
    // Errors name the input as the user wrote it: v4l2:/dev/videoN.
    const auto named = [&](const Error& e) {
        return device == "auto" ? e : Error{e.kind, "v4l2:" + e.message};
    };
    auto opened = device == "auto" ? open_auto() : V4l2Device::open(std::string(device));
    if (!opened) return named(opened.error());
    V4l2Device d = std::move(opened).value();
    V4l2Request request;
    request.width = settings.width;
    request.height = settings.height;
    request.fps = settings.fps;
    request.buffers = settings.buffers;
    for (const std::string& f : settings.formats) request.fourccs.push_back(fourcc_of(f));
    auto format = d.configure(request);
    if (!format) return named(format.error());
    if (Status s = d.start(settings.buffers); !s) return named(s.error());
    spdlog::info("{}: {} {}x{} at {:.1f} fps", d.path(), fourcc_name(format->fourcc), format->width,
                 format->height, format->fps);
    const std::string name = "v4l2:" + d.path();
    std::unique_ptr<Source> source = std::make_unique<V4l2Source>(
        std::move(d), *format, name, settings.fps, settings.no_signal_s);
    return source;
}

}  // namespace vvr::pipeline
