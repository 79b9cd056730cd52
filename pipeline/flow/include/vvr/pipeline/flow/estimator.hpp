#pragma once

// Optical flow behind one interface (SPEC §2). An estimator is
// thread-compatible: each flow worker owns one and calls it from its thread.

#include <memory>
#include <string_view>

#include <opencv2/core/mat.hpp>

#include "vvr/config/result.hpp"
#include "vvr/config/settings.hpp"

namespace vvr::pipeline {

class FlowEstimator {
  public:
    virtual ~FlowEstimator() = default;

    // Flow from `prev` to `next` (same size, CV_8UC1), anchored at `prev`'s
    // pixels (for `hs`, at the centre of the 2×2×2 cube whose corner is the
    // pixel: half a pixel right and down, midway in time; horn_schunck.hpp),
    // in pixels per frame: `flow` becomes CV_32FC2.
    virtual void compute(const cv::Mat& prev, const cv::Mat& next, cv::Mat& flow) = 0;
};

std::unique_ptr<FlowEstimator> make_flow_estimator(const config::FlowSettings& settings);

// "hs", "hs-pyramid", "dis", "farneback".
const char* to_string(config::FlowMethod method);
Result<config::FlowMethod> parse_flow_method(std::string_view name);

}  // namespace vvr::pipeline
