#pragma once

// V4L2 capture through the kernel interface (linux/videodev2.h): raw open,
// ioctl, mmap and poll, no libv4l2, so that a fake device interposed on
// those calls (tests/v4l2fake) exercises exactly this code. A device is
// opened non-blocking, checked for video capture with streaming I/O,
// configured with what the driver actually sets (size, pixel format,
// bytesperline, frame interval), and streams through mmap buffers.
//
// Thread-compatible: one thread uses a V4l2Device.

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "vvr/config/result.hpp"
#include "vvr/config/settings.hpp"
#include "vvr/pipeline/source/source.hpp"

namespace vvr::pipeline {

// "YUYV" → V4L2_PIX_FMT_YUYV and back.
std::uint32_t fourcc_of(std::string_view name);
std::string fourcc_name(std::uint32_t fourcc);

// The pixel formats we convert from, in our order of preference when the
// user names none: MJPEG (least bandwidth), YUYV, NV12, GREY.
const std::vector<std::uint32_t>& supported_fourccs();

struct V4l2FrameSize {
    int width = 0;
    int height = 0;
    std::vector<double> fps;  // the discrete frame rates, or a stepwise range's ends
};

struct V4l2FormatInfo {
    std::uint32_t fourcc = 0;
    std::string description;
    std::vector<V4l2FrameSize> sizes;  // discrete sizes, or a stepwise range's ends
};

struct V4l2DeviceInfo {
    std::string path;
    std::string card;
    std::string driver;
    std::string bus;
    std::vector<V4l2FormatInfo> formats;
};

// What to ask the driver for; it may set something else, which is then used.
struct V4l2Request {
    int width = 640;
    int height = 480;
    double fps = 30.0;
    std::vector<std::uint32_t> fourccs;  // in order of preference; empty: supported_fourccs()
    int buffers = 4;
};

// What the driver set.
struct CaptureFormat {
    std::uint32_t fourcc = 0;
    int width = 0;
    int height = 0;
    int bytes_per_line = 0;
    std::size_t image_bytes = 0;
    double fps = 0.0;  // 0 when the driver does not say
};

// A filled buffer, valid until it is given back with requeue().
struct V4l2Buffer {
    int index = 0;
    const std::uint8_t* data = nullptr;
    std::size_t bytes = 0;
    double timestamp_s = 0.0;  // the driver's timestamp
    std::uint32_t sequence = 0;
    bool error = false;  // the driver flagged the buffer (V4L2_BUF_FLAG_ERROR)
};

class V4l2Device {
  public:
    // Opens the device non-blocking and checks that it captures video with
    // streaming I/O. Errors name the device: no such device, permission
    // denied, not a capture device.
    static Result<V4l2Device> open(const std::string& path);

    V4l2Device(V4l2Device&& other) noexcept;
    V4l2Device& operator=(V4l2Device&& other) noexcept;
    V4l2Device(const V4l2Device&) = delete;
    V4l2Device& operator=(const V4l2Device&) = delete;
    ~V4l2Device();  // stops streaming, unmaps and closes

    const std::string& path() const { return path_; }

    // Formats, frame sizes and frame rates (VIDIOC_ENUM_FMT, _FRAMESIZES,
    // _FRAMEINTERVALS).
    Result<V4l2DeviceInfo> describe() const;

    // Negotiates format and rate (S_FMT then G_FMT, S_PARM): the first of the
    // request's formats the device lists; the result is what the driver set.
    Result<CaptureFormat> configure(const V4l2Request& request);

    // REQBUFS with mmap buffers, queues them all, STREAMON.
    Status start(int buffers);
    // Waits up to `timeout` for a filled buffer; std::nullopt when none came.
    Result<std::optional<V4l2Buffer>> dequeue(std::chrono::milliseconds timeout);
    Status requeue(const V4l2Buffer& buffer);
    void stop();  // STREAMOFF and unmap; configure() and start() may follow

    const CaptureFormat& format() const { return format_; }

  private:
    V4l2Device(int fd, std::string path);
    Status ioctl_or_error(unsigned long request, void* arg, const char* what) const;
    Status queue(std::uint32_t index);  // VIDIOC_QBUF
    void close_all();

    struct Mapping {
        void* data = nullptr;
        std::size_t length = 0;
    };

    int fd_ = -1;
    std::string path_;
    CaptureFormat format_;
    std::vector<Mapping> buffers_;
    bool streaming_ = false;
};

// One captured image to BGR (and grey, for the pipeline), honouring the
// format's bytes per line. A corrupt MJPEG image is an input error.
Status convert_capture(const CaptureFormat& format, const std::uint8_t* data, std::size_t bytes,
                       cv::Mat& bgr);

// Where capture devices are looked for (v4l2:auto, vvr devices): /dev/video0..63.
std::vector<std::string> capture_device_candidates();

// A camera as a Source (live): opened, configured as `settings` ask (what
// the driver sets is used) and streaming. next() waits for the next frame;
// a corrupt MJPEG frame is skipped and counted; a device that is lost, or
// that delivers nothing for settings.no_signal_s, is an input error naming
// the device, so that the caller reopens it (the daemon retries with backoff).
// `device` is a path, or "auto": the first capture device among /dev/video0..63.
Result<std::unique_ptr<Source>> open_v4l2_source(std::string_view device,
                                                 const config::CaptureSettings& settings);

}  // namespace vvr::pipeline
