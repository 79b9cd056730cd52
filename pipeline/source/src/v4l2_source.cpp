// A V4L2 camera as a pipeline Source (v4l2.hpp).

#include <atomic>
#include <chrono>
#include <cmath>

#include <spdlog/spdlog.h>
#include <opencv2/imgproc.hpp>

#include "vvr/pipeline/source/v4l2.hpp"

namespace vvr::pipeline {
namespace {

constexpr std::chrono::milliseconds kWaitSlice{100};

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
            cv::cvtColor(frame.colour, frame.grey, cv::COLOR_BGR2GRAY);
            frame.seq = seq_++;
            frame.timestamp_s = b.timestamp_s;
            frame.ingest = Clock::now();
            return std::optional<Frame>(std::move(frame));
        }
    }

    std::uint64_t corrupt_frames() const override { return corrupt_.load(); }

  private:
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
