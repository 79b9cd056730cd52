#pragma once

// An adaptive Gaussian mixture per pixel (Zivkovic 2004, "Improved adaptive
// Gaussian mixture model for background subtraction"; the model of OpenCV's
// MOG2, with its defaults and its shadow test, Prati et al.), written for
// the object field's two models: the state is kept in planes of floats, one
// per mode and quantity, and eight pixels are classified and learnt at once
// (AVX2), with a short path for the common case of eight pixels that all fit
// their heaviest mode. OpenCV's implementation visits one pixel at a time and
// costs about twice as much on real footage (bench/background_bench.cpp:
// background/mixture-vtest against background/opencv-mog2-vtest); the masks
// are the same (tests/pipeline/analysis/gaussian_mixture_test.cpp).
//
// Each pixel keeps up to kModes modes (weight, mean colour, one variance),
// sorted by weight. A frame's colour x updates the first mode it fits
// (Mahalanobis distance² < var_threshold_gen · var) and decays the others;
// a colour no mode fits replaces the lightest mode. x is background when it
// fits (distance² < var_threshold · var) one of the modes whose weights, from
// the heaviest, sum to under background_ratio.
//
// Inputs: BGR CV_8UC3 frames of one size, in order. Outputs: CV_8UC1 masks,
// 255 foreground, 127 shadow (when detected), 0 background.
// Thread: one caller.

#include <vector>

#include <opencv2/core/mat.hpp>
#include <opencv2/video/background_segm.hpp>

namespace vvr::pipeline {

struct MixtureParams {
    float var_threshold = 16.0f;     // background test: distance² < this · var
    float var_threshold_gen = 9.0f;  // a sample fits a mode: distance² < this · var
    float background_ratio = 0.9f;   // the heaviest modes up to this total weight are background
    float complexity_reduction = 0.05f;  // a mode's weight decays by rate · this (prunes modes)
    float var_init = 15.0f;
    float var_min = 4.0f;
    float var_max = 75.0f;
    bool detect_shadows = true;
    float shadow_tau = 0.5f;  // a shadow darkens the background by at most this factor
};

// A cv::BackgroundSubtractor, so the background model holds it or OpenCV's
// own subtractors alike.
class GaussianMixture final : public cv::BackgroundSubtractor {
  public:
    static constexpr int kModes = 3;

    explicit GaussianMixture(MixtureParams params = {});

    // Classifies `image` (BGR CV_8UC3; a new size restarts the model) and
    // learns it at `learningRate` in [0, 1]; a negative rate is 1/n over the
    // first frames, as OpenCV's subtractors do, down to 1/500.
    void apply(cv::InputArray image, cv::OutputArray fgmask, double learningRate = -1) override;

    // Per pixel, the weighted mean of the background modes (BGR CV_8UC3).
    void getBackgroundImage(cv::OutputArray backgroundImage) const override;

    const MixtureParams& params() const { return params_; }

    // Whether this CPU runs the eight lanes natively (x86-64-v3: AVX2, FMA).
    // Elsewhere the same code runs at a few times OpenCV's MOG2's cost, and
    // OpenCV's is the better choice for the same model.
    static bool vectorised();

  private:
    MixtureParams params_;
    cv::Size size_;
    long long frames_ = 0;
    std::size_t count_ = 0;   // pixels
    std::size_t padded_ = 0;  // pixels rounded up to whole vectors
    // Planes of padded_ floats: weight, variance and mean (b, g, r) of each mode.
    std::vector<float> weight_[kModes];
    std::vector<float> var_[kModes];
    std::vector<float> mean_[kModes][3];
    std::vector<float> input_[3];     // the frame's channels, de-interleaved
    std::vector<std::uint8_t> mask_;  // padded_
};

}  // namespace vvr::pipeline
