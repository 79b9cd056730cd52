#pragma once

// Shared by the render tests that need a GL context (label gpu), the GL layer's here and the
// renderers' in tests/render/ ("gl/gl_test_support.hpp"): one EglContext per test executable,
// and an image comparison that writes the actual, expected and difference images on failure
// (STYLE.md "Tests").

#include <filesystem>
#include <optional>
#include <string>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "vvr/render/gl/egl_context.hpp"

namespace vvr::render::testing {

class GlTest : public ::testing::Test {
  protected:
    static void SetUpTestSuite() {
        auto made = EglContext::create();
        if (made) {
            context().emplace(std::move(made).value());
        } else {
            error() = made.error().message;
        }
    }
    static void TearDownTestSuite() { context().reset(); }

    void SetUp() override {
        ASSERT_TRUE(context().has_value()) << "no GL context: " << error();
        ASSERT_TRUE(context()->make_current().ok());
    }

    static std::optional<EglContext>& context() {
        static std::optional<EglContext> c;
        return c;
    }
    static std::string& error() {
        static std::string e;
        return e;
    }
};

// Compares two CV_8UC4 RGBA images exactly; on a difference writes <name>_actual.png,
// <name>_expected.png and <name>_diff.png under build/.../test-output/render/.
inline ::testing::AssertionResult images_equal(const cv::Mat& actual, const cv::Mat& expected,
                                               const std::string& name) {
    if (actual.size() != expected.size() || actual.type() != expected.type()) {
        return ::testing::AssertionFailure()
               << name << ": image " << actual.cols << "x" << actual.rows << " type "
               << actual.type() << ", expected " << expected.cols << "x" << expected.rows
               << " type " << expected.type();
    }
    cv::Mat diff;
    cv::absdiff(actual, expected, diff);
    cv::Mat channels = diff.reshape(1);
    const int differing = cv::countNonZero(channels);
    if (differing == 0) return ::testing::AssertionSuccess();

    const std::filesystem::path dir =
        std::filesystem::path(VVR_BINARY_DIR) / "test-output" / "render";
    std::filesystem::create_directories(dir);
    const auto save = [&](const cv::Mat& rgba, const std::string& suffix) {
        cv::Mat bgra;
        cv::cvtColor(rgba, bgra, cv::COLOR_RGBA2BGRA);
        cv::imwrite((dir / (name + suffix)).string(), bgra);
    };
    save(actual, "_actual.png");
    save(expected, "_expected.png");
    cv::Mat opaque_diff;  // differences ×16, opaque so that they show
    cv::add(diff * 16, cv::Scalar(0, 0, 0, 255), opaque_diff);
    save(opaque_diff, "_diff.png");
    double max_diff = 0.0;
    cv::minMaxLoc(channels, nullptr, &max_diff);
    return ::testing::AssertionFailure()
           << name << ": " << differing << " channel values differ (max " << max_diff
           << "); images in " << dir.string();
}

}  // namespace vvr::render::testing
