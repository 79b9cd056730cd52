#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>

#include "gl/gl_test_support.hpp"
#include "render_test_support.hpp"
#include "vvr/render/time_labels.hpp"
#include "vvr/render/volume_renderer.hpp"

namespace vvr::render {
namespace {

using testing::GlTest;
using testing::make_brick;

// Writes an image a test looked at, when it failed, to test-output/render/.
void save_on_failure(const cv::Mat& bgr, const std::string& name) {
    if (!::testing::Test::HasFailure()) return;
    const auto dir = std::filesystem::path(VVR_BINARY_DIR) / "test-output" / "render";
    std::filesystem::create_directories(dir);
    cv::imwrite((dir / (name + "_actual.png")).string(), bgr);
    ADD_FAILURE() << "image written to " << (dir / (name + "_actual.png")).string();
}

// The same for a comparison: the expected image, the actual one and their difference (×8).
void save_on_failure(const cv::Mat& expected, const cv::Mat& actual, const std::string& name) {
    if (!::testing::Test::HasFailure() || expected.empty() || actual.size() != expected.size())
        return;
    const auto dir = std::filesystem::path(VVR_BINARY_DIR) / "test-output" / "render";
    std::filesystem::create_directories(dir);
    cv::Mat diff;
    cv::absdiff(expected, actual, diff);
    cv::imwrite((dir / (name + "_expected.png")).string(), expected);
    cv::imwrite((dir / (name + "_diff.png")).string(), diff * 8);
    save_on_failure(actual, name);
}

// White and opaque above half the range, transparent below.
config::TransferFunctionSettings threshold_tf() {
    config::TransferFunctionSettings tf;
    tf.points = {{0.0f, 0, 0, 0, 0.0f},
                 {0.49f, 0, 0, 0, 0.0f},
                 {0.5f, 1, 1, 1, 1.0f},
                 {1.0f, 1, 1, 1, 1.0f}};
    return tf;
}

config::RenderSettings base_settings() {
    config::RenderSettings s;
    s.width = 400;
    s.height = 400;
    s.bricks = 2;
    s.field = config::RenderField::intensity;
    s.span = config::SpanMode::none;
    s.background = {0.0f, 0.0f, 0.0f};
    s.transfer_function = threshold_tf();
    return s;
}

RingSettings ring_settings(int k, int m) {
    RingSettings r;
    r.bricks = k;
    r.frames_per_brick = m;
    r.span_stride = m;
    r.field = config::RenderField::intensity;
    return r;
}

class VolumeRendererTest : public GlTest {
  protected:
    void SetUp() override {
        GlTest::SetUp();
        if (HasFatalFailure()) return;
        auto r = VolumeRenderer::create();
        ASSERT_TRUE(r.ok()) << r.error().message;
        renderer_.emplace(std::move(r).value());
    }

    // A ring of k bricks of m frames, values from `value`.
    BrickRing ring(int k, int m, cv::Size size, const testing::FieldFunction& value) {
        auto made = BrickRing::create(size, ring_settings(k, m));
        EXPECT_TRUE(made.ok()) << made.error().message;
        for (int j = 0; j < k; ++j) EXPECT_TRUE(made->push(make_brick(j, m, size, value)).ok());
        return std::move(made).value();
    }

    cv::Mat render(const BrickRing& r, const config::RenderSettings& s) {
        auto image = renderer_->render(r, s);
        EXPECT_TRUE(image.ok()) << image.error().message;
        return image.ok() ? *image : cv::Mat();
    }

    // Where a P-space point lands in the last image (pixel, top row 0).
    cv::Point2f pixel(const glm::vec3& p, const config::RenderSettings& s) const {
        const Camera& cam = renderer_->camera();
        const glm::vec4 clip = cam.projection * cam.view * glm::vec4(p, 1.0f);
        const glm::vec2 ndc = glm::vec2(clip) / clip.w;
        return {(ndc.x * 0.5f + 0.5f) * s.width, (0.5f - ndc.y * 0.5f) * s.height};
    }

    static int brightest_near(const cv::Mat& bgr, cv::Point2f at, int radius) {
        int best = 0;
        for (int dy = -radius; dy <= radius; ++dy) {
            for (int dx = -radius; dx <= radius; ++dx) {
                const int x = static_cast<int>(std::lround(at.x)) + dx;
                const int y = static_cast<int>(std::lround(at.y)) + dy;
                if (x < 0 || y < 0 || x >= bgr.cols || y >= bgr.rows) continue;
                best = std::max(best, int{bgr.at<cv::Vec3b>(y, x)[1]});
            }
        }
        return best;
    }

