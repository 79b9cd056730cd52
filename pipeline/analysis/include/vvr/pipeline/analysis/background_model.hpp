#pragma once

// The object field of real footage (SPEC §2, adapted): no camera gives an
// empty-scene reference, so two adaptive per-pixel background models
// (GaussianMixture, MOG2's model, or OpenCV's KNN) learn the scene while
// people move through it, at two rates:
//   short model: takes in a thing that stays still after short_history_s;
//   long model:  after long_history_s (minutes).
// A pixel that differs from the long model is an object. If it has for
// stationary_after_s and the short model has taken it in, it is
// stationary — a bag put down, a parked car, or the place where something
// that used to be there is gone; otherwise it is moving. A pixel only the
// short model calls foreground is the short model's own ghost (an object
// that left after it was taken in) and is background.
//
// Real cameras also change brightness as a whole (lights, auto exposure,
// clouds): each frame is first mapped onto the background's brightness by a
// robust affine fit I ≈ a·B + b over background pixels, so a global change
// never becomes foreground.
//
// What is in view from the first frame is the scene: there is no other
// evidence. A place that changes within 2 · stationary_after_s of the start
// and turns still (the frame stops changing there, or the short model takes
// it in) is judged: if the long model's view of it differs more across its
// outline than the frame does (boundary_contrast), what was there from the
// start has gone (a person who stood there when the stream began), and it is
// a ghost — background until the long model learns the place. A thing put
// down (or someone lying on a textured floor) differs from its surroundings
// in the frame and stays; a thing taken away later than that is a removed
// object, stationary.
//
// Both fields are cleaned: a morphological opening and closing, blobs under
// min_blob_area removed, the ignore mask cleared.
//
// Inputs: colour (BGR CV_8UC3) and grey (CV_8UC1) frames at the working
// resolution, in frame order. Outputs: two CV_8UC1 masks, 0 or 255.
// Thread: one caller, in frame order.

#include <cstdint>

#include <opencv2/core/mat.hpp>
#include <opencv2/video/background_segm.hpp>

#include "vvr/config/result.hpp"
#include "vvr/config/settings.hpp"

namespace vvr::pipeline {

// A frame's object fields, CV_8UC1 at the working resolution.
struct ObjectMasks {
    cv::Mat moving;      // what moves (or has not been still for stationary_after_s)
    cv::Mat stationary;  // what stopped, or where something that was there is gone
};

// The brightness model of one frame: I ≈ gain · B + offset.
struct LightingFit {
    double gain = 1.0;
    double offset = 0.0;
    int samples = 0;  // background pixels the fit used
};

// Fits I ≈ gain · B + offset over the pixels of a sampling grid (every
// `step`-th pixel) where `exclude` is zero (or everywhere if it is empty),
// robust to the foreground: a median offset first, then least squares over
// the pixels that agree with it, twice. grey: CV_8UC1; background: CV_32FC1.
LightingFit fit_lighting(const cv::Mat& grey, const cv::Mat& background, const cv::Mat& exclude,
                         int step = 4);

// The frame with its masks over it, as a motion tuner shows them: moving
// orange, stationary blue, half opaque, each outlined. BGR CV_8UC3 of the
// frame's size; the masks are scaled to it.
cv::Mat overlay_masks(const cv::Mat& bgr, const cv::Mat& moving, const cv::Mat& stationary);

// Mean gradient magnitude (Sobel) of a grey image over a mask: how much edge
// there is along an outline (a thing's edges tell it is there).
double edge_energy(const cv::Mat& grey, const cv::Mat& mask);
// How much a grey image's two sides of a 0/255 blob's outline differ, over
// the band: the mean of |local mean inside − local mean outside| (each side
// averaged on its own, σ = 3 px). A thing differs from its surroundings; a
// place that only shows more of the surroundings (a textured floor where
// someone stood) does not, however much texture it has.
double boundary_contrast(const cv::Mat& grey, const cv::Mat& blob, const cv::Mat& band);
// The band `px` pixels either side of a 0/255 blob's outline.
cv::Mat outline_band(const cv::Mat& blob, int px);

// Cleans a 0/255 mask in place: opening, closing, then blobs under min_area
// (8-connected) removed.
void clean_mask(cv::Mat& mask, int min_area);

// A 0/255 mask scaled up to `size` as bilinear interpolation and a
// threshold at half would (a 2 × 2 block per pixel at exactly twice the size).
void upscale_mask(const cv::Mat& small, cv::Mat& out, cv::Size size);

class BackgroundModel {
  public:
    // Settings are ObjectFieldSettings' background keys (validated by the
    // config reader); fps turns their seconds into frames.
    static Result<BackgroundModel> create(const config::ObjectFieldSettings& settings,
                                          cv::Size size, double fps);

