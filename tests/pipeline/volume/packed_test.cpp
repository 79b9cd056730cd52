#include <gtest/gtest.h>

#include <random>

#include <opencv2/imgproc.hpp>

#include "vvr/pipeline/volume/brick.hpp"
#include "vvr/pipeline/volume/packed.hpp"

namespace vvr::pipeline {
namespace {

const cv::Size kSize(384, 288);

cv::Mat blobs() {
    cv::Mat mask = cv::Mat::zeros(kSize, CV_8UC1);
    cv::ellipse(mask, {120, 150}, {18, 55}, 0, 0, 360, cv::Scalar(255), cv::FILLED);
    cv::rectangle(mask, cv::Rect(250, 200, 40, 30), cv::Scalar(255), cv::FILLED);
    return mask;
}

TEST(PackedMask, GivesBackEveryByteOfAnyMask) {
    std::mt19937 rng(7);
    cv::Mat noise(kSize, CV_8UC1);
    for (int y = 0; y < noise.rows; ++y) {
        for (int x = 0; x < noise.cols; ++x) noise.at<std::uint8_t>(y, x) = rng() & 0xff;
    }
    cv::Mat graded = blobs();
    cv::GaussianBlur(graded, graded, {9, 9}, 3.0);  // the |I − R| modes' soft fields
    cv::Mat runs(1, 1000, CV_8UC1, cv::Scalar(9));  // runs longer than one code
    runs.colRange(300, 302).setTo(1);               // a run of two among runs
    const cv::Mat big = blobs();
    const cv::Mat window = big(cv::Rect(100, 90, 60, 120));  // not continuous
    for (const cv::Mat& mask :
         {blobs(), noise, graded, runs, window, cv::Mat(cv::Mat::zeros(kSize, CV_8UC1)),
          cv::Mat(1, 1, CV_8UC1, cv::Scalar(3))}) {
        const PackedMask packed = PackedMask::pack(mask);
        ASSERT_EQ(packed.size(), mask.size());
        const cv::Mat back = packed.unpack();
        ASSERT_EQ(back.type(), CV_8UC1);
        EXPECT_EQ(cv::norm(back, mask, cv::NORM_INF), 0.0) << mask.size();
    }
}

TEST(PackedMask, AnObjectFieldPacksSmallAndNoiseNoLargerThanItsBytes) {
    const auto raw = static_cast<std::size_t>(kSize.area());
    EXPECT_LT(PackedMask::pack(blobs()).bytes(), raw / 50) << "a few blobs: a few kilobytes";
    EXPECT_LT(PackedMask::pack(cv::Mat::zeros(kSize, CV_8UC1)).bytes(), raw / 50);
    std::mt19937 rng(3);
    cv::Mat noise(kSize, CV_8UC1);
    for (int y = 0; y < noise.rows; ++y) {
        for (int x = 0; x < noise.cols; ++x) noise.at<std::uint8_t>(y, x) = rng() & 0xff;
    }
    EXPECT_LE(PackedMask::pack(noise).bytes(), raw + raw / 128 + 1);
}

TEST(PackedMask, EmptyIsNoField) {
    const PackedMask none = PackedMask::pack(cv::Mat());
    EXPECT_TRUE(none.empty());
    EXPECT_TRUE(none.unpack().empty());
}

// A field linear in x and y: the 2×2 means and the bilinear samples between
// them give it back exactly, to the 1/64 px of the fixed point.
cv::Mat linear_flow(cv::Size size) {
    cv::Mat flow(size, CV_32FC2);
    for (int y = 0; y < size.height; ++y) {
        for (int x = 0; x < size.width; ++x) {
            flow.at<cv::Vec2f>(y, x) = {0.02f * static_cast<float>(x) - 3.0f,
                                        1.5f - 0.01f * static_cast<float>(y)};
        }
    }
    return flow;
}

TEST(PackedFlow, KeepsASmoothFieldToAFractionOfAPixelInAnEighthOfTheBytes) {
    const cv::Mat flow = linear_flow(kSize);
    const PackedFlow packed = PackedFlow::pack(flow);
    EXPECT_EQ(packed.size(), kSize);
    EXPECT_EQ(packed.bytes(), flow.total() * flow.elemSize() / 8);
    const cv::Mat back = packed.unpack();
    ASSERT_EQ(back.type(), CV_32FC2);
    ASSERT_EQ(back.size(), kSize);
    // Inside, where both neighbours of every sample exist.
    const cv::Rect inside(1, 1, kSize.width - 2, kSize.height - 2);
    EXPECT_LT(cv::norm(back(inside), flow(inside), cv::NORM_INF), 1.0 / 64.0);
    for (const cv::Point2f p : {cv::Point2f(10.0f, 20.0f), cv::Point2f(200.5f, 100.25f),
                                cv::Point2f(383.0f, 287.0f), cv::Point2f(0.0f, 0.0f)}) {
        const cv::Vec2f v = packed.at(p.x, p.y);
        // At the border the nearest sample stands for the half pixel outside it.
        EXPECT_NEAR(v[0], 0.02f * p.x - 3.0f, 0.02f) << p;
        EXPECT_NEAR(v[1], 1.5f - 0.01f * p.y, 0.02f) << p;
        const cv::Vec2f u = back.at<cv::Vec2f>(static_cast<int>(p.y), static_cast<int>(p.x));
        if (p.x == std::floor(p.x) && p.y == std::floor(p.y)) {
            EXPECT_NEAR(v[0], u[0], 1e-4f) << "at() and unpack() agree";
            EXPECT_NEAR(v[1], u[1], 1e-4f);
        }
    }
}

TEST(PackedFlow, OddSizesAndFastMotion) {
    cv::Mat flow(7, 5, CV_32FC2, cv::Scalar(600.0f, -2.25f));
    const PackedFlow packed = PackedFlow::pack(flow);
    EXPECT_EQ(packed.size(), cv::Size(5, 7));
    const cv::Vec2f v = packed.at(4.0f, 6.0f);
    EXPECT_NEAR(v[0], 512.0f, 0.1f) << "clamped to the fixed point's range";
    EXPECT_FLOAT_EQ(v[1], -2.25f);
    EXPECT_TRUE(PackedFlow::pack(cv::Mat()).empty());
}

TEST(PackedGrey, KeepsAQuarterOfThePixelsAndSmoothShadingWithinALevel) {
    cv::Mat ramp(kSize, CV_8UC1);
    for (int y = 0; y < ramp.rows; ++y) {
        for (int x = 0; x < ramp.cols; ++x) ramp.at<std::uint8_t>(y, x) = (x / 2 + y / 3) & 0xff;
    }
    const PackedGrey packed = PackedGrey::pack(ramp);
    EXPECT_EQ(packed.size(), kSize);
    EXPECT_EQ(packed.bytes(), ramp.total() / 4);
    const cv::Mat back = packed.unpack();
    ASSERT_EQ(back.type(), CV_8UC1);
    ASSERT_EQ(back.size(), kSize);
    const cv::Rect inside(2, 2, 300, kSize.height - 4);  // the ramp wraps past x = 300
    EXPECT_LE(cv::norm(back(inside), ramp(inside), cv::NORM_INF), 1.0);
    EXPECT_TRUE(PackedGrey::pack(cv::Mat()).unpack().empty());
}

FrameFields full_frame(std::int64_t index) {
    auto frame = std::make_shared<Frame>();
    frame->seq = index;
    frame->grey = cv::Mat(kSize, CV_8UC1, cv::Scalar(static_cast<double>(index)));
    frame->colour = cv::Mat(kSize, CV_8UC3, cv::Scalar::all(static_cast<double>(index)));
    FrameFields f;
    f.frame = std::move(frame);
    f.index = index;
    f.moving = blobs();
    f.stationary = cv::Mat::zeros(kSize, CV_8UC1);
    f.flow = linear_flow(kSize);
    return f;
}

TEST(Bricker, KeepsColourAtTheSpanFramesAndOfTheNewest) {
    Bricker bricker(6, 3);
    std::optional<Brick> snapshot;
    for (std::int64_t i = 0; i < 5; ++i) bricker.add(full_frame(i));
    snapshot = bricker.snapshot();
    ASSERT_TRUE(snapshot);
    ASSERT_EQ(snapshot->frames.size(), 5u);
    for (const auto& f : snapshot->frames) {
        EXPECT_EQ(f->frame->colour.empty(), f->index % 3 != 0) << "frame " << f->index;
        EXPECT_EQ(f->grey.unpack().at<std::uint8_t>(0, 0), f->index) << "grey kept everywhere";
        EXPECT_EQ(f->size(), kSize);
        EXPECT_EQ(cv::norm(f->moving.unpack(), blobs(), cv::NORM_INF), 0.0);
    }
    ASSERT_FALSE(snapshot->newest_colour.empty());
    EXPECT_EQ(snapshot->newest_colour.at<cv::Vec3b>(0, 0)[0], 4) << "frame 4's, not kept in it";
    const auto complete = bricker.add(full_frame(5));
    ASSERT_TRUE(complete);
    EXPECT_EQ(complete->newest_colour.at<cv::Vec3b>(0, 0)[0], 5);
    // What a resident frame holds: grey and the packed fields, a fifth of the full frame.
    const FieldFrame& f = *complete->frames[1];
    const std::size_t full = 443'000 + 110'592 * 2 + 884'736;
    EXPECT_LT(f.bytes(), full / 5) << f.bytes();
}

}  // namespace
}  // namespace vvr::pipeline
