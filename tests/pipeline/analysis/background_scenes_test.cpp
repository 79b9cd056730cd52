// The background model on the synthetic scenes made for it (crowd-start,
// lights, left-bag), scored against their ground-truth masks.

#include <cstdint>
#include <cstdio>
#include <map>
#include <string>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "vvr/pipeline/analysis/object_field.hpp"
#include "vvr/pipeline/source/synthetic.hpp"

namespace vvr::pipeline {
namespace {

struct Score {
    double tp = 0, fp = 0, fn = 0;
    void add(const cv::Mat& found, const cv::Mat& truth) {
        const double both = cv::countNonZero(found & truth);
        tp += both;
        fp += cv::countNonZero(found) - both;
        fn += cv::countNonZero(truth) - both;
    }
    double f1() const { return tp == 0 ? 0.0 : 2 * tp / (2 * tp + fp + fn); }
};

// One scene through the default object field, as the pipeline runs it:
// presmoothed grey and colour at 384x288.
struct SceneRun {
    std::unique_ptr<SyntheticScene> scene;
    std::map<std::string, double> milestones;
    std::vector<ObjectMasks> masks;
    std::vector<cv::Mat> moving_truth;
    std::vector<cv::Mat> stationary_truth;
    // Truth no model can see: people standing where they stood in frame 0,
    // unchanged since (they are part of the only view of the scene there is).
    std::vector<cv::Mat> unknowable;

