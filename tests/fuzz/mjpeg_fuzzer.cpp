// Fuzzes the MJPEG path of the V4L2 capture (convert_capture in
// vvr/pipeline/source/v4l2.hpp): a camera's buffer holds arbitrary bytes (a torn
// frame, a driver bug, a hostile device), converted for a stream of a size negotiated
// beforehand. The first input byte picks that size; the rest is the buffer. Any buffer is a
// BGR image of the stream's size or an input error; nothing may crash, read out of bounds or
// leak.

#include <linux/videodev2.h>

#include <array>
#include <cstddef>
#include <cstdint>

#include <opencv2/core.hpp>

#include "vvr/config/result.hpp"
#include "vvr/pipeline/source/v4l2.hpp"

namespace {

struct Size {
    int width;
    int height;
};

// Sizes cameras deliver, and a few odd ones; 0 bytes per line as for a compressed format.
constexpr std::array<Size, 8> kSizes = {{
    {16, 16},
    {64, 48},
    {160, 120},
    {320, 240},
    {640, 480},
    {1, 1},
    {17, 9},
    {33, 65},
}};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    if (size < 1) return 0;
    const Size claimed = kSizes[data[0] % kSizes.size()];
    vvr::pipeline::CaptureFormat format;
    format.fourcc = V4L2_PIX_FMT_MJPEG;
    format.width = claimed.width;
    format.height = claimed.height;
    format.bytes_per_line = 0;
    format.image_bytes = static_cast<std::size_t>(claimed.width) * claimed.height * 2;

    cv::Mat bgr;
    const vvr::Status s = vvr::pipeline::convert_capture(format, data + 1, size - 1, bgr);
    if (s.ok()) {
        VVR_CHECK(bgr.type() == CV_8UC3 && bgr.cols == claimed.width && bgr.rows == claimed.height,
                  "a decoded frame has the stream's size");
    } else {
        VVR_CHECK(s.error().kind == vvr::ErrorKind::input, "a bad frame is an input error");
    }
    return 0;
}
