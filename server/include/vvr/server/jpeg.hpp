#pragma once

// JPEG encoding of rendered images with libjpeg-turbo. The daemon encodes
// each image once and sends the same bytes to every client.
//
// Thread: one encoder per thread (a libjpeg-turbo handle is not shared).

#include <cstdint>
#include <memory>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "vvr/config/result.hpp"

namespace vvr::server {

class JpegEncoder {
  public:
    static Result<JpegEncoder> create();

    // BGR CV_8UC3 or grey CV_8UC1, any row stride; quality in [1, 100].
    // Colour is subsampled 4:2:0. Returns the JFIF bytes.
    Result<std::vector<std::uint8_t>> encode(const cv::Mat& image, int quality = 85);

  private:
    struct HandleDeleter {
        void operator()(void* handle) const noexcept;
    };
    struct BufferDeleter {
        void operator()(unsigned char* buffer) const noexcept;
    };

    std::unique_ptr<void, HandleDeleter> handle_;
    // The output buffer, kept across calls and grown for larger images.
    std::unique_ptr<unsigned char, BufferDeleter> buffer_;
    unsigned long capacity_ = 0;
};

}  // namespace vvr::server
