#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <ctime>
#include <map>
#include <string>

#include "vvr/render/time_labels.hpp"

namespace vvr::render {
namespace {

TEST(TimeLabelFormat, MediaTimeIsMinutesSecondsAndTenthsHoursPastAnHour) {
    EXPECT_EQ(format_media_time(0.0), "00:00.0");
    EXPECT_EQ(format_media_time(72.4), "01:12.4");
    EXPECT_EQ(format_media_time(59.96), "01:00.0");  // rounds to the tenth
    EXPECT_EQ(format_media_time(3599.9), "59:59.9");
    EXPECT_EQ(format_media_time(3723.4), "1:02:03.4");
    EXPECT_EQ(format_media_time(36000.0), "10:00:00.0");
    EXPECT_EQ(format_media_time(-1.0), "00:00.0");
}

TEST(TimeLabelFormat, WallClockHasTheDateWhenNotToday) {
    setenv("TZ", "UTC", 1);
    tzset();
    // 2026-12-15 14:03:27.600 UTC.
    const std::int64_t t = 1797343407600;
    EXPECT_EQ(format_wall_clock(t, t + 3600 * 1000), "14:03:27");
    EXPECT_EQ(format_wall_clock(t, t + 24 * 3600 * 1000), "2026-12-15 14:03:27");
    EXPECT_EQ(format_wall_clock(t, t - 15 * 3600 * 1000), "2026-12-15 14:03:27");
    setenv("TZ", "Asia/Tokyo", 1);  // UTC+9: 23:03:27 the same day
    tzset();
    EXPECT_EQ(format_wall_clock(t, t + 3600 * 1000 / 2), "23:03:27");
    EXPECT_EQ(format_wall_clock(t, t + 3600 * 1000), "2026-12-15 23:03:27");  // past midnight
    unsetenv("TZ");
    tzset();
}

TEST(TimeLabelFrames, TheNewestThenEachBricksFirstFrameNewestFirst) {
    EXPECT_EQ(label_frames({10, 22}, 4), (std::vector<std::int64_t>{21, 20, 16, 12}));
    EXPECT_EQ(label_frames({8, 20}, 4), (std::vector<std::int64_t>{19, 16, 12, 8}));
    EXPECT_EQ(label_frames({0, 1}, 4), (std::vector<std::int64_t>{0}));
    EXPECT_EQ(label_frames({8, 17}, 4), (std::vector<std::int64_t>{16, 12, 8}));  // newest a first
    EXPECT_TRUE(label_frames({5, 5}, 4).empty());
}

class PlaceLabelsTest : public ::testing::Test {
  protected:
    void SetUp() override {
        settings_.width = 800;
        settings_.height = 600;
        geometry_ = make_geometry(settings_, 64, 48);
        camera_ = orbit_camera(settings_.camera, geometry_, 800.0f / 600.0f);
    }

    std::vector<TimeLabel> place(const FrameWindow& window, std::vector<std::int64_t> frames,
                                 const LabelLayout& layout = LabelLayout::for_image({800, 600})) {
        std::vector<TimeLabel> labels;
        for (const std::int64_t f : frames) labels.push_back({"00:00.0", 0.0f, 0.0f, f});
        return place_labels(std::move(labels), window, geometry_, camera_, {800, 600}, layout);
    }

