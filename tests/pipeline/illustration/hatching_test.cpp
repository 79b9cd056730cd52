// The pyramid, seeding and stroke tracing of SPEC §4 on fields whose
// answers are known.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <set>
#include <tuple>

#include "vvr/pipeline/illustration/hatching.hpp"

namespace {

using namespace vvr::pipeline;

cv::Vec3f normalised(const cv::Vec3f& v) { return v / static_cast<float>(cv::norm(v)); }

// Brute-force over the voxels an entry at `level` (0 = level 2) covers.
struct Truth {
    float min = INFINITY, max = -INFINITY, gradient = 0.0f, curvature = 0.0f;
};
Truth brute_force(const CurvatureField& f, std::size_t level, int x, int y, int z) {
    const int span = 2 << level;  // cells per axis
    Truth t;
    const auto& d = f.dims;
    for (int vz = z * span; vz <= std::min((z + 1) * span, d[2] - 1); ++vz)
        for (int vy = y * span; vy <= std::min((y + 1) * span, d[1] - 1); ++vy)
            for (int vx = x * span; vx <= std::min((x + 1) * span, d[0] - 1); ++vx) {
                const std::size_t i = f.smoothed.index(vx, vy, vz);
                t.min = std::min(t.min, f.smoothed.values[i]);
                t.max = std::max(t.max, f.smoothed.values[i]);
                t.gradient = std::max(t.gradient, static_cast<float>(cv::norm(f.gradient[i])));
                t.curvature = std::max(t.curvature, std::abs(f.mean_curvature(i)));
            }
    return t;
}

TEST(Pyramid, EveryLevelBoundsItsRegionWithinOneQuantisationStep) {
    // Noise on an odd-sized volume: no level divides evenly.
    std::mt19937 rng(3);
    std::uniform_real_distribution<float> u(0.0f, 1.0f);
    Volume v({37, 29, 21});
    for (float& x : v.values) x = u(rng);
    CurvatureSettings cs;
    cs.presmooth_sigma = 0.7f;
    const CurvatureField field = compute_curvature(v, cs);
    const Pyramid p = build_pyramid(field);
    ASSERT_GE(p.levels.size(), 5u);
    EXPECT_EQ(p.levels[0].dims, (std::array<int, 3>{18, 14, 10}));
    EXPECT_EQ(p.levels.back().dims, (std::array<int, 3>{1, 1, 1}));
    const float step = (p.value_hi - p.value_lo) / 255.0f;
    for (std::size_t level = 0; level < p.levels.size(); ++level) {
        const PyramidLevel& l = p.levels[level];
        for (int z = 0; z < l.dims[2]; ++z)
            for (int y = 0; y < l.dims[1]; ++y)
                for (int x = 0; x < l.dims[0]; ++x) {
                    const Truth t = brute_force(field, level, x, y, z);
                    const std::size_t e = l.index(x, y, z);
                    const float qmin = p.value_of(l.min[e]), qmax = p.value_of(l.max[e]);
                    ASSERT_LE(qmin, t.min + 1e-6f) << level << " " << x << "," << y << "," << z;
                    ASSERT_GT(qmin, t.min - step - 1e-6f);
                    ASSERT_GE(qmax, t.max - 1e-6f);
                    ASSERT_LT(qmax, t.max + step + 1e-6f);
                    const float k = std::min(t.curvature / p.curvature_scale, 1.0f) * 255.0f;
                    ASSERT_GE(l.max_curvature[e], std::floor(k)) << level;
                    ASSERT_LE(l.max_curvature[e], std::ceil(k) + 1.0f) << level;
                    if (level == 0) {
                        const float g = t.gradient / p.gradient_scale * 255.0f;
                        ASSERT_GE(l.max_gradient[e], std::floor(g));
                        ASSERT_LE(l.max_gradient[e], std::ceil(g) + 1.0f);
                    } else {
                        ASSERT_TRUE(l.max_gradient.empty()) << "level 3 and up store none";
                    }
                }
    }
}

struct Scene {
    CurvatureField field;
    Pyramid pyramid;
};
Scene scene(const char* name, int n = 48) {
    auto v = synthetic_volume(name, n);
    EXPECT_TRUE(v);
    Scene s{compute_curvature(*v), {}};
    s.pyramid = build_pyramid(s.field);
    return s;
}

TEST(Seeds, LieJustInFrontOfTheSurfaceAndNowhereElse) {
    const Scene s = scene("sphere");
    SeedingSettings settings;
    SeedingStats stats;
    const auto seeds = place_seeds(s.field, s.pyramid, settings, &stats);
    ASSERT_GT(seeds.size(), 100u);
    EXPECT_EQ(stats.seeds, seeds.size());
    EXPECT_LE(seeds.size(), stats.cells_tried);
    for (const cv::Vec3f& p : seeds) {
        // In front of the surface by (0, 2·offset] voxels as the gradient measures it ...
        const float v = s.field.smoothed.sample(p);
        const float g = static_cast<float>(cv::norm(s.field.gradient_at(p)));
        ASSERT_LT(v, settings.iso);
        ASSERT_LE((settings.iso - v) / g, 2.0f * settings.offset * 1.001f);
        // ... and so by distance from the sphere: radius 0.3 n in the field,
        // σ²/r less after presmoothing with σ = 1 (the Laplacian of r is 2/r).
        const float surface = 0.3f * 48 - 1.0f / (0.3f * 48);
        const float r = static_cast<float>(cv::norm(p - cv::Vec3f(23.5f, 23.5f, 23.5f)));
        ASSERT_GT(r, surface - 0.02f);
        ASSERT_LT(r, surface + 2.0f * settings.offset + 0.05f);
    }
    // Regions without the iso-value are not entered: far fewer visited than there are entries.
    std::uint64_t entries = 0;
    for (const auto& l : s.pyramid.levels) entries += l.min.size();
    EXPECT_LT(stats.regions_visited, entries / 2);
}

TEST(Seeds, NoneOnAPlaneWhereCurvatureIsBelowTheThreshold) {
    const Volume plane = Volume::from_function({32, 32, 32}, [](float x, float, float) {
        return x / 31.0f;  // iso-surfaces are planes x = const
    });
    const CurvatureField field = compute_curvature(plane);
    const Pyramid pyramid = build_pyramid(field);
    SeedingStats stats;
    EXPECT_TRUE(place_seeds(field, pyramid, {}, &stats).empty());
    EXPECT_EQ(stats.cells_tried, 0u) << "the traversal stops above the cells";
}

TEST(Seeds, DensityFollowsTheProbability) {
    const Scene s = scene("torus");
    SeedingSettings settings;
    settings.min_curvature = 0.0f;
    // The expected count: Σ p over the cells holding the iso-value.
    const PyramidLevel& l2 = s.pyramid.levels.front();
    const auto& d = s.field.dims;
    for (const float density : {0.3f, 1.0f}) {
        settings.density = density;
        double expected = 0.0, variance = 0.0;
        std::uint64_t cells = 0;
        for (int z = 0; z < d[2] - 1; ++z)
            for (int y = 0; y < d[1] - 1; ++y)
                for (int x = 0; x < d[0] - 1; ++x) {
                    float lo = INFINITY, hi = -INFINITY;
                    for (int k = 0; k < 8; ++k) {
                        const float v = s.field.smoothed.at(x + (k & 1), y + ((k >> 1) & 1),
                                                            z + ((k >> 2) & 1));
                        lo = std::min(lo, v);
                        hi = std::max(hi, v);
                    }
                    if (lo > settings.iso || hi < settings.iso) continue;
                    ++cells;
                    const std::size_t e = l2.index(x / 2, y / 2, z / 2);
                    const double p =
                        std::min(1.0f, density * seed_probability(l2.max_gradient[e] / 255.0f,
                                                                  l2.max_curvature[e] / 255.0f,
                                                                  settings.c0, settings.c1));
                    expected += p;
                    variance += p * (1.0 - p);
                }
        SeedingStats stats;
        const auto seeds = place_seeds(s.field, s.pyramid, settings, &stats);
        EXPECT_EQ(stats.cells_tried, cells);
        const double placed = static_cast<double>(seeds.size() + stats.not_placed);
        EXPECT_NEAR(placed, expected, 4.0 * std::sqrt(variance) + 1.0)
            << "density " << density << ", " << cells << " cells";
        EXPECT_LT(stats.not_placed, seeds.size() / 100 + 1);
    }
    // Certain placement: exactly one seed in every cell holding the iso-value.
    settings.density = 100.0f;
    settings.c0 = settings.c1 = 0.0f;
    SeedingStats stats;
    const auto seeds = place_seeds(s.field, s.pyramid, settings, &stats);
    EXPECT_EQ(seeds.size() + stats.not_placed, stats.cells_tried);
}

TEST(Seeds, TheSameSettingsGiveTheSameSeeds) {
    const Scene s = scene("molecule");
    SeedingSettings settings;
    settings.iso = 0.2f;
    const auto a = place_seeds(s.field, s.pyramid, settings);
    const auto b = place_seeds(s.field, s.pyramid, settings);
    ASSERT_GT(a.size(), 50u);
    EXPECT_EQ(a, b);
    settings.random_seed = 2;
    EXPECT_NE(place_seeds(s.field, s.pyramid, settings), a);
}

// On a cylinder the maximum-curvature lines are circles about the axis.
class CylinderStroke : public ::testing::Test {
  protected:
    static constexpr int kN = 64;
    void SetUp() override {
        auto v = synthetic_volume("cylinder", kN);
        ASSERT_TRUE(v);
        field_ = compute_curvature(*v);
        auto r = parse_reference_field("cylindrical", field_.dims);
        ASSERT_TRUE(r);
        settings_.reference = *r;
        settings_.max_angle_deg = 100.0f;
        settings_.max_length = 25.0f;
        settings_.max_points = 1000;
        settings_.max_step = 16.0f;
        // A seed just in front of the surface (ρ = 16).
        seed_ = {centre_ + 16.3f, centre_, 30.0f};
    }
    // The largest distance of a stroke's points from the seed's circle.
    double radial_error(const std::vector<StrokePoint>& points) const {
        const double rho0 = std::hypot(seed_[0] - centre_, seed_[1] - centre_);
        double worst = 0.0;
        for (const StrokePoint& p : points) {
            const double rho = std::hypot(p.position[0] - centre_, p.position[1] - centre_);
            worst = std::max({worst, std::abs(rho - rho0),
                              static_cast<double>(std::abs(p.position[2] - seed_[2]))});
        }
        return worst;
    }
    float centre_ = (kN - 1) / 2.0f;
    CurvatureField field_;
    StrokeSettings settings_;
    cv::Vec3f seed_;
};

TEST_F(CylinderStroke, StaysOnItsCircleAndGoesTheReferenceWay) {
    StrokeStats stats;
    const auto points = trace_stroke(field_, seed_, settings_, false, &stats);
    ASSERT_GE(points.size(), 3u);
    EXPECT_LT(radial_error(points), 0.05);
    EXPECT_NEAR(points.back().texcoord, 1.0f, 1e-6f);
    EXPECT_EQ(points.front().texcoord, 0.0f);
    // Counter-clockwise about +z, as the cylindrical reference field.
    EXPECT_GT(points[1].position[1], seed_[1]);
    // Ends at the length limit (about 90° of arc on a circle of 16).
    double length = 0.0;
    for (std::size_t i = 1; i < points.size(); ++i) {
        length += cv::norm(points[i].position - points[i - 1].position);
    }
    EXPECT_NEAR(length, settings_.max_length, 0.5);
}

// Strokes of 80° of arc on circles of radius 6 to 26: one fixed step must
// suit the tightest circle, the adaptive step follows each.
TEST_F(CylinderStroke, AdaptiveRk43NeedsFewerStepsThanFixedRk4ForTheSameAccuracy) {
    settings_.iso = 1.0f;  // seeds inside the surface too: no stop on the value
    settings_.max_angle_deg = 80.0f;
    settings_.max_length = 100.0f;
    // The embedded third-order solution's error overstates the fourth-order
    // one's: a tolerance of 0.1 voxel per step gives strokes within 0.01.
    settings_.tolerance = 0.1f;
    settings_.initial_step = 4.0f;
    settings_.max_step = 32.0f;
    const auto run = [&](const StrokeSettings& s, std::uint64_t& steps) {
        double worst = 0.0;
        steps = 0;
        for (const float rho : {6.3f, 10.3f, 14.3f, 18.3f, 22.3f, 26.3f}) {
            seed_ = {centre_ + rho, centre_, 30.0f};
            StrokeStats st;
            const auto points = trace_stroke(field_, seed_, s, false, &st);
            if (points.size() < 2) return static_cast<double>(INFINITY);
            worst = std::max(worst, radial_error(points));
            steps += st.steps + st.rejected;
        }
        return worst;
    };
    std::uint64_t adaptive_steps = 0;
    const double error = run(settings_, adaptive_steps);
    ASSERT_LT(error, 0.02);
    // The largest fixed step reaching the same accuracy on every circle.
    StrokeSettings fixed = settings_;
    fixed.adaptive = false;
    std::uint64_t fixed_steps = 0;
    double fixed_error = INFINITY;
    for (float h = 8.0f; h > 0.01f && fixed_error > error; h *= 0.8f) {
        fixed.initial_step = h;
        fixed_error = run(fixed, fixed_steps);
    }
    ASSERT_LE(fixed_error, error) << "fixed-step RK4 reaches " << error;
    EXPECT_LT(adaptive_steps, fixed_steps)
        << "adaptive: " << adaptive_steps << " steps (rejected ones included), error " << error;
}

TEST_F(CylinderStroke, EndsWhenTheDirectionTurnsTooFar) {
    settings_.max_length = 200.0f;
    settings_.max_angle_deg = 30.0f;
    const auto points = trace_stroke(field_, seed_, settings_, false);
    ASSERT_GE(points.size(), 2u);
    const cv::Vec3f first = points[0].position - cv::Vec3f(centre_, centre_, points[0].position[2]);
    const cv::Vec3f last =
        points.back().position - cv::Vec3f(centre_, centre_, points[0].position[2]);
    const double turned =
        std::acos(first.dot(last) / (cv::norm(first) * cv::norm(last))) * 180 / CV_PI;
    EXPECT_LE(turned, 31.0);
    EXPECT_GT(turned, 20.0);
}

TEST(Strokes, FromSeedsWithConesOfNormalsAndCrossHatches) {
    const Scene s = scene("torus", 48);
    SeedingSettings seeding;
    seeding.density = 0.5f;
    const auto seeds = place_seeds(s.field, s.pyramid, seeding);
    ASSERT_GT(seeds.size(), 100u);
    StrokeSettings settings;
    settings.reference = *parse_reference_field("cylindrical", s.field.dims);
    settings.cross_hatches = true;
    StrokeStats stats;
    const Strokes strokes = trace_strokes(s.field, seeds, settings, &stats);
    ASSERT_GT(strokes.strokes.size(), seeds.size());  // most seeds give two
    std::size_t crosses = 0;
    const float c = 23.5f, major = 0.28f * 48, minor = 0.12f * 48;
    const auto from_surface = [&](const cv::Vec3f& p) {
        return std::hypot(std::hypot(p[0] - c, p[1] - c) - major, p[2] - c) - minor;
    };
    for (const Stroke& st : strokes.strokes) {
        ASSERT_GE(st.count, 2u);
        ASSERT_LE(st.first + st.count, strokes.points.size());
        crosses += st.cross;
        for (std::uint32_t i = st.first; i < st.first + st.count; ++i) {
            const StrokePoint& p = strokes.points[i];
            if (i > st.first) {
                ASSERT_GE(cv::norm(p.position - strokes.points[i - 1].position),
                          0.5 * settings.min_step)
                    << "no empty segments";
            }
            const cv::Vec3f n = -p.gradient / static_cast<float>(cv::norm(p.gradient));
            ASSERT_GE(n.dot(st.cone_axis), st.cone_cos - 1e-5f) << "every normal in the cone";
            ASSERT_LT(s.field.smoothed.sample(p.position), seeding.iso)
                << "in front of the surface";
            // On it, also where the reference field is across the strokes (the
            // equator, where it is perpendicular to the tube's circles).
            ASSERT_LT(std::abs(from_surface(p.position)), 1.5f) << p.position;
        }
    }
    EXPECT_GT(crosses, 0u);
    EXPECT_LT(crosses, strokes.strokes.size());
    // The same again, however the work is split.
    const Strokes again = trace_strokes(s.field, seeds, settings);
    ASSERT_EQ(again.points.size(), strokes.points.size());
    EXPECT_EQ(again.points.back().position, strokes.points.back().position);
}

TEST(Strokes, PackInSixteenBytesAPointWithinTheirPrecision) {
    const Scene s = scene("torus", 48);
    StrokeSettings settings;
    settings.reference = *parse_reference_field("cylindrical", s.field.dims);
    settings.cross_hatches = true;
    const Strokes strokes = trace_strokes(s.field, place_seeds(s.field, s.pyramid, {}), settings);
    ASSERT_GT(strokes.strokes.size(), 100u);
    const PackedStrokes packed = pack_strokes(strokes, s.field.dims);
    EXPECT_EQ(packed.point_count(), strokes.points.size());
    EXPECT_EQ(packed.bytes(), 16 * strokes.points.size() + 12 * strokes.strokes.size());
    const Strokes back = unpack_strokes(packed, s.field.dims);
    ASSERT_EQ(back.points.size(), strokes.points.size());
    ASSERT_EQ(back.strokes.size(), strokes.strokes.size());
    const float position_step = 47.0f / 65535.0f;
    for (std::size_t i = 0; i < strokes.points.size(); ++i) {
        const StrokePoint& a = strokes.points[i];
        const StrokePoint& b = back.points[i];
        for (int k = 0; k < 3; ++k) ASSERT_NEAR(a.position[k], b.position[k], position_step);
        ASSERT_NEAR(a.texcoord, b.texcoord, 1.0f / 65535.0f);
        const double angle =
            std::acos(std::min(1.0, b.gradient.dot(a.gradient) / cv::norm(a.gradient)));
        ASSERT_LT(angle * 180 / CV_PI, 0.05) << "normals to a twentieth of a degree";
    }
    for (std::size_t i = 0; i < strokes.strokes.size(); ++i) {
        const Stroke& a = strokes.strokes[i];
        const Stroke& b = back.strokes[i];
        ASSERT_EQ(a.first, b.first);
        ASSERT_EQ(a.count, b.count);
        ASSERT_EQ(a.cross, b.cross);
        // The decoded cone still holds every normal of the stroke (culling stays safe).
        for (std::uint32_t k = a.first; k < a.first + a.count; ++k) {
            const cv::Vec3f n = -normalised(strokes.points[k].gradient);
            ASSERT_GE(n.dot(b.cone_axis), b.cone_cos) << "stroke " << i;
        }
        ASSERT_LT(std::acos(std::clamp(b.cone_cos, -1.0f, 1.0f)) -
                      std::acos(std::clamp(a.cone_cos, -1.0f, 1.0f)),
                  0.05f)
            << "and is not much wider";
    }
}

}  // namespace
