#pragma once

// A source's encoded video as it arrived (a network camera's H.264 or H.265,
// MJPEG), handed on before decoding so that it can be recorded without
// re-encoding. FFmpeg's own types, declared here and defined by libavcodec.

#include <functional>
#include <memory>
#include <string>

extern "C" {
struct AVCodecParameters;
struct AVPacket;
}

namespace vvr::pipeline {

struct EncodedPacket {
    // A reference to the demuxer's packet: pts and dts in time_base units.
    std::shared_ptr<const AVPacket> packet;
    // The stream's parameters (codec, size, extradata); the same object for
    // every packet of one opening of the source.
    std::shared_ptr<const AVCodecParameters> parameters;
    int time_base_num = 1;
    int time_base_den = 90000;
    double arrival_unix_s = 0.0;  // when the packet was read
    bool keyframe = false;        // decoding can start here
};

// Called on the source's thread for each packet of the video stream; must not block.
using PacketSink = std::function<void(const EncodedPacket&)>;

// FFmpeg's text for one of its error codes (AVERROR).
std::string ffmpeg_error(int code);

}  // namespace vvr::pipeline