    std::optional<VolumeRenderer> renderer_;
};

// One bright frame at a known time: in a top view it is the radial segment at
// angle π·t_C that Eq. 1 predicts; in the box layout the plane z = depth·t_C.
TEST_F(VolumeRendererTest, BrightFrameAppearsWhereEquationOnePutsIt) {
    const int m = 20;
    const std::int64_t bright = 13;  // of frames [0, 40)
    const BrickRing r = ring(2, m, {64, 48}, [&](std::int64_t f, int, int) {
        return static_cast<std::uint8_t>(f == bright ? 255 : 0);
    });
    for (const auto layout : {config::Layout::horseshoe, config::Layout::box}) {
        config::RenderSettings s = base_settings();
        s.layout = layout;
        s.camera.elevation_deg = 90.0f;  // top view
        const cv::Mat image = render(r, s);
        ASSERT_FALSE(image.empty());
        const VolumeGeometry& g = renderer_->geometry();
        const float t_c = (40.0f - static_cast<float>(bright) - 0.5f) / 40.0f;
        int lit = 0;
        for (int i = 1; i <= 9; ++i) {
            const float x = 0.1f * static_cast<float>(i);
            // The top surface (y_C = 1) of the slice.
            const cv::Point2f on = pixel(c_to_p(g, {x, 1.0f, t_c}), s);
            const bool is_lit = brightest_near(image, on, 2) > 200;
            EXPECT_TRUE(is_lit) << "x_C " << x << " at " << on;
            lit += is_lit;
            // A tenth of the time axis away, nothing.
            for (const float off : {-0.1f, 0.1f}) {
                const cv::Point2f away = pixel(c_to_p(g, {x, 1.0f, t_c + off}), s);
                EXPECT_LT(brightest_near(image, away, 1), 10)
                    << "x_C " << x << " t_C " << t_c + off;
            }
        }
        EXPECT_EQ(lit, 9) << (layout == config::Layout::box ? "box" : "horseshoe");
        save_on_failure(
            image, layout == config::Layout::box ? "bright_frame_box" : "bright_frame_horseshoe");
    }
}

// The window drawn is the k·m frames ending at the newest, once there are
// that many: it no longer swings with the growing brick (from (k−1)·m + 1 to
// k·m frames), and the ring keeps it resident throughout.
TEST_F(VolumeRendererTest, TheWindowIsKmFramesEndingAtTheNewest) {
    const int k = 3;
    const int m = 4;
    auto made = BrickRing::create({16, 8}, ring_settings(k, m));
    ASSERT_TRUE(made.ok()) << made.error().message;
    BrickRing& r = *made;
    const auto value = [](std::int64_t f, int, int) { return static_cast<std::uint8_t>(f); };
    EXPECT_EQ(default_window(r).frames(), 0);
    struct Step {
        std::int64_t brick;
        int count;
        std::int64_t first, end;  // the window after the push
    };
    for (const Step step : {Step{0, m, 0, 4}, Step{1, 2, 0, 6}, Step{1, m, 0, 8}, Step{2, m, 0, 12},
                            Step{3, 1, 1, 13}, Step{3, 3, 3, 15}, Step{3, m, 4, 16},
                            Step{4, 1, 5, 17}, Step{4, m, 8, 20}, Step{5, 2, 10, 22}}) {
        ASSERT_TRUE(r.push(make_brick(step.brick, m, {16, 8}, value, step.count)).ok());
        const FrameWindow w = default_window(r);
        EXPECT_EQ(w.first, step.first) << "brick " << step.brick << " of " << step.count;
        EXPECT_EQ(w.end, step.end) << "brick " << step.brick << " of " << step.count;
        EXPECT_GE(w.first, r.first_frame()) << "resident";
        EXPECT_EQ(w.end, r.end_frame());
        if (w.end >= k * m) {
            EXPECT_EQ(w.frames(), k * m);
        }
    }
    // The renderer draws that window unless asked for another.
    config::RenderSettings s = base_settings();
    s.bricks = k;
    s.width = s.height = 64;
    ASSERT_FALSE(render(r, s).empty());
    EXPECT_EQ(renderer_->window().first, 10);
    EXPECT_EQ(renderer_->window().end, 22);
}

// A frame's place on the time axis moves only because newer frames arrived:
// across a brick boundary its t_C grows by exactly the new frames over k·m,
// and the horseshoe draws it there (a bright frame in the top view).
TEST_F(VolumeRendererTest, AFrameMovesAlongTheAxisByTheFramesThatArrived) {
    const int k = 3;
    const int m = 4;
    const std::int64_t bright = 10;
    const cv::Size size(64, 48);
    const auto value = [&](std::int64_t f, int, int) {
        return static_cast<std::uint8_t>(f == bright ? 255 : 0);
    };
    auto made = BrickRing::create(size, ring_settings(k, m));
    ASSERT_TRUE(made.ok()) << made.error().message;
    BrickRing& r = *made;
    for (int j = 0; j < 3; ++j) ASSERT_TRUE(r.push(make_brick(j, m, size, value)).ok());
    ASSERT_TRUE(r.push(make_brick(3, m, size, value, m - 1)).ok());  // just before the boundary
    config::RenderSettings s = base_settings();
    s.bricks = k;
    s.camera.elevation_deg = 90.0f;  // top view
    float last_t = frame_t(default_window(r), bright);
    std::int64_t last_end = r.end_frame();
    // Brick 3 completes, brick 4 starts, then grows by two.
    for (const auto& [brick, count] : {std::pair{3, m}, std::pair{4, 1}, std::pair{4, 3}}) {
        ASSERT_TRUE(r.push(make_brick(brick, m, size, value, count)).ok());
        const FrameWindow w = default_window(r);
        ASSERT_EQ(w.frames(), k * m);
        const float t = frame_t(w, bright);
        EXPECT_FLOAT_EQ(t - last_t, static_cast<float>(w.end - last_end) / (k * m))
            << "brick " << brick << " of " << count;
        const cv::Mat image = render(r, s);
        ASSERT_FALSE(image.empty());
        const VolumeGeometry& g = renderer_->geometry();
        for (const float x : {0.3f, 0.5f, 0.7f}) {
            const cv::Point2f on = pixel(c_to_p(g, {x, 1.0f, t}), s);
            EXPECT_GT(brightest_near(image, on, 2), 200) << "x_C " << x << " t_C " << t;
            // Two frames newer, nothing: the frame is drawn where t_C says.
            const cv::Point2f newer = pixel(c_to_p(g, {x, 1.0f, t - 2.0f / (k * m)}), s);
            EXPECT_LT(brightest_near(image, newer, 1), 10) << "x_C " << x << " t_C " << t;
        }
        save_on_failure(image, "frame_moves_" + std::to_string(w.end));
        last_t = t;
        last_end = w.end;
    }
}

// A time label's anchor is on its frame's slice as drawn: a bright frame at
// a brick boundary shows at its label's anchor, not at the newest frame's.
TEST_F(VolumeRendererTest, ATimeLabelsAnchorIsOnItsFramesSlice) {
    const int m = 20;
    const std::int64_t bright = 20;  // brick 1's first frame, of frames [0, 40)
    const BrickRing r = ring(2, m, {64, 48}, [&](std::int64_t f, int, int) {
        return static_cast<std::uint8_t>(f == bright ? 255 : 0);
    });
    config::RenderSettings s = base_settings();
    const cv::Mat image = render(r, s);
    ASSERT_FALSE(image.empty());
    const auto labels = time_labels(r, *renderer_, image.size(), LabelClock::media);
    const auto of = [&](std::int64_t f) {
        return std::find_if(labels.begin(), labels.end(),
                            [&](const TimeLabel& l) { return l.frame == f; });
    };
    ASSERT_NE(of(bright), labels.end()) << "the boundary's label is in sight";
    ASSERT_NE(of(39), labels.end()) << "the newest frame's label is in sight";
    EXPECT_EQ(of(bright)->text, "00:00.8");  // frame 20 at 25 fps
    EXPECT_GT(brightest_near(image, {of(bright)->x, of(bright)->y}, 2), 200);
    EXPECT_LT(brightest_near(image, {of(39)->x, of(39)->y}, 2), 10);
    save_on_failure(image, "label_anchor");
}

TEST_F(VolumeRendererTest, NewestBrickIsAtTheOpenEndOldestAtTheOther) {
    // Frames get brighter with time; in the top view of the box the newest
    // end (t_C = 0) must be the bright one.
    const int m = 10;
    BrickRing r = ring(3, m, {32, 32},
                       [](std::int64_t f, int, int) { return static_cast<std::uint8_t>(8 * f); });
    ASSERT_TRUE(r.push(make_brick(3, m, {32, 32}, [](std::int64_t f, int, int) {
                     return static_cast<std::uint8_t>(6 * f);  // frames 30..39 of 180..234
                 })).ok());
    config::RenderSettings s = base_settings();
    s.bricks = 3;
    s.layout = config::Layout::box;
    s.camera.elevation_deg = 90.0f;
    s.transfer_function.points = {{0.0f, 0, 0, 0, 1.0f}, {1.0f, 1, 1, 1, 1.0f}};  // grey, opaque
    const cv::Mat image = render(r, s);
    ASSERT_FALSE(image.empty());
    const VolumeGeometry& g = renderer_->geometry();
    // Frames [10, 40): brick 1 (80..152), brick 2 (160..232), brick 3 (180..234).
    auto value_at = [&](float t_c) {
        return brightest_near(image, pixel(c_to_p(g, {0.5f, 1.0f, t_c}), s), 0);
    };
    const int newest = value_at(0.05f);  // frame ≈ 38: 228
    const int middle = value_at(0.5f);   // frame ≈ 25: 200
    const int oldest = value_at(0.95f);  // frame ≈ 11: 88
    EXPECT_NEAR(newest, 228, 8);
    EXPECT_NEAR(middle, 200, 8);
    EXPECT_NEAR(oldest, 88, 8);
    save_on_failure(image, "ring_order");
}

TEST_F(VolumeRendererTest, TransparentFunctionShowsTheBackground) {
    const BrickRing r = ring(
        2, 8, {32, 24}, [](std::int64_t, int x, int) { return static_cast<std::uint8_t>(x * 8); });
    config::RenderSettings s = base_settings();
    s.background = {0.2f, 0.4f, 0.6f};
    s.transfer_function.points = {{0.0f, 1, 1, 1, 0.0f}, {1.0f, 1, 1, 1, 0.0f}};
    const cv::Mat image = render(r, s);
    ASSERT_FALSE(image.empty());
    const cv::Scalar bg(std::lround(0.6 * 255), std::lround(0.4 * 255), std::lround(0.2 * 255));
    cv::Mat expected(image.size(), CV_8UC3, bg);
    EXPECT_EQ(cv::norm(image, expected, cv::NORM_INF), 0.0);
    save_on_failure(image, "transparent");
}

// The object field's two channels, each in the objects preset's colour:
// what moves orange, what stopped blue, seen from above.
TEST_F(VolumeRendererTest, MovingAndStationaryShowInTheirOwnColours) {
    const cv::Size size(32, 24);
    RingSettings rs = ring_settings(2, 8);
    rs.field = config::RenderField::object;
    auto made = BrickRing::create(size, rs);
    ASSERT_TRUE(made.ok()) << made.error().message;
    auto left = [](std::int64_t, int x, int) {
        return static_cast<std::uint8_t>(x < 14 ? 255 : 0);
    };
    auto right = [](std::int64_t, int x, int) {
        return static_cast<std::uint8_t>(x >= 18 ? 255 : 0);
    };
    for (int j = 0; j < 2; ++j)
        ASSERT_TRUE(made->push(make_brick(j, 8, size, left, -1, right)).ok());
    config::RenderSettings s = base_settings();
    s.field = config::RenderField::object;
    s.transfer_function = {};  // the objects preset
    s.layout = config::Layout::box;
    s.camera.elevation_deg = 89.0f;
    for (const bool skip : {false, true}) {
        s.empty_space_skipping = skip;
        const cv::Mat image = render(*made, s);
        ASSERT_FALSE(image.empty());
        const VolumeGeometry& g = renderer_->geometry();
        // x_C is mirrored in the box: frame column x is at x_C = x / width.
        const cv::Vec3b moving = image.at<cv::Vec3b>(pixel(c_to_p(g, {4.0f / 32, 1.0f, 0.5f}), s));
        const cv::Vec3b stationary =
            image.at<cv::Vec3b>(pixel(c_to_p(g, {28.0f / 32, 1.0f, 0.5f}), s));
        // BGR: orange is red over blue, the stationary colour blue over red.
        EXPECT_GT(moving[2], moving[0] + 100) << "skip " << skip;
        EXPECT_GT(stationary[0], stationary[2] + 100) << "skip " << skip;
        save_on_failure(image, skip ? "two_fields_skip" : "two_fields");
    }
    // Shown alone, each field keeps its colour.
    ASSERT_TRUE(made->set_field(config::RenderField::stationary, 4.0f).ok());
    s.field = config::RenderField::stationary;
    const cv::Mat alone = render(*made, s);
    const VolumeGeometry& g = renderer_->geometry();
    const cv::Vec3b gone = alone.at<cv::Vec3b>(pixel(c_to_p(g, {4.0f / 32, 1.0f, 0.5f}), s));
    const cv::Vec3b blue = alone.at<cv::Vec3b>(pixel(c_to_p(g, {28.0f / 32, 1.0f, 0.5f}), s));
    EXPECT_EQ(gone, cv::Vec3b(0, 0, 0));
    EXPECT_GT(blue[0], blue[2] + 100);
}

TEST_F(VolumeRendererTest, OpaqueFunctionStopsAtTheFirstSurface) {
    // Newest half 200, oldest half 60; from the front the rays hit the newest
    // end face first and see nothing else.
    const BrickRing r = ring(2, 10, {32, 24}, [](std::int64_t f, int, int) {
        return static_cast<std::uint8_t>(f >= 10 ? 200 : 60);
    });
    config::RenderSettings s = base_settings();
    s.camera.elevation_deg = 0.0f;
    s.transfer_function.points = {{0.0f, 0, 0, 0, 1.0f}, {1.0f, 1, 1, 1, 1.0f}};
    const cv::Mat image = render(r, s);
    ASSERT_FALSE(image.empty());
    const VolumeGeometry& g = renderer_->geometry();
    const cv::Point2f face = pixel(c_to_p(g, {0.5f, 0.5f, 0.0f}), s);
    EXPECT_NEAR(brightest_near(image, face, 0), 200, 3);
    save_on_failure(image, "opaque");
}

TEST_F(VolumeRendererTest, EarlyTerminationAndSkippingKeepTheImage) {
    // A blob moving through mostly empty frames: the object-field case.
    const BrickRing r = ring(2, 16, {64, 48}, [](std::int64_t f, int x, int y) {
        const float dx = static_cast<float>(x) - 8.0f - 1.5f * static_cast<float>(f);
        const float dy = static_cast<float>(y) - 24.0f;
        return static_cast<std::uint8_t>(dx * dx + dy * dy < 64.0f ? 230 : 0);
    });
    config::RenderSettings s = base_settings();
    s.transfer_function.preset = "objects";
    s.transfer_function.points.clear();
    s.empty_space_skipping = false;
    s.early_termination = 1.0f;
    const cv::Mat reference = render(r, s);
    s.early_termination = 0.98f;
    const cv::Mat early = render(r, s);
    s.empty_space_skipping = true;
    const cv::Mat skipped = render(r, s);
    EXPECT_TRUE(renderer_->last().skipped_empty_space);
    EXPECT_GT(renderer_->last().empty_fraction, 0.5);
    ASSERT_FALSE(reference.empty());
    cv::Mat diff;
    cv::absdiff(reference, early, diff);
    EXPECT_LE(cv::norm(diff, cv::NORM_INF), 12.0);
    EXPECT_LT(cv::mean(diff)[0], 0.5);
    cv::absdiff(reference, skipped, diff);
    EXPECT_LE(cv::norm(diff, cv::NORM_INF), 12.0);
    EXPECT_LT(cv::mean(diff)[0], 0.5);
    EXPECT_GT(cv::countNonZero(reference.reshape(1)), 1000);  // the blob is drawn at all
    save_on_failure(reference, early, "early_termination");
    save_on_failure(reference, skipped, "skipping");
}

TEST_F(VolumeRendererTest, VideoSpanIsOpaqueAndHidesTheVolumeBehindIt) {
    const int m = 10;
    BrickRing r = ring(2, m, {32, 24}, [](std::int64_t, int, int) { return 255; });
    config::RenderSettings s = base_settings();
    s.camera.elevation_deg = 0.0f;
    s.span = config::SpanMode::fixed;
    const auto slices = span_slices(r, {0, 2 * m}, config::SpanMode::fixed);
    ASSERT_EQ(slices.size(), 3u);  // newest, brick 1's first frame, brick 0's first frame
    EXPECT_FLOAT_EQ(slices[0].t, 0.0f);
    EXPECT_EQ(slices[0].layer, r.newest_layer());
    EXPECT_NEAR(slices[1].t, 0.5f - 0.5f / (2 * m), 1e-6f);
    EXPECT_NEAR(slices[2].t, 1.0f - 0.5f / (2 * m), 1e-6f);
    const auto dynamic = span_slices(r, {0, 2 * m}, config::SpanMode::dynamic);
    EXPECT_EQ(dynamic.size(), slices.size());  // stride = m here
    // Volume: transparent; the span's white frame shows as white.
    s.transfer_function.points = {{0.0f, 1, 0, 0, 0.0f}, {1.0f, 1, 0, 0, 0.0f}};
    const cv::Mat image = render(r, s);
    ASSERT_FALSE(image.empty());
    EXPECT_EQ(renderer_->last().spans, 3);
    const cv::Point2f face = pixel(c_to_p(renderer_->geometry(), {0.5f, 0.5f, 0.0f}), s);
    const cv::Vec3b px = image.at<cv::Vec3b>(static_cast<int>(face.y), static_cast<int>(face.x));
    EXPECT_EQ(px, cv::Vec3b(255, 255, 255));
    save_on_failure(image, "span");
}

// SPEC §3 "Compositing": glyphs are opaque and drawn with depth first; the
// rays stop at them.
class GlyphCompositingTest : public VolumeRendererTest {
  protected:
    // An opaque white volume (every voxel above the threshold), seen from the front.
    void SetUp() override {
        VolumeRendererTest::SetUp();
        if (HasFatalFailure()) return;
        settings_ = base_settings();
        settings_.camera.elevation_deg = 10.0f;
        settings_.glyphs.colour = config::GlyphColour::magnitude;
        settings_.glyphs.scale = 2.0f;
        settings_.flow_max = 1000.0f;  // the ramp's blue end
    }