    // Learns the frame and returns its masks; `ignore` (CV_8UC1, 255 where
    // ignored, or empty) is cleared in both.
    ObjectMasks update(const cv::Mat& colour, const cv::Mat& grey, const cv::Mat& ignore);

    // Per-frame learning rates, for a frame number n from 0.
    double short_rate(std::int64_t n) const { return rate(n, short_alpha_); }
    double long_rate(std::int64_t n) const { return rate(n, long_alpha_); }
    const LightingFit& last_fit() const { return fit_; }
    std::int64_t frames() const { return frames_; }

  private:
    BackgroundModel() = default;

    double rate(std::int64_t n, double alpha) const;
    ObjectMasks update_at_model_size(const cv::Mat& colour, const cv::Mat& grey,
                                     const cv::Mat& ignore);
    // Judges the candidates that changed early (in `early`): ghosts of
    // what was in view from the start, or things put there. `long_fg`:
    // the long model's.
    void judge_start_changes(const cv::Mat& early, const cv::Mat& grey, const cv::Mat& long_fg);

    // The models learn fast for this long at the start, to settle their
    // variances; longer, and whatever stays still in a short clip's first
    // seconds (a person who falls) would be taken in.
    static constexpr double kWarmUpSeconds = 1.0;
    // Changes within this many stationary_after_s of the start are judged.
    static constexpr double kStartSpan = 2.0;
    // Frames of agreement with the long model before a pixel is background again.
    static constexpr std::uint8_t kCalmFrames = 12;
    // A pixel whose grey level changed by at most kStillChange for
    // kStillFrames frames is still: foreground there is judged without
    // waiting for the short model to take it in.
    static constexpr int kStillChange = 6;
    static constexpr int kStillFrames = 12;
    static constexpr std::uint8_t kRejudgeFrames = 25;
    cv::Mat foreground(cv::BackgroundSubtractor& model, const cv::Mat& colour, double rate);

    config::ObjectFieldSettings settings_;
    cv::Size out_size_;         // the working size: frames in, masks out
    cv::Size size_;             // the models' (model_scale of it)
    int min_area_ = 1;          // min_blob_area at the models' size
    double short_alpha_ = 0.0;  // per frame, after the start
    double long_alpha_ = 0.0;
    std::int64_t warm_up_frames_ = 0;
    std::int64_t stationary_frames_ = 0;
    cv::Ptr<cv::BackgroundSubtractor> short_;
    cv::Ptr<cv::BackgroundSubtractor> long_;
    cv::Mat brightness_;  // CV_32FC1: the background's grey levels, for the lighting fit
    cv::Mat since_;       // CV_32SC1: frame the long model began to call a pixel foreground, or -1
    cv::Mat judged_;      // CV_8UC1: frames until an early change judged no ghost is judged again
    cv::Mat ghost_;       // CV_8UC1: ghosts of the start, background until the long model learns
    cv::Mat unchanged_;   // CV_8UC1: frames the grey level has hardly changed, to 255
    cv::Mat last_grey_;   // CV_8UC1: the last frame, at the background's brightness
    cv::Mat real_;        // CV_8UC1: early changes judged no ghost (at least once)
    cv::Mat calm_;  // CV_8UC1: frames the long model has called a pixel background, to kCalmFrames
    std::int64_t start_frames_ = 0;
    cv::Mat previous_;    // CV_8UC1: the last frame's long-model foreground
    cv::Mat normalised_;  // scratch
    std::int64_t frames_ = 0;
    LightingFit fit_;
};

}  // namespace vvr::pipeline
