// A V4L2 capture driver in user space, for tests: loaded with LD_PRELOAD it
// makes /dev/video-fake0 (…1, …2 with devices=N) behave like a camera. It
// interposes open/openat (and their 64-bit and fortified forms), close,
// ioctl, mmap and munmap; the descriptor it hands out is an eventfd that is
// readable while a filled buffer waits, so poll() and select() work
// untouched. Everything else passes through to the C library, so the
// capture code under test is exactly the production code; only the kernel
// is faked.
//
// Configuration, read from VVR_V4L2FAKE at every open of a fake device (a
// change resets the devices): "key=value;key=value", keys
//   devices=N          fake devices (1)
//   path=P             their paths are P0, P1, ... (/dev/video-fake); /dev/video
//                      stands in for the machine's cameras (v4l2:auto)
//   formats=A,B        pixel formats offered, in order (YUYV,MJPG,NV12,GREY)
//   width=W;height=H   the one frame size offered (640x480)
//   fps=F              frame rate (30)
//   scene=SPEC         the synthetic scene the frames come from (left-box)
//   substitute=WxH     S_FMT sets this size, whatever was asked
//   refuse=FOURCC      S_FMT never sets this format (it sets the first other one)
//   unplug_after=N     after N frames the device is gone (ENODEV; open: ENOENT) ...
//   replug_after_ms=T  ... and back T ms later
//   stall_after=N      no frames after the N-th
//   eio_after=N        DQBUF fails with EIO after N frames
//   eagain_every=K     every K-th DQBUF fails with EAGAIN although a frame waits
//   corrupt_at=N       frame N's MJPEG image is garbage
//   not_capture=1      QUERYCAP: an output device
//   deny=1             open: EACCES

#include <dlfcn.h>
#include <fcntl.h>
#include <linux/videodev2.h>
#include <sys/eventfd.h>
#include <sys/mman.h>
#include <unistd.h>

#include <array>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <condition_variable>
#include <cstdarg>
#include <cstdint>
#include <cstring>
#include <deque>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include <turbojpeg.h>
#include <opencv2/imgproc.hpp>

#include "vvr/pipeline/source/synthetic.hpp"

