#include "vvr/pipeline/source/v4l2.hpp"

#include <fcntl.h>
#include <linux/videodev2.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <sys/mman.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <memory>
#include <utility>

#include <turbojpeg.h>
#include <opencv2/imgproc.hpp>

namespace vvr::pipeline {
namespace {

int xioctl(int fd, unsigned long request, void* arg) {
    int r = 0;
    do {
        r = ::ioctl(fd, request, arg);
    } while (r == -1 && errno == EINTR);
    return r;
}

std::string errno_text(int e) { return std::strerror(e); }

// The driver's fixed-size strings, up to their NUL.
template <std::size_t N>
std::string text_of(const std::uint8_t (&s)[N]) {
    const auto* end = std::find(s, s + N, 0);
    return std::string(reinterpret_cast<const char*>(s), reinterpret_cast<const char*>(end));
}

// Lost devices: a camera unplugged (ENODEV) or failing (EIO).
bool device_lost(int e) { return e == ENODEV || e == EIO || e == ENXIO; }

// A capture buffer of ours (memory-mapped) for QUERYBUF, QBUF and DQBUF.
v4l2_buffer mmap_buffer(std::uint32_t index = 0) {
    v4l2_buffer buf{};
    buf.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    buf.memory = V4L2_MEMORY_MMAP;
    buf.index = index;
    return buf;
}

struct TjDeleter {
    void operator()(void* h) const { tjDestroy(h); }
};

}  // namespace

std::uint32_t fourcc_of(std::string_view name) {
    if (name.size() != 4) return 0;
    return v4l2_fourcc(name[0], name[1], name[2], name[3]);
}

std::string fourcc_name(std::uint32_t f) {
    std::string s;
    for (int i = 0; i < 4; ++i) {
        const char c = static_cast<char>((f >> (8 * i)) & 0xff);
        s += (c >= 32 && c < 127) ? c : '?';
    }
    return s;
}

const std::vector<std::uint32_t>& supported_fourccs() {
    static const std::vector<std::uint32_t> formats = {V4L2_PIX_FMT_MJPEG, V4L2_PIX_FMT_YUYV,
                                                       V4L2_PIX_FMT_NV12, V4L2_PIX_FMT_GREY};
    return formats;
}

V4l2Device::V4l2Device(int fd, std::string path) : fd_(fd), path_(std::move(path)) {}

V4l2Device::V4l2Device(V4l2Device&& o) noexcept
    : fd_(std::exchange(o.fd_, -1)),
      path_(std::move(o.path_)),
      format_(o.format_),
      buffers_(std::move(o.buffers_)),
      streaming_(std::exchange(o.streaming_, false)) {}

V4l2Device& V4l2Device::operator=(V4l2Device&& o) noexcept {
    if (this != &o) {
        close_all();
        fd_ = std::exchange(o.fd_, -1);
        path_ = std::move(o.path_);
        format_ = o.format_;
        buffers_ = std::move(o.buffers_);
        streaming_ = std::exchange(o.streaming_, false);
    }
    return *this;
}

V4l2Device::~V4l2Device() { close_all(); }

void V4l2Device::close_all() {
    stop();
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
}

Status V4l2Device::ioctl_or_error(unsigned long request, void* arg, const char* what) const {
    if (xioctl(fd_, request, arg) == 0) return {};
    const int e = errno;
    if (device_lost(e)) return input_error(path_ + ": device lost (" + errno_text(e) + ")");
    return input_error(path_ + ": " + what + ": " + errno_text(e));
}

Result<V4l2Device> V4l2Device::open(const std::string& path) {
    const int fd = ::open(path.c_str(), O_RDWR | O_NONBLOCK | O_CLOEXEC);
    if (fd < 0) {
        const int e = errno;
        if (e == ENOENT || e == ENODEV || e == ENXIO) return input_error(path + ": no such device");
        if (e == EACCES || e == EPERM) {
            return input_error(path +
                               ": permission denied (is the user in the device's group, "
                               "usually video?)");
        }
        return input_error(path + ": cannot open: " + errno_text(e));
    }
    V4l2Device device(fd, path);
    v4l2_capability cap{};
    if (xioctl(fd, VIDIOC_QUERYCAP, &cap) != 0) {
        const int e = errno;
        return input_error(path + ": not a V4L2 device (VIDIOC_QUERYCAP: " + errno_text(e) + ")");
    }
    const std::uint32_t caps =
        (cap.capabilities & V4L2_CAP_DEVICE_CAPS) ? cap.device_caps : cap.capabilities;
    if (!(caps & V4L2_CAP_VIDEO_CAPTURE)) {
        return input_error(
            path + ": not a capture device (" + text_of(cap.card) +
            (caps & V4L2_CAP_VIDEO_CAPTURE_MPLANE ? ": multi-planar capture only" : "") + ")");
    }
    if (!(caps & V4L2_CAP_STREAMING)) {
        return input_error(path + ": " + text_of(cap.card) + " does not stream (no mmap I/O)");
    }
    return device;
}

Result<V4l2DeviceInfo> V4l2Device::describe() const {
    V4l2DeviceInfo info;
    info.path = path_;
    v4l2_capability cap{};
    if (Status s = ioctl_or_error(VIDIOC_QUERYCAP, &cap, "VIDIOC_QUERYCAP"); !s) return s.error();
    info.card = text_of(cap.card);
    info.driver = text_of(cap.driver);
    info.bus = text_of(cap.bus_info);
    for (std::uint32_t i = 0;; ++i) {
        v4l2_fmtdesc fmt{};
        fmt.index = i;
        fmt.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
        if (xioctl(fd_, VIDIOC_ENUM_FMT, &fmt) != 0) break;
        V4l2FormatInfo f;
        f.fourcc = fmt.pixelformat;
        f.description = text_of(fmt.description);
        for (std::uint32_t j = 0;; ++j) {
            v4l2_frmsizeenum size{};
            size.index = j;
            size.pixel_format = fmt.pixelformat;
            if (xioctl(fd_, VIDIOC_ENUM_FRAMESIZES, &size) != 0) break;
            std::vector<std::pair<int, int>> sizes;
            if (size.type == V4L2_FRMSIZE_TYPE_DISCRETE) {
                sizes.emplace_back(size.discrete.width, size.discrete.height);
            } else {
                sizes.emplace_back(size.stepwise.min_width, size.stepwise.min_height);
                sizes.emplace_back(size.stepwise.max_width, size.stepwise.max_height);
            }
            for (const auto& [w, h] : sizes) {
                V4l2FrameSize s;
                s.width = w;
                s.height = h;
                for (std::uint32_t k = 0;; ++k) {
                    v4l2_frmivalenum iv{};
                    iv.index = k;
                    iv.pixel_format = fmt.pixelformat;
                    iv.width = static_cast<std::uint32_t>(w);
                    iv.height = static_cast<std::uint32_t>(h);
                    if (xioctl(fd_, VIDIOC_ENUM_FRAMEINTERVALS, &iv) != 0) break;
                    const auto fps = [](const v4l2_fract& t) {
                        return t.numerator == 0 ? 0.0
                                                : static_cast<double>(t.denominator) / t.numerator;
                    };
                    if (iv.type == V4L2_FRMIVAL_TYPE_DISCRETE) {
                        s.fps.push_back(fps(iv.discrete));
                    } else {
                        s.fps.push_back(fps(iv.stepwise.max));  // the longest interval: slowest
                        s.fps.push_back(fps(iv.stepwise.min));
                        break;
                    }
                }
                f.sizes.push_back(std::move(s));
            }
            if (size.type != V4L2_FRMSIZE_TYPE_DISCRETE) break;
        }
        info.formats.push_back(std::move(f));
    }
    return info;
}

Result<CaptureFormat> V4l2Device::configure(const V4l2Request& request) {
    if (streaming_) stop();
    auto info = describe();
    if (!info) return info.error();
    const std::vector<std::uint32_t>& wanted =
        request.fourccs.empty() ? supported_fourccs() : request.fourccs;
    std::uint32_t chosen = 0;
    for (const std::uint32_t f : wanted) {
        const bool listed = std::any_of(info->formats.begin(), info->formats.end(),
                                        [&](const V4l2FormatInfo& i) { return i.fourcc == f; });
        if (listed) {
            chosen = f;
            break;
        }
    }
    if (chosen == 0) {
        std::string has;
        for (const auto& f : info->formats)
            has += (has.empty() ? "" : ", ") + fourcc_name(f.fourcc);
        std::string asked;
        for (const auto f : wanted) asked += (asked.empty() ? "" : ", ") + fourcc_name(f);
        return input_error(path_ + ": none of the pixel formats " + asked +
                           " is offered (the device has " + (has.empty() ? "none" : has) + ")");
    }

    v4l2_format fmt{};
    fmt.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    fmt.fmt.pix.width = static_cast<std::uint32_t>(request.width);
    fmt.fmt.pix.height = static_cast<std::uint32_t>(request.height);
    fmt.fmt.pix.pixelformat = chosen;
    fmt.fmt.pix.field = V4L2_FIELD_ANY;
    if (Status s = ioctl_or_error(VIDIOC_S_FMT, &fmt, "VIDIOC_S_FMT"); !s) return s.error();
    // What the driver set, which may differ from what was asked.
    v4l2_format got{};
    got.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    if (Status s = ioctl_or_error(VIDIOC_G_FMT, &got, "VIDIOC_G_FMT"); !s) return s.error();
    const v4l2_pix_format& pix = got.fmt.pix;
    if (std::find(supported_fourccs().begin(), supported_fourccs().end(), pix.pixelformat) ==
        supported_fourccs().end()) {
        return input_error(path_ + ": the driver set pixel format " + fourcc_name(pix.pixelformat) +
                           ", which vvr cannot convert");
    }
    CaptureFormat out;
    out.fourcc = pix.pixelformat;
    out.width = static_cast<int>(pix.width);
    out.height = static_cast<int>(pix.height);
    out.bytes_per_line = static_cast<int>(pix.bytesperline);
    out.image_bytes = pix.sizeimage;
    if (out.width <= 0 || out.height <= 0) {
        return input_error(path_ + ": the driver set an empty frame size");
    }
    if (out.bytes_per_line == 0) {  // compressed, or a driver that leaves it to us
        out.bytes_per_line = out.fourcc == V4L2_PIX_FMT_YUYV    ? 2 * out.width
                             : out.fourcc == V4L2_PIX_FMT_MJPEG ? 0
                                                                : out.width;
    }

    // The frame rate, where the driver lets it be set.
    v4l2_streamparm parm{};
    parm.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    if (xioctl(fd_, VIDIOC_G_PARM, &parm) == 0) {
        if ((parm.parm.capture.capability & V4L2_CAP_TIMEPERFRAME) && request.fps > 0.0) {
            parm.parm.capture.timeperframe.numerator = 1000;
            parm.parm.capture.timeperframe.denominator =
                static_cast<std::uint32_t>(std::lround(request.fps * 1000.0));
            if (Status s = ioctl_or_error(VIDIOC_S_PARM, &parm, "VIDIOC_S_PARM"); !s)
                return s.error();
        }
        const v4l2_fract& t = parm.parm.capture.timeperframe;
        if (t.numerator > 0) out.fps = static_cast<double>(t.denominator) / t.numerator;
    }
    format_ = out;
    return out;
}

Status V4l2Device::start(int count) {
    if (streaming_) return {};
    v4l2_requestbuffers req{};
    req.count = static_cast<std::uint32_t>(std::max(count, 2));
    req.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    req.memory = V4L2_MEMORY_MMAP;
    if (Status s = ioctl_or_error(VIDIOC_REQBUFS, &req, "VIDIOC_REQBUFS"); !s) return s;
    if (req.count < 2) {
        return input_error(path_ + ": the driver gave " + std::to_string(req.count) +
                           " buffer(s); streaming needs at least 2");
    }
    for (std::uint32_t i = 0; i < req.count; ++i) {
        v4l2_buffer buf = mmap_buffer(i);
        if (Status s = ioctl_or_error(VIDIOC_QUERYBUF, &buf, "VIDIOC_QUERYBUF"); !s) {
            stop();
            return s;
        }
        void* p = ::mmap(nullptr, buf.length, PROT_READ | PROT_WRITE, MAP_SHARED, fd_,
                         static_cast<off_t>(buf.m.offset));
        if (p == MAP_FAILED) {
            const int e = errno;
            stop();
            return input_error(path_ + ": mmap of buffer " + std::to_string(i) + ": " +
                               errno_text(e));
        }
        buffers_.push_back({p, buf.length});
    }
    for (std::uint32_t i = 0; i < buffers_.size(); ++i) {
        if (Status s = queue(i); !s) {
            stop();
            return s;
        }
    }
    int type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    if (Status s = ioctl_or_error(VIDIOC_STREAMON, &type, "VIDIOC_STREAMON"); !s) {
        stop();
        return s;
    }
    streaming_ = true;
    return {};
}

Result<std::optional<V4l2Buffer>> V4l2Device::dequeue(std::chrono::milliseconds timeout) {
    if (!streaming_) return usage_error(path_ + ": dequeue before start");
    pollfd p{fd_, POLLIN, 0};
    int r = 0;
    do {
        r = ::poll(&p, 1, static_cast<int>(timeout.count()));
    } while (r == -1 && errno == EINTR);
    if (r < 0) return input_error(path_ + ": poll: " + errno_text(errno));
    if (r == 0) return std::optional<V4l2Buffer>();
    if (p.revents & (POLLERR | POLLHUP | POLLNVAL) && !(p.revents & POLLIN)) {
        return input_error(path_ + ": device lost (poll reports an error)");
    }
    v4l2_buffer buf = mmap_buffer();
    if (xioctl(fd_, VIDIOC_DQBUF, &buf) != 0) {
        const int e = errno;
        if (e == EAGAIN) return std::optional<V4l2Buffer>();
        if (device_lost(e)) return input_error(path_ + ": device lost (" + errno_text(e) + ")");
        return input_error(path_ + ": VIDIOC_DQBUF: " + errno_text(e));
    }
    if (buf.index >= buffers_.size()) {
        return input_error(path_ + ": the driver returned buffer " + std::to_string(buf.index) +
                           " of " + std::to_string(buffers_.size()));
    }
    V4l2Buffer out;
    out.index = static_cast<int>(buf.index);
    out.data = static_cast<const std::uint8_t*>(buffers_[buf.index].data);
    out.bytes = std::min<std::size_t>(buf.bytesused, buffers_[buf.index].length);
    out.timestamp_s = static_cast<double>(buf.timestamp.tv_sec) +
                      1e-6 * static_cast<double>(buf.timestamp.tv_usec);
    out.sequence = buf.sequence;
    out.error = (buf.flags & V4L2_BUF_FLAG_ERROR) != 0;
    return std::optional<V4l2Buffer>(out);
}

Status V4l2Device::requeue(const V4l2Buffer& buffer) {
    return queue(static_cast<std::uint32_t>(buffer.index));
}

Status V4l2Device::queue(std::uint32_t index) {
    v4l2_buffer buf = mmap_buffer(index);
    return ioctl_or_error(VIDIOC_QBUF, &buf, "VIDIOC_QBUF");
}

void V4l2Device::stop() {
    if (fd_ < 0) return;
    if (streaming_) {
        int type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
        xioctl(fd_, VIDIOC_STREAMOFF, &type);  // a lost device fails this; nothing to do about it
        streaming_ = false;
    }
    for (const Mapping& m : buffers_) ::munmap(m.data, m.length);
    if (!buffers_.empty()) {
        v4l2_requestbuffers req{};
        req.count = 0;
        req.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
        req.memory = V4L2_MEMORY_MMAP;
        xioctl(fd_, VIDIOC_REQBUFS, &req);
    }
    buffers_.clear();
}

namespace {
constexpr int kMaxCaptureSide = 16384;  // no camera's frame is larger; a bogus driver's may be
}  // namespace

Status convert_capture(const CaptureFormat& f, const std::uint8_t* data, std::size_t bytes,
                       cv::Mat& bgr) {
    const auto need = [&](std::size_t n, const char* what) -> Status {
        if (bytes >= n) return {};
        return input_error(std::string(what) + " frame of " + std::to_string(bytes) + " bytes; " +
                           std::to_string(f.width) + "x" + std::to_string(f.height) + " needs " +
                           std::to_string(n));
    };
    const auto w = static_cast<std::size_t>(f.width);
    const auto h = static_cast<std::size_t>(f.height);
    const auto bpl = static_cast<std::size_t>(f.bytes_per_line);
    auto* p = const_cast<std::uint8_t*>(data);  // cv::Mat headers over read-only data
    if (f.width <= 0 || f.height <= 0 || f.width > kMaxCaptureSide || f.height > kMaxCaptureSide) {
        return input_error("frame size " + std::to_string(f.width) + "x" +
                           std::to_string(f.height) + " from the driver is out of range");
    }
    // A driver's line length shorter than a row would have rows overlap (and
    // OpenCV refuse the image); it is the driver's error, not a crash.
    const std::size_t row = f.fourcc == V4L2_PIX_FMT_YUYV ? 2 * w : w;
    if (f.fourcc != V4L2_PIX_FMT_MJPEG && bpl < row) {
        return input_error("the driver's bytes per line " + std::to_string(bpl) +
                           " is less than a " + std::to_string(f.width) + "-pixel row needs (" +
                           std::to_string(row) + ")");
    }
    switch (f.fourcc) {
        case V4L2_PIX_FMT_YUYV: {
            if (Status s = need(bpl * (h - 1) + 2 * w, "YUYV"); !s) return s;
            cv::cvtColor(cv::Mat(f.height, f.width, CV_8UC2, p, bpl), bgr, cv::COLOR_YUV2BGR_YUYV);
            return {};
        }
        case V4L2_PIX_FMT_GREY: {
            if (Status s = need(bpl * (h - 1) + w, "GREY"); !s) return s;
            cv::cvtColor(cv::Mat(f.height, f.width, CV_8UC1, p, bpl), bgr, cv::COLOR_GRAY2BGR);
            return {};
        }
        case V4L2_PIX_FMT_NV12: {
            if (f.width % 2 != 0 || f.height % 2 != 0) {
                return input_error("NV12 frame of odd size " + std::to_string(f.width) + "x" +
                                   std::to_string(f.height));
            }
            // The Y plane then the interleaved UV plane, both bytes_per_line apart.
            if (Status s = need(bpl * (h + h / 2 - 1) + w, "NV12"); !s) return s;
            cv::cvtColor(cv::Mat(f.height * 3 / 2, f.width, CV_8UC1, p, bpl), bgr,
                         cv::COLOR_YUV2BGR_NV12);
            return {};
        }
        case V4L2_PIX_FMT_MJPEG: {
            thread_local std::unique_ptr<void, TjDeleter> decoder(tjInitDecompress());
            if (!decoder) return runtime_error("cannot start a JPEG decoder");
            int jw = 0;
            int jh = 0;
            int subsampling = 0;
            int colourspace = 0;
            if (bytes == 0 ||
                tjDecompressHeader3(decoder.get(), data, static_cast<unsigned long>(bytes), &jw,
                                    &jh, &subsampling, &colourspace) != 0) {
                return input_error(std::string("corrupt MJPEG frame: ") +
                                   (bytes == 0 ? "empty" : tjGetErrorStr2(decoder.get())));
            }
            if (jw != f.width || jh != f.height) {
                return input_error("MJPEG frame of " + std::to_string(jw) + "x" +
                                   std::to_string(jh) + " in a " + std::to_string(f.width) + "x" +
                                   std::to_string(f.height) + " stream");
            }
            bgr.create(f.height, f.width, CV_8UC3);
            if (tjDecompress2(decoder.get(), data, static_cast<unsigned long>(bytes), bgr.data,
                              f.width, static_cast<int>(bgr.step), f.height, TJPF_BGR, 0) != 0 &&
                tjGetErrorCode(decoder.get()) == TJERR_FATAL) {
                return input_error(std::string("corrupt MJPEG frame: ") +
                                   tjGetErrorStr2(decoder.get()));
            }
            return {};
        }
        default:
            return input_error("pixel format " + fourcc_name(f.fourcc) + " is not supported");
    }
}

std::vector<std::string> capture_device_candidates() {
    std::vector<std::string> paths;
    for (int i = 0; i < 64; ++i) paths.push_back("/dev/video" + std::to_string(i));
    return paths;
}

}  // namespace vvr::pipeline
