#include <gtest/gtest.h>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "vvr/pipeline/source/synthetic.hpp"
#include "vvr/server/jpeg.hpp"

namespace vvr::server {
namespace {

cv::Mat scene_frame(int width, int height) {
    auto scene = pipeline::parse_synthetic_scene("left-box?width=" + std::to_string(width) +
                                                 "&height=" + std::to_string(height));
    EXPECT_TRUE(scene.ok()) << scene.error().message;
    cv::Mat frame;
    (*scene)->render(150, frame);  // the figure with the box, over the textured room
    return frame;
}

TEST(Jpeg, EncodesWhatDecodesBackClose) {
    auto encoder = JpegEncoder::create();
    ASSERT_TRUE(encoder.ok()) << encoder.error().message;
    const cv::Mat frame = scene_frame(384, 288);
    auto bytes = encoder->encode(frame, 90);
    ASSERT_TRUE(bytes.ok()) << bytes.error().message;
    ASSERT_GT(bytes->size(), 4u);
    EXPECT_EQ((*bytes)[0], 0xFF);  // SOI
    EXPECT_EQ((*bytes)[1], 0xD8);
    const cv::Mat decoded = cv::imdecode(*bytes, cv::IMREAD_COLOR);
    ASSERT_EQ(decoded.size(), frame.size());
    EXPECT_GT(cv::PSNR(frame, decoded), 32.0);
    // Lower quality: fewer bytes, still the same picture.
    auto small = encoder->encode(frame, 30);
    ASSERT_TRUE(small.ok());
    EXPECT_LT(small->size(), bytes->size());
    EXPECT_GT(cv::PSNR(frame, cv::imdecode(*small, cv::IMREAD_COLOR)), 25.0);
}

TEST(Jpeg, GreyStridedAndGrowingImages) {
    auto encoder = JpegEncoder::create();
    ASSERT_TRUE(encoder.ok());
    const cv::Mat big = scene_frame(640, 480);
    // A view into a larger image: rows are longer than the width.
    const cv::Mat roi = big(cv::Rect(100, 50, 320, 240));
    for (const cv::Mat& image : {roi, big}) {  // the second one grows the buffer
        auto bytes = encoder->encode(image);
        ASSERT_TRUE(bytes.ok()) << bytes.error().message;
        const cv::Mat decoded = cv::imdecode(*bytes, cv::IMREAD_COLOR);
        ASSERT_EQ(decoded.size(), image.size());
        EXPECT_GT(cv::PSNR(image, decoded), 28.0);
    }
    cv::Mat grey;
    cv::extractChannel(big, grey, 1);
    auto bytes = encoder->encode(grey);
    ASSERT_TRUE(bytes.ok()) << bytes.error().message;
    const cv::Mat decoded = cv::imdecode(*bytes, cv::IMREAD_UNCHANGED);
    ASSERT_EQ(decoded.type(), CV_8UC1);
    EXPECT_GT(cv::PSNR(grey, decoded), 30.0);
}

TEST(Jpeg, BadImagesAndQualitiesAreErrors) {
    auto encoder = JpegEncoder::create();
    ASSERT_TRUE(encoder.ok());
    const auto empty = encoder->encode(cv::Mat());
    ASSERT_FALSE(empty.ok());
    EXPECT_NE(empty.error().message.find("empty"), std::string::npos);
    const auto floats = encoder->encode(cv::Mat::zeros(8, 8, CV_32FC1));
    ASSERT_FALSE(floats.ok());
    EXPECT_NE(floats.error().message.find("expected an 8-bit BGR or grey image"),
              std::string::npos);
    const auto quality = encoder->encode(cv::Mat::zeros(8, 8, CV_8UC3), 101);
    ASSERT_FALSE(quality.ok());
    EXPECT_NE(quality.error().message.find("quality must be in [1, 100], got 101"),
              std::string::npos);
    // The encoder still works after the errors.
    EXPECT_TRUE(encoder->encode(cv::Mat(8, 8, CV_8UC3, cv::Scalar(10, 200, 30))).ok());
}

}  // namespace
}  // namespace vvr::server
