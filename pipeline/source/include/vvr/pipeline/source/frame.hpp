#pragma once

#include <chrono>
#include <cstdint>
#include <memory>

#include <opencv2/core/mat.hpp>

namespace vvr::pipeline {

using Clock = std::chrono::steady_clock;

// One video frame. Immutable once published: stages share it as FramePtr.
struct Frame {
    std::int64_t seq = 0;  // sequence number in its source, from 0
    double timestamp_s =
        0.0;  // capture time: media time for files and scenes, driver time for cameras
    // timestamp_s is the camera's own clock in Unix seconds (a network
    // camera's RTCP sender reports), not its arrival.
    bool camera_clock = false;
    Clock::time_point
        ingest;      // when the frame entered the pipeline (latency is measured from here)
    cv::Mat grey;    // CV_8UC1
    cv::Mat colour;  // CV_8UC3, BGR
};

using FramePtr = std::shared_ptr<const Frame>;

}  // namespace vvr::pipeline