    // One glyph at C-space point c of the 20-frame window, pointing up the
    // frame (1 px/frame, scale 2 on frames 32 px wide: P-space length 0.5,
    // within the volume's height of 0.75).
    static FlowGeometry glyph_at(const glm::vec3& c) {
        FlowGeometry g;
        g.seed_points = {{c.x, c.y}};
        g.glyphs = {{0, kFrames - 0.5f - c.z * kFrames, 0.0f, -1.0f}};
        return g;
    }

    // The P-space point `fraction` of the way along that glyph (the shader's
    // mapping, on the CPU).
    glm::vec3 along(const glm::vec3& c, float fraction) const {
        const VolumeGeometry& g = renderer_->geometry();
        const glm::vec3 v = vector_to_p(g, c, flow_to_c({0.0f, -1.0f}, 0.0f, 32, 24, kFrames));
        return c_to_p(g, c) + 0.5f * fraction * glm::normalize(v);
    }

    cv::Vec3b at(const cv::Mat& image, const glm::vec3& p) const {
        const cv::Point2f px = pixel(p, settings_);
        return image.at<cv::Vec3b>(static_cast<int>(px.y), static_cast<int>(px.x));
    }

    static constexpr int kFrames = 20;  // 2 bricks of 10
    config::RenderSettings settings_;
};

TEST_F(GlyphCompositingTest, AGlyphInFrontOfOpaqueVolumeIsSeenAndCoversIt) {
    const BrickRing r = ring(2, 10, {32, 24}, [](std::int64_t, int, int) { return 220; });
    const cv::Mat plain = render(r, settings_);  // sets the camera for along()
    ASSERT_FALSE(plain.empty());
    // Inside the horseshoe's bend (x_C < 0: r < r_min), in front of the
    // inner wall the camera looks at through the open end.
    const glm::vec3 c(-0.15f, 0.05f, 0.5f);
    const FlowGeometry glyph = glyph_at(c);
    auto image = renderer_->render(r, settings_, std::nullopt, 1.0f, &glyph);
    ASSERT_TRUE(image.ok()) << image.error().message;
    EXPECT_EQ(renderer_->last().glyphs, 1);
    // Along the shaft (40% of the way): the glyph's blue, not the white volume.
    const glm::vec3 mid = along(c, 0.4f);
    const cv::Vec3b before = at(plain, mid);
    const cv::Vec3b after = at(*image, mid);
    EXPECT_GT(int{before[1]}, 200) << "the volume is white there without the glyph";
    EXPECT_GT(int{after[0]}, int{after[2]} + 40) << "BGR " << after << ": blue glyph in front";
    EXPECT_LT(int{after[1]}, 200);
    save_on_failure(plain, *image, "glyph_in_front");
}

TEST_F(GlyphCompositingTest, AGlyphInsideOpaqueVolumeIsHidden) {
    const BrickRing r = ring(2, 10, {32, 24}, [](std::int64_t, int, int) { return 220; });
    const cv::Mat plain = render(r, settings_);
    ASSERT_FALSE(plain.empty());
    // Deep inside, well behind the front surface.
    const glm::vec3 c(0.5f, 0.05f, 0.6f);
    const FlowGeometry glyph = glyph_at(c);
    auto image = renderer_->render(r, settings_, std::nullopt, 1.0f, &glyph);
    ASSERT_TRUE(image.ok()) << image.error().message;
    EXPECT_EQ(cv::norm(plain, *image, cv::NORM_INF), 0.0) << "nothing of it shows";

    // With a transparent function the same glyph is seen.
    config::RenderSettings clear = settings_;
    clear.transfer_function.points = {{0.0f, 0, 0, 0, 0.0f}, {1.0f, 0, 0, 0, 0.0f}};
    auto seen = renderer_->render(r, clear, std::nullopt, 1.0f, &glyph);
    ASSERT_TRUE(seen.ok());
    const cv::Vec3b px = at(*seen, along(c, 0.4f));
    EXPECT_GT(int{px[0]}, 60) << "BGR " << px;
    save_on_failure(plain, *image, "glyph_inside");

    // Outside the window shown (the older brick's frames), it is not drawn at all.
    auto newer = renderer_->render(r, clear, FrameWindow{10, 20}, 1.0f, &glyph);
    ASSERT_TRUE(newer.ok());
    auto without = renderer_->render(r, clear, FrameWindow{10, 20});
    ASSERT_TRUE(without.ok());
    EXPECT_EQ(cv::norm(*newer, *without, cv::NORM_INF), 0.0);
}

// The shader turns a glyph with v_t as geometry.hpp's Jacobian says: at the
// horseshoe's apex e_t runs across the view, so a glyph with v_t leans
// sideways, to the side the CPU predicts.
TEST_F(GlyphCompositingTest, GlyphsLeanAlongTimeWithVt) {
    const BrickRing r = ring(2, 10, {32, 24}, [](std::int64_t, int, int) { return 0; });
    config::RenderSettings s = settings_;
    s.vt = 4.0f;
    s.glyphs.scale = 8.0f;  // 1 px/frame: P-space length 2
    const cv::Mat plain = render(r, s);
    ASSERT_FALSE(plain.empty());
    const glm::vec3 c(-0.3f, 0.5f, 0.5f);  // in the bend, in front of the inner wall
    FlowGeometry glyph;
    glyph.seed_points = {{c.x, c.y}};
    glyph.glyphs = {{0, kFrames - 0.5f - c.z * kFrames, 1.0f, 0.0f}};
    auto image = renderer_->render(r, s, std::nullopt, 1.0f, &glyph);
    ASSERT_TRUE(image.ok()) << image.error().message;
    const VolumeGeometry& g = renderer_->geometry();
    const glm::vec3 v = vector_to_p(g, c, flow_to_c({1.0f, 0.0f}, s.vt, 32, 24, kFrames));
    const glm::vec3 d = glm::normalize(v);
    ASSERT_GT(std::abs(d.x), 0.9f) << "mostly along e_t, across the view";
    const glm::vec3 p = c_to_p(g, c);
    const auto px = [&](const glm::vec3& q) {
        const cv::Point2f at = pixel(q, s);
        return image->at<cv::Vec3b>(static_cast<int>(at.y), static_cast<int>(at.x));
    };
    EXPECT_GT(int{px(p + 0.8f * d)[0]}, 60) << "the shaft, where the CPU puts it";
    EXPECT_EQ(px(p - 0.8f * d), cv::Vec3b(0, 0, 0)) << "nothing on the other side";
    save_on_failure(plain, *image, "glyph_vt");
}

// SPEC §3 "Directional textured trace lines": the zebra texture moves along
// the line, from the seed towards its end, as the phase grows.
TEST_F(VolumeRendererTest, TraceTextureStripesMoveAlongTheFlowAsThePhaseGrows) {
    const BrickRing r = ring(2, 10, {32, 24}, [](std::int64_t, int, int) { return 0; });
    config::RenderSettings s = base_settings();
    s.layout = config::Layout::box;
    s.streamlines.texture = true;
    s.streamlines.stripes = 4.0f;
    s.streamlines.width = 5.0f;
    s.streamlines.colour = config::GlyphColour::magnitude;
    s.flow_max = 1e-3f;  // the ramp's red end: bright in every channel the zebra shades
    // One straight line across the newest frame, x_C 0.1 → 0.9, flowing right.
    const glm::vec3 a(0.1f, 0.5f, 0.0f);
    const glm::vec3 b(0.9f, 0.5f, 0.0f);
    FlowGeometry line;
    line.vertices = {{{a.x, a.y, 19.5f, 0.0f}, {1, 0, 0, 0}},
                     {{b.x, b.y, 19.5f, 1.0f}, {1, 0, 0, 0}}};
    line.line_first = {0};
    line.line_count = {2};
    // Brightness along the line at 400 points of s in [0, 1].
    const auto profile = [&](float phase) {
        s.streamlines.phase = phase;
        auto image = renderer_->render(r, s, std::nullopt, 1.0f, &line);
        EXPECT_TRUE(image.ok()) << image.error().message;
        EXPECT_EQ(renderer_->last().lines, 1);
        std::vector<int> out;
        for (int i = 0; i < 400; ++i) {
            const float t = (static_cast<float>(i) + 0.5f) / 400.0f;
            const cv::Point2f px = pixel(c_to_p(renderer_->geometry(), glm::mix(a, b, t)), s);
            out.push_back(image->at<cv::Vec3b>(static_cast<int>(px.y), static_cast<int>(px.x))[2]);
        }
        return out;
    };
    const std::vector<int> p0 = profile(0.0f);
    const std::vector<int> p1 = profile(0.25f);
    const int lo = *std::min_element(p0.begin(), p0.end());
    const int hi = *std::max_element(p0.begin(), p0.end());
    ASSERT_GT(hi - lo, 80) << "light and dark stripes";
    // The shift of s that best maps the first profile onto the second: a
    // quarter period forward (0.25 / 4 stripes = 1/16 of the line).
    int best_shift = 0;
    double best = 1e30;
    for (int shift = -50; shift <= 50; ++shift) {
        double err = 0.0;
        for (int i = 60; i < 340; ++i) {
            const int d = p1[static_cast<std::size_t>(i)] - p0[static_cast<std::size_t>(i - shift)];
            err += d * d;
        }
        if (err < best) {
            best = err;
            best_shift = shift;
        }
    }
    EXPECT_NEAR(best_shift, 25, 3) << "samples of 1/400 of the line";
    // Stripes: 4 light and 4 dark runs along the line.
    int edges = 0;
    const int mid = (lo + hi) / 2;
    for (std::size_t i = 1; i < p0.size(); ++i) edges += (p0[i] > mid) != (p0[i - 1] > mid);
    EXPECT_NEAR(edges, 7, 1);
}

// An object standing still is a tube along time; drawn as its iso-surface
// (SPEC §4) it takes exactly the two toon tones and the black outline over
// the background, and the iso-value sets its width.
TEST_F(VolumeRendererTest, AnObjectsTubeIsToonShadedAndOutlined) {
    // A disc of radius 8 px at the centre, distance-like: 128 on its edge.
    const BrickRing r = ring(2, 10, {48, 48}, [](std::int64_t, int x, int y) {
        const double d = std::hypot(x - 23.5, y - 23.5) - 8.0;
        return static_cast<std::uint8_t>(std::clamp(128.0 - 12.0 * d, 0.0, 255.0));
    });
    config::RenderSettings s = base_settings();
    s.layout = config::Layout::box;
    s.illustration.mode = config::IllustrationMode::toon_silhouette;
    s.illustration.iso = 0.5f;
    const cv::Mat image = render(r, s);
    ASSERT_FALSE(image.empty());
    const auto bgr = [](const std::array<float, 3>& c) {
        return cv::Vec3b(static_cast<std::uint8_t>(std::lround(c[2] * 255)),
                         static_cast<std::uint8_t>(std::lround(c[1] * 255)),
                         static_cast<std::uint8_t>(std::lround(c[0] * 255)));
    };
    const cv::Vec3b light = bgr(s.illustration.tone_light), dark = bgr(s.illustration.tone_dark);
    int lights = 0, darks = 0, other = 0;
    for (int y = 0; y < image.rows; ++y)
        for (int x = 0; x < image.cols; ++x) {
            const cv::Vec3b px = image.at<cv::Vec3b>(y, x);
            const auto near = [&](const cv::Vec3b& c) {
                return std::abs(px[0] - c[0]) <= 1 && std::abs(px[1] - c[1]) <= 1 &&
                       std::abs(px[2] - c[2]) <= 1;
            };
            if (near(light)) {
                ++lights;
            } else if (near(dark)) {
                ++darks;
            } else if (px != cv::Vec3b(0, 0, 0)) {  // outline and background are black
                ++other;
            }
        }
    EXPECT_EQ(other, 0) << "two tones and black only";
    EXPECT_GT(lights, 500);
    EXPECT_GT(darks, 500);
    save_on_failure(image, "toon_tube");

    // The outline alone, over a grey background: black pixels around the tube.
    s.background = {0.5f, 0.5f, 0.5f};
    s.illustration.mode = config::IllustrationMode::silhouette;
    const cv::Mat outline = render(r, s);
    int outlined = 0;
    for (int y = 0; y < outline.rows; ++y)
        for (int x = 0; x < outline.cols; ++x)
            outlined += outline.at<cv::Vec3b>(y, x) == cv::Vec3b(0, 0, 0);
    EXPECT_GT(outlined, 200) << "an outline along the tube's sides";
    save_on_failure(outline, "silhouette_tube");

    // A lower iso-value: a wider tube; above its values: nothing.
    const auto surface_pixels = [&](float iso) {
        s.illustration.mode = config::IllustrationMode::toon;
        s.illustration.iso = iso;
        const cv::Mat im = render(r, s);
        cv::Mat grey;
        cv::cvtColor(im, grey, cv::COLOR_BGR2GRAY);
        return cv::countNonZero(cv::abs(grey - 128) > 2);
    };
    const int narrow = surface_pixels(0.5f);
    EXPECT_GT(surface_pixels(0.3f), narrow + 500);
    EXPECT_EQ(surface_pixels(0.99f), 0);
}

// The same tube hatched (SPEC §4): strokes per brick, in P-space by Eq. 1,
// over the plain surface only within its outline; alone, over the volume.
TEST_F(VolumeRendererTest, ATubeIsHatchedInFrontOfItsSurface) {
    const BrickRing r = ring(2, 12, {64, 48}, [](std::int64_t, int x, int y) {
        const double d = std::hypot(x - 31.5, y - 23.5) - 12.0;
        return static_cast<std::uint8_t>(std::clamp(128.0 - 10.0 * d, 0.0, 255.0));
    });
    for (const config::Layout layout : {config::Layout::box, config::Layout::horseshoe}) {
        config::RenderSettings s = base_settings();
        s.layout = layout;
        s.illustration.iso = 0.5f;
        s.illustration.mode = config::IllustrationMode::toon;  // the surface in tones, no outline
        const cv::Mat plain = render(r, s);
        s.illustration.mode = config::IllustrationMode::hatching_surface;
        const cv::Mat hatched = render(r, s);
        ASSERT_FALSE(plain.empty() || hatched.empty());
        EXPECT_GT(renderer_->last().strokes, 50);
        cv::Mat surface, ink;
        cv::inRange(plain, cv::Scalar(1, 1, 1), cv::Scalar(255, 255, 255),
                    surface);  // not background
        cv::Mat grey;
        cv::cvtColor(hatched, grey, cv::COLOR_BGR2GRAY);
        cv::inRange(grey, 1, 200, ink);  // neither background nor paper
        cv::Mat grown;
        cv::dilate(surface, grown, cv::Mat(), {-1, -1}, 2);
        EXPECT_GT(cv::countNonZero(ink), 200) << "strokes show";
        cv::Mat outside;
        cv::bitwise_and(ink, ~grown, outside);
        EXPECT_LT(cv::countNonZero(outside), cv::countNonZero(ink) / 50) << "within the outline";
        save_on_failure(hatched,
                        layout == config::Layout::box ? "hatched_tube_box" : "hatched_tube");

        // Strokes alone over the volume: the rays stop at them.
        s.illustration.mode = config::IllustrationMode::hatching;
        const cv::Mat over_volume = render(r, s);
        s.illustration.mode = config::IllustrationMode::none;
        const cv::Mat volume = render(r, s);
        cv::Mat diff;
        cv::absdiff(over_volume, volume, diff);
        cv::cvtColor(diff, grey, cv::COLOR_BGR2GRAY);
        EXPECT_GT(cv::countNonZero(grey > 30), 200) << "strokes over the volume";
    }
}

TEST_F(VolumeRendererTest, PreviewScaleKeepsTheOutputSize) {
    const BrickRing r = ring(
        2, 8, {32, 24}, [](std::int64_t f, int, int) { return static_cast<std::uint8_t>(f * 16); });
    config::RenderSettings s = base_settings();
    auto image = renderer_->render(r, s, std::nullopt, 0.5f);
    ASSERT_TRUE(image.ok()) << image.error().message;
    EXPECT_EQ(image->size(), cv::Size(400, 400));
    auto bad = renderer_->render(r, s, FrameWindow{0, 100});
    ASSERT_FALSE(bad.ok());
    EXPECT_NE(bad.error().message.find("not in the ring"), std::string::npos);
}

}  // namespace
}  // namespace vvr::render

