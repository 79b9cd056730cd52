#include "vvr/pipeline/illustration/curvature.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>

#include <opencv2/core/utility.hpp>

namespace vvr::pipeline {
namespace {

cv::Vec3f gradient_of(const Volume& f, int x, int y, int z) {
    return {0.5f * (f.clamped(x + 1, y, z) - f.clamped(x - 1, y, z)),
            0.5f * (f.clamped(x, y + 1, z) - f.clamped(x, y - 1, z)),
            0.5f * (f.clamped(x, y, z + 1) - f.clamped(x, y, z - 1))};
}

// Central second differences at step s (1, or 2 for the wider filter).
cv::Matx33f hessian_of(const Volume& f, int x, int y, int z, int s) {
    const float c = f.at(x, y, z);
    const float s2 = static_cast<float>(s * s);
    const auto v = [&](int dx, int dy, int dz) { return f.clamped(x + dx, y + dy, z + dz); };
    const float xx = (v(s, 0, 0) - 2.0f * c + v(-s, 0, 0)) / s2;
    const float yy = (v(0, s, 0) - 2.0f * c + v(0, -s, 0)) / s2;
    const float zz = (v(0, 0, s) - 2.0f * c + v(0, 0, -s)) / s2;
    const float xy = (v(s, s, 0) - v(s, -s, 0) - v(-s, s, 0) + v(-s, -s, 0)) / (4.0f * s2);
    const float xz = (v(s, 0, s) - v(s, 0, -s) - v(-s, 0, s) + v(-s, 0, -s)) / (4.0f * s2);
    const float yz = (v(0, s, s) - v(0, s, -s) - v(0, -s, s) + v(0, -s, -s)) / (4.0f * s2);
    return {xx, xy, xz, xy, yy, yz, xz, yz, zz};
}

// The cell corners around p with their trilinear weights.
template <typename Visit>
void for_corners(const std::array<int, 3>& d, const cv::Vec3f& p, Visit visit) {
    int base[3];
    float frac[3];
    for (int a = 0; a < 3; ++a) {
        const float c = std::clamp(p[a], 0.0f, d[static_cast<std::size_t>(a)] - 1.0f);
        base[a] = std::min(static_cast<int>(c), std::max(d[static_cast<std::size_t>(a)] - 2, 0));
        frac[a] = c - static_cast<float>(base[a]);
    }
    for (int corner = 0; corner < 8; ++corner) {
        float w = 1.0f;
        int q[3];
        for (int a = 0; a < 3; ++a) {
            const int bit = (corner >> a) & 1;
            q[a] = std::min(base[a] + bit, d[static_cast<std::size_t>(a)] - 1);
            w *= bit ? frac[a] : 1.0f - frac[a];
        }
        if (w > 0.0f) {
            visit((static_cast<std::size_t>(q[2]) * d[1] + q[1]) * d[0] + q[0], w);
        }
    }
}

}  // namespace

PrincipalCurvature principal_curvature(const cv::Vec3f& gradient, const cv::Matx33f& hessian,
                                       float umbilic_ratio) {
    PrincipalCurvature out;
    const float length = static_cast<float>(cv::norm(gradient));
    if (length <= 0.0f) {
        out.umbilic = true;
        return out;
    }
    const cv::Vec3f g = gradient / length;
    // A tangent basis: h from the axis least aligned with g, f = g × h.
    int axis = 0;
    for (int a = 1; a < 3; ++a) {
        if (std::abs(g[a]) < std::abs(g[axis])) axis = a;
    }
    cv::Vec3f e(0.0f, 0.0f, 0.0f);
    e[axis] = 1.0f;
    cv::Vec3f h = e - e.dot(g) * g;
    h /= static_cast<float>(cv::norm(h));
    const cv::Vec3f f = g.cross(h);
    const float a = h.dot(hessian * h);
    const float b = h.dot(hessian * f);
    const float c = f.dot(hessian * f);
    const float mean = 0.5f * (a + c);
    const float radius = std::sqrt(0.25f * (a - c) * (a - c) + b * b);
    const float l1 = mean + radius;  // vᵀHv at v1, the larger
    const float l2 = mean - radius;
    const float theta = 0.5f * std::atan2(2.0f * b, a - c);
    const cv::Vec3f v1 = h * std::cos(theta) + f * std::sin(theta);
    const cv::Vec3f v2 = -h * std::sin(theta) + f * std::cos(theta);
    const float k1 = -l1 / length;
    const float k2 = -l2 / length;
    out.umbilic = 2.0f * radius <= umbilic_ratio * (std::abs(l1) + std::abs(l2));
    const bool first = std::abs(k1) >= std::abs(k2);
    out.kappa_max = first ? k1 : k2;
    out.kappa_min = first ? k2 : k1;
    if (!out.umbilic) out.max_direction = first ? v1 : v2;
    return out;
}

CurvatureField compute_curvature(const Volume& volume, const CurvatureSettings& settings) {
    CurvatureField out;
    out.dims = volume.dims;
    out.smoothed = gaussian_smooth(volume, settings.presmooth_sigma, settings.cancel);
    const std::size_t n = volume.voxels();
    out.gradient.assign(n, cv::Vec3f(0, 0, 0));
    out.max_direction.assign(n, cv::Vec3f(0, 0, 0));
    out.curvature.assign(n, cv::Vec2f(0, 0));
    std::atomic<std::uint64_t> widened{0}, umbilics{0};
    const Volume& f = out.smoothed;
    const auto& d = volume.dims;
    cv::parallel_for_(cv::Range(0, d[2]), [&](const cv::Range& zs) {
        std::uint64_t wide = 0, umb = 0;
        for (int z = zs.start; z < zs.end; ++z)
            for (int y = 0; y < d[1]; ++y) {
                if (settings.cancel && settings.cancel->load(std::memory_order_relaxed)) return;
                for (int x = 0; x < d[0]; ++x) {
                    const std::size_t i = f.index(x, y, z);
                    const cv::Vec3f g = gradient_of(f, x, y, z);
                    out.gradient[i] = g;
                    if (cv::norm(g) < settings.min_gradient) continue;
                    PrincipalCurvature pc =
                        principal_curvature(g, hessian_of(f, x, y, z, 1), settings.umbilic_ratio);
                    if (pc.umbilic) {
                        ++wide;
                        pc = principal_curvature(g, hessian_of(f, x, y, z, 2),
                                                 settings.umbilic_ratio);
                        if (pc.umbilic) ++umb;
                    }
                    out.max_direction[i] = pc.max_direction;
                    out.curvature[i] = {pc.kappa_max, pc.kappa_min};
                }
            }
        widened += wide;
        umbilics += umb;
    });
    out.widened = widened;
    out.umbilics = umbilics;
    return out;
}

cv::Vec3f CurvatureField::min_direction(std::size_t i) const {
    const cv::Vec3f& m = max_direction[i];
    const double g = cv::norm(gradient[i]);
    if (g <= 0.0 || m == cv::Vec3f(0, 0, 0)) return {0, 0, 0};
    return (gradient[i] / static_cast<float>(g)).cross(m);
}

cv::Vec3f CurvatureField::gradient_at(const cv::Vec3f& p) const {
    cv::Vec3f sum(0, 0, 0);
    for_corners(dims, p, [&](std::size_t i, float w) { sum += w * gradient[i]; });
    return sum;
}

cv::Vec3f CurvatureField::direction_at(const cv::Vec3f& p, const cv::Vec3f& along,
                                       bool minimum) const {
    // The corners agree with the heaviest one, which agrees with `along`: a
    // reference across the field would otherwise flip neighbours apart.
    const auto direction = [&](std::size_t i) {
        return minimum ? min_direction(i) : max_direction[i];
    };
    cv::Vec3f pivot(0, 0, 0);
    float heaviest = 0.0f;
    for_corners(dims, p, [&](std::size_t i, float w) {
        const cv::Vec3f v = direction(i);
        if (w > heaviest && v != cv::Vec3f(0, 0, 0)) {
            heaviest = w;
            pivot = v;
        }
    });
    if (pivot.dot(along) < 0.0f) pivot = -pivot;
    cv::Vec3f sum(0, 0, 0);
    for_corners(dims, p, [&](std::size_t i, float w) {
        cv::Vec3f v = direction(i);
        if (v.dot(pivot) < 0.0f) v = -v;
        sum += w * v;
    });
    const double length = cv::norm(sum);
    return length > 1e-3 ? sum / static_cast<float>(length) : cv::Vec3f(0, 0, 0);
}

cv::Vec3f ReferenceField::at(const cv::Vec3f& p) const {
    if (kind == Kind::linear) return axis;
    const cv::Vec3f around = axis.cross(p - centre);
    const double length = cv::norm(around);
    return length > 1e-6 ? around / static_cast<float>(length) : cv::Vec3f(0, 0, 0);
}

Result<ReferenceField> parse_reference_field(std::string_view text, std::array<int, 3> dims) {
    ReferenceField r;
    r.centre = {(dims[0] - 1) / 2.0f, (dims[1] - 1) / 2.0f, (dims[2] - 1) / 2.0f};
    std::string_view axis;
    if (text == "cylindrical") {
        axis = "z";
    } else if (text.starts_with("cylindrical:")) {
        axis = text.substr(12);
    } else if (text.starts_with("linear:")) {
        r.kind = ReferenceField::Kind::linear;
        axis = text.substr(7);
    }
    if (axis != "x" && axis != "y" && axis != "z") {
        return usage_error("reference field '" + std::string(text) +
                           "': expected cylindrical[:x|y|z] or linear:x|y|z");
    }
    r.axis = {axis == "x" ? 1.0f : 0.0f, axis == "y" ? 1.0f : 0.0f, axis == "z" ? 1.0f : 0.0f};
    return r;
}

}  // namespace vvr::pipeline
