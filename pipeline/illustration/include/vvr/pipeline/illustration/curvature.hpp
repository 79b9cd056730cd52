#pragma once

// Gradients, Hessians and principal curvatures of a scalar volume's
// iso-surfaces (SPEC §4, after Monga et al.): per voxel, with an orthonormal
// basis (h, f) of the tangent plane and H = D²F,
//   tan 2θ = 2 hᵀHf / (hᵀHh − fᵀHf),   v = h cos θ + f sin θ,
// and the normal curvature of a tangent direction v is κ(v) = −vᵀHv / |∇F|
// (positive on a convex object, objects being where F is high). Derivatives
// are central differences of the presmoothed field; where the denominator
// and the numerator vanish (an umbilic: the surface is locally spherical or
// flat) they are taken again with a wider filter (twice the step).
//
// Directions are defined up to sign; directions_at() orients the ones it
// interpolates against a reference, and reference_direction() is the global
// field that picks a stroke's way (cylindrical about an axis by default).

#include <array>
#include <atomic>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include <opencv2/core.hpp>

#include "vvr/config/result.hpp"
#include "vvr/pipeline/illustration/scalar_volume.hpp"

namespace vvr::pipeline {

struct CurvatureSettings {
    float presmooth_sigma = 1.0f;  // Gaussian before differentiating, voxels (0: none)
    // An umbilic: |κ₁ − κ₂| at most this fraction of |κ₁| + |κ₂|.
    float umbilic_ratio = 0.02f;
    float min_gradient = 1e-5f;  // |∇F| below this: no surface, no curvature
    // Set by another thread, ends the computation at the next slice (the
    // field is then incomplete: the caller drops it).
    const std::atomic<bool>* cancel = nullptr;
};

struct CurvatureField {
    std::array<int, 3> dims{0, 0, 0};
    Volume smoothed;                       // the presmoothed values
    std::vector<cv::Vec3f> gradient;       // ∇F per voxel
    std::vector<cv::Vec3f> max_direction;  // unit, of the larger |κ|; zero where undefined
    std::vector<cv::Vec2f> curvature;      // (κ of max_direction, κ of the other direction)
    std::uint64_t widened = 0;             // voxels taken again with the wider filter
    std::uint64_t umbilics = 0;            // still umbilic after it: no direction

    float mean_curvature(std::size_t i) const { return 0.5f * (curvature[i][0] + curvature[i][1]); }
    // The minimum-curvature direction: the tangent perpendicular to the maximum one.
    cv::Vec3f min_direction(std::size_t i) const;

    // Trilinear gradient at a point (voxel coordinates).
    cv::Vec3f gradient_at(const cv::Vec3f& p) const;
    // The max- (or min-) curvature direction at a point: the eight voxels'
    // directions, turned to agree with the heaviest one, itself turned to
    // agree with `along`, trilinearly weighted; zero where they are undefined.
    cv::Vec3f direction_at(const cv::Vec3f& p, const cv::Vec3f& along, bool minimum = false) const;
};

CurvatureField compute_curvature(const Volume& volume, const CurvatureSettings& settings = {});

// The principal curvature of one voxel from its gradient and Hessian (the
// formula above); exposed for tests. `umbilic` is set when the tangent-plane
// Hessian is isotropic within `umbilic_ratio`.
struct PrincipalCurvature {
    cv::Vec3f max_direction;  // unit; zero when umbilic
    float kappa_max = 0.0f;   // the larger |κ|, signed
    float kappa_min = 0.0f;
    bool umbilic = false;
};
PrincipalCurvature principal_curvature(const cv::Vec3f& gradient, const cv::Matx33f& hessian,
                                       float umbilic_ratio);

// The global reference field that orients strokes (SPEC §4).
struct ReferenceField {
    enum class Kind { cylindrical, linear };
    Kind kind = Kind::cylindrical;
    cv::Vec3f axis{0.0f, 0.0f, 1.0f};    // cylindrical: about this axis; linear: this direction
    cv::Vec3f centre{0.0f, 0.0f, 0.0f};  // a point on the cylinder's axis

    cv::Vec3f at(const cv::Vec3f& p) const;
};
// "cylindrical[:x|y|z]" (default z) or "linear:x|y|z"; the centre is the volume's.
Result<ReferenceField> parse_reference_field(std::string_view text, std::array<int, 3> dims);

}  // namespace vvr::pipeline