namespace vvr::render {
namespace {

// Two sources' rings drawn in turn by one renderer: each image must be the
// one its ring gives alone. Their bricks have the same numbers and their
// rings the same upload counts, which is what a cache keyed by brick number
// or by upload count would mistake for each other's.
class TwoRingsTest : public VolumeRendererTest {
  protected:
    // A bright square at `where` moving by `flow` per frame, with seeds on it.
    BrickRing moving_square(cv::Point where, cv::Vec2f flow) {
        const cv::Size size(48, 36);
        auto made = BrickRing::create(size, ring_settings(2, 10));
        EXPECT_TRUE(made.ok()) << made.error().message;
        const auto value = [where](std::int64_t, int x, int y) -> std::uint8_t {
            return std::abs(x - where.x) < 6 && std::abs(y - where.y) < 6 ? 230 : 10;
        };
        for (int j = 0; j < 2; ++j) {
            auto brick = std::make_shared<pipeline::Brick>(*make_brick(j, 10, size, value));
            for (auto& f : brick->frames) {
                auto field = std::make_shared<pipeline::FieldFrame>(*f);
                field->flow = pipeline::PackedFlow::pack(
                    cv::Mat(size, CV_32FC2, cv::Scalar(flow[0], flow[1])));
                for (int dy = -4; dy <= 4; dy += 4) {
                    for (int dx = -4; dx <= 4; dx += 4) {
                        field->seeds.push_back({static_cast<std::uint16_t>(where.x + dx),
                                                static_cast<std::uint16_t>(where.y + dy), flow[0],
                                                flow[1], std::hypot(flow[0], flow[1])});
                    }
                }
                f = field;
            }
            EXPECT_TRUE(made->push(brick).ok());
        }
        return std::move(made).value();
    }

