// The illustration renderer on Mesa (SPEC §4): toon shading gives exactly
// two tones, split where L·N crosses 0.5; silhouettes are the rim of a
// sphere; strokes show, and over the surface only in front of it. Every
// image is written to test-output/render/ for a look.

#include <cmath>
#include <filesystem>
#include <set>
#include <tuple>
#include <vector>

#include <glm/glm.hpp>

#include "gl/gl_test_support.hpp"
#include "vvr/pipeline/illustration/curvature.hpp"
#include "vvr/pipeline/illustration/hatching.hpp"
#include "vvr/pipeline/illustration/scalar_volume.hpp"
#include "vvr/render/illustration_renderer.hpp"

namespace vvr::render {
namespace {

using testing::GlTest;
constexpr int kN = 48;
constexpr int kSize = 256;

cv::Vec3b bgr_of(const std::array<float, 3>& c) {
    const auto b = [](float v) { return static_cast<std::uint8_t>(std::lround(v * 255.0f)); };
    return {b(c[2]), b(c[1]), b(c[0])};
}

bool near(const cv::Vec3b& a, const cv::Vec3b& b) {
    for (int i = 0; i < 3; ++i) {
        if (std::abs(a[i] - b[i]) > 1) return false;
    }
    return true;
}

void save(const cv::Mat& image, const std::string& name) {
    const auto dir = std::filesystem::path(VVR_BINARY_DIR) / "test-output" / "render";
    std::filesystem::create_directories(dir);
    cv::imwrite((dir / ("illustration_" + name + ".png")).string(), image);
}

class Illustration : public GlTest {
  protected:
    void SetUp() override {
        GlTest::SetUp();
        auto r = IllustrationRenderer::create();
        ASSERT_TRUE(r) << r.error().message;
        renderer_.emplace(std::move(r).value());
    }
    cv::Mat render(const pipeline::Volume& v, config::IllustrationMode mode,
                   const pipeline::Strokes* strokes = nullptr) {
        EXPECT_TRUE(renderer_->set_volume(v));
        EXPECT_TRUE(renderer_->set_strokes(strokes ? *strokes : pipeline::Strokes{}));
        settings_.mode = mode;
        auto image = renderer_->render(settings_, camera_, kSize, kSize);
        EXPECT_TRUE(image) << image.error().message;
        return image ? *image : cv::Mat();
    }
    static pipeline::Volume sphere() { return *pipeline::synthetic_volume("sphere", kN); }

