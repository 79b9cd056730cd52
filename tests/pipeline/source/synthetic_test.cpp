#include "vvr/pipeline/source/synthetic.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <thread>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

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

cv::Mat grey(const cv::Mat& bgr) {
    cv::Mat g, f;
    cv::cvtColor(bgr, g, cv::COLOR_BGR2GRAY);
    g.convertTo(f, CV_32F);
    return f;
}

bool same(const cv::Mat& a, const cv::Mat& b) {
    return a.size() == b.size() && a.type() == b.type() && cv::norm(a, b, cv::NORM_INF) == 0.0;
}

struct FlowStats {
    double max = 0.0;
    int moving = 0;  // pixels with non-zero flow
};

FlowStats flow_stats(const cv::Mat& flow) {
    FlowStats s;
    float max2 = 0.0f;
    for (int y = 0; y < flow.rows; ++y) {
        const auto* f = flow.ptr<cv::Vec2f>(y);
        for (int x = 0; x < flow.cols; ++x) {
            const float m2 = f[x][0] * f[x][0] + f[x][1] * f[x][1];
            max2 = std::max(max2, m2);
            s.moving += m2 > 0.0f;
        }
    }
    s.max = std::sqrt(max2);
    return s;
}

// Mean |I_{t+1}(p + flow(p)) - I_t(p)| over valid pixels (only moving ones when
// asked): small when the rendered motion is the ground-truth motion.
double warp_error(const SyntheticScene& s, std::int64_t t, bool moving_only, int* count) {
    const cv::Mat g0 = grey(frame(s, t));
    const cv::Mat g1 = grey(frame(s, t + 1));
    cv::Mat flow, mask;
    s.true_flow(t, flow);
    s.valid_mask(t, mask);
    cv::Mat map(flow.size(), CV_32FC2);
    for (int y = 0; y < flow.rows; ++y) {
        for (int x = 0; x < flow.cols; ++x) {
            const cv::Vec2f f = flow.at<cv::Vec2f>(y, x);
            map.at<cv::Vec2f>(y, x) = {static_cast<float>(x) + f[0], static_cast<float>(y) + f[1]};
            if (moving_only && f == cv::Vec2f(0, 0)) mask.at<std::uint8_t>(y, x) = 0;
        }
    }
    cv::Mat warped;
    cv::remap(g1, warped, map, cv::noArray(), cv::INTER_CUBIC, cv::BORDER_REPLICATE);
    *count = cv::countNonZero(mask);
    return *count == 0 ? 0.0 : cv::mean(cv::abs(warped - g0), mask)[0];
}

// Stages with runs merged: the story's outline.
std::vector<Stage> outline(const SyntheticScene& s) {
    std::vector<Stage> runs;
    for (std::int64_t t = 0; t < s.frame_count(); ++t) {
        if (runs.empty() || runs.back() != s.stage(t)) runs.push_back(s.stage(t));
    }
    return runs;
}

TEST(SyntheticTest, StageNames) {
    EXPECT_STREQ(to_string(Stage::empty), "empty");
    EXPECT_STREQ(to_string(Stage::entering), "entering");
    EXPECT_STREQ(to_string(Stage::moving), "moving");
    EXPECT_STREQ(to_string(Stage::still), "still");
    EXPECT_STREQ(to_string(Stage::object_left), "object_left");
    EXPECT_STREQ(to_string(Stage::exiting), "exiting");
    EXPECT_TRUE(is_motion(Stage::entering) && is_motion(Stage::moving) &&
                is_motion(Stage::exiting));
    EXPECT_FALSE(is_motion(Stage::empty) || is_motion(Stage::still) ||
                 is_motion(Stage::object_left));
}

TEST(SyntheticTest, FrameCountIsRoundedSecondsTimesFps) {
    EXPECT_EQ(scene("translate?seconds=1.02&fps=25")->frame_count(), 26);  // 25.5
    EXPECT_EQ(scene("translate?seconds=1.01&fps=25")->frame_count(), 25);  // 25.25
    EXPECT_EQ(scene("rotate?seconds=2&fps=7.5")->frame_count(), 15);
    // Default durations.
    EXPECT_EQ(scene("left-box")->frame_count(), 1000);
    EXPECT_EQ(scene("fall")->frame_count(), 750);
    EXPECT_EQ(scene("translate")->frame_count(), 100);
    EXPECT_EQ(scene("left-box")->params().seconds, 40.0);
}

