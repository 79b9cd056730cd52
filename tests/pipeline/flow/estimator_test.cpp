// Optical flow behind FlowEstimator (SPEC §2): names, the factory, and the
// accuracy of hs and hs-pyramid against exact ground truth (synthetic scenes
// and a natural-looking texture warped by a known smooth field).

#include "vvr/pipeline/flow/estimator.hpp"

#include <cmath>
#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "vvr/pipeline/flow/flow_io.hpp"
#include "vvr/pipeline/source/synthetic.hpp"

namespace vvr::pipeline {
namespace {

using config::FlowMethod;

// OpenCV's own thread pool (TBB here) is not instrumented for ThreadSanitizer
// and shows up as false races; our threads are what these tests exercise.
const bool kOpenCvSerial = (cv::setNumThreads(1), true);

// The pipeline presmooths frames before the flow (PipelineSettings::presmooth_sigma).
FlowPair presmoothed(FlowPair p) {
    cv::GaussianBlur(p.prev, p.prev, {0, 0}, 1.0, 0, cv::BORDER_REPLICATE);
    cv::GaussianBlur(p.next, p.next, {0, 0}, 1.0, 0, cv::BORDER_REPLICATE);
    return p;
}

FlowPair scene_pair(const std::string& name, const std::map<std::string, double>& extra,
                    cv::Size size = {384, 288}) {
    SceneParams params;
    params.width = size.width;
    params.height = size.height;
    params.extra = extra;
    auto scene = make_synthetic_scene(name, params);
    EXPECT_TRUE(scene.ok()) << (scene.ok() ? "" : scene.error().message);
    if (!scene.ok()) return {};
    return presmoothed(scene_flow_pair(**scene, 1));
}

// Translation at `speed` px/frame in a direction that is not a lattice one,
// so that no speed gives integer shifts.
FlowPair translation(double speed) {
    return scene_pair("translate", {{"vx", 0.866 * speed}, {"vy", 0.5 * speed}});
}

FlowPair warped_texture(double amplitude) {
    return presmoothed(warped_texture_pair({384, 288}, amplitude));
}

double run(FlowMethod method, const FlowPair& p, int threads = 1,
           const config::HsPyramidSettings& pyramid = {}) {
    config::FlowSettings s;
    s.method = method;
    s.threads = threads;
    s.pyramid = pyramid;
    cv::Mat flow;
    make_flow_estimator(s)->compute(p.prev, p.next, flow);
    EXPECT_EQ(flow.type(), CV_32FC2);
    EXPECT_EQ(flow.size(), p.truth.size());
    return mean_endpoint_error(flow, p.truth, p.valid);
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
    const FlowPair p = translation(1.0);
    for (const auto m :
         {FlowMethod::hs, FlowMethod::hs_pyramid, FlowMethod::dis, FlowMethod::farneback}) {
        EXPECT_LT(run(m, p), 0.25) << to_string(m);
    }
}

TEST(FlowEstimatorTest, OutputMatrixIsReused) {
    const FlowPair p = translation(0.5);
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
        const FlowPair p = translation(speed);
        const double pyramid = run(FlowMethod::hs_pyramid, p, 2);
        EXPECT_LT(pyramid, 0.05) << speed << " px/frame";
        if (speed >= 5.0) {
            EXPECT_LT(pyramid, 0.1 * run(FlowMethod::hs, p)) << speed << " px/frame";
        }
    }
}

TEST(FlowAccuracyTest, Rotation) {
    // Default: the rim of the disc moves 1 px/frame; then about 5.8 px/frame.
    const FlowPair slow = scene_pair("rotate", {});
    EXPECT_LT(run(FlowMethod::hs, slow), 0.05);
    EXPECT_LT(run(FlowMethod::hs_pyramid, slow), 0.05);
    const FlowPair fast = scene_pair("rotate", {{"omega", 0.05}});
    const double pyramid = run(FlowMethod::hs_pyramid, fast);
    EXPECT_LT(pyramid, 0.06);
    EXPECT_LT(pyramid, 0.25 * run(FlowMethod::hs, fast));
}

TEST(FlowAccuracyTest, WarpedNaturalTexture) {
    const FlowPair small = warped_texture(3.0);
    EXPECT_LT(run(FlowMethod::hs_pyramid, small), 0.1);
    const FlowPair large = warped_texture(8.0);
    const double pyramid = run(FlowMethod::hs_pyramid, large, 2);
    EXPECT_LT(pyramid, 0.15);
    EXPECT_LT(pyramid, 0.1 * run(FlowMethod::hs, large));
}

TEST(FlowEstimatorTest, ReferenceMethodsAtTheSizesTheySurvive) {
    // OpenCV 4.6's DIS fails at some sizes (PLATFORM.md): its accuracy is
    // checked here at a working resolution, the guard against those sizes in
    // DisIsGuardedAtSmallAndThinSizes.
    const FlowPair p = scene_pair("translate", {{"vx", 1.5}, {"vy", -0.5}}, {768, 576});
    EXPECT_LT(run(FlowMethod::dis, p), 0.2);
    // hs-pyramid solves the full size by default; solving at most 512 px wide
    // (here at 384×288) and upsampling is faster and less accurate.
    const double solved = run(FlowMethod::hs_pyramid, p, 0);  // threads = one per core
    EXPECT_LT(solved, 0.05);
    config::HsPyramidSettings capped;
    capped.max_size = 512;
    const double upsampled = run(FlowMethod::hs_pyramid, p, 0, capped);
    EXPECT_LT(upsampled, 0.12);
    EXPECT_LT(solved, upsampled);
}

// A smooth random texture of any size and the same moved by (dx, dy).
FlowPair moved_texture(cv::Size size, double dx, double dy) {
    cv::Mat noise(size, CV_32F);
    cv::RNG rng(static_cast<std::uint64_t>(size.width * 1000 + size.height));
    rng.fill(noise, cv::RNG::UNIFORM, 0.0, 255.0);
    cv::GaussianBlur(noise, noise, {0, 0}, 2.0, 0, cv::BORDER_REFLECT);
    cv::normalize(noise, noise, 10.0, 245.0, cv::NORM_MINMAX);
    FlowPair p;
    noise.convertTo(p.prev, CV_8U);
    const cv::Mat m = (cv::Mat_<double>(2, 3) << 1, 0, dx, 0, 1, dy);
    cv::Mat moved;
    cv::warpAffine(noise, moved, m, size, cv::INTER_LINEAR, cv::BORDER_REFLECT);
    moved.convertTo(p.next, CV_8U);
    return p;
}

// Unguarded, OpenCV 4.6's DIS throws on the smallest of these sizes, crashes
// on the 8–15 rows high and wide ones, and after any frame too small for its
// preset's levels computes every later frame with other levels. The estimator
// pads such frames: each gives a finite flow of its own size, and a working
// resolution pair gives the same flow before and after them.
TEST(FlowEstimatorTest, DisIsGuardedAtSmallAndThinSizes) {
    config::FlowSettings s;
    s.method = FlowMethod::dis;
    auto estimator = make_flow_estimator(s);
    const FlowPair working = translation(1.0);
    cv::Mat before;
    estimator->compute(working.prev, working.next, before);
    const std::vector<cv::Size> sizes = {{1, 1},   {5, 3},   {11, 11},  {20, 20},
                                         {40, 8},  {60, 10}, {100, 15}, {15, 100},
                                         {45, 16}, {47, 13}, {200, 9},  {30, 45}};
    for (const cv::Size size : sizes) {
        SCOPED_TRACE(std::to_string(size.width) + "x" + std::to_string(size.height));
        const FlowPair p = moved_texture(size, 0.8, -0.4);
        cv::Mat flow;
        estimator->compute(p.prev, p.next, flow);
        ASSERT_EQ(flow.type(), CV_32FC2);
        ASSERT_EQ(flow.size(), size);
        EXPECT_TRUE(cv::checkRange(flow, true, nullptr, -50.0, 50.0));
        // A fresh estimator agrees: the guard does not depend on what came before.
        cv::Mat fresh;
        make_flow_estimator(s)->compute(p.prev, p.next, fresh);
        EXPECT_EQ(cv::norm(flow, fresh, cv::NORM_INF), 0.0);
    }
    // Where a padded frame still has texture to follow, the motion is found.
    const FlowPair thin = moved_texture({200, 12}, 0.8, 0.0);
    cv::Mat flow;
    estimator->compute(thin.prev, thin.next, flow);
    EXPECT_NEAR(cv::mean(flow(cv::Rect(20, 0, 160, 12)))[0], 0.8, 0.2);
    cv::Mat after;
    estimator->compute(working.prev, working.next, after);
    EXPECT_EQ(cv::norm(before, after, cv::NORM_INF), 0.0);
}

// --- The harder proxies: what real pairs have and the smooth ones lack ------

FlowPair layered(cv::Size size = {384, 288}) {
    LayeredPairParams params;
    const double k = size.width / 384.0;
    params.amplitude *= k;
    params.shift *= k;
    params.square_shift *= k;
    return layered_texture_pair(size, params);
}

// The generator's truth and valid mask: where valid, prev's pixel is found in
// next at p + truth(p) (up to the cubic resampling and rounding); the mask
// leaves out the pixels that next no longer shows, where that fails.
TEST(SyntheticPairsTest, LayeredTruthHoldsOnValidPixelsAndOcclusionsAreExcluded) {
    const FlowPair p = layered();
    cv::Mat map(p.truth.size(), CV_32FC2);
    for (int y = 0; y < map.rows; ++y) {
        for (int x = 0; x < map.cols; ++x) {
            const auto f = p.truth.at<cv::Vec2f>(y, x);
            map.at<cv::Vec2f>(y, x) = {static_cast<float>(x) + f[0], static_cast<float>(y) + f[1]};
        }
    }
    cv::Mat next_f, prev_f, back;
    p.next.convertTo(next_f, CV_32F);
    p.prev.convertTo(prev_f, CV_32F);
    cv::remap(next_f, back, map, cv::noArray(), cv::INTER_LINEAR, cv::BORDER_REPLICATE);
    const cv::Mat error = cv::abs(back - prev_f);
    EXPECT_LT(cv::mean(error, p.valid)[0], 0.6);
    // Away from the border, what is left out (outlines and the pixels that
    // next no longer shows) is where the truth does not explain next.
    const cv::Rect inner(8, 8, map.cols - 16, map.rows - 16);
    const cv::Mat left_out = (p.valid == 0)(inner);
    const double left_out_error = cv::mean(error(inner), left_out)[0];
    EXPECT_GT(left_out_error, 4.0);
    // Most of the frame is scored.
    EXPECT_GT(cv::countNonZero(p.valid), static_cast<int>(map.total() / 2));
}

TEST(FlowAccuracyTest, PyramidAtMotionBoundariesAndOcclusions) {
    const FlowPair p = presmoothed(layered());
    const double pyramid = run(FlowMethod::hs_pyramid, p);
    EXPECT_LT(pyramid, 0.45);
    // The robust terms and the wide median are what make the difference:
    // the plain coarse-to-fine scheme smears the boundaries.
    config::HsPyramidSettings plain;
    plain.highpass_sigma = 0.0f;
    plain.data_eps = plain.edge_kappa = plain.flow_eps = 0.0f;
    plain.wide_median = 0;
    plain.alpha2 = 40.0f;
    plain.finest_alpha2 = 300.0f;
    EXPECT_LT(pyramid, 0.8 * run(FlowMethod::hs_pyramid, p, 1, plain));
}

TEST(FlowAccuracyTest, PyramidWithNoiseAndBrightnessChange) {
    // next = 1.03 · T + 4 and noise of 2 grey levels: brightness constancy no
    // longer holds on the frames, only on their high-passed versions.
    const FlowPair p = presmoothed(degraded(warped_texture_pair({384, 288}, 3.0), 2.0, 1.03, 4.0));
    const double pyramid = run(FlowMethod::hs_pyramid, p);
    EXPECT_LT(pyramid, 0.15);
    config::HsPyramidSettings no_highpass;
    no_highpass.highpass_sigma = 0.0f;
    EXPECT_GT(run(FlowMethod::hs_pyramid, p, 1, no_highpass), 3.0 * pyramid);
    // All of it at once: layers, occlusions, noise of 3 grey levels, brightness.
    const FlowPair hard = presmoothed(degraded(layered(), 3.0, 1.03, 4.0));
    EXPECT_LT(run(FlowMethod::hs_pyramid, hard, 2), 0.6);
}

}  // namespace
}  // namespace vvr::pipeline
