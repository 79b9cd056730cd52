// Principal curvature directions (SPEC §4) against analytic surfaces: the
// discrete estimate from a sampled field against directions derived in
// closed form (cylinder, torus) or from the exact derivatives of the field
// by an eigen-decomposition (ellipsoid), independent of Monga's formula.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <vector>

#include <opencv2/core.hpp>

#include "vvr/pipeline/illustration/curvature.hpp"
#include "vvr/pipeline/illustration/scalar_volume.hpp"

namespace {

using vvr::pipeline::CurvatureField;
using vvr::pipeline::Volume;

constexpr int kN = 64;

// Angle between two undirected lines, degrees.
double line_angle(const cv::Vec3f& a, const cv::Vec3f& b) {
    const double c = std::abs(a.dot(b)) / (cv::norm(a) * cv::norm(b));
    return std::acos(std::min(1.0, c)) * 180.0 / CV_PI;
}

struct Agreement {
    std::vector<double> angles;  // degrees, per voxel compared
    int undefined = 0;           // voxels without a direction

    double median() {
        std::nth_element(angles.begin(), angles.begin() + angles.size() / 2, angles.end());
        return angles[angles.size() / 2];
    }
    double quantile(double q) {
        std::vector<double> s = angles;
        std::sort(s.begin(), s.end());
        return s[static_cast<std::size_t>(q * (s.size() - 1))];
    }
};

// Voxels near the iso-surface 0.5, away from the volume's border, compared
// with `expected` (zero: skip that voxel).
Agreement compare(const CurvatureField& field,
                  const std::function<cv::Vec3f(const cv::Vec3f&)>& expected, int margin = 6) {
    Agreement a;
    for (int z = margin; z < kN - margin; ++z)
        for (int y = margin; y < kN - margin; ++y)
            for (int x = margin; x < kN - margin; ++x) {
                const std::size_t i = field.smoothed.index(x, y, z);
                if (std::abs(field.smoothed.values[i] - 0.5f) > 0.02f) continue;
                const cv::Vec3f want = expected(cv::Vec3f(x, y, z));
                if (want == cv::Vec3f(0, 0, 0)) continue;
                const cv::Vec3f got = field.max_direction[i];
                if (got == cv::Vec3f(0, 0, 0)) {
                    ++a.undefined;
                    continue;
                }
                a.angles.push_back(line_angle(got, want));
            }
    return a;
}

const float kC = (kN - 1) / 2.0f;

TEST(Curvature, MongaFormulaOnAnExactCylinder) {
    // F = 1 - ρ/R at ρ = R = 10 on the x axis: ∇F = -x̂/R, H = -(ŷŷᵀ)/(R ρ).
    const float r = 10.0f;
    const cv::Vec3f g(-1.0f / r, 0.0f, 0.0f);
    const cv::Matx33f hessian(0, 0, 0, 0, -1.0f / (r * r), 0, 0, 0, 0);
    const auto pc = vvr::pipeline::principal_curvature(g, hessian, 0.02f);
    EXPECT_FALSE(pc.umbilic);
    EXPECT_LT(line_angle(pc.max_direction, {0, 1, 0}), 1e-3);
    EXPECT_NEAR(pc.kappa_max, 1.0f / r, 1e-6);  // convex: positive
    EXPECT_NEAR(pc.kappa_min, 0.0f, 1e-6);
}

TEST(Curvature, CylinderMaxDirectionIsCircumferential) {
    auto volume = vvr::pipeline::synthetic_volume("cylinder", kN);
    ASSERT_TRUE(volume);
    const CurvatureField field = vvr::pipeline::compute_curvature(*volume);
    Agreement a = compare(field, [](const cv::Vec3f& p) {
        return cv::Vec3f(-(p[1] - kC), p[0] - kC, 0.0f);  // φ̂
    });
    ASSERT_GT(a.angles.size(), 500u);
    EXPECT_EQ(a.undefined, 0);
    EXPECT_LT(a.median(), 0.5);
    EXPECT_LT(a.quantile(0.99), 2.0);
    // κ = 1/ρ on the surface ρ = 0.25 n.
    const std::size_t i = field.smoothed.index(static_cast<int>(kC + 0.25f * kN + 0.5f), 32, 32);
    EXPECT_NEAR(field.curvature[i][0], 1.0f / (0.25f * kN), 0.15f / (0.25f * kN));
    EXPECT_NEAR(field.curvature[i][1], 0.0f, 0.01f);
}

TEST(Curvature, TorusMaxDirectionRunsAroundTheTube) {
    auto volume = vvr::pipeline::synthetic_volume("torus", kN);
    ASSERT_TRUE(volume);
    const CurvatureField field = vvr::pipeline::compute_curvature(*volume);
    const float major = 0.28f * kN;
    // The tube's circle: in the plane of the axis, perpendicular to the normal.
    Agreement a = compare(
        field,
        [&](const cv::Vec3f& p) {
            const cv::Vec3f q = p - cv::Vec3f(kC, kC, kC);
            const float rho = std::hypot(q[0], q[1]);
            const cv::Vec3f radial(q[0] / rho, q[1] / rho, 0.0f);
            const cv::Vec3f normal = radial * (rho - major) + cv::Vec3f(0, 0, q[2]);
            const cv::Vec3f around(-radial[1], radial[0], 0.0f);
            return normal.cross(around);
        },
        2);
    ASSERT_GT(a.angles.size(), 500u);
    EXPECT_LT(a.median(), 1.0);
    EXPECT_LT(a.quantile(0.95), 3.0);
}

// An ellipsoid q(x) = sqrt(xᵀAx), F = 1/2 - (q - 1)·s: the reference
// direction from the exact ∇F and H by eigen-decomposition of the
// tangent-projected Hessian; umbilics (near the xz-plane's four) skipped.
TEST(Curvature, EllipsoidDirectionsAgreeAwayFromUmbilics) {
    const cv::Vec3f semi(26.0f, 19.0f, 13.0f);
    const cv::Matx33f A(1 / (semi[0] * semi[0]), 0, 0, 0, 1 / (semi[1] * semi[1]), 0, 0, 0,
                        1 / (semi[2] * semi[2]));
    const float scale = 0.15f;
    const Volume volume = Volume::from_function({kN, kN, kN}, [&](float x, float y, float z) {
        const cv::Vec3f p(x - kC, y - kC, z - kC);
        return 0.5f - (std::sqrt(p.dot(A * p)) - 1.0f) * scale;
    });
    const CurvatureField field = vvr::pipeline::compute_curvature(volume);
    int skipped = 0;
    Agreement a = compare(
        field,
        [&](const cv::Vec3f& voxel) -> cv::Vec3f {
            const cv::Vec3f p = voxel - cv::Vec3f(kC, kC, kC);
            const float q = std::sqrt(p.dot(A * p));
            const cv::Vec3f ap = A * p;
            const cv::Vec3f g = -scale * ap / q;
            const cv::Matx33f H = -scale * (A - ap * ap.t() * (1.0f / (q * q))) * (1.0f / q);
            const cv::Vec3f n = g / static_cast<float>(cv::norm(g));
            const cv::Matx33f P = cv::Matx33f::eye() - n * n.t();
            cv::Mat values, vectors;
            cv::eigen(cv::Mat(P * H * P), values, vectors);
            // The two tangent eigenvectors (the third is the normal, value 0).
            std::vector<std::pair<float, cv::Vec3f>> tangent;
            for (int r = 0; r < 3; ++r) {
                const cv::Vec3f v(vectors.at<float>(r, 0), vectors.at<float>(r, 1),
                                  vectors.at<float>(r, 2));
                if (std::abs(v.dot(n)) < 0.5f) tangent.push_back({values.at<float>(r), v});
            }
            if (tangent.size() != 2) return {0, 0, 0};
            const float k0 = -tangent[0].first / static_cast<float>(cv::norm(g));
            const float k1 = -tangent[1].first / static_cast<float>(cv::norm(g));
            if (std::abs(k0 - k1) < 0.25f * (std::abs(k0) + std::abs(k1))) {
                ++skipped;
                return {0, 0, 0};
            }
            return std::abs(k0) >= std::abs(k1) ? tangent[0].second : tangent[1].second;
        },
        2);
    ASSERT_GT(a.angles.size(), 500u);
    EXPECT_GT(skipped, 0) << "the umbilic regions";
    EXPECT_LT(a.median(), 1.0);
    EXPECT_LT(a.quantile(0.9), 3.0);
}

// Every direction of a sphere is principal: it is umbilic (no direction),
// or any tangent direction it gives is accepted.
TEST(Curvature, SphereIsUmbilicOrTangent) {
    auto volume = vvr::pipeline::synthetic_volume("sphere", kN);
    ASSERT_TRUE(volume);
    const CurvatureField field = vvr::pipeline::compute_curvature(*volume);
    int tangent = 0, umbilic = 0, wrong = 0;
    for (int z = 4; z < kN - 4; ++z)
        for (int y = 4; y < kN - 4; ++y)
            for (int x = 4; x < kN - 4; ++x) {
                const std::size_t i = field.smoothed.index(x, y, z);
                if (std::abs(field.smoothed.values[i] - 0.5f) > 0.02f) continue;
                const cv::Vec3f& d = field.max_direction[i];
                if (d == cv::Vec3f(0, 0, 0)) {
                    ++umbilic;
                    continue;
                }
                const cv::Vec3f radial(x - kC, y - kC, z - kC);
                (line_angle(d, radial) > 87.0 ? tangent : wrong)++;
                EXPECT_NEAR(field.curvature[i][0], field.curvature[i][1],
                            0.3f * std::abs(field.curvature[i][0]));
            }
    EXPECT_GT(umbilic + tangent, 500);
    EXPECT_EQ(wrong, 0);
    EXPECT_GT(field.widened, 0u) << "umbilic voxels are taken again with the wider filter";
}

TEST(Curvature, DirectionsAreOrientedAgainstTheReference) {
    auto volume = vvr::pipeline::synthetic_volume("cylinder", 32);
    ASSERT_TRUE(volume);
    const CurvatureField field = vvr::pipeline::compute_curvature(*volume);
    auto reference = vvr::pipeline::parse_reference_field("cylindrical", field.dims);
    ASSERT_TRUE(reference);
    for (const cv::Vec3f& p : {cv::Vec3f(23.5f, 15.5f, 10.2f), cv::Vec3f(15.5f, 7.1f, 20.0f),
                               cv::Vec3f(8.0f, 15.5f, 16.0f)}) {
        const cv::Vec3f r = reference->at(p);
        const cv::Vec3f d = field.direction_at(p, r);
        EXPECT_GT(d.dot(r), 0.95f) << p;
        EXPECT_LT(field.direction_at(p, -r).dot(r), -0.95f) << p;
    }
    EXPECT_FALSE(vvr::pipeline::parse_reference_field("spherical", field.dims));
    EXPECT_EQ(vvr::pipeline::parse_reference_field("linear:y", field.dims)->at({1, 2, 3}),
              cv::Vec3f(0, 1, 0));
    EXPECT_FALSE(vvr::pipeline::parse_reference_field("cylindrical:w", field.dims));
}

}  // namespace