TEST(SyntheticTest, SameParametersGiveSameFramesInAnyOrder) {
    for (const char* name : {"translate", "rotate", "left-box", "fall"}) {
        SCOPED_TRACE(name);
        const std::string spec = std::string(name) + "?noise=2&seed=5";
        const auto a = scene(spec);
        const auto b = scene(spec);
        const std::int64_t n = a->frame_count();
        const std::int64_t ts[] = {n - 1, 0, n / 3, n / 2, 1};
        for (const std::int64_t t : ts) EXPECT_TRUE(same(frame(*a, t), frame(*b, t))) << t;
        // Rendering does not depend on what was rendered before.
        EXPECT_TRUE(same(frame(*a, n / 2), frame(*b, n / 2)));
    }
}

TEST(SyntheticTest, OtherSeedGivesOtherFrames) {
    for (const char* name : {"translate", "rotate", "left-box", "fall"}) {
        SCOPED_TRACE(name);
        const auto a = scene(std::string(name) + "?seed=1");
        const auto b = scene(std::string(name) + "?seed=2");
        EXPECT_FALSE(same(frame(*a, 0), frame(*b, 0)));  // textures
        const auto c = scene(std::string(name) + "?seed=1&noise=3");
        const auto d = scene(std::string(name) + "?seed=2&noise=3");
        cv::Mat na, nb;
        cv::subtract(frame(*c, 0), frame(*a, 0), na, cv::noArray(), CV_16S);
        cv::subtract(frame(*d, 0), frame(*b, 0), nb, cv::noArray(), CV_16S);
        EXPECT_FALSE(same(na, nb));  // noise
    }
}

TEST(SyntheticTest, RenderIsThreadSafe) {
    const auto s = scene("fall?noise=2");
    std::vector<cv::Mat> expected;
    for (std::int64_t t = 140; t < 180; ++t) expected.push_back(frame(*s, t));
    std::vector<cv::Mat> got(expected.size());
    std::vector<std::thread> threads;
    for (int k = 0; k < 2; ++k) {
        threads.emplace_back([&, k] {
            for (std::size_t i = k; i < got.size(); i += 2) got[i] = frame(*s, 140 + i);
        });
    }
    for (auto& th : threads) th.join();
    for (std::size_t i = 0; i < got.size(); ++i) EXPECT_TRUE(same(got[i], expected[i])) << i;
}

TEST(SyntheticTest, TranslateMovesByWholePixelsExactly) {
    // (vx, vy, frames ahead): k (vx, vy) is a whole-pixel shift (dx, dy).
    struct Case {
        double vx, vy;
        int k;
    };
    for (const Case c : {Case{2, 0, 1}, Case{-1, 3, 1}, Case{0.5, 0.25, 4}, Case{0.25, -0.5, 8}}) {
        const std::string spec = "translate?width=96&height=64&vx=" + std::to_string(c.vx) +
                                 "&vy=" + std::to_string(c.vy);
        SCOPED_TRACE(spec);
        const auto s = scene(spec);
        const int dx = static_cast<int>(std::lround(c.vx * c.k));
        const int dy = static_cast<int>(std::lround(c.vy * c.k));
        const cv::Rect from(std::max(0, -dx), std::max(0, -dy), 96 - std::abs(dx),
                            64 - std::abs(dy));
        const cv::Rect to = from + cv::Point(dx, dy);
        for (const std::int64_t t : {0, 7, 50}) {
            const cv::Mat f0 = frame(*s, t);
            const cv::Mat f1 = frame(*s, t + c.k);
            EXPECT_TRUE(same(f0(from), f1(to))) << "t=" << t;
            EXPECT_FALSE(same(f0(from), f1(from))) << "t=" << t;
        }
    }
}

