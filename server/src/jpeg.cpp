#include "vvr/server/jpeg.hpp"

#include <turbojpeg.h>

#include <string>

namespace vvr::server {

void JpegEncoder::HandleDeleter::operator()(void* handle) const noexcept { tjDestroy(handle); }

void JpegEncoder::BufferDeleter::operator()(unsigned char* buffer) const noexcept {
    tjFree(buffer);
}

Result<JpegEncoder> JpegEncoder::create() {
    JpegEncoder encoder;
    encoder.handle_.reset(tjInitCompress());
    if (!encoder.handle_) {
        return runtime_error(std::string("JPEG: cannot create a libjpeg-turbo compressor: ") +
                             tjGetErrorStr2(nullptr));
    }
    return encoder;
}

Result<std::vector<std::uint8_t>> JpegEncoder::encode(const cv::Mat& image, int quality) {
    if (image.empty()) return usage_error("JPEG: the image is empty");
    if (image.type() != CV_8UC3 && image.type() != CV_8UC1) {
        return usage_error("JPEG: expected an 8-bit BGR or grey image, got type " +
                           std::to_string(image.type()) + " with " +
                           std::to_string(image.channels()) + " channels");
    }
    if (quality < 1 || quality > 100) {
        return usage_error("JPEG: quality must be in [1, 100], got " + std::to_string(quality));
    }
    const bool grey = image.type() == CV_8UC1;
    const int subsampling = grey ? TJSAMP_GRAY : TJSAMP_420;
    // A buffer of the worst-case size, kept across calls: libjpeg-turbo never
    // reallocates it (TJFLAG_NOREALLOC).
    const unsigned long needed = tjBufSize(image.cols, image.rows, subsampling);
    if (needed > capacity_) {
        buffer_.reset(tjAlloc(static_cast<int>(needed)));
        capacity_ = buffer_ ? needed : 0;
        if (!buffer_) return runtime_error("JPEG: out of memory");
    }
    unsigned char* out = buffer_.get();
    unsigned long size = capacity_;
    if (tjCompress2(handle_.get(), image.data, image.cols, static_cast<int>(image.step), image.rows,
                    grey ? TJPF_GRAY : TJPF_BGR, &out, &size, subsampling, quality,
                    TJFLAG_NOREALLOC | TJFLAG_FASTDCT) != 0) {
        return runtime_error(std::string("JPEG: ") + tjGetErrorStr2(handle_.get()));
    }
    return std::vector<std::uint8_t>(out, out + size);
}

}  // namespace vvr::server