    config::RenderSettings settings_;
    VolumeGeometry geometry_;
    Camera camera_;
};

// The anchor is the outer edge of the frame's slice on the horseshoe (Eq. 1
// at x_C = 1, t_C of the frame; y_C = 1 seen from above the middle, else 0),
// projected by the camera; the text stands outside the horseshoe.
TEST_F(PlaceLabelsTest, AnAnchorIsItsFramesSliceOnTheOuterEdge) {
    const FrameWindow window{25, 400};
    for (const float elevation : {30.0f, -30.0f}) {
        settings_.camera.elevation_deg = elevation;
        camera_ = orbit_camera(settings_.camera, geometry_, 800.0f / 600.0f);
        const bool top = elevation > 0.0f;
        ASSERT_EQ(labels_on_top(geometry_, camera_), top);
        const auto labels = place(window, {399, 375, 300, 225});
        ASSERT_GE(labels.size(), 3u) << "elevation " << elevation;
        EXPECT_EQ(labels.front().frame, 399) << "the newest stays";
        const cv::Point2f centre(400.0f, 300.0f);
        for (const TimeLabel& l : labels) {
            const float t = frame_t(window, static_cast<double>(l.frame));
            const glm::vec3 p = c_to_p(geometry_, {1.0f, top ? 1.0f : 0.0f, t});
            const glm::vec4 clip = camera_.projection * camera_.view * glm::vec4(p, 1.0f);
            EXPECT_NEAR(l.x, (clip.x / clip.w * 0.5f + 0.5f) * 800.0f, 1e-3f) << l.frame;
            EXPECT_NEAR(l.y, (0.5f - clip.y / clip.w * 0.5f) * 600.0f, 1e-3f) << l.frame;
            // On the outer edge: r = r_max, at the top or the bottom.
            EXPECT_NEAR(glm::length(glm::vec2(p.x, p.z)), geometry_.r_max, 1e-5f);
            EXPECT_FLOAT_EQ(p.y, top ? geometry_.y_s : 0.0f);
            // The text is further from the image's centre (the volume's) than
            // the anchor, unless it would not fit the image there.
            const LabelLayout layout = LabelLayout::for_image({800, 600});
            const auto outward = [&](const TimeLabel& label) {
                const cv::Rect2f box = layout.box(label);
                const cv::Point2f mid(box.x + 0.5f * box.width, box.y + 0.5f * box.height);
                return cv::norm(mid - centre) > cv::norm(cv::Point2f(l.x, l.y) - centre);
            };
            if (!outward(l)) {
                TimeLabel flipped = l;
                flipped.side = l.side == LabelSide::left    ? LabelSide::right
                               : l.side == LabelSide::right ? LabelSide::left
                               : l.side == LabelSide::above ? LabelSide::below
                                                            : LabelSide::above;
                ASSERT_TRUE(outward(flipped));
                const cv::Rect2f box = layout.box(flipped);
                EXPECT_TRUE(box.x < 0.0f || box.br().x > 800.0f || box.y < 0.0f ||
                            box.br().y > 600.0f)
                    << l.frame << " " << label_side_name(l.side) << ": inward, but outward fits";
            }
        }
    }
}

TEST_F(PlaceLabelsTest, LabelsNeverOverlapAndTheNewestWins) {
    // Every frame of the window: most must go.
    const FrameWindow window{0, 375};
    std::vector<std::int64_t> frames;
    for (std::int64_t f = 374; f >= 0; --f) frames.push_back(f);
    const LabelLayout layout = LabelLayout::for_image({800, 600});
    const auto labels = place(window, frames, layout);
    ASSERT_GT(labels.size(), 2u);
    ASSERT_LT(labels.size(), frames.size());
    EXPECT_EQ(labels.front().frame, 374);
    for (std::size_t i = 0; i < labels.size(); ++i) {
        for (std::size_t j = i + 1; j < labels.size(); ++j) {
            EXPECT_EQ((layout.box(labels[i]) & layout.box(labels[j])).area(), 0.0f)
                << labels[i].frame << " and " << labels[j].frame;
        }
        // Newer first: the order they were given in.
        if (i > 0) {
            EXPECT_LT(labels[i].frame, labels[i - 1].frame);
        }
    }
    // Two labels at the same frame: the first (newer) alone.
    const auto same = place(window, {374, 374});
    EXPECT_EQ(same.size(), 1u);
}

TEST_F(PlaceLabelsTest, HiddenAndOffScreenAnchorsAreLeftOut) {
    const FrameWindow window{0, 100};
    // From straight above the top outer edge is in sight everywhere.
    settings_.camera.elevation_deg = 90.0f;
    camera_ = orbit_camera(settings_.camera, geometry_, 800.0f / 600.0f);
    EXPECT_EQ(place(window, {99, 50, 0}).size(), 3u) << "top view";

    // Seen from +x (the oldest end's side, level with the volume's middle:
    // neither the top nor the bottom faces the eye), the outer surface near
    // t_C = 1 faces the eye and that near t_C = 0 faces away.
    settings_.camera.elevation_deg = 0.0f;
    settings_.camera.azimuth_deg = 90.0f;
    camera_ = orbit_camera(settings_.camera, geometry_, 800.0f / 600.0f);
    const glm::vec3 p_old = c_to_p(geometry_, {1.0f, 0.0f, frame_t(window, 0)});
    const glm::vec3 p_new = c_to_p(geometry_, {1.0f, 0.0f, frame_t(window, 99)});
    ASSERT_GT(glm::dot(camera_.eye - p_old, glm::normalize(glm::vec3(p_old.x, 0, p_old.z))), 0.0f);
    ASSERT_LT(glm::dot(camera_.eye - p_new, glm::normalize(glm::vec3(p_new.x, 0, p_new.z))), 0.0f);
    const auto side = place(window, {99, 0});
    ASSERT_EQ(side.size(), 1u);
    EXPECT_EQ(side[0].frame, 0);

    // Close up, the anchors leave the image.
    settings_.camera = {};
    settings_.camera.distance = 0.3f;
    camera_ = orbit_camera(settings_.camera, geometry_, 800.0f / 600.0f);
    for (const TimeLabel& l : place(window, {99, 75, 50, 25, 0})) {
        EXPECT_GE(l.x, 0.0f);
        EXPECT_LT(l.x, 800.0f);
        EXPECT_GE(l.y, 0.0f);
        EXPECT_LT(l.y, 600.0f);
    }
    EXPECT_LT(place(window, {99, 75, 50, 25, 0}).size(), 5u);
}

// An event's marker is its box's centre at its start frame, in the volume:
// C-space (u, 1 - v, t_C of the frame) projected as the labels are. On the
// newest frame the picture reads as in the video (right is right, up is up);
// frames outside the window are left out.
TEST_F(PlaceLabelsTest, AnEventMarkerIsItsBoxCentreAtItsFrameInsideTheVolume) {
    const FrameWindow window{25, 400};
    const auto marker = [](std::string id, std::int64_t frame, float u, float v) {
        EventMarker m;
        m.id = std::move(id);
        m.type = "entered";
        m.frame = frame;
        m.centre = {u, v};
        return m;
    };
    const auto placed =
        place_markers({marker("left", 399, 0.1f, 0.5f), marker("right", 399, 0.9f, 0.5f),
                       marker("up", 399, 0.5f, 0.2f), marker("down", 399, 0.5f, 0.8f),
                       marker("old", 24, 0.5f, 0.5f), marker("future", 400, 0.5f, 0.5f),
                       marker("middle", 212, 0.5f, 0.5f), marker("corner", 300, 1.0f, 0.0f)},
                      window, geometry_, camera_, {800, 600});
    std::map<std::string, cv::Point2f> at;
    for (const EventMarker& m : placed) at[m.id] = {m.x, m.y};
    EXPECT_EQ(at.count("old"), 0u);
    EXPECT_EQ(at.count("future"), 0u);
    ASSERT_EQ(at.size(), 6u);
    EXPECT_GT(at["right"].x, at["left"].x + 20.0f);
    EXPECT_LT(at["up"].y, at["down"].y - 20.0f);
    // Order kept; each where its C-space point projects.
    EXPECT_EQ(placed.front().id, "left");
    const glm::vec3 mid = c_to_p(geometry_, {0.5f, 0.5f, frame_t(window, 212.0)});
    const auto expected = project_to_image(camera_, mid, {800, 600});
    ASSERT_TRUE(expected.has_value());
    EXPECT_NEAR(at["middle"].x, expected->x, 1e-3f);
    EXPECT_NEAR(at["middle"].y, expected->y, 1e-3f);
    // The top right corner of a frame is where its time label hangs from above.
    settings_.camera.elevation_deg = 30.0f;
    camera_ = orbit_camera(settings_.camera, geometry_, 800.0f / 600.0f);
    const auto corner =
        place_markers({marker("corner", 300, 1.0f, 0.0f)}, window, geometry_, camera_, {800, 600});
    const auto labels = place(window, {399, 300});
    const auto label = std::find_if(labels.begin(), labels.end(),
                                    [](const TimeLabel& l) { return l.frame == 300; });
    ASSERT_EQ(corner.size(), 1u);
    ASSERT_NE(label, labels.end());
    EXPECT_NEAR(corner.front().x, label->x, 1e-3f);
    EXPECT_NEAR(corner.front().y, label->y, 1e-3f);
}

}  // namespace
}  // namespace vvr::render