TEST(SyntheticTest, TranslateIsTexturedAndBandLimited) {
    const auto s = scene("translate?vx=0.5&vy=0.25");
    const cv::Mat g = grey(frame(*s, 10));
    cv::Scalar mean, sd;
    cv::meanStdDev(g, mean, sd);
    EXPECT_GT(sd[0], 20.0);
    EXPECT_NEAR(mean[0], 128.0, 15.0);
    // Sub-pixel motion: frame t+1 is frame t resampled at p - v, to within the
    // interpolation error, which is small only for a band-limited texture.
    int count = 0;
    EXPECT_LT(warp_error(*s, 10, false, &count), 1.0);
    EXPECT_GT(count, 0.8 * g.total());
}

TEST(SyntheticTest, TranslateFlowAndMask) {
    const auto s = scene("translate?vx=3.5&vy=-1&seconds=1");
    cv::Mat flow, mask;
    s->true_flow(0, flow);
    ASSERT_EQ(flow.type(), CV_32FC2);
    ASSERT_EQ(flow.size(), cv::Size(384, 288));
    EXPECT_EQ(cv::norm(flow - cv::Scalar(3.5, -1.0), cv::NORM_INF), 0.0);
    s->true_flow(s->frame_count() - 1, flow);
    EXPECT_EQ(cv::norm(flow, cv::NORM_INF), 0.0);
    EXPECT_EQ(s->stage(0), Stage::moving);
    EXPECT_EQ(s->stage(s->frame_count() - 1), Stage::still);

    s->valid_mask(3, mask);
    ASSERT_EQ(mask.type(), CV_8UC1);
    const int border = 4 + 4;  // 4 px + ceil(speed)
    EXPECT_EQ(cv::countNonZero(mask), (384 - 2 * border) * (288 - 2 * border));
    EXPECT_EQ(mask.at<std::uint8_t>(border, border), 255);
    EXPECT_EQ(mask.at<std::uint8_t>(border - 1, 100), 0);
}

TEST(SyntheticTest, RotateFlowIsTheExactRotation) {
    const double omega = 0.05;
    const double radius = 100.0;
    const auto s = scene("rotate?omega=0.05&radius=100&seconds=1");
    const cv::Point2d c(0.5 * (384 - 1), 0.5 * (288 - 1));
    cv::Mat flow, mask;
    s->true_flow(3, flow);
    s->valid_mask(3, mask);
    int inside = 0;
    for (int y = 0; y < 288; y += 3) {
        for (int x = 0; x < 384; x += 3) {
            const double px = x - c.x, py = y - c.y;
            const double r = std::hypot(px, py);
            const cv::Vec2f f = flow.at<cv::Vec2f>(y, x);
            if (r < radius - 1.0) {
                // Rotated position minus position (not ω × r).
                const double ex = std::cos(omega) * px - std::sin(omega) * py - px;
                const double ey = std::sin(omega) * px + std::cos(omega) * py - py;
                ASSERT_NEAR(f[0], ex, 1e-4) << x << "," << y;
                ASSERT_NEAR(f[1], ey, 1e-4) << x << "," << y;
                ++inside;
            } else if (r > radius + 1.0) {
                ASSERT_EQ(f, cv::Vec2f(0, 0)) << x << "," << y;
            }
            const bool near_rim = std::abs(r - radius) < 2.0 + omega * radius;
            if (near_rim) {
                ASSERT_EQ(mask.at<std::uint8_t>(y, x), 0) << x << "," << y;
            }
        }
    }
    EXPECT_GT(inside, 3000);
    EXPECT_EQ(mask.at<std::uint8_t>(static_cast<int>(c.y), static_cast<int>(c.x)), 255);
    // Positive omega turns clockwise on screen: the point above the centre moves right.
    EXPECT_GT(flow.at<cv::Vec2f>(static_cast<int>(c.y) - 50, static_cast<int>(c.x))[0], 2.0f);

    int count = 0;
    EXPECT_LT(warp_error(*s, 3, true, &count), 1.5);
    EXPECT_GT(count, 10000);
}

TEST(SyntheticTest, RotateDefaultRimSpeedIsAboutOnePixel) {
    const auto s = scene("rotate?seconds=1");
    cv::Mat flow;
    s->true_flow(0, flow);
    EXPECT_NEAR(flow_stats(flow).max, 1.0, 0.05);
}

