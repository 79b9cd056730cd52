// The optical flow factory (SPEC §2): our Horn–Schunck, single scale and
// coarse-to-fine, and OpenCV's DIS and Farnebäck as references.

#include "vvr/pipeline/flow.hpp"

#include <string>

#include <opencv2/core.hpp>
#include <opencv2/video/tracking.hpp>

#include "vvr/pipeline/horn_schunck.hpp"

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

// OpenCV DIS at its MEDIUM preset. A reference only: OpenCV 4.6's DIS can
// read out of bounds at some image sizes (PLATFORM.md), so it is never the default.
class DisEstimator final : public FlowEstimator {
  public:
    DisEstimator() : dis_(cv::DISOpticalFlow::create(cv::DISOpticalFlow::PRESET_MEDIUM)) {}
    void compute(const cv::Mat& prev, const cv::Mat& next, cv::Mat& flow) override {
        check_frames(prev, next);
        // DIS takes a flow of the right size as its initial estimate; start
        // from zero every time, as the other methods do.
        flow.release();
        dis_->calc(prev, next, flow);
    }

  private:
    cv::Ptr<cv::DISOpticalFlow> dis_;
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
