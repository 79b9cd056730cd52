#include "vvr/pipeline/analysis/background_model.hpp"

#include <cstdint>
#include <random>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

namespace vvr::pipeline {
namespace {

constexpr double kFps = 25.0;
const cv::Size kSize(96, 72);

// A textured, noisy scene, so the models see what cameras give them.
class Scene {
  public:
    Scene() : background_(kSize, CV_8UC3) {
        cv::RNG rng(5);
        rng.fill(background_, cv::RNG::UNIFORM, cv::Scalar::all(30), cv::Scalar::all(220));
        cv::GaussianBlur(background_, background_, {0, 0}, 1.0);
    }

    // The frame with `boxes` painted over it, each in its colour, then gain,
    // offset and noise of σ = 2.
    cv::Mat frame(const std::vector<std::pair<cv::Rect, cv::Scalar>>& boxes, double gain = 1.0,
                  double offset = 0.0) {
        cv::Mat f = background_.clone();
        for (const auto& [r, c] : boxes) f(r).setTo(c);
        f.convertTo(f, CV_8U, gain, offset);
        cv::Mat noise(kSize, CV_16SC3);
        rng_.fill(noise, cv::RNG::NORMAL, cv::Scalar::all(0), cv::Scalar::all(2));
        cv::Mat out;
        cv::add(f, noise, out, cv::noArray(), CV_8U);
        return out;
    }

