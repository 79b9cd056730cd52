#pragma once

// The object field (SPEC §2) as two per-frame fields, moving and stationary,
// with an optional ignore mask. By default they come from the adaptive
// background model of real footage (background_model.hpp). The paper's
// |I − R| — each frame's difference to a reference frame R of the scene
// without its objects: the stream's first frame, a given empty-scene image,
// or a running average that forgets slowly — stays as an option; it is the
// moving field then, and nothing is stationary.
//
// Inputs: presmoothed grey frames (CV_8UC1) and colour frames (CV_8UC3) at
// the working resolution, in frame order. Outputs: CV_8UC1 at the same size.
// Thread: one caller, in frame order (every mode but "image" is stateful).

#include <optional>

#include <opencv2/core/mat.hpp>

#include "vvr/config/result.hpp"
#include "vvr/config/settings.hpp"
#include "vvr/pipeline/analysis/background_model.hpp"

namespace vvr::pipeline {

class ObjectField {
  public:
    // Loads the reference image and ignore mask, if configured, scaled to
    // `size`; errors name the file and the config key. The reference image
    // gets the presmoothing of the frames it is compared with. fps turns the
    // background model's seconds into frames.
    static Result<ObjectField> create(const config::ObjectFieldSettings& settings,
                                      float presmooth_sigma, cv::Size size, double fps);

    cv::Size size() const { return size_; }
    const cv::Mat& ignore_mask() const { return ignore_; }  // CV_8UC1, 255 where ignored, or empty

    // The frame's fields, zero where ignored. Reference modes: moving =
    // |smoothed − R| (R taken from the first frame in first-frame mode, moved
    // towards the frame in running-average mode), stationary all zero.
    ObjectMasks update(const cv::Mat& smoothed, const cv::Mat& colour);

  private:
    ObjectField() = default;

    config::ObjectFieldSettings settings_;
    cv::Size size_;
    cv::Mat ignore_;     // CV_8UC1, 255 where ignored
    cv::Mat reference_;  // CV_32FC1 reference R; empty until the first frame for first_frame mode
    cv::Mat scratch_;    // CV_32FC1
    cv::Mat nothing_;    // CV_8UC1 zeros: the stationary field of the reference modes
    std::optional<BackgroundModel> background_;  // ReferenceMode::background
};

}  // namespace vvr::pipeline
