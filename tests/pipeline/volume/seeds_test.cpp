#include <gtest/gtest.h>

#include <cmath>
#include <set>

#include "vvr/pipeline/volume/seeds.hpp"

namespace vvr::pipeline {
namespace {

// A flow field whose magnitude at (x, y) is x + y/1000: unique magnitudes, so
// the order of seeds is fully determined by position.
cv::Mat ramp_flow(int width, int height) {
    cv::Mat flow(height, width, CV_32FC2);
    for (int y = 0; y < height; ++y) {
        for (int x = 0; x < width; ++x) {
            const float m = static_cast<float>(x) + static_cast<float>(y) / 1000.0f;
            flow.at<cv::Vec2f>(y, x) = {m * 0.6f, -m * 0.8f};
        }
    }
    return flow;
}

config::SeedSettings settings(int grid, float min_flow) {
    config::SeedSettings s;
    s.grid = grid;
    s.min_flow = min_flow;
    return s;
}

TEST(Seeds, OnlyGridPointsAboveThresholdAreEligible) {
    const cv::Mat flow = ramp_flow(64, 48);
    const auto seeds = generate_seeds(flow, settings(8, 20.0f));
    // Grid x = 4, 12, ..., 60 and y = 4, 12, ..., 44; magnitude ≈ x, so x >= 20 passes.
    std::set<int> xs;
    std::set<int> ys;
    for (const Seed& s : seeds) {
        EXPECT_EQ(s.x % 8, 4);
        EXPECT_EQ(s.y % 8, 4);
        EXPECT_GE(s.magnitude, 20.0f);
        EXPECT_NEAR(s.magnitude, std::hypot(s.u, s.v), 1e-4);
        EXPECT_FLOAT_EQ(s.u, flow.at<cv::Vec2f>(s.y, s.x)[0]);
        xs.insert(s.x);
        ys.insert(s.y);
    }
    EXPECT_EQ(xs, (std::set<int>{20, 28, 36, 44, 52, 60}));
    EXPECT_EQ(ys.size(), 6u);
    EXPECT_EQ(seeds.size(), 36u);
}

TEST(Seeds, ThresholdIsInclusiveAndRejectsStillAndNaN) {
    cv::Mat flow = cv::Mat::zeros(16, 16, CV_32FC2);
    flow.at<cv::Vec2f>(0, 0) = {0.5f, 0.0f};   // exactly τ: eligible
    flow.at<cv::Vec2f>(0, 1) = {0.0f, 0.49f};  // below τ
    flow.at<cv::Vec2f>(1, 0) = {NAN, 1.0f};    // invalid flow never seeds
    const auto seeds = generate_seeds(flow, settings(1, 0.5f));
    ASSERT_EQ(seeds.size(), 1u);
    EXPECT_EQ(seeds[0].x, 0);
    EXPECT_EQ(seeds[0].y, 0);
    EXPECT_TRUE(generate_seeds(cv::Mat::zeros(16, 16, CV_32FC2), settings(1, 0.1f)).empty());
}

TEST(Seeds, SortedByMagnitudeDescendingTiesInRasterOrder) {
    cv::Mat flow = cv::Mat::zeros(8, 8, CV_32FC2);
    flow.at<cv::Vec2f>(5, 5) = {3.0f, 0.0f};
    flow.at<cv::Vec2f>(1, 6) = {0.0f, 2.0f};
    flow.at<cv::Vec2f>(1, 2) = {2.0f, 0.0f};  // ties with (6,1): comes first in raster order
    flow.at<cv::Vec2f>(7, 0) = {0.0f, -5.0f};
    const auto seeds = generate_seeds(flow, settings(1, 1.0f));
    ASSERT_EQ(seeds.size(), 4u);
    EXPECT_EQ(seeds[0].x, 0);
    EXPECT_EQ(seeds[0].y, 7);
    EXPECT_EQ(seeds[1].x, 5);
    EXPECT_EQ(seeds[2].x, 2);
    EXPECT_EQ(seeds[2].y, 1);
    EXPECT_EQ(seeds[3].x, 6);
    EXPECT_EQ(seeds[3].y, 1);
}

TEST(Seeds, FirstNKeepsTheMostImportant) {
    const cv::Mat flow = ramp_flow(64, 48);
    auto s = settings(4, 0.0f);
    const auto all = generate_seeds(flow, s);
    s.select = config::SeedSelection::first;
    s.count = 5;
    const auto first = generate_seeds(flow, s);
    ASSERT_EQ(first.size(), 5u);
    for (std::size_t i = 0; i < first.size(); ++i) {
        EXPECT_EQ(first[i].x, all[i].x);
        EXPECT_EQ(first[i].y, all[i].y);
    }
    s.count = 100000;  // more than eligible: all of them
    EXPECT_EQ(generate_seeds(flow, s).size(), all.size());
}

TEST(Seeds, RandomNIsReproducibleSortedAndVariesWithSeed) {
    const cv::Mat flow = ramp_flow(128, 96);
    auto s = settings(2, 0.0f);
    const auto all = generate_seeds(flow, s);
    s.select = config::SeedSelection::random;
    s.count = 50;
    s.random_seed = 7;
    const auto a = generate_seeds(flow, s, {}, 3);
    const auto b = generate_seeds(flow, s, {}, 3);
    ASSERT_EQ(a.size(), 50u);
    ASSERT_EQ(b.size(), 50u);
    for (std::size_t i = 0; i < a.size(); ++i) {
        EXPECT_EQ(a[i].x, b[i].x);
        EXPECT_EQ(a[i].y, b[i].y);
        if (i > 0) {
            EXPECT_GE(a[i - 1].magnitude, a[i].magnitude);
        }
    }
    // Not simply the first N.
    int same_as_first = 0;
    for (std::size_t i = 0; i < a.size(); ++i)
        same_as_first += a[i].x == all[i].x && a[i].y == all[i].y;
    EXPECT_LT(same_as_first, 50);
    // Another seed, or another frame, gives another selection.
    auto differs = [&](const std::vector<Seed>& c) {
        for (std::size_t i = 0; i < a.size(); ++i) {
            if (a[i].x != c[i].x || a[i].y != c[i].y) return true;
        }
        return false;
    };
    s.random_seed = 8;
    EXPECT_TRUE(differs(generate_seeds(flow, s, {}, 3)));
    s.random_seed = 7;
    EXPECT_TRUE(differs(generate_seeds(flow, s, {}, 4)));
    // No point chosen twice.
    std::set<std::pair<int, int>> unique;
    for (const Seed& seed : a) unique.insert({seed.x, seed.y});
    EXPECT_EQ(unique.size(), a.size());
}

TEST(Seeds, RandomSelectionIsRoughlyUniform) {
    // Each of 100 eligible points should be picked about count/100 of the time.
    cv::Mat flow(10, 10, CV_32FC2, cv::Scalar(1.0f, 0.0f));
    auto s = settings(1, 0.0f);
    s.select = config::SeedSelection::random;
    s.count = 10;
    std::vector<int> hits(100, 0);
    for (int frame = 0; frame < 2000; ++frame) {
        for (const Seed& seed : generate_seeds(flow, s, {}, frame)) ++hits[seed.y * 10 + seed.x];
    }
    for (int h : hits) {
        EXPECT_GT(h, 130);  // expectation 200, σ ≈ 13.4
        EXPECT_LT(h, 270);
    }
}

TEST(Seeds, IgnoreMaskExcludesPoints) {
    const cv::Mat flow = ramp_flow(32, 32);
    cv::Mat ignore = cv::Mat::zeros(32, 32, CV_8UC1);
    ignore(cv::Rect(0, 0, 16, 32)).setTo(255);  // left half ignored
    const auto seeds = generate_seeds(flow, settings(2, 0.0f), ignore);
    ASSERT_FALSE(seeds.empty());
    for (const Seed& s : seeds) EXPECT_GE(s.x, 16);
}

}  // namespace
}  // namespace vvr::pipeline
