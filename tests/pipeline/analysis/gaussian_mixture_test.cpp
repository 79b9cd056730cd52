#include "vvr/pipeline/analysis/gaussian_mixture.hpp"

#include <cstdint>
#include <cstdio>
#include <string>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "vvr/pipeline/analysis/background_model.hpp"
#include "vvr/pipeline/source/synthetic.hpp"

namespace vvr::pipeline {
namespace {

// A textured background with a camera's noise (σ = 2), optionally with a box
// of `colour` over `box`.
class Scene {
  public:
    explicit Scene(cv::Size size) : background_(size, CV_8UC3) {
        cv::RNG rng(3);
        rng.fill(background_, cv::RNG::UNIFORM, cv::Scalar::all(40), cv::Scalar::all(210));
        cv::GaussianBlur(background_, background_, {0, 0}, 1.0);
    }

    cv::Mat frame(cv::Rect box = {}, cv::Scalar colour = {}, double gain = 1.0) {
        cv::Mat f = background_.clone();
        if (gain != 1.0)
            f(box).convertTo(f(box), CV_8U, gain);
        else if (box.area() > 0)
            f(box).setTo(colour);
        cv::Mat noise(f.size(), CV_16SC3);
        rng_.fill(noise, cv::RNG::NORMAL, cv::Scalar::all(0), cv::Scalar::all(2));
        cv::Mat out;
        cv::add(f, noise, out, cv::noArray(), CV_8U);
        return out;
    }

