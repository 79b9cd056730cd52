#pragma once

// Network cameras: rtsp://, rtsps://, http:// and https:// streams (H.264,
// H.265, MJPEG and whatever else FFmpeg reads) through libavformat and
// libavcodec directly rather than OpenCV's FFmpeg backend, which has no
// per-source options (transport, timeouts), no way to stop a blocked read
// and no access to the packets or to the camera's clock.
//
// A stream is read like a camera: live (frames drop when the pipeline lags),
// with the capture time of each frame, and a stream that fails is an error
// naming its URL, password masked, so that the daemon reopens it. The
// password comes from the URL or from /input/network/password_file, and never
// reaches a log, a status or a metric.

#include <optional>
#include <string>
#include <string_view>

#include "vvr/config/result.hpp"
#include "vvr/config/settings.hpp"
#include "vvr/pipeline/source/source.hpp"

namespace vvr::pipeline {

// rtsp://, rtsps://, http:// or https:// (case-insensitive scheme).
bool is_network_input(std::string_view input);

// The URL with the password of its user part replaced by "***"
// ("rtsp://admin:***@cam/live"); anything else unchanged.
std::string mask_url(std::string_view url);

// Its syntax alone: a host after the scheme, no spaces or control
// characters; with settings.password_file, a user in the URL and no
// password beside it. Errors name the masked URL.
Status check_network_input(std::string_view url, const config::NetworkSettings& settings);

// What a stream offers, read from its headers (and its first packets where
// they say nothing).
struct StreamProbe {
    std::string url;     // masked
    std::string format;  // FFmpeg's demuxer: rtsp, mpjpeg, ...
    std::string codec;   // h264, hevc, mjpeg, ...
    std::string profile;
    int width = 0;
    int height = 0;
    double fps = 0.0;         // 0 when the stream does not say
    std::string decoder;      // the decoder that would be used, and its hardware if any
    bool wall_clock = false;  // the stream carries the camera's clock (RTCP sender reports)
};

// Opens the stream within settings.open_timeout_s, reads what it offers and closes it.
Result<StreamProbe> probe_stream(std::string_view url, const config::NetworkSettings& settings);

// A network camera as a Source (live). Opening connects, reads the stream's
// headers and opens a decoder, within settings.network.open_timeout_s; next() waits
// for the next decoded frame. Each frame's timestamp_s is its capture time in
// seconds since the Unix epoch: the camera's clock where the stream carries it
// (RTSP sender reports), else the arrival time. A packet the decoder rejects
// is skipped and counted; a stream that ends or fails is an input error, one
// that delivers no frame for read_timeout_s a no_signal error, and a
// refused login a usage error, each naming the masked URL. A stream that does
// not say its rate (MJPEG over HTTP) runs at settings.fallback_fps.
Result<std::unique_ptr<Source>> open_network_source(std::string_view url,
                                                    const config::InputSettings& settings);

}  // namespace vvr::pipeline
