// Ground truth for background subtraction (SyntheticScene::truth_masks,
// milestones, true_events) and the scenes made for it: crowd-start, lights,
// left-bag.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "vvr/pipeline/source/synthetic.hpp"

namespace vvr::pipeline {
namespace {

std::unique_ptr<SyntheticScene> scene(const std::string& spec) {
    auto r = parse_synthetic_scene(spec);
    EXPECT_TRUE(r.ok()) << spec << ": " << (r.ok() ? "" : r.error().message);
    return r.ok() ? std::move(r).value() : nullptr;
}

cv::Mat frame(const SyntheticScene& s, std::int64_t t) {
    cv::Mat bgr;
    s.render(t, bgr);
    return bgr;
}

cv::Mat empty_scene(const SyntheticScene& s) {
    cv::Mat bgr;
    s.render_empty(bgr);
    return bgr;
}

struct Truth {
    cv::Mat moving, stationary;
};

Truth truth(const SyntheticScene& s, std::int64_t t) {
    Truth m;
    EXPECT_TRUE(s.truth_masks(t, m.moving, m.stationary)) << s.name();
    return m;
}

// The frame of a milestone.
std::int64_t at(const SyntheticScene& s, const std::string& name) {
    for (const auto& [n, seconds] : s.milestones()) {
        if (n == name) return std::llround(seconds * s.params().fps);
    }
    ADD_FAILURE() << s.name() << " has no milestone " << name;
    return 0;
}

// 255 where the images differ in any channel.
cv::Mat differs(const cv::Mat& a, const cv::Mat& b) {
    cv::Mat d;
    cv::absdiff(a, b, d);
    std::vector<cv::Mat> ch;
    cv::split(d, ch);
    return cv::max(cv::max(ch[0], ch[1]), ch[2]) > 0;
}

cv::Mat dilated(const cv::Mat& mask) {
    cv::Mat out;
    cv::dilate(mask, out, cv::Mat::ones(3, 3, CV_8U));
    return out;
}

int count(const cv::Mat& mask) { return cv::countNonZero(mask); }

bool same(const cv::Mat& a, const cv::Mat& b) {
    return a.size() == b.size() && a.type() == b.type() && cv::norm(a, b, cv::NORM_INF) == 0.0;
}

// The masks' form, and the moving truth against the frame: moving pixels show
// something other than `reference` (the empty scene as lit at t), and every
// pixel that differs from it is within 1 px of the truth (anti-aliased edges
// of less than half coverage) or in `extra` (an object of frame 0 at rest).
void expect_truth_explains_frame(const SyntheticScene& s, std::int64_t t, const cv::Mat& reference,
                                 const cv::Mat& extra = {}) {
    SCOPED_TRACE(std::string(s.name()) + " t=" + std::to_string(t));
    const Truth m = truth(s, t);
    const cv::Size size(s.params().width, s.params().height);
    for (const cv::Mat* mask : {&m.moving, &m.stationary}) {
        ASSERT_EQ(mask->type(), CV_8UC1);
        ASSERT_EQ(mask->size(), size);
        ASSERT_EQ(count((*mask != 0) & (*mask != 255)), 0);
    }
    ASSERT_EQ(count(m.moving & m.stationary), 0);
    const cv::Mat d = differs(frame(s, t), reference);
    cv::Mat unexplained = d & ~dilated(m.moving | m.stationary);
    if (!extra.empty()) unexplained &= ~extra;
    EXPECT_EQ(count(unexplained), 0);
    EXPECT_GE(count(m.moving & d), 0.97 * count(m.moving));
}

// Every `step`-th frame against the empty scene.
void expect_truth_explains_frames(const SyntheticScene& s, int step) {
    const cv::Mat e = empty_scene(s);
    for (std::int64_t t = 0; t < s.frame_count(); t += step) expect_truth_explains_frame(s, t, e);
}

double max_flow(const cv::Mat& flow) {
    double m = 0.0;
    for (int y = 0; y < flow.rows; ++y) {
        for (int x = 0; x < flow.cols; ++x) m = std::max(m, cv::norm(flow.at<cv::Vec2f>(y, x)));
    }
    return m;
}

// The header's stage rule: motion stages exactly where the true flow is
// non-zero (or, on a first entering frame, a figure appears at the border by
// t+1); otherwise frame t+1 is frame t (`lit`: but for the lighting).
void expect_stage_rule(const SyntheticScene& s, bool lit = false) {
    cv::Mat flow, prev, next;
    s.render(0, prev);
    for (std::int64_t t = 0; t + 1 < s.frame_count(); ++t) {
        SCOPED_TRACE("t=" + std::to_string(t) + " stage=" + to_string(s.stage(t)));
        s.true_flow(t, flow);
        s.render(t + 1, next);
        const double m = max_flow(flow);
        if (is_motion(s.stage(t)) && m == 0.0) {
            ASSERT_EQ(s.stage(t), Stage::entering);
            const cv::Rect r = cv::boundingRect(differs(prev, next));
            ASSERT_GT(r.area(), 0);
            ASSERT_TRUE(r.x == 0 || r.x + r.width == prev.cols) << r;
        } else if (is_motion(s.stage(t))) {
            ASSERT_GE(m, 1.0);
            ASSERT_FALSE(same(prev, next));
        } else {
            ASSERT_EQ(m, 0.0);
            if (!lit) {
                ASSERT_TRUE(same(prev, next));
            }
        }
        std::swap(prev, next);
    }
}

// Mean |I_{t+1}(p + flow(p)) - I_t(p)| over valid moving pixels.
double warp_error(const SyntheticScene& s, std::int64_t t, int* moving) {
    cv::Mat g0, g1, flow, valid;
    cv::cvtColor(frame(s, t), g0, cv::COLOR_BGR2GRAY);
    cv::cvtColor(frame(s, t + 1), g1, cv::COLOR_BGR2GRAY);
    s.true_flow(t, flow);
    s.valid_mask(t, valid);
    cv::Mat map(flow.size(), CV_32FC2);
    for (int y = 0; y < flow.rows; ++y) {
        for (int x = 0; x < flow.cols; ++x) {
            const cv::Vec2f f = flow.at<cv::Vec2f>(y, x);
            map.at<cv::Vec2f>(y, x) = {static_cast<float>(x) + f[0], static_cast<float>(y) + f[1]};
            if (f == cv::Vec2f(0, 0)) valid.at<std::uint8_t>(y, x) = 0;
        }
    }
    cv::Mat warped, diff;
    cv::remap(g1, warped, map, cv::noArray(), cv::INTER_CUBIC, cv::BORDER_REPLICATE);
    cv::absdiff(warped, g0, diff);
    *moving = count(valid);
    return *moving == 0 ? 0.0 : cv::mean(diff, valid)[0];
}

TEST(SyntheticTruthTest, ScenesWithoutTruthLeaveTheMasksAlone) {
    for (const char* name : {"translate", "rotate"}) {
        SCOPED_TRACE(name);
        const auto s = scene(name);
        cv::Mat moving(3, 3, CV_8UC1, cv::Scalar(7)), stationary = moving.clone();
        EXPECT_FALSE(s->truth_masks(0, moving, stationary));
        EXPECT_EQ(moving.size(), cv::Size(3, 3));
        EXPECT_EQ(count(moving != 7) + count(stationary != 7), 0);
        EXPECT_TRUE(s->milestones().empty());
    }
}

TEST(SyntheticTruthTest, MilestonesAreInTimeOrderWithinTheScene) {
    for (const char* name : {"left-box", "fall", "crowd-start", "lights", "left-bag"}) {
        SCOPED_TRACE(name);
        const auto s = scene(name);
        const auto m = s->milestones();
        ASSERT_FALSE(m.empty());
        for (std::size_t i = 0; i < m.size(); ++i) {
            EXPECT_GE(m[i].second, 0.0) << m[i].first;
            EXPECT_LT(m[i].second, s->params().seconds) << m[i].first;
            if (i > 0) {
                EXPECT_LE(m[i - 1].second, m[i].second) << m[i].first;
            }
        }
    }
}

TEST(SyntheticTruthTest, LeftBoxCarriesTheBoxUntilItIsDown) {
    const auto s = scene("left-box");
    expect_truth_explains_frames(*s, 5);
    const std::int64_t down = at(*s, "box_down");
    EXPECT_NEAR(down / 25.0, 11.28, 0.05);
    // Carried: the box is part of the moving figure, nothing is stationary.
    const Truth carried = truth(*s, down - 1);
    EXPECT_EQ(count(carried.stationary), 0);
    const int figure_and_box = count(carried.moving);
    // Down: the box is stationary, the figure alone moving.
    const Truth down_truth = truth(*s, down);
    EXPECT_GT(count(down_truth.stationary), 500);
    EXPECT_NEAR(count(down_truth.moving) + count(down_truth.stationary), figure_and_box,
                0.02 * figure_and_box);
    // At the end only the box: stationary, where the frame shows it.
    const std::int64_t last = s->frame_count() - 1;
    const Truth end = truth(*s, last);
    EXPECT_EQ(count(end.moving), 0);
    EXPECT_EQ(count(end.stationary), count(down_truth.stationary));
    EXPECT_EQ(count(end.stationary & ~differs(frame(*s, last), empty_scene(*s))), 0);
    EXPECT_EQ(count(truth(*s, at(*s, "figure_in") - 1).moving), 0);
    EXPECT_GT(count(truth(*s, at(*s, "figure_in")).moving), 0);
}

TEST(SyntheticTruthTest, FallHasOnlyTheFigure) {
    const auto s = scene("fall");
    expect_truth_explains_frames(*s, 5);
    for (std::int64_t t = 0; t < s->frame_count(); t += 25) {
        EXPECT_EQ(count(truth(*s, t).stationary), 0) << t;
    }
    const Truth lying = truth(*s, at(*s, "fallen") + 10);
    const cv::Rect body = cv::boundingRect(lying.moving);
    EXPECT_GT(body.width, 2 * body.height);
}

TEST(SyntheticTruthTest, CrowdStartsInViewAndLeaves) {
    const auto s = scene("crowd-start");
    EXPECT_EQ(s->frame_count(), 500);
    expect_truth_explains_frames(*s, 5);

    // Frame 0: four people, apart, one over the middle of the frame.
    const Truth first = truth(*s, 0);
    cv::Mat labels, stats, centroids;
    const int n = cv::connectedComponentsWithStats(first.moving, labels, stats, centroids);
    int people = 0;
    for (int i = 1; i < n; ++i) people += stats.at<int>(i, cv::CC_STAT_AREA) > 1500;
    EXPECT_EQ(people, 4);
    EXPECT_EQ(first.moving.at<std::uint8_t>(200, 192), 255);
    EXPECT_EQ(count(first.stationary), 0);
    EXPECT_EQ(s->stage(0), Stage::still);
    // They stand for a second.
    EXPECT_TRUE(same(frame(*s, 0), frame(*s, 24)));

    const std::int64_t all_gone = at(*s, "all_gone");
    std::int64_t last = 0;
    for (const char* p : {"p1_gone", "p2_gone", "p3_gone", "p4_gone"}) {
        const std::int64_t gone = at(*s, p);
        EXPECT_GT(gone, 25) << p;
        EXPECT_GT(count(truth(*s, gone - 1).moving), 0) << p;
        last = std::max(last, gone);
    }
    EXPECT_EQ(all_gone, last);
    EXPECT_LE(all_gone, 8 * 25);
    // Then nobody, until the walker comes.
    const std::int64_t walker = at(*s, "walker_in");
    EXPECT_GT(walker, all_gone + 25);
    const cv::Mat e = empty_scene(*s);
    for (std::int64_t t = all_gone; t < walker; ++t) {
        const Truth m = truth(*s, t);
        ASSERT_EQ(count(m.moving) + count(m.stationary), 0) << t;
        ASSERT_TRUE(same(frame(*s, t), e)) << t;
    }
    EXPECT_GT(count(truth(*s, walker).moving), 0);
    EXPECT_EQ(count(truth(*s, s->frame_count() - 1).moving), 0);
    expect_stage_rule(*s);
}

// The lighting as the header documents it: +35 grey levels from "step", then
// -40 more, linearly from "ramp_start" to "ramp_end".
double light_offset(const SyntheticScene& s, std::int64_t t) {
    const std::int64_t rs = at(s, "ramp_start");
    const std::int64_t re = at(s, "ramp_end");
    const double o = t >= at(s, "step") ? 35.0 : 0.0;
    if (t >= re) return o - 40.0;
    if (t <= rs) return o;
    return o + -40.0 * static_cast<double>(t - rs) / static_cast<double>(re - rs);
}

double mean_grey(const cv::Mat& bgr, const cv::Mat& mask) {
    cv::Mat g;
    cv::cvtColor(bgr, g, cv::COLOR_BGR2GRAY);
    return cv::mean(g, mask)[0];
}

TEST(SyntheticTruthTest, LightsStepAndRampWhilePeopleWalk) {
    EXPECT_EQ(scene("lights")->params().noise, 3.0);
    EXPECT_EQ(scene("lights?noise=0")->params().noise, 0.0);
    EXPECT_EQ(scene("lights?noise=5")->params().noise, 5.0);
    EXPECT_EQ(scene("left-bag")->params().noise, 0.0);
    SceneParams p;
    EXPECT_EQ(make_synthetic_scene("lights", p).value()->params().noise, 3.0);
    p.noise = 0.0;
    EXPECT_EQ(make_synthetic_scene("lights", p).value()->params().noise, 0.0);

    const auto s = scene("lights?noise=0");
    EXPECT_EQ(s->frame_count(), 600);
    const std::int64_t step = at(*s, "step");
    EXPECT_EQ(step, 200);
    EXPECT_EQ(at(*s, "ramp_start"), 300);
    EXPECT_EQ(at(*s, "ramp_end"), 500);

    // The truth is the people, against the empty scene as lit at t.
    const cv::Mat e = empty_scene(*s);
    int with_people = 0;
    for (std::int64_t t = 0; t < s->frame_count(); t += 5) {
        cv::Mat lit;
        e.convertTo(lit, -1, 1.0, light_offset(*s, t));
        expect_truth_explains_frame(*s, t, lit);
        const Truth m = truth(*s, t);
        EXPECT_EQ(count(m.stationary), 0);
        with_people += count(m.moving) > 0;
    }
    EXPECT_GT(with_people, 0.75 * 120);
    EXPECT_GT(count(truth(*s, step).moving), 0);  // someone walks through the step

    // The step: within one frame, by 35 grey levels away from the people.
    const cv::Mat away = ~(dilated(truth(*s, step - 1).moving) | dilated(truth(*s, step).moving));
    EXPECT_NEAR(mean_grey(frame(*s, step), away) - mean_grey(frame(*s, step - 1), away), 35.0,
                0.01);
    EXPECT_NEAR(mean_grey(frame(*s, step), {}) - mean_grey(frame(*s, step - 1), {}), 35.0, 1.0);
    EXPECT_TRUE(same(frame(*s, step - 2), frame(*s, step - 1)) ||
                count(truth(*s, step - 2).moving) > 0);
    // The ramp: 40 levels darker over 8 s.
    const std::int64_t rs = at(*s, "ramp_start"), re = at(*s, "ramp_end");
    const cv::Mat away_ramp = ~(dilated(truth(*s, rs).moving) | dilated(truth(*s, re).moving));
    EXPECT_NEAR(mean_grey(frame(*s, re), away_ramp) - mean_grey(frame(*s, rs), away_ramp), -40.0,
                0.01);

    // The default noise: σ = 3 on top of the same frames.
    const auto noisy = scene("lights");
    cv::Mat a, b, n;
    cv::cvtColor(frame(*noisy, 250), a, cv::COLOR_BGR2GRAY);
    cv::cvtColor(frame(*s, 250), b, cv::COLOR_BGR2GRAY);
    cv::subtract(a, b, n, cv::noArray(), CV_32F);
    cv::Scalar mean, sd;
    cv::meanStdDev(n, mean, sd);
    EXPECT_NEAR(sd[0], 3.0, 0.15);

    expect_stage_rule(*s, true);
}

TEST(SyntheticTruthTest, LeftBagLeavesTheBagAndLosesTheSuitcase) {
    const auto s = scene("left-bag");
    EXPECT_EQ(s->frame_count(), 1125);
    const cv::Mat e = empty_scene(*s);
    // Frame 0: nobody, the suitcase at its place; it is not in the empty scene.
    const cv::Mat suitcase = differs(frame(*s, 0), e);
    EXPECT_GT(count(suitcase), 800);
    EXPECT_EQ(s->stage(0), Stage::empty);
    const Truth first = truth(*s, 0);
    EXPECT_EQ(count(first.moving) + count(first.stationary), 0);

    const std::int64_t down = at(*s, "bag_down");
    const std::int64_t taken = at(*s, "object_taken");
    EXPECT_NEAR(down / 25.0, 8.0, 0.5);
    EXPECT_NEAR(taken / 25.0, 24.0, 0.5);
    for (std::int64_t t = 0; t < s->frame_count(); t += 5) {
        expect_truth_explains_frame(*s, t, e, t < taken ? suitcase : cv::Mat());
    }

    // The bag: moving while carried, stationary from the frame it rests on the floor.
    EXPECT_EQ(count(truth(*s, down - 1).stationary), 0);
    const cv::Mat bag = truth(*s, down).stationary;
    const cv::Rect r = cv::boundingRect(bag);
    EXPECT_GT(count(bag), 500);
    EXPECT_LE(r.width, 32);
    EXPECT_LE(r.height, 28);
    EXPECT_NEAR(r.y + r.height, 0.86 * 288, 2.0);
    EXPECT_EQ(count(bag & ~differs(frame(*s, down), e)), 0);

    // The suitcase's place: stationary from the frame it leaves it, where no
    // one stands in front of it.
    const cv::Mat inner_place = [&] {
        cv::Mat m;
        cv::erode(suitcase, m, cv::Mat::ones(3, 3, CV_8U));
        return m;
    }();
    const Truth before = truth(*s, taken - 1);
    EXPECT_EQ(count(before.stationary & suitcase), 0);
    EXPECT_EQ(count(before.stationary & ~bag), 0);
    const Truth lifted = truth(*s, taken);
    EXPECT_EQ(count(inner_place & ~lifted.moving & ~lifted.stationary), 0);
    EXPECT_GT(count(lifted.stationary & suitcase), 0);

    // To the end: the bag and the empty place, nobody.
    const std::int64_t last = s->frame_count() - 1;
    const Truth end = truth(*s, last);
    EXPECT_EQ(count(end.moving), 0);
    EXPECT_EQ(count(inner_place & ~end.stationary), 0);
    EXPECT_EQ(count(bag & ~end.stationary), 0);
    EXPECT_EQ(s->stage(last), Stage::object_left);

    // Everyone leaves; walkers never stand still for more than about a second.
    for (const char* p :
         {"walker1_gone", "walker2_gone", "walker3_gone", "carrier_gone", "taker_gone"}) {
        EXPECT_LT(at(*s, p), last) << p;
    }
    EXPECT_LT(at(*s, "carrier_gone"), taken);
    EXPECT_LT(at(*s, "taker_gone"), at(*s, "walker2_gone"));

    // A walker in front of the bag: those pixels are moving only.
    bool crossed = false;
    for (std::int64_t t = at(*s, "walker2_in"); t < at(*s, "walker2_gone"); ++t) {
        const Truth m = truth(*s, t);
        if (count(m.moving & bag) > 100) {
            crossed = true;
            EXPECT_EQ(count(m.stationary & m.moving), 0);
            int moving = 0;
            EXPECT_LT(warp_error(*s, t, &moving), 3.0);
            EXPECT_GT(moving, 500);
            break;
        }
    }
    EXPECT_TRUE(crossed);
    // The suitcase's lift moves as the flow says.
    int moving = 0;
    EXPECT_LT(warp_error(*s, taken + 5, &moving), 3.0);
    EXPECT_GT(moving, 500);

    expect_stage_rule(*s);
}

TEST(SyntheticTruthTest, FramesRenderTheSameTwice) {
    for (const char* name : {"crowd-start", "lights", "left-bag"}) {
        SCOPED_TRACE(name);
        const std::string spec = std::string(name) + "?noise=2&seed=5";
        const auto a = scene(spec);
        const auto b = scene(spec);
        const std::int64_t n = a->frame_count();
        for (const std::int64_t t : {n - 1, std::int64_t{0}, n / 3, std::int64_t{200}, n / 2}) {
            EXPECT_TRUE(same(frame(*a, t), frame(*b, t))) << t;
            EXPECT_TRUE(same(frame(*a, t), frame(*a, t))) << t;
            const Truth ta = truth(*a, t), tb = truth(*b, t);
            EXPECT_TRUE(same(ta.moving, tb.moving) && same(ta.stationary, tb.stationary)) << t;
        }
        EXPECT_FALSE(same(frame(*a, n / 3), frame(*scene(std::string(name) + "?seed=6"), n / 3)));
    }
}

std::string parse_error(const std::string& spec) {
    auto r = parse_synthetic_scene(spec);
    EXPECT_FALSE(r.ok()) << spec;
    if (r.ok()) return "";
    EXPECT_EQ(r.error().kind, ErrorKind::usage) << spec;
    EXPECT_EQ(r.error().message.rfind("synthetic:" + spec + ": ", 0), 0u) << r.error().message;
    return r.error().message;
}

::testing::AssertionResult contains(const std::string& text, const std::string& part) {
    if (text.find(part) != std::string::npos) return ::testing::AssertionSuccess();
    return ::testing::AssertionFailure() << "'" << part << "' not in: " << text;
}

TEST(SyntheticTruthTest, ParseErrorsNameTheKey) {
    EXPECT_TRUE(contains(parse_error("walk"), "crowd-start, lights, left-bag"));
    EXPECT_TRUE(contains(parse_error("crowd-start?vx=1"), "unknown parameter 'vx'"));
    EXPECT_TRUE(contains(parse_error("lights?omega=1"), "unknown parameter 'omega'"));
    EXPECT_TRUE(
        contains(parse_error("lights?noise=-1"), "noise=-1: expected a number in [0, 100]"));
    EXPECT_TRUE(contains(parse_error("lights?noise=x"), "noise=x: expected a number"));
    EXPECT_TRUE(contains(parse_error("left-bag?seconds=10"), "seconds=10: expected at least"));
    EXPECT_TRUE(contains(parse_error("crowd-start?seconds=5"), "seconds=5: expected at least"));
    EXPECT_TRUE(contains(parse_error("left-bag?width=9"), "width=9: expected an integer"));
    const std::string m = parse_error("crowd-start?fps=0&bogus=2");
    EXPECT_TRUE(contains(m, "fps=0"));
    EXPECT_TRUE(contains(m, "'bogus'"));
    // A longer duration stretches the end.
    EXPECT_EQ(scene("left-bag?seconds=60")->frame_count(), 1500);
    EXPECT_EQ(at(*scene("left-bag?seconds=60"), "bag_down"), at(*scene("left-bag"), "bag_down"));
}

// The stories' events at the default rules, as told from the scenes'
// descriptions (synthetic.hpp): each figure in and out of view, its stops of
// 3 s or more after walking (left-box's figure stands 7 s, setting the box
// down meanwhile), the fall, the boxes left and taken.
TEST(SyntheticTruthTest, TrueEventsTellTheStories) {
    using Told = std::vector<std::pair<std::string, double>>;
    const std::vector<std::pair<std::string, Told>> stories = {
        {"left-box",
         {{"entered", 4.24},
          {"stopped", 7.16},
          {"left_behind", 15.00},
          {"left_scene", 18.88},
          {"scene_empty", 18.88}}},
        {"fall",
         {{"entered", 2.12}, {"fell", 5.92}, {"left_scene", 23.72}, {"scene_empty", 23.72}}},
        {"crowd-start",
         {{"left_scene", 2.08},
          {"left_scene", 4.48},
          {"left_scene", 6.60},
          {"left_scene", 7.12},
          {"entered", 11.04},
          {"left_scene", 18.20}}},
        {"lights",
         {{"entered", 0.56},
          {"entered", 7.04},
          {"left_scene", 7.72},
          {"entered", 14.04},
          {"left_scene", 14.20},
          {"left_scene", 21.20}}},
        {"left-bag",
         {{"entered", 1.04},
          {"entered", 3.76},
          {"left_scene", 8.20},
          {"left_behind", 9.12},
          {"left_scene", 13.48},
          {"entered", 14.04},
          {"entered", 20.56},
          {"left_scene", 21.20},
          {"removed", 23.88},
          {"left_scene", 29.80},
          {"entered", 30.04},
          {"left_scene", 37.20},
          {"scene_empty", 37.20},
          {"abandoned", 39.16}}},
        {"translate", {}},
        {"rotate", {}},
    };
    for (const auto& [name, told] : stories) {
        SCOPED_TRACE(name);
        const auto s = scene(name);
        const auto events = s->true_events();
        std::vector<std::pair<std::string, double>> got;
        for (const TrueEvent& e : events) got.emplace_back(e.type, std::round(e.t * 100.0) / 100.0);
        Told sorted = told;
        std::stable_sort(sorted.begin(), sorted.end(),
                         [](const auto& a, const auto& b) { return a.second < b.second; });
        std::stable_sort(got.begin(), got.end(),
                         [](const auto& a, const auto& b) { return a.second < b.second; });
        EXPECT_EQ(got, sorted);
        const cv::Rect frame_rect(0, 0, s->params().width, s->params().height);
        for (const TrueEvent& e : events) {
            SCOPED_TRACE(e.type + " at " + std::to_string(e.t));
            EXPECT_GT(e.box.area(), 0);
            EXPECT_EQ(e.box & frame_rect, e.box);
            if (e.type == "scene_empty") {
                EXPECT_EQ(e.box, frame_rect);
                continue;
            }
            // The box is of what the event is about: mostly covered by it
            // (the figure moving, the box stationary) at the event's time.
            const bool place =
                e.type == "left_behind" || e.type == "abandoned" || e.type == "removed";
            const std::int64_t t = std::min<std::int64_t>(
                s->frame_count() - 1,
                std::llround(e.t * s->params().fps) + (e.type == "entered" ? 15 : 0) +
                    (e.type == "fell" ? 25 : 0) - (e.type == "left_scene" ? 13 : 0));
            // A removed box's place shows once the taker has walked off with it.
            const Truth m = truth(*s, e.type == "removed" ? t + 100 : t);
            const cv::Mat mask = place ? m.stationary : m.moving;
            EXPECT_GT(count(mask(e.box)), e.box.area() / 3);
        }
    }
    // The rules' times move the events they time.
    const auto s = scene("left-box");
    TrueEventRules patient;
    patient.stopped_after_s = 7.5;  // the figure stands 7.1 s
    const auto events = s->true_events(patient);
    EXPECT_EQ(std::count_if(events.begin(), events.end(),
                            [](const TrueEvent& e) { return e.type == "stopped"; }),
              0);
}

}  // namespace
}  // namespace vvr::pipeline
