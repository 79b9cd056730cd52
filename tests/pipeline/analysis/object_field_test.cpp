#include "vvr/pipeline/analysis/object_field.hpp"

#include <cstdint>
#include <filesystem>
#include <string>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace vvr::pipeline {
namespace {

std::string temp_png(const char* name) {
    return (std::filesystem::temp_directory_path() / name).string();
}

// The reference modes' moving field (|I − R|) of a grey frame.
cv::Mat moving(ObjectField& field, const cv::Mat& grey) {
    cv::Mat colour;
    cv::cvtColor(grey, colour, cv::COLOR_GRAY2BGR);
    const ObjectMasks masks = field.update(grey, colour);
    EXPECT_EQ(cv::countNonZero(masks.stationary), 0);  // nothing is stationary against R
    return masks.moving;
}

config::ObjectFieldSettings first_frame() {
    config::ObjectFieldSettings s;
    s.reference = config::ReferenceMode::first_frame;
    return s;
}

TEST(ObjectFieldTest, FirstFrameIsTheReference) {
    auto field = ObjectField::create(first_frame(), 0.0f, {40, 30}, 25.0);
    ASSERT_TRUE(field.ok()) << field.error().message;
    EXPECT_EQ(field->size(), cv::Size(40, 30));
    EXPECT_TRUE(field->ignore_mask().empty());

    const cv::Mat empty(30, 40, CV_8UC1, cv::Scalar(60));
    EXPECT_EQ(cv::countNonZero(moving(*field, empty)), 0);
    cv::Mat person = empty.clone();
    person(cv::Rect(10, 5, 4, 12)).setTo(200);
    const cv::Mat object = moving(*field, person);
    ASSERT_EQ(object.type(), CV_8UC1);
    EXPECT_EQ(object.at<std::uint8_t>(8, 11), 140);
    EXPECT_EQ(cv::countNonZero(object), 4 * 12);
    // First-frame mode never adapts: the person standing still stays in the field.
    for (int i = 0; i < 20; ++i) moving(*field, person);
    EXPECT_EQ(moving(*field, person).at<std::uint8_t>(8, 11), 140);
}

TEST(ObjectFieldTest, RunningAverageTakesInWhatStays) {
    config::ObjectFieldSettings settings;
    settings.reference = config::ReferenceMode::running_average;
    settings.adapt_rate = 0.5f;
    auto field = ObjectField::create(settings, 0.0f, {8, 8}, 25.0);
    ASSERT_TRUE(field.ok()) << field.error().message;
    moving(*field, cv::Mat(8, 8, CV_8UC1, cv::Scalar(0)));  // R = 0
    const cv::Mat parked(8, 8, CV_8UC1, cv::Scalar(64));
    // R moves half way to the frame after each difference: 64, 32, 16, 8.
    for (const int expected : {64, 32, 16, 8}) {
        EXPECT_EQ(moving(*field, parked).at<std::uint8_t>(3, 3), expected);
    }
}

TEST(ObjectFieldTest, ReferenceImageIsScaledAndPresmoothedLikeTheFrames) {
    // An empty scene saved at twice the working size, with a bright square.
    cv::Mat reference(60, 80, CV_8UC1, cv::Scalar(90));
    reference(cv::Rect(20, 20, 20, 20)).setTo(170);
    const std::string path = temp_png("vvr_object_field_reference.png");
    ASSERT_TRUE(cv::imwrite(path, reference));

    config::ObjectFieldSettings settings;
    settings.reference = config::ReferenceMode::image;
    settings.reference_image = path;
    const float sigma = 1.5f;
    auto field = ObjectField::create(settings, sigma, {40, 30}, 25.0);
    ASSERT_TRUE(field.ok()) << field.error().message;

    // The same scene as a frame: scaled and smoothed as the preprocessing does, it matches R
    // but for rounding (a reference without the smoothing would differ by tens at the edges).
    cv::Mat frame;
    cv::resize(reference, frame, {40, 30}, 0, 0, cv::INTER_AREA);
    cv::GaussianBlur(frame, frame, {0, 0}, sigma);
    double max_difference = 0.0;
    cv::minMaxLoc(moving(*field, frame), nullptr, &max_difference);
    EXPECT_LE(max_difference, 1.0);
    std::filesystem::remove(path);
}

TEST(ObjectFieldTest, IgnoreMaskIsScaledAndZeroesTheField) {
    cv::Mat mask = cv::Mat::zeros(60, 80, CV_8UC1);
    mask(cv::Rect(0, 0, 40, 60)).setTo(7);  // any non-zero value ignores: the left half
    const std::string path = temp_png("vvr_object_field_mask.png");
    ASSERT_TRUE(cv::imwrite(path, mask));
    config::ObjectFieldSettings settings = first_frame();
    settings.ignore_mask = path;
    auto field = ObjectField::create(settings, 0.0f, {40, 30}, 25.0);
    ASSERT_TRUE(field.ok()) << field.error().message;
    ASSERT_EQ(field->ignore_mask().size(), cv::Size(40, 30));
    EXPECT_EQ(field->ignore_mask().at<std::uint8_t>(10, 5), 255);
    EXPECT_EQ(field->ignore_mask().at<std::uint8_t>(10, 35), 0);

    moving(*field, cv::Mat(30, 40, CV_8UC1, cv::Scalar(0)));
    const cv::Mat object = moving(*field, cv::Mat(30, 40, CV_8UC1, cv::Scalar(50)));
    EXPECT_EQ(object.at<std::uint8_t>(10, 5), 0);
    EXPECT_EQ(object.at<std::uint8_t>(10, 35), 50);
    EXPECT_EQ(cv::countNonZero(object), 20 * 30);
    std::filesystem::remove(path);
}

TEST(ObjectFieldTest, UnreadableIgnoreMaskNamesKeyAndFile) {
    config::ObjectFieldSettings settings;
    settings.ignore_mask = "/nonexistent/mask.png";
    auto field = ObjectField::create(settings, 1.0f, {40, 30}, 25.0);
    ASSERT_FALSE(field.ok());
    EXPECT_EQ(field.error().kind, ErrorKind::input);
    EXPECT_NE(field.error().message.find("/pipeline/object_field/ignore_mask"), std::string::npos);
    EXPECT_NE(field.error().message.find("/nonexistent/mask.png"), std::string::npos);
}

}  // namespace
}  // namespace vvr::pipeline
