// Optical flow behind FlowEstimator (SPEC §2): names, the factory, and the
// accuracy of hs and hs-pyramid against exact ground truth (synthetic scenes
// and a natural-looking texture warped by a known smooth field).

#include "vvr/pipeline/flow.hpp"

#include <cmath>
#include <map>
#include <memory>
#include <string>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "vvr/pipeline/synthetic.hpp"

namespace vvr::pipeline {
namespace {

using config::FlowMethod;

// OpenCV's own thread pool (TBB here) is not instrumented for ThreadSanitizer
// and shows up as false races; our threads are what these tests exercise.
const bool kOpenCvSerial = (cv::setNumThreads(1), true);

struct Pair {
    cv::Mat prev, next;  // CV_8UC1
    cv::Mat truth;       // CV_32FC2
    cv::Mat valid;       // CV_8UC1
};

// The pipeline presmooths frames before the flow (PipelineSettings::presmooth_sigma).
void presmooth(Pair& p) {
    cv::GaussianBlur(p.prev, p.prev, {0, 0}, 1.0, 0, cv::BORDER_REPLICATE);
    cv::GaussianBlur(p.next, p.next, {0, 0}, 1.0, 0, cv::BORDER_REPLICATE);
}

cv::Mat grey(const cv::Mat& bgr) {
    cv::Mat g;
    cv::cvtColor(bgr, g, cv::COLOR_BGR2GRAY);
    return g;
}

Pair scene_pair(const std::string& name, const std::map<std::string, double>& extra,
                cv::Size size = {384, 288}) {
    SceneParams params;
    params.width = size.width;
    params.height = size.height;
    params.extra = extra;
    auto scene = make_synthetic_scene(name, params);
    EXPECT_TRUE(scene.ok()) << (scene.ok() ? "" : scene.error().message);
    Pair p;
    if (!scene.ok()) return p;
    cv::Mat bgr;
    (*scene)->render(1, bgr);
    p.prev = grey(bgr);
    (*scene)->render(2, bgr);
    p.next = grey(bgr);
    (*scene)->true_flow(1, p.truth);
    (*scene)->valid_mask(1, p.valid);
    presmooth(p);
    return p;
}

// Translation at `speed` px/frame in a direction that is not a lattice one,
// so that no speed gives integer shifts.
Pair translation(double speed) {
    return scene_pair("translate", {{"vx", 0.866 * speed}, {"vy", 0.5 * speed}});
}

// A natural-looking texture (1/f-like blurred noise plus soft-edged patches)
// and prev(p) = T(p + w(p)), next = T: the flow from prev to next is exactly
// the smooth field w, up to `amplitude` px/frame.
Pair warped_texture(double amplitude, cv::Size size = {384, 288}) {
    cv::RNG rng(7);
    cv::Mat t = cv::Mat::zeros(size, CV_32F);
    for (int octave = 0; octave < 6; ++octave) {
        cv::Mat n(size, CV_32F);
        rng.fill(n, cv::RNG::NORMAL, 0.0, 1.0);
        cv::GaussianBlur(n, n, {0, 0}, std::pow(2.0, octave), 0, cv::BORDER_REFLECT);
        cv::Scalar mean, sd;
        cv::meanStdDev(n, mean, sd);
        t += n * (std::pow(1.6, octave) / sd[0]);
    }
    cv::Scalar mean, sd;
    cv::meanStdDev(t, mean, sd);
    t = (t - mean[0]) * (25.0 / sd[0]);
    cv::Mat patches = cv::Mat::zeros(size, CV_32F);
    for (int i = 0; i < 25; ++i) {
        const cv::Point c(rng.uniform(0, size.width), rng.uniform(0, size.height));
        const int r = rng.uniform(8, size.width / 8);
        const float v = rng.uniform(-50.f, 50.f);
        if (i % 2) {
            cv::circle(patches, c, r, v, cv::FILLED, cv::LINE_AA);
        } else {
            cv::rectangle(patches, cv::Rect(c.x - r, c.y - r / 2, 2 * r, r), v, cv::FILLED);
        }
    }
    cv::GaussianBlur(patches, patches, {0, 0}, 1.0);
    t += patches + 128.0;

    Pair p;
    p.truth.create(size, CV_32FC2);
    cv::Mat map(size, CV_32FC2);
    for (int y = 0; y < size.height; ++y) {
        for (int x = 0; x < size.width; ++x) {
            const double X = (x - size.width / 2.0) / size.width;
            const double Y = (y - size.height / 2.0) / size.height;
            const double u = amplitude * (0.6 * std::sin(2 * CV_PI * (0.7 * X + 0.3 * Y) + 0.4) +
                                          0.4 * std::cos(2 * CV_PI * 1.3 * Y));
            const double v = amplitude * (0.5 * std::cos(2 * CV_PI * (0.5 * X - 0.8 * Y) + 1.1) +
                                          0.5 * std::sin(2 * CV_PI * 1.1 * X));
            p.truth.at<cv::Vec2f>(y, x) = {static_cast<float>(u), static_cast<float>(v)};
            map.at<cv::Vec2f>(y, x) = {static_cast<float>(x + u), static_cast<float>(y + v)};
        }
    }
    cv::Mat warped;
    cv::remap(t, warped, map, cv::noArray(), cv::INTER_CUBIC, cv::BORDER_REFLECT);
    warped.convertTo(p.prev, CV_8U);
    t.convertTo(p.next, CV_8U);
    // Valid: away from the border, and the target inside the image.
    p.valid = cv::Mat::zeros(size, CV_8U);
    const int margin = static_cast<int>(std::ceil(amplitude)) + 4;
    for (int y = margin; y < size.height - margin; ++y) {
        for (int x = margin; x < size.width - margin; ++x) {
            const auto f = p.truth.at<cv::Vec2f>(y, x);
            if (x + f[0] >= 2 && x + f[0] <= size.width - 3 && y + f[1] >= 2 &&
                y + f[1] <= size.height - 3) {
                p.valid.at<std::uint8_t>(y, x) = 255;
            }
        }
    }
    presmooth(p);
    return p;
}

// Mean endpoint error over the valid pixels.
double epe(const cv::Mat& flow, const Pair& p) {
    EXPECT_EQ(flow.type(), CV_32FC2);
    EXPECT_EQ(flow.size(), p.truth.size());
    cv::Mat d = flow - p.truth;
    cv::Mat channels[2];
    cv::split(d, channels);
    cv::Mat mag;
    cv::magnitude(channels[0], channels[1], mag);
    return cv::mean(mag, p.valid)[0];
}

double run(FlowMethod method, const Pair& p, int threads = 1) {
    config::FlowSettings s;
    s.method = method;
    s.threads = threads;
    cv::Mat flow;
    make_flow_estimator(s)->compute(p.prev, p.next, flow);
    return epe(flow, p);
}

TEST(FlowMethodTest, NamesRoundTrip) {
    for (const auto m :
         {FlowMethod::hs, FlowMethod::hs_pyramid, FlowMethod::dis, FlowMethod::farneback}) {
        auto parsed = parse_flow_method(to_string(m));
        ASSERT_TRUE(parsed.ok());
        EXPECT_EQ(*parsed, m);
    }
    EXPECT_STREQ(to_string(FlowMethod::hs_pyramid), "hs-pyramid");
    auto bad = parse_flow_method("lucas-kanade");
    ASSERT_FALSE(bad.ok());
    EXPECT_EQ(bad.error().kind, ErrorKind::usage);
    EXPECT_NE(bad.error().message.find("lucas-kanade"), std::string::npos);
    EXPECT_NE(bad.error().message.find("hs-pyramid"), std::string::npos);
}

// Every method measures motion from prev to next (not the reverse) in pixels.
TEST(FlowEstimatorTest, AllMethodsAgreeOnDirectionAndUnits) {
    const Pair p = translation(1.0);
    for (const auto m :
         {FlowMethod::hs, FlowMethod::hs_pyramid, FlowMethod::dis, FlowMethod::farneback}) {
        EXPECT_LT(run(m, p), 0.25) << to_string(m);
    }
}

TEST(FlowEstimatorTest, OutputMatrixIsReused) {
    const Pair p = translation(0.5);
    config::FlowSettings s;
    auto estimator = make_flow_estimator(s);
    cv::Mat flow;
    estimator->compute(p.prev, p.next, flow);
    const uchar* data = flow.data;
    estimator->compute(p.next, p.prev, flow);
    EXPECT_EQ(flow.data, data);
    // prev and next swapped: the motion reverses.
    EXPECT_LT(cv::mean(flow, p.valid)[0], -0.3);
}

// Single scale (the paper's scheme) is good for motions up to about a pixel.
TEST(FlowAccuracyTest, HornSchunckSmallTranslations) {
    EXPECT_LT(run(FlowMethod::hs, translation(0.25)), 0.05);
    EXPECT_LT(run(FlowMethod::hs, translation(0.5)), 0.07);
    EXPECT_LT(run(FlowMethod::hs, translation(1.0)), 0.15);
    // and then it breaks down.
    EXPECT_GT(run(FlowMethod::hs, translation(5.0)), 1.0);
}

TEST(FlowAccuracyTest, PyramidTranslations) {
    for (const double speed : {0.25, 0.5, 1.0, 2.0, 5.0, 10.0}) {
        const Pair p = translation(speed);
        const double pyramid = run(FlowMethod::hs_pyramid, p, 2);
        EXPECT_LT(pyramid, 0.05) << speed << " px/frame";
        if (speed >= 5.0) {
            EXPECT_LT(pyramid, 0.1 * run(FlowMethod::hs, p)) << speed << " px/frame";
        }
    }
}

TEST(FlowAccuracyTest, Rotation) {
    // Default: the rim of the disc moves 1 px/frame; then about 5.8 px/frame.
    const Pair slow = scene_pair("rotate", {});
    EXPECT_LT(run(FlowMethod::hs, slow), 0.05);
    EXPECT_LT(run(FlowMethod::hs_pyramid, slow), 0.05);
    const Pair fast = scene_pair("rotate", {{"omega", 0.05}});
    const double pyramid = run(FlowMethod::hs_pyramid, fast);
    EXPECT_LT(pyramid, 0.06);
    EXPECT_LT(pyramid, 0.25 * run(FlowMethod::hs, fast));
}

TEST(FlowAccuracyTest, WarpedNaturalTexture) {
    const Pair small = warped_texture(3.0);
    EXPECT_LT(run(FlowMethod::hs_pyramid, small), 0.1);
    const Pair large = warped_texture(8.0);
    const double pyramid = run(FlowMethod::hs_pyramid, large, 2);
    EXPECT_LT(pyramid, 0.15);
    EXPECT_LT(pyramid, 0.1 * run(FlowMethod::hs, large));
}

TEST(FlowEstimatorTest, ReferenceMethodsAtTheSizesTheySurvive) {
    // OpenCV 4.6's DIS can read out of bounds at some sizes (PLATFORM.md):
    // only the working resolutions are used here.
    const Pair p = scene_pair("translate", {{"vx", 1.5}, {"vy", -0.5}}, {768, 576});
    EXPECT_LT(run(FlowMethod::dis, p), 0.2);
    EXPECT_LT(run(FlowMethod::hs_pyramid, p, 0), 0.05);  // threads = one per core
}

}  // namespace
}  // namespace vvr::pipeline