  private:
    cv::Mat background_;
    cv::RNG rng_{11};
};

double fraction(const cv::Mat& mask, int label, cv::Rect r) {
    return static_cast<double>(cv::countNonZero(mask(r) == label)) / r.area();
}

TEST(GaussianMixture, LearnsTheSceneAndFindsWhatIsNew) {
    const cv::Size size(67, 41);  // not a whole number of vectors
    Scene scene(size);
    GaussianMixture model;
    cv::Mat mask;
    for (int t = 0; t < 60; ++t) model.apply(scene.frame(), mask, t < 20 ? 1.0 / (t + 1) : 0.01);
    EXPECT_LT(cv::countNonZero(mask), size.area() / 100) << "noise alone is background";

    const cv::Rect box(20, 10, 15, 12);
    model.apply(scene.frame(box, {250, 20, 20}), mask, 0.01);
    EXPECT_GT(fraction(mask, 255, box), 0.95);
    const cv::Mat outside = mask.clone();
    outside(box).setTo(0);
    EXPECT_LT(cv::countNonZero(outside), size.area() / 100);
    EXPECT_EQ(mask.at<std::uint8_t>(size.height - 1, size.width - 1), 0) << "the last pixel";

    // Left there, the box becomes a mode of its own and then background.
    for (int t = 0; t < 200; ++t) model.apply(scene.frame(box, {250, 20, 20}), mask, 0.02);
    EXPECT_LT(fraction(mask, 255, box), 0.05);
    cv::Mat background;
    model.getBackgroundImage(background);
    ASSERT_EQ(background.type(), CV_8UC3);
    const cv::Vec3b inside = background.at<cv::Vec3b>(box.y + 5, box.x + 5);
    EXPECT_NEAR(inside[0], 250, 6);
    EXPECT_NEAR(inside[2], 20, 6);
}

TEST(GaussianMixture, ADarkerPatchIsAShadowUnlessShadowsAreOff) {
    const cv::Size size(64, 48);
    const cv::Rect box(10, 10, 20, 20);
    for (const bool shadows : {true, false}) {
        Scene scene(size);
        MixtureParams params;
        params.detect_shadows = shadows;
        GaussianMixture model(params);
        cv::Mat mask;
        for (int t = 0; t < 60; ++t)
            model.apply(scene.frame(), mask, t < 20 ? 1.0 / (t + 1) : 0.01);
        model.apply(scene.frame(box, {}, 0.65), mask, 0.01);
        EXPECT_GT(fraction(mask, shadows ? 127 : 255, box), 0.9) << "shadows " << shadows;
    }
}

TEST(GaussianMixture, ANewSizeRestartsAndOnlyColourFramesAreTaken) {
    GaussianMixture model;
    cv::Mat mask;
    Scene small({32, 24});
    for (int t = 0; t < 5; ++t) model.apply(small.frame(), mask, 0.5);
    Scene other({40, 16});
    // As OpenCV's MOG2: the first frame has no mode to fit, the second is the scene.
    model.apply(other.frame(), mask, 0.5);
    EXPECT_EQ(mask.size(), cv::Size(40, 16));
    EXPECT_EQ(cv::countNonZero(mask), 40 * 16);
    model.apply(other.frame(), mask, 0.5);
    EXPECT_EQ(cv::countNonZero(mask), 0);
    EXPECT_DEATH(model.apply(cv::Mat(16, 40, CV_8UC1, cv::Scalar(0)), mask, 0.5), "CV_8UC3");
}

// The same model as OpenCV's MOG2 with three modes: the masks and the
// background agree with it on the synthetic scenes, at the object field's
// short and long rates.
TEST(GaussianMixture, AgreesWithOpenCvsMog2) {
    for (const std::string spec :
         {"crowd-start?width=160&height=120", "lights?width=160&height=120"}) {
        auto scene = parse_synthetic_scene(spec);
        ASSERT_TRUE(scene.ok()) << scene.error().message;
        for (const double rate : {0.0014, 7e-6}) {
            GaussianMixture ours;
            auto theirs = cv::createBackgroundSubtractorMOG2(500, 16.0, true);
            theirs->setNMixtures(GaussianMixture::kModes);
            cv::Mat frame;
            cv::Mat a;
            cv::Mat b;
            double agree = 0.0;
            double both = 0.0;
            double either = 0.0;
            double pixels = 0.0;
            for (std::int64_t t = 0; t < (*scene)->frame_count(); ++t) {
                (*scene)->render(t, frame);
                const double r = t < 25 ? std::max(0.25 / static_cast<double>(t + 1), rate) : rate;
                ours.apply(frame, a, r);
                theirs->apply(frame, b, r);
                agree += cv::countNonZero(a == b);
                both += cv::countNonZero((a == 255) & (b == 255));
                either += cv::countNonZero((a == 255) | (b == 255));
                pixels += static_cast<double>(a.total());
            }
            cv::Mat bg_ours;
            cv::Mat bg_theirs;
            ours.getBackgroundImage(bg_ours);
            theirs->getBackgroundImage(bg_theirs);
            cv::Mat diff;
            cv::absdiff(bg_ours, bg_theirs, diff);
            const double iou = either > 0 ? both / either : 1.0;
            std::printf("%s at %g: labels agree %.5f, foreground IoU %.4f, background %.3f\n",
                        spec.c_str(), rate, agree / pixels, iou, cv::mean(diff)[0]);
            EXPECT_GT(agree / pixels, 0.999) << spec << " at " << rate;
            EXPECT_GT(iou, 0.98) << spec << " at " << rate;
            EXPECT_LT(cv::mean(diff)[0], 0.5) << spec << " at " << rate;
        }
    }
}

// The object field with our mixture and with OpenCV's MOG2 (model
// "opencv-mog2", the reference) gives the same masks.
TEST(GaussianMixture, TheObjectFieldIsTheSameWithOpenCvsMog2) {
    auto scene = parse_synthetic_scene("left-bag?width=160&height=120");
    ASSERT_TRUE(scene.ok()) << scene.error().message;
    const cv::Size size(160, 120);
    config::ObjectFieldSettings ours;
    config::ObjectFieldSettings theirs;
    theirs.model = config::BackgroundKind::opencv_mog2;
    auto a = BackgroundModel::create(ours, size, 25.0);
    auto b = BackgroundModel::create(theirs, size, 25.0);
    ASSERT_TRUE(a.ok() && b.ok());
    cv::Mat frame;
    cv::Mat grey;
    double differ = 0.0;
    double pixels = 0.0;
    double stationary = 0.0;
    for (std::int64_t t = 0; t < (*scene)->frame_count(); ++t) {
        (*scene)->render(t, frame);
        cv::cvtColor(frame, grey, cv::COLOR_BGR2GRAY);
        const ObjectMasks ma = a->update(frame, grey, {});
        const ObjectMasks mb = b->update(frame, grey, {});
        differ += cv::countNonZero(ma.moving != mb.moving) +
                  cv::countNonZero(ma.stationary != mb.stationary);
        stationary += cv::countNonZero(mb.stationary);
        pixels += 2.0 * static_cast<double>(size.area());
    }
    std::printf("masks differ on %.5f of pixels\n", differ / pixels);
    EXPECT_GT(stationary, 0.0) << "the scene's bag is stationary in both";
    EXPECT_LT(differ / pixels, 0.001);
}

TEST(UpscaleMask, IsBilinearAndAThresholdAtHalf) {
    cv::RNG rng(4);
    for (const cv::Size small : {cv::Size(37, 23), cv::Size(40, 30)}) {
        cv::Mat mask(small, CV_8UC1);
        rng.fill(mask, cv::RNG::UNIFORM, 0, 2);
        mask *= 255;
        for (const cv::Size size : {cv::Size(2 * small.width, 2 * small.height),
                                    cv::Size(3 * small.width + 1, 3 * small.height - 2)}) {
            cv::Mat expected;
            cv::resize(mask, expected, size, 0, 0, cv::INTER_LINEAR);
            cv::threshold(expected, expected, 127, 255, cv::THRESH_BINARY);
            cv::Mat out;
            upscale_mask(mask, out, size);
            ASSERT_EQ(out.size(), size);
            EXPECT_EQ(cv::countNonZero(out != expected), 0) << small << " to " << size;
        }
    }
    cv::Mat out;
    upscale_mask(cv::Mat::zeros(10, 10, CV_8UC1), out, {20, 20});
    EXPECT_EQ(out.size(), cv::Size(20, 20));
    EXPECT_EQ(cv::countNonZero(out), 0);
}

}  // namespace
}  // namespace vvr::pipeline
