#pragma once

// The object field |I − R| (SPEC §2): each frame's difference to a reference
// frame R of the scene without its objects, with an optional ignore mask.
// R is the stream's first frame, a given empty-scene image, or a running
// average that forgets slowly.
//
// Inputs: presmoothed grey frames (CV_8UC1) at the working resolution, in
// frame order. Outputs: the field, CV_8UC1 at the same size.
// Thread: one caller, in frame order (the first-frame and running-average
// references are stateful).

#include <opencv2/core/mat.hpp>

#include "vvr/config/result.hpp"
#include "vvr/config/settings.hpp"

namespace vvr::pipeline {

class ObjectField {
  public:
    // Loads the reference image and ignore mask, if configured, scaled to
    // `size`; errors name the file and the config key. The reference image
    // gets the presmoothing of the frames it is compared with.
    static Result<ObjectField> create(const config::ObjectFieldSettings& settings,
                                      float presmooth_sigma, cv::Size size);

    cv::Size size() const { return size_; }
    const cv::Mat& ignore_mask() const { return ignore_; }  // CV_8UC1, 255 where ignored, or empty

    // |smoothed − R|, zero where ignored; takes R from the first frame in
    // first-frame mode and moves R towards the frame in running-average mode.
    cv::Mat update(const cv::Mat& smoothed);

  private:
    ObjectField() = default;

    config::ObjectFieldSettings settings_;
    cv::Size size_;
    cv::Mat ignore_;     // CV_8UC1, 255 where ignored
    cv::Mat reference_;  // CV_32FC1 reference R; empty until the first frame for first_frame mode
    cv::Mat scratch_;    // CV_32FC1
};

}  // namespace vvr::pipeline