// The rule other tests rely on: motion stages exactly when the ground-truth
// flow is non-zero, and then it is a figure-sized motion of >= 1 px/frame;
// otherwise frames t and t+1 are the same image.
void expect_stage_rule(const SyntheticScene& s) {
    // Buffers are reused: fresh multi-megabyte images per frame cost more in
    // page faults than the scene does.
    cv::Mat flow, prev, next, diff, changed;
    s.render(0, prev);
    for (std::int64_t t = 0; t < s.frame_count(); ++t) {
        SCOPED_TRACE("t=" + std::to_string(t) + " stage=" + to_string(s.stage(t)));
        s.true_flow(t, flow);
        const FlowStats st = flow_stats(flow);
        const bool last = t + 1 == s.frame_count();
        if (!last) s.render(t + 1, next);
        const bool appears = is_motion(s.stage(t)) && st.max == 0.0;
        if (appears) {
            // The first entering frame: nothing is in view yet; only the step
            // of what comes into view at t+1 differs, at the border.
            ASSERT_EQ(s.stage(t), Stage::entering);
            ASSERT_FALSE(last);
            ASSERT_TRUE(t == 0 || !is_motion(s.stage(t - 1)));
            s.true_flow(t + 1, flow);
            cv::absdiff(prev, next, diff);
            cv::cvtColor(diff, changed, cv::COLOR_BGR2GRAY);
            const cv::Rect r = cv::boundingRect(changed);
            ASSERT_GT(r.area(), 0);
            ASSERT_TRUE(r.x == 0 || r.x + r.width == prev.cols) << r;
            ASSERT_LE(r.width, std::ceil(flow_stats(flow).max) + 1) << r;
        } else if (is_motion(s.stage(t))) {
            ASSERT_GE(st.max, 1.0);
            ASSERT_GE(st.moving, 150);
            if (s.stage(t) == Stage::moving) {
                ASSERT_GE(st.moving, 500);
            }
            ASSERT_FALSE(same(prev, next));
        } else {
            ASSERT_EQ(st.max, 0.0);
            if (!last) {
                ASSERT_TRUE(same(prev, next));
            }
        }
        std::swap(prev, next);
    }
}

TEST(SyntheticTest, LeftBoxStagesFollowTheFlow) {
    expect_stage_rule(*scene("left-box"));
    expect_stage_rule(*scene("left-box?width=320&height=240&fps=15&seconds=20&seed=3"));
}

TEST(SyntheticTest, FallStagesFollowTheFlow) {
    expect_stage_rule(*scene("fall"));
    expect_stage_rule(*scene("fall?width=480&height=270&fps=20&seconds=22"));
}

TEST(SyntheticTest, LeftBoxTellsTheStory) {
    const auto s = scene("left-box");
    using enum Stage;
    const std::vector<Stage> expected = {empty, entering, moving,  still,      moving,
                                         still, moving,   exiting, object_left};
    EXPECT_EQ(outline(*s), expected);

    // The box stays: the last frame differs from the empty scene in one
    // box-sized blob on the floor.
    cv::Mat empty_scene, diff;
    s->render_empty(empty_scene);
    EXPECT_TRUE(same(frame(*s, 0), empty_scene));
    cv::absdiff(frame(*s, s->frame_count() - 1), empty_scene, diff);
    cv::Mat changed;
    cv::cvtColor(diff, changed, cv::COLOR_BGR2GRAY);
    changed = changed > 20;
    const cv::Rect blob = cv::boundingRect(changed);
    EXPECT_GT(cv::countNonZero(changed), 300);
    EXPECT_LE(blob.width, 40);
    EXPECT_LE(blob.height, 35);
    EXPECT_GT(blob.y, 288 / 2);
}

TEST(SyntheticTest, FallLiesStillBetweenMotions) {
    const auto s = scene("fall");
    using enum Stage;
    const std::vector<Stage> expected = {empty,  entering, moving, still,   moving, still,
                                         moving, still,    moving, exiting, empty};
    EXPECT_EQ(outline(*s), expected);

    // The longest still stretch (lying) is several seconds and lies between
    // motions, and the figure is lying: wider than tall.
    std::int64_t best = 0, best_start = 0;
    for (std::int64_t t = 0, run = 0; t < s->frame_count(); ++t) {
        run = s->stage(t) == still ? run + 1 : 0;
        if (run > best) {
            best = run;
            best_start = t - run + 1;
        }
    }
    EXPECT_GE(best, 5 * 25);
    EXPECT_TRUE(is_motion(s->stage(best_start - 1)));
    EXPECT_TRUE(is_motion(s->stage(best_start + best)));
    cv::Mat empty_scene, diff, changed;
    s->render_empty(empty_scene);
    cv::absdiff(frame(*s, best_start + best / 2), empty_scene, diff);
    cv::cvtColor(diff, changed, cv::COLOR_BGR2GRAY);
    const cv::Rect body = cv::boundingRect(changed > 20);
    EXPECT_GT(body.width, 2 * body.height);
    EXPECT_TRUE(same(frame(*s, s->frame_count() - 1), empty_scene));
}