    double fps() const { return scene->params().fps; }
    std::int64_t frame_at(const std::string& milestone) const {
        return std::llround(milestones.at(milestone) * fps());
    }
};

SceneRun run_scene(const std::string& spec, const config::ObjectFieldSettings& settings = {}) {
    SceneRun r;
    auto scene = parse_synthetic_scene(spec);
    EXPECT_TRUE(scene.ok()) << scene.error().message;
    r.scene = std::move(scene).value();
    for (const auto& [name, t] : r.scene->milestones()) r.milestones[name] = t;
    const cv::Size size(r.scene->params().width, r.scene->params().height);
    auto field = ObjectField::create(settings, 1.0f, size, r.fps());
    EXPECT_TRUE(field.ok()) << field.error().message;
    cv::Mat bgr;
    cv::Mat grey;
    cv::Mat first;
    for (std::int64_t t = 0; t < r.scene->frame_count(); ++t) {
        r.scene->render(t, bgr);
        cv::cvtColor(bgr, grey, cv::COLOR_BGR2GRAY);
        if (t == 0) first = grey.clone();
        cv::GaussianBlur(grey, grey, {0, 0}, 1.0, 0, cv::BORDER_REPLICATE);
        r.masks.push_back(field->update(grey, bgr));
        cv::Mat moving;
        cv::Mat stationary;
        EXPECT_TRUE(r.scene->truth_masks(t, moving, stationary));
        cv::Mat same;
        cv::compare(cv::abs(grey - first) + cv::abs(first - grey), 12, same, cv::CMP_LT);
        const cv::Mat& at_start = r.moving_truth.empty() ? moving : r.moving_truth[0];
        r.unknowable.push_back(moving & at_start & same);
        r.moving_truth.push_back(moving);
        r.stationary_truth.push_back(stationary);
    }
    return r;
}

double fraction(const cv::Mat& mask) {
    return static_cast<double>(cv::countNonZero(mask)) / static_cast<double>(mask.total());
}

// F1 over the whole scene, but for `latency` frames after each listed
// milestone for the stationary masks (the model needs stationary_after_s to
// call a thing stationary: until then it is correctly still "moving").
std::pair<double, double> f1(const SceneRun& r, const std::vector<std::string>& changes,
                             std::int64_t latency) {
    Score moving;
    Score stationary;
    for (std::size_t t = 0; t < r.masks.size(); ++t) {
        bool settling = false;
        for (const auto& c : changes) {
            const std::int64_t from = r.frame_at(c);
            settling |= static_cast<std::int64_t>(t) >= from &&
                        static_cast<std::int64_t>(t) < from + latency;
        }
        if (settling) continue;
        const cv::Mat known = ~r.unknowable[t];
        moving.add(r.masks[t].moving & known, r.moving_truth[t] & known);
        stationary.add(r.masks[t].stationary, r.stationary_truth[t]);
    }
    return {moving.f1(), stationary.f1()};
}

const config::ObjectFieldSettings kDefaults;
const std::int64_t kLatency = std::llround((kDefaults.stationary_after_s + 1.0) * 25.0);

TEST(BackgroundScenes, CrowdStartPlacesAreBackgroundSoonAfterThePeopleLeave) {
    const SceneRun r = run_scene("crowd-start");
    // A start place: the person's truth in frame 0, eroded (edges blur).
    cv::Mat start;
    cv::erode(r.moving_truth[0], start, cv::Mat(), {-1, -1}, 2);
    ASSERT_GT(cv::countNonZero(start), 1000);
    // The last person's start place is free once they have gone; from then
    // on, the places must be background within 5 s.
    const std::int64_t gone = r.frame_at("all_gone");
    std::int64_t clear = -1;
    for (std::int64_t t = gone; t < r.frame_at("walker_in"); ++t) {
        const auto& m = r.masks[static_cast<std::size_t>(t)];
        const int left = cv::countNonZero((m.moving | m.stationary) & start);
        if (left == 0 && clear < 0) clear = t;
        if (clear >= 0) {
            EXPECT_EQ(left, 0) << "frame " << t;
        }
    }
    ASSERT_GE(clear, 0) << "the start places never became background";
    const double seconds = static_cast<double>(clear - gone) / r.fps();
    std::printf("crowd-start: start places background %.2f s after all_gone\n", seconds);
    RecordProperty("clear_after_all_gone_s", std::to_string(seconds));
    EXPECT_LE(seconds, 5.0);
    const auto [moving, stationary] = f1(r, {}, 0);
    std::printf("crowd-start: F1 moving %.3f\n", moving);
    RecordProperty("f1_moving", std::to_string(moving));
    EXPECT_GE(moving, 0.8);
    for (const auto& m : r.masks) EXPECT_EQ(cv::countNonZero(m.stationary), 0);
}

TEST(BackgroundScenes, LightsNeverFillTheFrame) {
    const SceneRun r = run_scene("lights");
    const std::int64_t step = r.frame_at("step");
    double worst_after_2s = 0.0;
    double worst_ramp = 0.0;
    for (std::int64_t t = 0; t < r.scene->frame_count(); ++t) {
        const auto& m = r.masks[static_cast<std::size_t>(t)];
        cv::Mat extra = (m.moving | m.stationary) & ~r.moving_truth[static_cast<std::size_t>(t)];
        const double f = fraction(extra);
        if (t >= step + 50) worst_after_2s = std::max(worst_after_2s, f);
        if (t >= r.frame_at("ramp_start") && t < r.frame_at("ramp_end")) {
            worst_ramp = std::max(worst_ramp, f);
        }
    }
    std::printf("lights: false foreground at most %.4f after the step (+2 s), %.4f on the ramp\n",
                worst_after_2s, worst_ramp);
    EXPECT_LT(worst_after_2s, 0.01);
    EXPECT_LT(worst_ramp, 0.01);
    const auto [moving, stationary] = f1(r, {}, 0);
    std::printf("lights: F1 moving %.3f\n", moving);
    RecordProperty("f1_moving", std::to_string(moving));
    EXPECT_GE(moving, 0.8);
}

TEST(BackgroundScenes, LeftBagIsStationaryThePassersByAreNot) {
    const SceneRun r = run_scene("left-bag");
    const std::int64_t down = r.frame_at("bag_down");
    const std::int64_t taken = r.frame_at("object_taken");
    const cv::Mat bag = r.stationary_truth[static_cast<std::size_t>(down + 1)].clone();
    cv::Mat place = r.stationary_truth.back() & ~bag;  // the suitcase's old place
    ASSERT_GT(cv::countNonZero(bag), 100);
    ASSERT_GT(cv::countNonZero(place), 100);
    std::int64_t found = -1;
    for (std::int64_t t = down; t < r.scene->frame_count(); ++t) {
        const auto& m = r.masks[static_cast<std::size_t>(t)];
        // A walker in front of the bag hides it: score the bag where it shows.
        const cv::Mat shown = bag & r.stationary_truth[static_cast<std::size_t>(t)];
        if (cv::countNonZero(shown) < cv::countNonZero(bag) / 2) continue;  // mostly hidden
        const bool is = cv::countNonZero(m.stationary & shown) > cv::countNonZero(shown) / 2;
        if (is && found < 0) found = t;
        if (found >= 0) {
            EXPECT_TRUE(is) << "frame " << t;
        }
    }
    ASSERT_GE(found, 0);
    const double latency = static_cast<double>(found - down) / r.fps();
    std::printf("left-bag: bag stationary %.2f s after it was put down\n", latency);
    EXPECT_LE(latency, kDefaults.stationary_after_s + 1.0);
    const auto& last = r.masks.back();
    EXPECT_GT(cv::countNonZero(last.stationary & place), cv::countNonZero(place) / 2);
    // The passers-by are never stationary: nothing stationary outside the truth's places.
    for (std::size_t t = 0; t < r.masks.size(); ++t) {
        cv::Mat wrong = r.masks[t].stationary & r.moving_truth[t] & ~bag & ~place;
        EXPECT_LT(cv::countNonZero(wrong), 20) << "frame " << t;
    }
    const auto [moving, stationary] = f1(r, {"bag_down", "object_taken"}, kLatency);
    std::printf("left-bag: F1 moving %.3f, stationary %.3f\n", moving, stationary);
    RecordProperty("f1_moving", std::to_string(moving));
    RecordProperty("f1_stationary", std::to_string(stationary));
    EXPECT_GE(moving, 0.8);
    EXPECT_GE(stationary, 0.8);
    (void)taken;
}

}  // namespace
}  // namespace vvr::pipeline
