// Middlebury .flo files and the colour-wheel picture.

#include "vvr/pipeline/flow/flow_io.hpp"

#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>

#include <iterator>

#include <gtest/gtest.h>
#include <unistd.h>
#include <opencv2/core.hpp>

namespace vvr::pipeline {
namespace {

namespace fs = std::filesystem;

class FlowIoTest : public ::testing::Test {
  protected:
    void SetUp() override {
        const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
        dir_ = fs::temp_directory_path() /
               (std::string("vvr_flow_io_") + info->name() + "_" + std::to_string(::getpid()));
        fs::create_directories(dir_);
    }
    void TearDown() override { fs::remove_all(dir_); }

    std::string path(const std::string& name) const { return (dir_ / name).string(); }

    static void write_bytes(const std::string& p, const std::string& bytes) {
        std::ofstream(p, std::ios::binary).write(bytes.data(), static_cast<long>(bytes.size()));
    }
    static std::string read_bytes(const std::string& p) {
        std::ifstream in(p, std::ios::binary);
        return {std::istreambuf_iterator<char>(in), {}};
    }

    fs::path dir_;
};

cv::Mat sample_flow() {
    cv::Mat flow(7, 13, CV_32FC2);
    cv::RNG rng(3);
    rng.fill(flow, cv::RNG::UNIFORM, -20.0, 20.0);
    flow.at<cv::Vec2f>(0, 0) = {1e10f, 1e10f};  // Middlebury's "unknown" survives as it is
    return flow;
}

TEST_F(FlowIoTest, RoundTrip) {
    const cv::Mat flow = sample_flow();
    ASSERT_TRUE(write_flo(path("a.flo"), flow).ok());
    auto back = read_flo(path("a.flo"));
    ASSERT_TRUE(back.ok()) << back.error().message;
    ASSERT_EQ(back->type(), CV_32FC2);
    ASSERT_EQ(back->size(), flow.size());
    EXPECT_EQ(cv::norm(*back, flow, cv::NORM_INF), 0.0);
    // A non-continuous view is written row by row.
    const cv::Mat view = flow(cv::Rect(2, 1, 5, 4));
    ASSERT_TRUE(write_flo(path("b.flo"), view).ok());
    auto b = read_flo(path("b.flo"));
    ASSERT_TRUE(b.ok());
    EXPECT_EQ(cv::norm(*b, view, cv::NORM_INF), 0.0);
}

TEST_F(FlowIoTest, LayoutIsMiddlebury) {
    cv::Mat flow(2, 3, CV_32FC2, cv::Scalar(0.5, -1.0));
    flow.at<cv::Vec2f>(1, 2) = {7.0f, 8.0f};
    ASSERT_TRUE(write_flo(path("l.flo"), flow).ok());
    const std::string bytes = read_bytes(path("l.flo"));
    ASSERT_EQ(bytes.size(), 12u + 8u * 6u);
    EXPECT_EQ(bytes.substr(0, 4), "PIEH");
    std::int32_t w = 0, h = 0;
    std::memcpy(&w, bytes.data() + 4, 4);
    std::memcpy(&h, bytes.data() + 8, 4);
    EXPECT_EQ(w, 3);
    EXPECT_EQ(h, 2);
    float last[2];
    std::memcpy(last, bytes.data() + bytes.size() - 8, 8);
    EXPECT_EQ(last[0], 7.0f);
    EXPECT_EQ(last[1], 8.0f);
}

TEST_F(FlowIoTest, MissingFileNamesIt) {
    auto r = read_flo(path("nope.flo"));
    ASSERT_FALSE(r.ok());
    EXPECT_EQ(r.error().kind, ErrorKind::input);
    EXPECT_NE(r.error().message.find(path("nope.flo")), std::string::npos) << r.error().message;
}

TEST_F(FlowIoTest, WrongMagicNamesIt) {
    write_bytes(path("bad.flo"), std::string("PIEX") + std::string(8 + 8, '\0'));
    auto r = read_flo(path("bad.flo"));
    ASSERT_FALSE(r.ok());
    EXPECT_NE(r.error().message.find(path("bad.flo")), std::string::npos);
    EXPECT_NE(r.error().message.find("PIEH"), std::string::npos) << r.error().message;
}

TEST_F(FlowIoTest, TruncatedFilesNameIt) {
    ASSERT_TRUE(write_flo(path("t.flo"), sample_flow()).ok());
    const std::string full = read_bytes(path("t.flo"));
    for (const std::size_t keep :
         {std::size_t{0}, std::size_t{3}, std::size_t{9}, std::size_t{12}, full.size() - 1}) {
        write_bytes(path("cut.flo"), full.substr(0, keep));
        auto r = read_flo(path("cut.flo"));
        ASSERT_FALSE(r.ok()) << keep;
        EXPECT_NE(r.error().message.find(path("cut.flo")), std::string::npos) << r.error().message;
    }
    write_bytes(path("long.flo"), full + "x");
    auto r = read_flo(path("long.flo"));
    ASSERT_FALSE(r.ok());
    EXPECT_NE(r.error().message.find(path("long.flo")), std::string::npos);
}

TEST_F(FlowIoTest, ImplausibleSizeIsAnError) {
    std::string bytes = "PIEH";
    const std::int32_t size[2] = {-4, 100000};
    bytes.append(reinterpret_cast<const char*>(size), sizeof size);
    write_bytes(path("size.flo"), bytes);
    auto r = read_flo(path("size.flo"));
    ASSERT_FALSE(r.ok());
    EXPECT_NE(r.error().message.find("size.flo"), std::string::npos);
}

TEST_F(FlowIoTest, HugeSizeInAShortFileIsAnErrorWithoutAllocating) {
    // A 12-byte file claiming 99999x99999 (80 GB): the length is checked before the matrix is
    // allocated (it used to be allocated first, and the allocation threw).
    std::string bytes = "PIEH";
    const std::int32_t size[2] = {99999, 99999};
    bytes.append(reinterpret_cast<const char*>(size), sizeof size);
    write_bytes(path("huge.flo"), bytes + std::string(64, '\0'));
    auto r = read_flo(path("huge.flo"));
    ASSERT_FALSE(r.ok());
    EXPECT_NE(r.error().message.find("truncated"), std::string::npos) << r.error().message;
    EXPECT_NE(r.error().message.find("huge.flo"), std::string::npos);
}

TEST_F(FlowIoTest, BytesInMemoryReadAsTheFile) {
    const cv::Mat flow = sample_flow();
    ASSERT_TRUE(write_flo(path("m.flo"), flow).ok());
    const std::string bytes = read_bytes(path("m.flo"));
    const auto* data = reinterpret_cast<const std::uint8_t*>(bytes.data());
    auto back = read_flo_bytes({data, bytes.size()}, "memory.flo");
    ASSERT_TRUE(back.ok()) << back.error().message;
    EXPECT_EQ(cv::norm(*back, flow, cv::NORM_INF), 0.0);
    for (const std::size_t keep : {std::size_t{0}, std::size_t{11}, bytes.size() - 1}) {
        auto cut = read_flo_bytes({data, keep}, "memory.flo");
        ASSERT_FALSE(cut.ok()) << keep;
        EXPECT_EQ(cut.error().message.rfind("memory.flo: ", 0), 0u) << cut.error().message;
    }
}

TEST_F(FlowIoTest, WriteErrorsNameTheFile) {
    const std::string p = path("missing_dir/x.flo");
    Status s = write_flo(p, sample_flow());
    ASSERT_FALSE(s.ok());
    EXPECT_NE(s.error().message.find(p), std::string::npos);
    Status wrong = write_flo(path("w.flo"), cv::Mat(2, 2, CV_32FC1));
    ASSERT_FALSE(wrong.ok());
    EXPECT_NE(wrong.error().message.find("w.flo"), std::string::npos);
}

TEST(FlowColourTest, StandardWheel) {
    // Zero motion is white; full magnitude to the right is red (the wheel's
    // start), upwards a blue-magenta, to the left a light blue; all BGR.
    cv::Mat flow(1, 6, CV_32FC2);
    flow.at<cv::Vec2f>(0, 0) = {0.0f, 0.0f};
    flow.at<cv::Vec2f>(0, 1) = {2.0f, 0.0f};
    flow.at<cv::Vec2f>(0, 2) = {0.0f, -2.0f};
    flow.at<cv::Vec2f>(0, 3) = {-2.0f, 0.0f};
    flow.at<cv::Vec2f>(0, 4) = {1.0f, 0.0f};                                     // half: paler red
    flow.at<cv::Vec2f>(0, 5) = {std::numeric_limits<float>::quiet_NaN(), 0.0f};  // unknown
    const cv::Mat c = flow_to_colour(flow);                                      // auto maximum: 2
    ASSERT_EQ(c.type(), CV_8UC3);
    EXPECT_EQ(c.at<cv::Vec3b>(0, 0), cv::Vec3b(255, 255, 255));
    const cv::Vec3b right = c.at<cv::Vec3b>(0, 1);
    EXPECT_EQ(right[2], 255);  // red
    EXPECT_EQ(right[1], 0);
    EXPECT_LT(right[0], 60);
    const cv::Vec3b up = c.at<cv::Vec3b>(0, 2);
    EXPECT_EQ(up[0], 255);  // blue
    EXPECT_EQ(up[1], 0);
    EXPECT_GT(up[2], 50);  // towards magenta
    const cv::Vec3b left = c.at<cv::Vec3b>(0, 3);
    EXPECT_EQ(left[0], 255);  // blue
    EXPECT_GT(left[1], 150);  // and green
    EXPECT_EQ(left[2], 0);    // no red
    const cv::Vec3b half = c.at<cv::Vec3b>(0, 4);
    EXPECT_EQ(half[2], 255);
    EXPECT_GT(half[1], 100);  // desaturated towards white
    EXPECT_EQ(c.at<cv::Vec3b>(0, 5), cv::Vec3b(0, 0, 0));

    // A fixed maximum: beyond it colours are darkened.
    const cv::Mat fixed = flow_to_colour(flow, 1.0f);
    EXPECT_EQ(fixed.at<cv::Vec3b>(0, 4), right);   // magnitude 1 of 1: full red
    EXPECT_LT(fixed.at<cv::Vec3b>(0, 1)[2], 200);  // magnitude 2 of 1: dark red
    // All-zero flow: white, no division by zero.
    const cv::Mat zero = flow_to_colour(cv::Mat(3, 3, CV_32FC2, cv::Scalar::all(0)));
    EXPECT_EQ(cv::countNonZero(zero.reshape(1) != 255), 0);
}

}  // namespace
}  // namespace vvr::pipeline