TEST(SyntheticTest, StoryFramesMoveAsTheFlowSays) {
    // Walking, lowering the box, falling, getting up: warp t+1 back by the
    // ground truth and compare with t on the moving pixels.
    const auto box = scene("left-box");
    const auto fall = scene("fall");
    struct Case {
        const SyntheticScene* s;
        Stage stage;
        int nth;  // which run of that stage
    };
    for (const Case c : {Case{box.get(), Stage::moving, 0}, Case{box.get(), Stage::moving, 1},
                         Case{box.get(), Stage::moving, 2}, Case{fall.get(), Stage::moving, 1},
                         Case{fall.get(), Stage::moving, 2}}) {
        std::int64_t t = 0;
        for (int run = -1; t < c.s->frame_count(); ++t) {
            if (c.s->stage(t) == c.stage && (t == 0 || c.s->stage(t - 1) != c.stage)) ++run;
            if (run == c.nth) break;
        }
        t += 5;
        SCOPED_TRACE(std::string(c.s->name()) + " t=" + std::to_string(t));
        ASSERT_EQ(c.s->stage(t), c.stage);
        int count = 0;
        const double err = warp_error(*c.s, t, true, &count);
        EXPECT_LT(err, 3.0);
        EXPECT_GT(count, 150);
    }
}

