#pragma once

// Deterministic synthetic scenes with exact ground truth (flow and stage per
// frame), for tests, benchmarks and the demo. A scene is a pure function of
// its parameters and the frame index: rendering frame t twice gives the same
// image, and frames may be rendered in any order.

#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <string_view>

#include <opencv2/core/mat.hpp>

#include "vvr/config/result.hpp"

namespace vvr::pipeline {

// What happens in the scene at a frame, for scoring event detection.
enum class Stage {
    empty,        // nothing in view but the static background
    entering,     // a figure is coming into view
    moving,       // a figure moves in view
    still,        // a figure is in view and does not move
    object_left,  // the figure has gone and left an object behind
    exiting,      // a figure is leaving the view
};

const char* to_string(Stage stage);

struct SceneParams {
    int width = 384;
    int height = 288;
    double fps = 25.0;
    double seconds = 0.0;      // 0: the scene's own default duration
    double noise = 0.0;        // standard deviation of additive Gaussian noise, grey levels
    std::uint64_t seed = 1;    // texture and noise
    // Scene-specific parameters (e.g. "vx", "vy" for translate, "omega" for rotate),
    // validated by the scene's factory.
    std::map<std::string, double> extra;
};

class SyntheticScene {
public:
    virtual ~SyntheticScene() = default;

    virtual std::string_view name() const = 0;
    const SceneParams& params() const { return params_; }
    std::int64_t frame_count() const { return frame_count_; }

    // Frame t (0 <= t < frame_count()) as BGR CV_8UC3, noise included.
    virtual void render(std::int64_t t, cv::Mat& bgr) const = 0;

    // True flow from frame t to frame t+1, anchored at frame t's pixels:
    // the point p of frame t is at p + flow(p) in frame t+1. CV_32FC2, pixels
    // per frame, zero where nothing moves. Pixels of t that are hidden in t+1
    // carry the motion of the surface they show.
    virtual void true_flow(std::int64_t t, cv::Mat& flow) const = 0;

    // Pixels where true_flow is meaningful for scoring (CV_8UC1, 255 = valid):
    // excludes pixels near occlusion boundaries and image borders.
    virtual void valid_mask(std::int64_t t, cv::Mat& mask) const = 0;

    virtual Stage stage(std::int64_t t) const = 0;

protected:
    SceneParams params_;
    std::int64_t frame_count_ = 0;
};

// Scene names: "left-box", "fall", "translate", "rotate".
Result<std::unique_ptr<SyntheticScene>> make_synthetic_scene(std::string_view name,
                                                              const SceneParams& params);

// Parses "NAME?key=value&..." (the part after "synthetic:"). Errors name the
// parameter and the spec.
Result<std::unique_ptr<SyntheticScene>> parse_synthetic_scene(std::string_view spec);

}  // namespace vvr::pipeline