    config::RenderSettings with_geometry() {
        config::RenderSettings s = base_settings();
        s.glyphs.enabled = true;
        s.streamlines.steps = 20;
        s.empty_space_skipping = true;
        return s;
    }
};

TEST_F(TwoRingsTest, EachRingKeepsItsOwnGeometryAndEmptySpaceMap) {
    const config::RenderSettings s = with_geometry();
    const BrickRing a = moving_square({12, 10}, {1.5f, 0.0f});
    const BrickRing b = moving_square({34, 26}, {0.0f, -1.5f});
    ASSERT_EQ(a.version(), b.version()) << "the rings must look alike to a naive cache";
    ASSERT_NE(a.id(), b.id());

    // Alone: each with a renderer state of its own, from scratch.
    RingRenderState alone_a;
    RingRenderState alone_b;
    auto ea = renderer_->render(a, alone_a, s);
    auto eb = renderer_->render(b, alone_b, s);
    ASSERT_TRUE(ea.ok() && eb.ok());
    ASSERT_GT(renderer_->last().glyphs, 0);
    ASSERT_GT(cv::norm(*ea, *eb, cv::NORM_L1), 0.0) << "the two rings must differ";

    // In turn with states of their own (the daemon), and through the
    // renderer's own state (which follows the ring it is given).
    RingRenderState state_a;
    RingRenderState state_b;
    for (int round = 0; round < 2; ++round) {
        auto ia = renderer_->render(a, state_a, s);
        auto ib = renderer_->render(b, state_b, s);
        ASSERT_TRUE(ia.ok() && ib.ok());
        EXPECT_EQ(cv::norm(*ea, *ia, cv::NORM_INF), 0.0) << "round " << round;
        EXPECT_EQ(cv::norm(*eb, *ib, cv::NORM_INF), 0.0) << "round " << round;
        save_on_failure(*ea, *ia, "two_rings_a");
        save_on_failure(*eb, *ib, "two_rings_b");
    }
    EXPECT_EQ(state_a.ring_id(), a.id());
    EXPECT_EQ(state_b.ring_id(), b.id());
    for (int round = 0; round < 2; ++round) {
        const cv::Mat ia = render(a, s);
        const cv::Mat ib = render(b, s);
        EXPECT_EQ(cv::norm(*ea, ia, cv::NORM_INF), 0.0) << "own state, round " << round;
        EXPECT_EQ(cv::norm(*eb, ib, cv::NORM_INF), 0.0) << "own state, round " << round;
    }
}

TEST_F(TwoRingsTest, AStateUsedWithAnotherRingStartsAfresh) {
    const config::RenderSettings s = with_geometry();
    const BrickRing a = moving_square({12, 10}, {1.5f, 0.0f});
    const BrickRing b = moving_square({34, 26}, {0.0f, -1.5f});
    RingRenderState fresh;
    auto expected = renderer_->render(b, fresh, s);
    RingRenderState state;
    ASSERT_TRUE(renderer_->render(a, state, s).ok());
    EXPECT_EQ(state.ring_id(), a.id());
    auto image = renderer_->render(b, state, s);  // e.g. the source restarted
    ASSERT_TRUE(expected.ok() && image.ok());
    EXPECT_EQ(state.ring_id(), b.id());
    EXPECT_EQ(cv::norm(*expected, *image, cv::NORM_INF), 0.0);
}

}  // namespace
}  // namespace vvr::render