TEST(SyntheticTest, NoiseHasTheRequestedSigma) {
    const auto clean = scene("left-box?seed=4");
    for (const double sigma : {2.0, 8.0}) {
        const auto noisy = scene("left-box?seed=4&noise=" + std::to_string(sigma));
        SCOPED_TRACE(sigma);
        cv::Mat n0, n1;
        cv::subtract(grey(frame(*noisy, 10)), grey(frame(*clean, 10)), n0);
        cv::subtract(grey(frame(*noisy, 11)), grey(frame(*clean, 11)), n1);
        cv::Scalar mean, sd;
        cv::meanStdDev(n0, mean, sd);
        EXPECT_NEAR(sd[0], sigma, 0.04 * sigma);
        EXPECT_NEAR(mean[0], 0.0, 5.0 * sigma / std::sqrt(double(n0.total())));
        // Fresh noise per frame: uncorrelated with the previous frame's.
        const double corr = n0.dot(n1) / std::sqrt(n0.dot(n0) * n1.dot(n1));
        EXPECT_LT(std::abs(corr), 0.02);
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

TEST(SyntheticTest, ParsesKeys) {
    const auto s =
        scene("translate?vx=2&vy=-1&seconds=2&fps=10&width=64&height=48&noise=1.5&seed=42");
    ASSERT_NE(s, nullptr);
    EXPECT_EQ(s->name(), "translate");
    EXPECT_EQ(s->params().width, 64);
    EXPECT_EQ(s->params().height, 48);
    EXPECT_EQ(s->params().fps, 10.0);
    EXPECT_EQ(s->params().noise, 1.5);
    EXPECT_EQ(s->params().seed, 42u);
    EXPECT_EQ(s->params().extra.at("vx"), 2.0);
    EXPECT_EQ(s->frame_count(), 20);
    EXPECT_EQ(frame(*s, 0).size(), cv::Size(64, 48));
    EXPECT_EQ(scene("fall?")->name(), "fall");
}

TEST(SyntheticTest, ParseErrorsNameTheProblem) {
    std::string m = parse_error("walk?width=3");
    EXPECT_TRUE(contains(m, "unknown scene 'walk'"));
    EXPECT_TRUE(contains(m, "left-box, fall, translate, rotate"));

    m = parse_error("left-box?colour=red");
    EXPECT_TRUE(contains(m, "unknown parameter 'colour'"));
    EXPECT_TRUE(contains(m, "width, height, fps, seconds, noise, seed"));
    EXPECT_TRUE(contains(parse_error("left-box?vx=1"), "unknown parameter 'vx'"));
    EXPECT_TRUE(contains(parse_error("rotate?vx=1"), "omega, radius"));

    EXPECT_TRUE(
        contains(parse_error("fall?width=abc"), "width=abc: expected an integer in [16, 4096]"));
    EXPECT_TRUE(contains(parse_error("fall?width=38.5"), "width=38.5: expected an integer"));
    EXPECT_TRUE(
        contains(parse_error("fall?height=8"), "height=8: expected an integer in [16, 4096]"));
    EXPECT_TRUE(contains(parse_error("fall?fps=500"), "fps=500: expected a number in (0, 240]"));
    EXPECT_TRUE(contains(parse_error("fall?fps=0"), "fps=0: expected a number in (0, 240]"));
    EXPECT_TRUE(
        contains(parse_error("fall?seconds=0"), "seconds=0: expected a number in (0, 36000]"));
    EXPECT_TRUE(
        contains(parse_error("fall?seconds=1e9"), "seconds=1e9: expected a number in (0, 36000]"));
    EXPECT_TRUE(contains(parse_error("fall?noise=-1"), "noise=-1: expected a number in [0, 100]"));
    EXPECT_TRUE(
        contains(parse_error("fall?noise=nan"), "noise=nan: expected a number in [0, 100]"));
    EXPECT_TRUE(contains(parse_error("fall?seed=-3"), "seed=-3: expected an integer"));
    EXPECT_TRUE(
        contains(parse_error("translate?vx=100"), "vx=100: expected a number in [-32, 32]"));
    EXPECT_TRUE(contains(parse_error("translate?vy="), "vy=: expected a number"));
    EXPECT_TRUE(
        contains(parse_error("rotate?radius=500"), "radius=500: expected a number in [4, 144]"));
    EXPECT_TRUE(contains(parse_error("translate?seconds=0.01"),
                         "seconds=0.01: expected at least one frame"));
    EXPECT_TRUE(contains(parse_error("left-box?seconds=5"), "seconds=5: expected at least"));
    EXPECT_TRUE(contains(parse_error("fall?width=64&width=64"), "'width' given twice"));
    EXPECT_TRUE(contains(parse_error("fall?width"), "'width' is not key=value"));

    // All problems at once.
    m = parse_error("fall?width=1&fps=x&bogus=2");
    EXPECT_TRUE(contains(m, "width=1"));
    EXPECT_TRUE(contains(m, "fps=x"));
    EXPECT_TRUE(contains(m, "'bogus'"));
}

TEST(SyntheticTest, FactoryValidatesTheSame) {
    SceneParams p;
    EXPECT_TRUE(make_synthetic_scene("left-box", p).ok());

    auto r = make_synthetic_scene("spin", p);
    ASSERT_FALSE(r.ok());
    EXPECT_EQ(r.error().kind, ErrorKind::usage);
    EXPECT_TRUE(contains(r.error().message, "synthetic:spin: unknown scene 'spin'"));

    p.width = 8;
    p.fps = 0;
    r = make_synthetic_scene("left-box", p);
    ASSERT_FALSE(r.ok());
    EXPECT_EQ(r.error().message.rfind("synthetic:left-box: ", 0), 0u) << r.error().message;
    EXPECT_TRUE(contains(r.error().message, "width=8"));
    EXPECT_TRUE(contains(r.error().message, "fps=0"));

    p = SceneParams{};
    p.extra["omega"] = 1.0;
    r = make_synthetic_scene("translate", p);
    ASSERT_FALSE(r.ok());
    EXPECT_TRUE(contains(r.error().message, "unknown parameter 'omega'"));
    r = make_synthetic_scene("rotate", p);
    ASSERT_FALSE(r.ok());
    EXPECT_TRUE(contains(r.error().message, "omega=1: expected a number in [-0.5, 0.5]"));

    p = SceneParams{};
    p.seconds = -1;
    EXPECT_FALSE(make_synthetic_scene("fall", p).ok());
}

}  // namespace
}  // namespace vvr::pipeline
