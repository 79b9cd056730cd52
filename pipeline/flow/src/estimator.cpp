// The optical flow factory (SPEC §2): our Horn–Schunck, single scale and
// coarse-to-fine, and OpenCV's DIS and Farnebäck as references.

#include "vvr/pipeline/flow/estimator.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include <opencv2/core.hpp>
#include <opencv2/video/tracking.hpp>

#include "vvr/pipeline/flow/horn_schunck.hpp"

namespace vvr::pipeline {
namespace {

void check_frames(const cv::Mat& prev, const cv::Mat& next) {
    VVR_CHECK(!prev.empty() && prev.type() == CV_8UC1 && next.type() == CV_8UC1 &&
                  prev.size() == next.size(),
              "flow frames must be non-empty CV_8UC1 of one size");
}

// The paper's scheme: one scale, from zero flow (good for ~1 px/frame).
class HsEstimator final : public FlowEstimator {
  public:
    explicit HsEstimator(const config::FlowSettings& s) : workspace_(s.threads) {
        params_.alpha2 = s.alpha2;
        params_.iterations = s.iterations;
    }
    void compute(const cv::Mat& prev, const cv::Mat& next, cv::Mat& flow) override {
        check_frames(prev, next);
        horn_schunck(prev, next, flow, params_, workspace_);
    }

  private:
    HornSchunckParams params_;
    HornSchunckWorkspace workspace_;
};

class HsPyramidEstimator final : public FlowEstimator {
  public:
    explicit HsPyramidEstimator(const config::FlowSettings& s) : pyramid_(s.pyramid, s.threads) {}
    void compute(const cv::Mat& prev, const cv::Mat& next, cv::Mat& flow) override {
        check_frames(prev, next);
        pyramid_.compute(prev, next, flow);
    }

  private:
    HsPyramid pyramid_;
};

// OpenCV DIS at its MEDIUM preset, a reference only (never the default).
//
// Guarded against OpenCV 4.6 (PLATFORM.md): DIS picks its coarsest pyramid
// level from the frame size, min(round(log2(long side / 4p)),
// floor(log2(⌊short side / p⌋))) with patch size p = 8. Below MEDIUM's finest
// level (1) it throws for the smallest frames and otherwise re-chooses its
// levels from the width alone and keeps them as its new preset: frames 8–15
// rows high and 40 or more columns wide then read outside the pyramid and
// crash, and every later frame is computed with the changed preset. So
// frames are padded (replicated border, right and bottom) to a size whose
// coarsest level is at least the finest one, at least 16 px on the short
// side and 46 on the long one, and the flow is cropped back.
class DisEstimator final : public FlowEstimator {
  public:
    DisEstimator() : dis_(cv::DISOpticalFlow::create(cv::DISOpticalFlow::PRESET_MEDIUM)) {
        finest_scale_ = dis_->getFinestScale();
        patch_size_ = dis_->getPatchSize();
    }
    void compute(const cv::Mat& prev, const cv::Mat& next, cv::Mat& flow) override {
        check_frames(prev, next);
        const cv::Size size = prev.size();
        const cv::Size padded = dis_safe_size(size);
        // DIS takes a flow of the right size as its initial estimate; start
        // from zero every time, as the other methods do.
        if (padded == size) {
            flow.release();
            dis_->calc(prev, next, flow);
        } else {
            const int right = padded.width - size.width;
            const int bottom = padded.height - size.height;
            cv::copyMakeBorder(prev, prev_padded_, 0, bottom, 0, right, cv::BORDER_REPLICATE);
            cv::copyMakeBorder(next, next_padded_, 0, bottom, 0, right, cv::BORDER_REPLICATE);
            flow_padded_.release();
            dis_->calc(prev_padded_, next_padded_, flow_padded_);
            flow_padded_(cv::Rect({0, 0}, size)).copyTo(flow);
        }
        VVR_CHECK(dis_->getFinestScale() == finest_scale_ && dis_->getPatchSize() == patch_size_,
                  "DIS changed its preset: the frame size guard does not hold");
    }

  private:
    // OpenCV 4.6's choice of the coarsest level (dis_flow.cpp, calc()).
    int coarsest_scale(cv::Size s) const {
        const int long_side = std::max(s.width, s.height);
        const int short_side = std::min(s.width, s.height);
        return std::min(
            static_cast<int>(std::log(long_side / (4.0 * patch_size_)) / std::log(2.0) + 0.5),
            static_cast<int>(std::log(short_side / patch_size_) / std::log(2.0)));
    }
    cv::Size dis_safe_size(cv::Size s) const {
        if (coarsest_scale(s) >= finest_scale_) return s;
        // Short side: ⌊short / p⌋ ≥ 2^finest; long side: log2(long / 4p) ≥ finest − ½.
        const int min_short = patch_size_ << finest_scale_;
        const int min_long =
            static_cast<int>(std::ceil(4.0 * patch_size_ * std::pow(2.0, finest_scale_ - 0.5)));
        cv::Size padded(std::max(s.width, min_short), std::max(s.height, min_short));
        if (std::max(padded.width, padded.height) < min_long) padded.width = min_long;
        VVR_CHECK(coarsest_scale(padded) >= finest_scale_);
        return padded;
    }

    cv::Ptr<cv::DISOpticalFlow> dis_;
    int finest_scale_ = 0, patch_size_ = 0;  // MEDIUM's, kept by the guard
    cv::Mat prev_padded_, next_padded_, flow_padded_;
};

// OpenCV Farnebäck with the parameters of OpenCV's own sample: 3 levels at
// scale 0.5, 15 px window, 3 iterations, degree-5 polynomial with σ = 1.2.
class FarnebackEstimator final : public FlowEstimator {
  public:
    void compute(const cv::Mat& prev, const cv::Mat& next, cv::Mat& flow) override {
        check_frames(prev, next);
        cv::calcOpticalFlowFarneback(prev, next, flow, 0.5, 3, 15, 3, 5, 1.2, 0);
    }
};

}  // namespace

std::unique_ptr<FlowEstimator> make_flow_estimator(const config::FlowSettings& settings) {
    switch (settings.method) {
        case config::FlowMethod::hs:
            return std::make_unique<HsEstimator>(settings);
        case config::FlowMethod::hs_pyramid:
            return std::make_unique<HsPyramidEstimator>(settings);
        case config::FlowMethod::dis:
            return std::make_unique<DisEstimator>();
        case config::FlowMethod::farneback:
            return std::make_unique<FarnebackEstimator>();
    }
    VVR_CHECK(false, "unknown flow method");
    return nullptr;
}

const char* to_string(config::FlowMethod method) {
    switch (method) {
        case config::FlowMethod::hs:
            return "hs";
        case config::FlowMethod::hs_pyramid:
            return "hs-pyramid";
        case config::FlowMethod::dis:
            return "dis";
        case config::FlowMethod::farneback:
            return "farneback";
    }
    return "?";
}

Result<config::FlowMethod> parse_flow_method(std::string_view name) {
    for (const auto m : {config::FlowMethod::hs, config::FlowMethod::hs_pyramid,
                         config::FlowMethod::dis, config::FlowMethod::farneback}) {
        if (name == to_string(m)) return m;
    }
    return usage_error("unknown flow method \"" + std::string(name) +
                       "\" (expected hs, hs-pyramid, dis or farneback)");
}

}  // namespace vvr::pipeline