  private:
    cv::Mat background_;
    cv::RNG rng_{9};
};

config::ObjectFieldSettings settings() {
    config::ObjectFieldSettings s;
    s.short_history_s = 1.0;
    s.stationary_after_s = 2.0;
    s.long_history_s = 60.0;
    s.min_blob_area = 20;
    return s;
}

ObjectMasks step(BackgroundModel& model, const cv::Mat& colour, const cv::Mat& ignore = {}) {
    cv::Mat grey;
    cv::cvtColor(colour, grey, cv::COLOR_BGR2GRAY);
    return model.update(colour, grey, ignore);
}

int count(const cv::Mat& mask, cv::Rect r) { return cv::countNonZero(mask(r)); }

TEST(BackgroundModel, WhatStopsTurnsStationaryAfterItsTimeAndStays) {
    Scene scene;
    auto model = BackgroundModel::create(settings(), kSize, kFps);
    ASSERT_TRUE(model.ok()) << model.error().message;
    for (int t = 0; t < 75; ++t) step(*model, scene.frame({}));  // past the warm-up (2 s)

    const cv::Rect bag(40, 30, 12, 10);
    const cv::Scalar red(40, 40, 220);
    int first_stationary = -1;
    for (int t = 0; t < 150; ++t) {
        const ObjectMasks m = step(*model, scene.frame({{bag, red}}));
        const bool stationary = count(m.stationary, bag) > bag.area() / 2;
        if (t < 25) {
            EXPECT_GT(count(m.moving, bag), bag.area() / 2) << "frame " << t;
        }
        if (stationary && first_stationary < 0) first_stationary = t;
        if (first_stationary >= 0) {
            EXPECT_TRUE(stationary) << "frame " << t;
            EXPECT_LT(count(m.moving, bag), bag.area() / 10) << "frame " << t;
        }
        EXPECT_EQ(cv::countNonZero(m.stationary) - count(m.stationary, bag), 0) << "frame " << t;
    }
    // stationary_after_s = 2 s = 50 frames, within a second.
    EXPECT_GE(first_stationary, 40);
    EXPECT_LE(first_stationary, 75);
}

TEST(BackgroundModel, SomethingWalkingIsNeverStationary) {
    Scene scene;
    auto model = BackgroundModel::create(settings(), kSize, kFps);
    ASSERT_TRUE(model.ok());
    for (int t = 0; t < 75; ++t) step(*model, scene.frame({}));
    for (int lap = 0; lap < 3; ++lap) {
        for (int x = 0; x + 10 < kSize.width; x += 1) {
            const cv::Rect person(x, 20, 10, 30);
            const ObjectMasks m = step(*model, scene.frame({{person, cv::Scalar(200, 180, 30)}}));
            EXPECT_EQ(cv::countNonZero(m.stationary), 0) << "lap " << lap << " x " << x;
            if (x > 2) {
                EXPECT_GT(count(m.moving, person), person.area() / 2) << "x " << x;
            }
        }
    }
}

TEST(BackgroundModel, PeopleInTheFirstFrameWhoLeaveLeaveNoGhost) {
    Scene scene;
    auto model = BackgroundModel::create(settings(), kSize, kFps);
    ASSERT_TRUE(model.ok());
    const cv::Rect start(20, 20, 12, 30);
    const cv::Scalar shirt(30, 200, 200);
    for (int t = 0; t < 15; ++t) step(*model, scene.frame({{start, shirt}}));  // stands 0.6 s
    ObjectMasks m;
    for (int t = 0; t < 100; ++t) m = step(*model, scene.frame({}));  // gone
    EXPECT_EQ(cv::countNonZero(m.moving), 0);
    EXPECT_EQ(cv::countNonZero(m.stationary), 0);
}

TEST(BackgroundModel, AThingTakenAwayLeavesAStationaryPlace) {
    Scene scene;
    auto model = BackgroundModel::create(settings(), kSize, kFps);
    ASSERT_TRUE(model.ok());
    const cv::Rect box(50, 30, 14, 12);
    for (int t = 0; t < 150; ++t) step(*model, scene.frame({{box, cv::Scalar(20, 90, 20)}}));
    ObjectMasks m;
    for (int t = 0; t < 100; ++t) m = step(*model, scene.frame({}));
    EXPECT_GT(count(m.stationary, box), box.area() / 2);
}

TEST(BackgroundModel, GlobalLightingChangesAreNotForeground) {
    Scene scene;
    auto model = BackgroundModel::create(settings(), kSize, kFps);
    ASSERT_TRUE(model.ok());
    for (int t = 0; t < 75; ++t) step(*model, scene.frame({}));
    // Lights on: a step in gain and offset within one frame, then a slow ramp down.
    for (int t = 0; t < 50; ++t) {
        const ObjectMasks m = step(*model, scene.frame({}, 1.2, 15.0));
        EXPECT_LT(cv::countNonZero(m.moving) + cv::countNonZero(m.stationary), kSize.area() / 100)
            << "frame " << t << " after the step";
        if (t == 0) {
            EXPECT_NEAR(model->last_fit().gain, 1.2, 0.05);
            EXPECT_NEAR(model->last_fit().offset, 15.0, 6.0);
        }
    }
    for (int t = 0; t < 100; ++t) {
        const ObjectMasks m = step(*model, scene.frame({}, 1.2 - 0.004 * t, 15.0 - 0.2 * t));
        EXPECT_LT(cv::countNonZero(m.moving) + cv::countNonZero(m.stationary), kSize.area() / 100)
            << "ramp frame " << t;
    }
    // ... and an object is still found under the new light.
    const cv::Rect person(30, 20, 10, 30);
    const ObjectMasks m = step(*model, scene.frame({{person, cv::Scalar(220, 220, 30)}}, 0.8, -5));
    EXPECT_GT(count(m.moving, person), person.area() / 2);
}

TEST(BackgroundModel, TheFramesGivenAreLeftAsTheyAre) {
    // The grey frame is the flow's input too: normalising the lighting must not touch it.
    Scene scene;
    auto model = BackgroundModel::create(settings(), kSize, kFps);
    ASSERT_TRUE(model.ok());
    for (int t = 0; t < 10; ++t) step(*model, scene.frame({}));
    const cv::Mat colour = scene.frame({}, 1.3, 20.0);
    cv::Mat grey;
    cv::cvtColor(colour, grey, cv::COLOR_BGR2GRAY);
    const cv::Mat colour_before = colour.clone();
    const cv::Mat grey_before = grey.clone();
    model->update(colour, grey, {});
    EXPECT_NE(model->last_fit().gain, 1.0);  // the frame was normalised
    EXPECT_EQ(cv::norm(colour, colour_before, cv::NORM_INF), 0.0);
    EXPECT_EQ(cv::norm(grey, grey_before, cv::NORM_INF), 0.0);
}

TEST(BackgroundModel, IgnoreMaskAndSmallBlobsStayOut) {
    Scene scene;
    auto model = BackgroundModel::create(settings(), kSize, kFps);
    ASSERT_TRUE(model.ok());
    for (int t = 0; t < 75; ++t) step(*model, scene.frame({}));
    cv::Mat ignore = cv::Mat::zeros(kSize, CV_8UC1);
    const cv::Rect tree(0, 0, 30, 72);
    ignore(tree).setTo(255);
    const cv::Rect sway(5, 10, 15, 15);  // in the ignored part
    const cv::Rect speck(60, 10, 3, 3);  // under min_blob_area
    const cv::Rect person(60, 30, 10, 25);
    const ObjectMasks m = step(*model,
                               scene.frame({{sway, cv::Scalar(0, 0, 0)},
                                            {speck, cv::Scalar(255, 255, 255)},
                                            {person, cv::Scalar(200, 30, 200)}}),
                               ignore);
    EXPECT_EQ(count(m.moving, tree), 0);
    EXPECT_EQ(count(m.moving, speck), 0);
    EXPECT_GT(count(m.moving, person), person.area() / 2);
}

TEST(BackgroundModel, KnnFindsWhatMovesToo) {
    Scene scene;
    auto s = settings();
    s.model = config::BackgroundKind::knn;
    auto model = BackgroundModel::create(s, kSize, kFps);
    ASSERT_TRUE(model.ok());
    for (int t = 0; t < 75; ++t) step(*model, scene.frame({}));
    const cv::Rect person(30, 20, 10, 30);
    const ObjectMasks m = step(*model, scene.frame({{person, cv::Scalar(220, 220, 30)}}));
    EXPECT_GT(count(m.moving, person), person.area() / 2);
    EXPECT_LT(cv::countNonZero(m.moving) - count(m.moving, person), kSize.area() / 100);
}

TEST(BackgroundModel, RatesLearnFastAtFirstThenAtTheirHistories) {
    auto model = BackgroundModel::create(settings(), kSize, kFps);
    ASSERT_TRUE(model.ok());
    EXPECT_DOUBLE_EQ(model->short_rate(0), 0.25);
    EXPECT_DOUBLE_EQ(model->long_rate(9), 0.025);
    // After the warm-up (stationary_after_s = 50 frames) the long model
    // takes a still thing in after about long_history_s: (1 − α)^n = 0.9.
    const double alpha = model->long_rate(50);
    EXPECT_NEAR(std::log(0.9) / std::log(1.0 - alpha), 60.0 * kFps, 1.0);
    EXPECT_NEAR(std::log(0.9) / std::log(1.0 - model->short_rate(1000)), 1.0 * kFps, 0.5);
}

TEST(LightingFit, RecoversGainAndOffsetDespiteForeground) {
    cv::Mat background(72, 96, CV_32FC1);
    cv::randu(background, 20, 200);
    cv::Mat grey;
    background.convertTo(grey, CV_8U, 0.8, 12.0);
    grey(cv::Rect(10, 10, 30, 30)).setTo(255);  // 13% foreground
    const LightingFit fit = fit_lighting(grey, background, {});
    EXPECT_NEAR(fit.gain, 0.8, 0.01);
    EXPECT_NEAR(fit.offset, 12.0, 1.0);
    EXPECT_GT(fit.samples, 300);
}

TEST(CleanMask, RemovesSpecksKeepsBlobs) {
    cv::Mat mask = cv::Mat::zeros(50, 50, CV_8UC1);
    mask(cv::Rect(5, 5, 2, 2)).setTo(255);
    mask(cv::Rect(20, 20, 10, 12)).setTo(255);
    mask.at<std::uint8_t>(25, 25) = 0;  // a hole the closing fills
    clean_mask(mask, 30);
    EXPECT_EQ(cv::countNonZero(mask(cv::Rect(0, 0, 10, 10))), 0);
    EXPECT_EQ(mask.at<std::uint8_t>(25, 25), 255);
    EXPECT_GT(cv::countNonZero(mask), 100);
}

TEST(BackgroundModel, SettingsOutOfOrderAreAnError) {
    auto s = settings();
    s.stationary_after_s = 0.5;  // below short_history_s
    auto model = BackgroundModel::create(s, kSize, kFps);
    ASSERT_FALSE(model.ok());
    EXPECT_NE(model.error().message.find("/pipeline/object_field"), std::string::npos);
}

// Where someone stood on a spotted floor, the floor there looks like the floor
// around it: its outline has texture on both sides (as many edges as a thing
// has) but no contrast across it. A person lying there differs from it.
TEST(BoundaryContrast, TellsAThingFromMoreOfItsTexturedSurroundings) {
    cv::Mat floor(120, 160, CV_8UC1);
    std::mt19937 rng(7);
    std::uniform_int_distribution<int> spot(0, 3);
    floor.setTo(200);
    for (int y = 2; y < floor.rows; y += 6) {
        for (int x = 2 + spot(rng); x < floor.cols; x += 6) {
            cv::circle(floor, {x, y}, 2, cv::Scalar(60), cv::FILLED);
        }
    }
    cv::Mat blob = cv::Mat::zeros(floor.size(), CV_8UC1);
    cv::rectangle(blob, cv::Rect(50, 40, 60, 30), cv::Scalar(255), cv::FILLED);
    const cv::Mat band = outline_band(blob, 2);
    cv::Mat person = floor.clone();
    person.setTo(90, blob);  // dark clothes lying on the floor
    const double place = boundary_contrast(floor, blob, band);
    const double thing = boundary_contrast(person, blob, band);
    EXPECT_GT(thing, 2.0 * place) << "floor " << place << ", person " << thing;
    // The edges alone do not tell them apart: the floor has as many.
    EXPECT_GT(edge_energy(floor, band), 0.5 * edge_energy(person, band));
    // Either way round: the thing on the outside of its surroundings too.
    cv::Mat around = person.clone();
    around.setTo(200, ~blob);
    EXPECT_GT(boundary_contrast(around, blob, band), 2.0 * place);
}

}  // namespace
}  // namespace vvr::pipeline
