#pragma once

// The filters in front of optical flow (SPEC §2): scaling to the working
// resolution, Gaussian presmoothing, and the object field — moving and
// stationary, from the background model or |I − R| against a reference
// frame R — with an optional ignore mask (analysis/object_field.hpp).
//
// Thread: prepare() on any one thread; object_fields() in frame order on one
// thread (the object field is stateful).

#include <memory>
#include <optional>

#include <opencv2/core/mat.hpp>

#include "vvr/config/result.hpp"
#include "vvr/config/settings.hpp"
#include "vvr/pipeline/analysis/object_field.hpp"
#include "vvr/pipeline/source/frame.hpp"

namespace vvr::pipeline {

// A frame at the working resolution with what the flow workers need.
struct PreparedFrame {
    FramePtr frame;    // grey and colour at the working resolution
    cv::Mat smoothed;  // CV_8UC1, presmoothed grey
    cv::Mat moving;    // CV_8UC1 object fields, zero where ignored
    cv::Mat stationary;
    cv::Mat flow_input;  // smoothed or the object field, as FlowSettings::input says
};

using PreparedFramePtr = std::shared_ptr<const PreparedFrame>;

// The largest size that fits in max_width × max_height with the source's
// aspect ratio; never larger than the source (0 means no limit).
cv::Size working_size(cv::Size source, int max_width, int max_height);

class Preprocessor {
  public:
    // Loads the reference image and ignore mask, if configured; errors name
    // the file and the config key.
    static Result<Preprocessor> create(const config::PipelineSettings& settings,
                                       cv::Size source_size, double fps);

    cv::Size size() const { return size_; }
    // CV_8UC1 at size(), 255 where ignored, or empty
    const cv::Mat& ignore_mask() const { return object_field_->ignore_mask(); }

    // Frame must have the source size given to create(). process() is
    // prepare() and the object fields; the pipeline prepares frames on its
    // source thread and makes their fields on the bricker thread, in frame
    // order, unless the flow needs them first.
    PreparedFramePtr process(Frame frame);
    PreparedFramePtr prepare(Frame frame);                     // moving and stationary left empty
    ObjectMasks object_fields(const PreparedFrame& prepared);  // in frame order
    bool flow_needs_fields() const { return settings_.flow.input == config::FlowInput::object; }

  private:
    Preprocessor() = default;

    config::PipelineSettings settings_;
    cv::Size source_size_;
    cv::Size size_;
    std::optional<ObjectField> object_field_;  // set by create()
};

}  // namespace vvr::pipeline