    std::optional<IllustrationRenderer> renderer_;
    config::IllustrationSettings settings_;
    config::CameraSettings camera_;
};

// Toon: each surface pixel takes the tone L·N says, with N of the sphere the
// pixel's ray hits (its centre and radius known in P-space).
TEST_F(Illustration, ToonGivesTwoTonesSplitWhereLightMeetsTheNormalAtHalf) {
    const cv::Mat image = render(sphere(), config::IllustrationMode::toon);
    ASSERT_FALSE(image.empty());
    save(image, "toon");
    const cv::Vec3b paper = bgr_of(settings_.paper), light = bgr_of(settings_.tone_light),
                    dark = bgr_of(settings_.tone_dark);
    const Camera& cam = renderer_->camera();
    const glm::vec3 centre = renderer_->voxel_to_p(glm::vec3((kN - 1) / 2.0f));
    const float radius = renderer_->voxel_to_p(glm::vec3(0.3f * kN)).x;
    const glm::vec3 to_light = headlight(cam);
    const glm::mat4 inv = glm::inverse(cam.projection * cam.view);
    int lights = 0, darks = 0, agree = 0, other = 0, missed = 0;
    for (int y = 0; y < kSize; ++y)
        for (int x = 0; x < kSize; ++x) {
            const cv::Vec3b px = image.at<cv::Vec3b>(y, x);
            const bool is_light = near(px, light), is_dark = near(px, dark);
            const glm::vec2 ndc((x + 0.5f) / kSize * 2 - 1, 1 - (y + 0.5f) / kSize * 2);
            const glm::vec4 far = inv * glm::vec4(ndc, 1.0f, 1.0f);
            const glm::vec3 dir = glm::normalize(glm::vec3(far) / far.w - cam.eye);
            const glm::vec3 oc = cam.eye - centre;
            const float b = glm::dot(oc, dir), c = glm::dot(oc, oc) - radius * radius;
            const float disc = b * b - c;
            if (!is_light && !is_dark) {
                other += !near(px, paper);
                // A ray well inside the rim that found no surface: skipping went wrong.
                missed += disc > 0.05f * radius * radius;
                continue;
            }
            (is_light ? lights : darks)++;
            if (disc < 0.0f) continue;  // the rim, within a pixel
            const glm::vec3 n = glm::normalize(cam.eye + (-b - std::sqrt(disc)) * dir - centre);
            agree += (glm::dot(to_light, n) > 0.5f) == is_light;
        }
    EXPECT_EQ(missed, 0) << "every ray that meets the sphere finds it (empty-space skipping)";
    EXPECT_EQ(other, 0) << "only paper and the two tones";
    EXPECT_GT(lights, 2000);
    EXPECT_GT(darks, 2000);
    EXPECT_GT(agree, 0.98 * (lights + darks)) << lights << " light, " << darks << " dark";
}

TEST_F(Illustration, SilhouettesAreTheSpheresRim) {
    const cv::Mat image = render(sphere(), config::IllustrationMode::silhouette);
    ASSERT_FALSE(image.empty());
    save(image, "silhouette");
    const cv::Vec3b paper = bgr_of(settings_.paper);
    // The ring: its centre the black pixels' centroid, its outer radius the farthest.
    double sx = 0, sy = 0;
    std::vector<cv::Point> black;
    for (int y = 0; y < kSize; ++y)
        for (int x = 0; x < kSize; ++x) {
            const cv::Vec3b px = image.at<cv::Vec3b>(y, x);
            if (px == cv::Vec3b(0, 0, 0)) {
                black.push_back({x, y});
                sx += x;
                sy += y;
            } else {
                EXPECT_TRUE(near(px, paper)) << "only paper and outline";
            }
        }
    ASSERT_GT(black.size(), 300u);
    const double cx = sx / black.size(), cy = sy / black.size();
    double r = 0.0;
    for (const cv::Point& p : black) r = std::max(r, std::hypot(p.x - cx, p.y - cy));
    // The sphere seen from the camera: its projected radius, from its angular size.
    const Camera& cam = renderer_->camera();
    const glm::vec3 centre = renderer_->voxel_to_p(glm::vec3((kN - 1) / 2.0f));
    const float radius = renderer_->voxel_to_p(glm::vec3(0.3f * kN)).x;
    const float distance = glm::length(cam.eye - centre);
    const float half_angle = std::asin(radius / distance);
    const double projected = std::tan(half_angle) * cam.projection[1][1] * kSize / 2.0;
    EXPECT_NEAR(r, projected, 2.0) << "the outline is the sphere's rim";
    std::set<int> sectors;
    int inside = 0;
    for (const cv::Point& p : black) {
        inside += std::hypot(p.x - cx, p.y - cy) < 0.8 * r;
        sectors.insert(
            static_cast<int>((std::atan2(p.y - cy, p.x - cx) + CV_PI) / (2 * CV_PI) * 36) % 36);
    }
    EXPECT_EQ(inside, 0) << "no outline inside the disc";
    EXPECT_EQ(sectors.size(), 36u) << "all the way round";
    // The rest of the disc is plain paper-white surface.
    EXPECT_TRUE(near(image.at<cv::Vec3b>(static_cast<int>(cy), static_cast<int>(cx)), paper));
}

TEST_F(Illustration, ToonAndSilhouetteTogether) {
    const cv::Mat image = render(sphere(), config::IllustrationMode::toon_silhouette);
    ASSERT_FALSE(image.empty());
    save(image, "toon_silhouette");
    std::set<std::tuple<int, int, int>> colours;
    for (int y = 0; y < kSize; ++y)
        for (int x = 0; x < kSize; ++x) {
            const cv::Vec3b px = image.at<cv::Vec3b>(y, x);
            colours.insert({px[0], px[1], px[2]});
        }
    EXPECT_EQ(colours.size(), 4u) << "paper, two tones and black";
    EXPECT_TRUE(colours.count({0, 0, 0}));
}

// Hatching a torus: strokes alone show; over the surface they show only
// within its outline (those behind it are hidden), and the surface between
// them is paper.
TEST_F(Illustration, HatchingShowsStrokesInFrontOfTheSurface) {
    const auto volume = *pipeline::synthetic_volume("torus", kN);
    const auto field = pipeline::compute_curvature(volume);
    const auto seeds = pipeline::place_seeds(field, pipeline::build_pyramid(field), {});
    pipeline::StrokeSettings ss;
    ss.reference = *pipeline::parse_reference_field("cylindrical", field.dims);
    const pipeline::Strokes strokes = pipeline::trace_strokes(field, seeds, ss);
    ASSERT_GT(strokes.strokes.size(), 500u);

    const cv::Mat outline = render(volume, config::IllustrationMode::toon);
    const cv::Mat alone = render(volume, config::IllustrationMode::hatching, &strokes);
    EXPECT_EQ(renderer_->last().strokes, static_cast<int>(strokes.strokes.size()));
    const cv::Mat over = render(volume, config::IllustrationMode::hatching_surface, &strokes);
    ASSERT_FALSE(outline.empty() || alone.empty() || over.empty());
    save(alone, "hatching");
    save(over, "hatching_surface");
    const cv::Vec3b paper = bgr_of(settings_.paper);
    cv::Mat surface(outline.size(), CV_8U);
    for (int y = 0; y < kSize; ++y)
        for (int x = 0; x < kSize; ++x) {
            surface.at<std::uint8_t>(y, x) = near(outline.at<cv::Vec3b>(y, x), paper) ? 0 : 255;
        }
    // Strokes lie up to a voxel (2 × the seeds' offset) in front: about 2 px here.
    cv::dilate(surface, surface, cv::Mat(), {-1, -1}, 3);
    int inked_alone = 0, inked_over = 0, outside = 0;
    for (int y = 0; y < kSize; ++y)
        for (int x = 0; x < kSize; ++x) {
            inked_alone += !near(alone.at<cv::Vec3b>(y, x), paper);
            const bool ink = !near(over.at<cv::Vec3b>(y, x), paper);
            inked_over += ink;
            outside += ink && surface.at<std::uint8_t>(y, x) == 0;
        }
    EXPECT_GT(inked_alone, 2000);
    EXPECT_GT(inked_over, 1000);
    EXPECT_EQ(outside, 0) << "strokes over the surface stay within its outline";
    EXPECT_LT(inked_over, cv::countNonZero(surface)) << "paper between the strokes";
}

}  // namespace
}  // namespace vvr::render