namespace {

using Clock = std::chrono::steady_clock;

// --- The C library's versions -------------------------------------------

template <typename F>
F next_symbol(const char* name) {
    return reinterpret_cast<F>(dlsym(RTLD_NEXT, name));
}

using OpenFn = int (*)(const char*, int, ...);
using OpenAtFn = int (*)(int, const char*, int, ...);
using CloseFn = int (*)(int);
using IoctlFn = int (*)(int, unsigned long, ...);
using MmapFn = void* (*)(void*, size_t, int, int, int, off_t);
using MunmapFn = int (*)(void*, size_t);

// --- Configuration ------------------------------------------------------

struct Config {
    int devices = 1;
    std::vector<std::uint32_t> formats = {V4L2_PIX_FMT_YUYV, V4L2_PIX_FMT_MJPEG, V4L2_PIX_FMT_NV12,
                                          V4L2_PIX_FMT_GREY};
    int width = 640;
    int height = 480;
    double fps = 30.0;
    std::string scene = "left-box";
    int substitute_w = 0;
    int substitute_h = 0;
    std::uint32_t refuse = 0;
    long unplug_after = -1;
    long replug_after_ms = -1;
    long stall_after = -1;
    long eio_after = -1;
    long eagain_every = 0;
    long corrupt_at = -1;
    bool not_capture = false;
    bool deny = false;
};

std::uint32_t fourcc(const std::string& s) {
    return s.size() == 4 ? v4l2_fourcc(s[0], s[1], s[2], s[3]) : 0;
}

Config parse_config(const std::string& text) {
    Config c;
    std::size_t at = 0;
    while (at < text.size()) {
        std::size_t end = text.find(';', at);
        if (end == std::string::npos) end = text.size();
        const std::string item = text.substr(at, end - at);
        at = end + 1;
        const std::size_t eq = item.find('=');
        if (eq == std::string::npos) continue;
        const std::string key = item.substr(0, eq);
        const std::string value = item.substr(eq + 1);
        const long n = std::atol(value.c_str());
        if (key == "devices") c.devices = static_cast<int>(n);
        if (key == "width") c.width = static_cast<int>(n);
        if (key == "height") c.height = static_cast<int>(n);
        if (key == "fps") c.fps = std::atof(value.c_str());
        if (key == "scene") c.scene = value;
        if (key == "refuse") c.refuse = fourcc(value);
        if (key == "unplug_after") c.unplug_after = n;
        if (key == "replug_after_ms") c.replug_after_ms = n;
        if (key == "stall_after") c.stall_after = n;
        if (key == "eio_after") c.eio_after = n;
        if (key == "eagain_every") c.eagain_every = n;
        if (key == "corrupt_at") c.corrupt_at = n;
        if (key == "not_capture") c.not_capture = n != 0;
        if (key == "deny") c.deny = n != 0;
        if (key == "substitute") {
            const std::size_t x = value.find('x');
            if (x != std::string::npos) {
                c.substitute_w = std::atoi(value.substr(0, x).c_str());
                c.substitute_h = std::atoi(value.substr(x + 1).c_str());
            }
        }
        if (key == "formats") {
            c.formats.clear();
            std::size_t p = 0;
            while (p <= value.size()) {
                std::size_t q = value.find(',', p);
                if (q == std::string::npos) q = value.size();
                if (const std::uint32_t f = fourcc(value.substr(p, q - p))) c.formats.push_back(f);
                p = q + 1;
            }
        }
    }
    return c;
}

// --- Frames ---------------------------------------------------------------

std::size_t bytes_per_line(std::uint32_t f, int width) {
    const auto w = static_cast<std::size_t>(width);
    return f == V4L2_PIX_FMT_YUYV ? 2 * w : f == V4L2_PIX_FMT_MJPEG ? 0 : w;
}

std::size_t image_bytes(std::uint32_t f, int width, int height) {
    const auto w = static_cast<std::size_t>(width);
    const auto h = static_cast<std::size_t>(height);
    switch (f) {
        case V4L2_PIX_FMT_YUYV:
            return 2 * w * h;
        case V4L2_PIX_FMT_NV12:
            return w * h * 3 / 2;
        case V4L2_PIX_FMT_GREY:
            return w * h;
        default:
            return w * h * 3 + 4096;  // MJPEG: room for any quality
    }
}

// Frame t of the scene in format f into out; returns the bytes used.
std::size_t encode(const cv::Mat& bgr, std::uint32_t f, bool corrupt, std::uint8_t* out,
                   std::size_t capacity) {
    const int w = bgr.cols;
    const int h = bgr.rows;
    if (f == V4L2_PIX_FMT_GREY) {
        cv::Mat grey(h, w, CV_8UC1, out);
        cv::cvtColor(bgr, grey, cv::COLOR_BGR2GRAY);
        return static_cast<std::size_t>(w) * h;
    }
    if (f == V4L2_PIX_FMT_MJPEG) {
        if (corrupt) {  // no SOI marker: no decoder takes it for a JPEG
            std::memset(out, 0x5a, 2048);
            return 2048;
        }
        tjhandle tj = tjInitCompress();
        unsigned char* jpeg = out;
        unsigned long size = capacity;
        const int r = tjCompress2(tj, bgr.data, w, static_cast<int>(bgr.step), h, TJPF_BGR, &jpeg,
                                  &size, TJSAMP_420, 90, TJFLAG_NOREALLOC);
        tjDestroy(tj);
        return r == 0 ? size : 0;
    }
    // OpenCV's own YUV (BT.601) as I420, rearranged.
    cv::Mat i420;
    cv::cvtColor(bgr, i420, cv::COLOR_BGR2YUV_I420);
    const std::uint8_t* y = i420.data;
    const std::uint8_t* u = y + static_cast<std::size_t>(w) * h;
    const std::uint8_t* v = u + static_cast<std::size_t>(w / 2) * (h / 2);
    if (f == V4L2_PIX_FMT_NV12) {
        std::memcpy(out, y, static_cast<std::size_t>(w) * h);
        std::uint8_t* uv = out + static_cast<std::size_t>(w) * h;
        for (int r = 0; r < h / 2; ++r) {
            for (int c = 0; c < w / 2; ++c) {
                uv[r * w + 2 * c] = u[r * (w / 2) + c];
                uv[r * w + 2 * c + 1] = v[r * (w / 2) + c];
            }
        }
        return static_cast<std::size_t>(w) * h * 3 / 2;
    }
    // YUYV: Y0 U Y1 V per pixel pair, chroma of the pair's 2x2 block.
    for (int r = 0; r < h; ++r) {
        std::uint8_t* row = out + static_cast<std::size_t>(r) * 2 * w;
        for (int c = 0; c < w; c += 2) {
            row[2 * c] = y[r * w + c];
            row[2 * c + 1] = u[(r / 2) * (w / 2) + c / 2];
            row[2 * c + 2] = y[r * w + c + 1];
            row[2 * c + 3] = v[(r / 2) * (w / 2) + c / 2];
        }
    }
    return static_cast<std::size_t>(w) * h * 2;
}

// --- Devices and open handles --------------------------------------------

struct Device {
    bool present = true;
    Clock::time_point back_at;  // when an unplugged device returns (max: never)
};

struct Buffer {
    std::uint8_t* data = nullptr;  // anonymous mapping, ours
    std::size_t length = 0;
    std::size_t used = 0;
    timeval timestamp{};
    std::uint32_t sequence = 0;
};

struct Handle {
    int device = 0;
    int fd = -1;  // the eventfd
    std::uint32_t fourcc = 0;
    int width = 0;
    int height = 0;
    std::vector<Buffer> buffers;
    std::deque<int> queued;
    std::deque<int> done;
    bool streaming = false;
    bool lost = false;  // unplugged or failed while open
    long frames = 0;    // delivered
    long dequeues = 0;
    std::thread producer;
    std::condition_variable wake;
};

struct Fake {
    std::mutex mu;
    std::string config_text;
    Config config;
    std::vector<Device> devices;
    std::map<int, std::unique_ptr<Handle>> handles;  // by fd
    std::unique_ptr<vvr::pipeline::SyntheticScene> scene;
};

// The buffer starts mmap() handed out, without a lock or an allocation:
// malloc itself calls mmap and munmap, also while the fake holds its mutex.
std::array<std::atomic<void*>, 256> g_mapped{};

void note_mapped(void* p) {
    for (auto& slot : g_mapped) {
        void* expected = nullptr;
        if (slot.compare_exchange_strong(expected, p)) return;
    }
}

bool forget_mapped(void* p) {
    for (auto& slot : g_mapped) {
        void* expected = p;
        if (slot.compare_exchange_strong(expected, nullptr)) return true;
    }
    return false;
}

Fake& fake() {
    static Fake* f = new Fake;  // never destroyed: calls may come during exit
    return *f;
}

// The device path prefix, from the configuration's path=, without
// allocating (every open of the process asks).
std::string_view device_prefix() {
    static constexpr std::string_view kDefault = "/dev/video-fake";
    const char* env = std::getenv("VVR_V4L2FAKE");
    if (env == nullptr) return kDefault;
    const std::string_view text(env);
    for (std::size_t at = 0; at < text.size();) {
        std::size_t end = text.find(';', at);
        if (end == std::string_view::npos) end = text.size();
        const std::string_view item = text.substr(at, end - at);
        if (item.starts_with("path=") && item.size() > 5) return item.substr(5);
        at = end + 1;
    }
    return kDefault;
}

// The fake device a path names, or -1.
int device_of(const char* path) {
    if (path == nullptr) return -1;
    const std::string_view prefix = device_prefix();
    if (std::strncmp(path, prefix.data(), prefix.size()) != 0) return -1;
    const char* digits = path + prefix.size();
    if (*digits == 0) return -1;
    for (const char* p = digits; *p; ++p) {
        if (*p < '0' || *p > '9') return -1;
    }
    return std::atoi(digits);
}

// Reads the configuration; a new one resets the devices. Holds mu.
void refresh_config(Fake& f) {
    const char* env = std::getenv("VVR_V4L2FAKE");
    const std::string text = env ? env : "";
    if (text == f.config_text && !f.devices.empty()) return;
    f.config_text = text;
    f.config = parse_config(text);
    f.devices.assign(static_cast<std::size_t>(std::max(f.config.devices, 0)), Device{});
    auto scene = vvr::pipeline::parse_synthetic_scene(
        f.config.scene + (f.config.scene.find('?') == std::string::npos ? "?" : "&") +
        "width=" + std::to_string(f.config.width) + "&height=" + std::to_string(f.config.height));
    f.scene = scene ? std::move(scene).value() : nullptr;
}

// Devices that were unplugged come back when their time is up. Holds mu.
bool present(Fake& f, int device) {
    if (device < 0 || device >= static_cast<int>(f.devices.size())) return false;
    Device& d = f.devices[static_cast<std::size_t>(device)];
    if (!d.present && Clock::now() >= d.back_at) d.present = true;
    return d.present;
}

void signal(int fd) {
    const std::uint64_t one = 1;
    [[maybe_unused]] const ssize_t n = ::write(fd, &one, sizeof one);
}

// The producer: a frame each 1/fps into the oldest queued buffer.
void produce(Handle* h) {
    Fake& f = fake();
    std::unique_lock lock(f.mu);
    const auto period = std::chrono::duration_cast<Clock::duration>(
        std::chrono::duration<double>(1.0 / std::max(f.config.fps, 0.1)));
    auto next = Clock::now() + period;
    cv::Mat bgr;
    while (h->streaming && !h->lost) {
        h->wake.wait_until(lock, next, [&] { return !h->streaming || h->lost; });
        if (!h->streaming || h->lost) break;
        if (Clock::now() < next) continue;
        next += period;
        const Config& c = f.config;
        if (c.unplug_after >= 0 && h->frames >= c.unplug_after) {
            Device& d = f.devices[static_cast<std::size_t>(h->device)];
            d.present = false;
            d.back_at = c.replug_after_ms >= 0
                            ? Clock::now() + std::chrono::milliseconds(c.replug_after_ms)
                            : Clock::time_point::max();
            for (auto& [fd, other] : f.handles) {
                if (other->device == h->device) {
                    other->lost = true;
                    signal(other->fd);
                }
            }
            break;
        }
        if (c.stall_after >= 0 && h->frames >= c.stall_after) continue;
        if (h->queued.empty() || !f.scene) continue;  // the application is behind: dropped
        const int index = h->queued.front();
        h->queued.pop_front();
        Buffer& b = h->buffers[static_cast<std::size_t>(index)];
        f.scene->render(h->frames % f.scene->frame_count(), bgr);
        b.used = encode(bgr, h->fourcc, c.corrupt_at == h->frames, b.data, b.length);
        timespec now{};
        clock_gettime(CLOCK_MONOTONIC, &now);
        b.timestamp.tv_sec = now.tv_sec;
        b.timestamp.tv_usec = now.tv_nsec / 1000;
        b.sequence = static_cast<std::uint32_t>(h->frames);
        ++h->frames;
        h->done.push_back(index);
        signal(h->fd);
    }
}

void stop_streaming(Fake& f, Handle& h, std::unique_lock<std::mutex>& lock) {
    h.streaming = false;
    h.wake.notify_all();
    if (h.producer.joinable()) {
        lock.unlock();
        h.producer.join();
        lock.lock();
    }
    h.queued.clear();
    h.done.clear();
    std::uint64_t drain = 0;
    while (::read(h.fd, &drain, sizeof drain) > 0) {
    }
    (void)f;
}

void free_buffers(Handle& h) {
    for (Buffer& b : h.buffers) {
        while (forget_mapped(b.data)) {
        }
        next_symbol<MunmapFn>("munmap")(b.data, b.length);
    }
    h.buffers.clear();
}

void copy_text(std::uint8_t* out, std::size_t n, const char* text) {
    std::strncpy(reinterpret_cast<char*>(out), text, n - 1);
}

int fail(int e) {
    errno = e;
    return -1;
}

// One ioctl on a fake handle. Holds mu (through lock).
int fake_ioctl(Fake& f, Handle& h, unsigned long request, void* arg,
               std::unique_lock<std::mutex>& lock) {
    const Config& c = f.config;
    if (h.lost || !present(f, h.device)) {
        h.lost = true;
        return fail(ENODEV);
    }
    const auto offered = [&](std::uint32_t fmt) {
        for (const auto o : c.formats) {
            if (o == fmt) return true;
        }
        return false;
    };
    switch (request) {
        case VIDIOC_QUERYCAP: {
            auto* cap = static_cast<v4l2_capability*>(arg);
            std::memset(cap, 0, sizeof *cap);
            copy_text(cap->driver, sizeof cap->driver, "v4l2fake");
            copy_text(cap->card, sizeof cap->card, "vvr fake camera");
            const std::string bus = "fake:" + std::to_string(h.device);
            copy_text(cap->bus_info, sizeof cap->bus_info, bus.c_str());
            cap->version = 0x060100;
            cap->device_caps = c.not_capture ? V4L2_CAP_VIDEO_OUTPUT | V4L2_CAP_STREAMING
                                             : V4L2_CAP_VIDEO_CAPTURE | V4L2_CAP_STREAMING;
            cap->capabilities = cap->device_caps | V4L2_CAP_DEVICE_CAPS;
            return 0;
        }
        case VIDIOC_ENUM_FMT: {
            auto* d = static_cast<v4l2_fmtdesc*>(arg);
            if (d->type != V4L2_BUF_TYPE_VIDEO_CAPTURE || d->index >= c.formats.size())
                return fail(EINVAL);
            const std::uint32_t fmt = c.formats[d->index];
            const std::uint32_t index = d->index;
            std::memset(d, 0, sizeof *d);
            d->index = index;
            d->type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
            d->pixelformat = fmt;
            d->flags = fmt == V4L2_PIX_FMT_MJPEG ? V4L2_FMT_FLAG_COMPRESSED : 0;
            const std::string name = fmt == V4L2_PIX_FMT_MJPEG  ? "Motion-JPEG"
                                     : fmt == V4L2_PIX_FMT_YUYV ? "YUYV 4:2:2"
                                     : fmt == V4L2_PIX_FMT_NV12 ? "Y/UV 4:2:0"
                                                                : "8-bit Greyscale";
            copy_text(d->description, sizeof d->description, name.c_str());
            return 0;
        }
        case VIDIOC_ENUM_FRAMESIZES: {
            auto* s = static_cast<v4l2_frmsizeenum*>(arg);
            if (s->index != 0 || !offered(s->pixel_format)) return fail(EINVAL);
            s->type = V4L2_FRMSIZE_TYPE_DISCRETE;
            s->discrete.width = static_cast<std::uint32_t>(c.width);
            s->discrete.height = static_cast<std::uint32_t>(c.height);
            return 0;
        }
        case VIDIOC_ENUM_FRAMEINTERVALS: {
            auto* iv = static_cast<v4l2_frmivalenum*>(arg);
            if (iv->index != 0 || !offered(iv->pixel_format)) return fail(EINVAL);
            iv->type = V4L2_FRMIVAL_TYPE_DISCRETE;
            iv->discrete.numerator = 1000;
            iv->discrete.denominator = static_cast<std::uint32_t>(c.fps * 1000.0);
            return 0;
        }
        case VIDIOC_S_FMT:
        case VIDIOC_TRY_FMT:
        case VIDIOC_G_FMT: {
            auto* fmt = static_cast<v4l2_format*>(arg);
            if (fmt->type != V4L2_BUF_TYPE_VIDEO_CAPTURE) return fail(EINVAL);
            if (request != VIDIOC_G_FMT) {
                if (h.streaming) return fail(EBUSY);
                std::uint32_t want = fmt->fmt.pix.pixelformat;
                if (!offered(want) || want == c.refuse) {
                    want = 0;
                    for (const auto o : c.formats) {
                        if (o != c.refuse) {
                            want = o;
                            break;
                        }
                    }
                }
                // One size only, as many cameras at a given mode: ours, or the substitute.
                const int w = c.substitute_w > 0 ? c.substitute_w : c.width;
                const int ht = c.substitute_h > 0 ? c.substitute_h : c.height;
                if (request == VIDIOC_S_FMT) {
                    h.fourcc = want;
                    h.width = w;
                    h.height = ht;
                    if (c.substitute_w > 0 && f.scene) {
                        auto scene = vvr::pipeline::parse_synthetic_scene(
                            c.scene + "?width=" + std::to_string(w) +
                            "&height=" + std::to_string(ht));
                        if (scene) f.scene = std::move(scene).value();
                    }
                } else {
                    fmt->fmt.pix.pixelformat = want;
                    fmt->fmt.pix.width = static_cast<std::uint32_t>(w);
                    fmt->fmt.pix.height = static_cast<std::uint32_t>(ht);
                    return 0;
                }
            }
            if (h.fourcc == 0) {  // the default mode
                h.fourcc = c.formats.empty() ? V4L2_PIX_FMT_YUYV : c.formats.front();
                h.width = c.width;
                h.height = c.height;
            }
            std::memset(&fmt->fmt.pix, 0, sizeof fmt->fmt.pix);
            fmt->fmt.pix.width = static_cast<std::uint32_t>(h.width);
            fmt->fmt.pix.height = static_cast<std::uint32_t>(h.height);
            fmt->fmt.pix.pixelformat = h.fourcc;
            fmt->fmt.pix.field = V4L2_FIELD_NONE;
            fmt->fmt.pix.bytesperline =
                static_cast<std::uint32_t>(bytes_per_line(h.fourcc, h.width));
            fmt->fmt.pix.sizeimage =
                static_cast<std::uint32_t>(image_bytes(h.fourcc, h.width, h.height));
            fmt->fmt.pix.colorspace = V4L2_COLORSPACE_SRGB;
            return 0;
        }
        case VIDIOC_G_PARM:
        case VIDIOC_S_PARM: {
            auto* p = static_cast<v4l2_streamparm*>(arg);
            if (p->type != V4L2_BUF_TYPE_VIDEO_CAPTURE) return fail(EINVAL);
            // The fake runs at its one rate whatever is asked, as a fixed-rate camera does.
            std::memset(&p->parm, 0, sizeof p->parm);
            p->parm.capture.capability = V4L2_CAP_TIMEPERFRAME;
            p->parm.capture.timeperframe.numerator = 1000;
            p->parm.capture.timeperframe.denominator = static_cast<std::uint32_t>(c.fps * 1000.0);
            return 0;
        }
        case VIDIOC_REQBUFS: {
            auto* r = static_cast<v4l2_requestbuffers*>(arg);
            if (r->type != V4L2_BUF_TYPE_VIDEO_CAPTURE || r->memory != V4L2_MEMORY_MMAP)
                return fail(EINVAL);
            if (h.streaming) return fail(EBUSY);
            free_buffers(h);
            const std::uint32_t n = std::min<std::uint32_t>(r->count, 32);
            const std::size_t length =
                (image_bytes(h.fourcc, h.width, h.height) + 4095) / 4096 * 4096;
            for (std::uint32_t i = 0; i < n; ++i) {
                void* p = next_symbol<MmapFn>("mmap")(nullptr, length, PROT_READ | PROT_WRITE,
                                                      MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
                if (p == MAP_FAILED) return fail(ENOMEM);
                h.buffers.push_back({static_cast<std::uint8_t*>(p), length, 0, {}, 0});
            }
            r->count = n;
            return 0;
        }
        case VIDIOC_QUERYBUF: {
            auto* b = static_cast<v4l2_buffer*>(arg);
            if (b->index >= h.buffers.size()) return fail(EINVAL);
            b->length = static_cast<std::uint32_t>(h.buffers[b->index].length);
            b->m.offset = b->index * 0x100000u;  // what mmap() is given back
            b->flags = 0;
            return 0;
        }
        case VIDIOC_QBUF: {
            auto* b = static_cast<v4l2_buffer*>(arg);
            if (b->index >= h.buffers.size()) return fail(EINVAL);
            h.queued.push_back(static_cast<int>(b->index));
            h.wake.notify_all();
            return 0;
        }
        case VIDIOC_DQBUF: {
            auto* b = static_cast<v4l2_buffer*>(arg);
            ++h.dequeues;
            if (c.eio_after >= 0 && h.frames > c.eio_after) return fail(EIO);
            if (c.eagain_every > 0 && h.dequeues % c.eagain_every == 0) return fail(EAGAIN);
            if (h.done.empty()) return fail(EAGAIN);
            const int index = h.done.front();
            h.done.pop_front();
            std::uint64_t one = 0;
            [[maybe_unused]] const ssize_t n = ::read(h.fd, &one, sizeof one);
            const Buffer& buf = h.buffers[static_cast<std::size_t>(index)];
            b->index = static_cast<std::uint32_t>(index);
            b->bytesused = static_cast<std::uint32_t>(buf.used);
            b->length = static_cast<std::uint32_t>(buf.length);
            b->timestamp = buf.timestamp;
            b->sequence = buf.sequence;
            b->flags = V4L2_BUF_FLAG_MAPPED | V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC;
            b->field = V4L2_FIELD_NONE;
            return 0;
        }
        case VIDIOC_STREAMON: {
            if (h.buffers.empty()) return fail(EINVAL);
            if (!h.streaming) {
                h.streaming = true;
                h.producer = std::thread(produce, &h);
            }
            return 0;
        }
        case VIDIOC_STREAMOFF: {
            stop_streaming(f, h, lock);
            return 0;
        }
        default:
            return fail(ENOTTY);
    }
}

int open_fake(int device, int flags) {
    Fake& f = fake();
    std::lock_guard lock(f.mu);
    refresh_config(f);
    if (!present(f, device)) return fail(ENOENT);
    if (f.config.deny) return fail(EACCES);
    const int fd =
        eventfd(0, EFD_SEMAPHORE | EFD_CLOEXEC | ((flags & O_NONBLOCK) ? EFD_NONBLOCK : 0));
    if (fd < 0) return -1;
    auto h = std::make_unique<Handle>();
    h->device = device;
    h->fd = fd;
    f.handles[fd] = std::move(h);
    return fd;
}

// The body of open and openat: a fake device's path opens the fake; any other
// goes to real(mode), the C library's call. ap holds the call's variadic part,
// where the mode stands only when the flags create a file.
template <typename Real>
int open_or_pass(const char* path, int flags, va_list ap, Real real) {
    if (const int device = device_of(path); device >= 0) return open_fake(device, flags);
    const mode_t mode = (flags & (O_CREAT | O_TMPFILE)) ? va_arg(ap, mode_t) : 0;
    return real(mode);
}

}  // namespace

// --- The interposed calls -------------------------------------------------

extern "C" {

__attribute__((visibility("default"))) int open(const char* path, int flags, ...) {
    va_list ap;
    va_start(ap, flags);
    const int fd = open_or_pass(path, flags, ap, [&](mode_t mode) {
        static const auto real = next_symbol<OpenFn>("open");
        return real(path, flags, mode);
    });
    va_end(ap);
    return fd;
}

__attribute__((visibility("default"))) int __open_2(const char* path, int flags) {
    return open(path, flags);
}

__attribute__((visibility("default"))) int __open64_2(const char* path, int flags) {
    return open64(path, flags);
}

__attribute__((visibility("default"))) int openat(int dir, const char* path, int flags, ...) {
    va_list ap;
    va_start(ap, flags);
    const int fd = open_or_pass(path, flags, ap, [&](mode_t mode) {
        static const auto real = next_symbol<OpenAtFn>("openat");
        return real(dir, path, flags, mode);
    });
    va_end(ap);
    return fd;
}

// With a 64-bit off_t the 64-bit forms are the same calls (glibc makes them
// aliases); ours are aliases too, so one body serves each pair.
static_assert(sizeof(off_t) == 8, "the fake assumes a 64-bit off_t");
__attribute__((visibility("default"))) int open64(const char* path, int flags, ...)
    __attribute__((alias("open")));
__attribute__((visibility("default"))) int openat64(int dir, const char* path, int flags, ...)
    __attribute__((alias("openat")));

__attribute__((visibility("default"))) int close(int fd) {
    static const auto real = next_symbol<CloseFn>("close");
    Fake& f = fake();
    std::unique_ptr<Handle> h;
    {
        std::unique_lock lock(f.mu);
        auto it = f.handles.find(fd);
        if (it != f.handles.end()) {
            stop_streaming(f, *it->second, lock);
            it = f.handles.find(fd);  // the lock was released meanwhile
            free_buffers(*it->second);
            h = std::move(it->second);
            f.handles.erase(it);
        }
    }
    return real(fd);
}

__attribute__((visibility("default"))) int ioctl(int fd, unsigned long request, ...) {
    va_list ap;
    va_start(ap, request);
    void* arg = va_arg(ap, void*);
    va_end(ap);
    {
        Fake& f = fake();
        std::unique_lock lock(f.mu);
        auto it = f.handles.find(fd);
        if (it != f.handles.end()) return fake_ioctl(f, *it->second, request, arg, lock);
    }
    static const auto real = next_symbol<IoctlFn>("ioctl");
    return real(fd, request, arg);
}

__attribute__((visibility("default"))) void* mmap(void* addr, size_t length, int prot, int flags,
                                                  int fd, off_t offset) {
    if (fd >= 0 && !(flags & MAP_ANONYMOUS)) {  // never for malloc's own mappings
        Fake& f = fake();
        std::lock_guard lock(f.mu);
        auto it = f.handles.find(fd);
        if (it != f.handles.end()) {
            Handle& h = *it->second;
            const auto index = static_cast<std::size_t>(offset / 0x100000);
            if (offset % 0x100000 != 0 || index >= h.buffers.size() ||
                length > h.buffers[index].length) {
                errno = EINVAL;
                return MAP_FAILED;
            }
            note_mapped(h.buffers[index].data);
            return h.buffers[index].data;
        }
    }
    static const auto real = next_symbol<MmapFn>("mmap");
    return real(addr, length, prot, flags, fd, offset);
}

__attribute__((visibility("default"))) void* mmap64(void* addr, size_t length, int prot, int flags,
                                                    int fd, off_t offset) {
    return mmap(addr, length, prot, flags, fd, offset);
}

__attribute__((visibility("default"))) int munmap(void* addr, size_t length) {
    if (forget_mapped(addr)) return 0;  // the buffer stays ours until REQBUFS 0 or close
    static const auto real = next_symbol<MunmapFn>("munmap");
    return real(addr, length);
}

}  // extern "C"
