#pragma once

// Bricks made by hand for the renderer tests: every frame's fields are
// generated from (frame number, pixel), so what the GPU shows can be
// predicted exactly.

#include <functional>
#include <memory>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "vvr/pipeline/volume/brick.hpp"

namespace vvr::render::testing {

// value(frame, x, y) -> 8-bit value used for grey, the moving field and colour (as grey).
using FieldFunction = std::function<std::uint8_t(std::int64_t frame, int x, int y)>;

// The stationary field from `stationary` if given, else zero.
inline pipeline::BrickPtr make_brick(std::int64_t index, int m, cv::Size size,
                                     const FieldFunction& value, int count = -1,
                                     const FieldFunction& stationary = {}) {
    auto brick = std::make_shared<pipeline::Brick>();
    brick->index = index;
    brick->first_frame = index * m;
    brick->frame_count = count < 0 ? m : count;
    brick->partial = brick->frame_count < m;
    for (int i = 0; i < brick->frame_count; ++i) {
        const std::int64_t f = brick->first_frame + i;
        auto frame = std::make_shared<pipeline::Frame>();
        frame->seq = f;
        frame->timestamp_s = static_cast<double>(f) / 25.0;  // media time at 25 fps
        frame->ingest = pipeline::Clock::now();
        frame->grey.create(size, CV_8UC1);
        for (int y = 0; y < size.height; ++y) {
            for (int x = 0; x < size.width; ++x)
                frame->grey.at<std::uint8_t>(y, x) = value(f, x, y);
        }
        cv::cvtColor(frame->grey, frame->colour, cv::COLOR_GRAY2BGR);
        pipeline::FrameFields field;
        field.index = f;
        field.moving = frame->grey;
        field.stationary = cv::Mat::zeros(size, CV_8UC1);
        if (stationary) {
            for (int y = 0; y < size.height; ++y) {
                for (int x = 0; x < size.width; ++x)
                    field.stationary.at<std::uint8_t>(y, x) = stationary(f, x, y);
            }
        }
        field.flow = cv::Mat::zeros(size, CV_32FC2);
        field.frame = frame;
        brick->frames.push_back(pipeline::pack(field, true));
        brick->newest_colour = frame->colour;
    }
    return brick;
}

}  // namespace vvr::render::testing
