#pragma once

// Hatching strokes on an iso-surface (SPEC §4): a pointerless octree pyramid
// over the volume's cells finds where seeds go, seeds are moved to just in
// front of the surface, and strokes are traced from them along the
// maximum-curvature direction with an adaptive RK4(3) integrator.

#include <array>
#include <atomic>
#include <cstdint>
#include <vector>

#include <opencv2/core.hpp>

#include "vvr/pipeline/illustration/curvature.hpp"

namespace vvr::pipeline {

// --- Pyramid -------------------------------------------------------------

// Level 1 is the data itself. Level 2 (levels[0] here) has one entry per
// 2×2×2 cells (a cell spans 2×2×2 voxels): min and max value, max gradient
// magnitude and max |mean curvature| of its voxels; each higher level one
// entry per 2×2×2 entries below: min, max and max |mean curvature|. All
// quantised to 8 bits, conservatively (min rounded down, maxima up), over
// the scales below.
struct PyramidLevel {
    std::array<int, 3> dims{0, 0, 0};
    std::vector<std::uint8_t> min, max, max_gradient, max_curvature;  // max_gradient: level 2 only

    std::size_t index(int x, int y, int z) const {
        return (static_cast<std::size_t>(z) * dims[1] + y) * dims[0] + x;
    }
};

struct Pyramid {
    float value_lo = 0.0f, value_hi = 1.0f;  // the value range quantised to 0..255
    float gradient_scale = 1.0f;             // |∇F| that quantises to 255 (the largest)
    float curvature_scale = 1.0f;      // |mean κ| that quantises to 255 (its 99th percentile)
    std::vector<PyramidLevel> levels;  // level 2, 3, ... up to one entry

    std::uint8_t quantise_down(float v) const;
    std::uint8_t quantise_up(float v) const;
    float value_of(std::uint8_t q) const { return value_lo + (value_hi - value_lo) * q / 255.0f; }
};

// Over the field's presmoothed values, with its gradients and curvatures.
Pyramid build_pyramid(const CurvatureField& field);
// Over any values; without a field, min and max only (gradient and curvature
// 0): what the ray caster needs to skip regions without the iso-value.
Pyramid build_pyramid(const Volume& values, const CurvatureField* field = nullptr);

// --- Seeds -----------------------------------------------------------------

struct SeedingSettings {
    float iso = 0.5f;
    float min_curvature = 0.02f;  // traversal stops where max |mean κ̂| is below (normalised)
    float c0 = 0.05f;             // p = 0 where ĝ < C₀
    float c1 = 0.02f;             // p = 0 where κ̂ < C₁
    float density = 1.0f;         // p is multiplied by this (at most 1)
    // A seed ends this far in front of the surface, voxels, as the gradient
    // there measures it: its value is iso − offset·|∇F| (within a factor 2).
    float offset = 0.5f;
    std::uint32_t random_seed = 1;
};

struct SeedingStats {
    std::uint64_t regions_visited = 0;  // pyramid entries looked at, all levels
    std::uint64_t cells_tried = 0;      // cells that contain the iso-value
    std::uint64_t seeds = 0;
    std::uint64_t not_placed = 0;  // the move to the surface did not converge
};

// Seed positions (voxel coordinates), each just in front of the surface
// (value in [iso − 2·offset·|∇F|, iso)); at most one per cell; the same for
// the same settings. Depth-first from the coarsest level.
std::vector<cv::Vec3f> place_seeds(const CurvatureField& field, const Pyramid& pyramid,
                                   const SeedingSettings& settings, SeedingStats* stats = nullptr);

// The probability of a seed in a cell of a level-2 region, SPEC §4.
float seed_probability(float gradient, float curvature, float c0, float c1);

// --- Strokes ---------------------------------------------------------------

struct StrokeSettings {
    float iso = 0.5f;             // a stroke ends where it would enter the surface
    float max_length = 12.0f;     // voxels
    float max_angle_deg = 40.0f;  // from the initial direction
    // RK4(3) local error per step, voxels, as the embedded third-order
    // solution estimates it (the fourth-order one taken is more accurate).
    float tolerance = 0.05f;
    float initial_step = 2.0f;  // voxels
    float min_step = 0.05f;
    float max_step = 4.0f;  // bounds a segment's chord error on the surface
    int max_points = 64;
    bool cross_hatches = false;  // also a shorter stroke along the minimum direction
    float cross_length = 0.5f;   // its length, as a fraction of max_length
    bool adaptive = true;        // false: fixed-step classic RK4 at initial_step
    ReferenceField reference;    // orients each stroke's start
    // Set by another thread, ends the tracing at the next seed (the strokes
    // are then incomplete: the caller drops them).
    const std::atomic<bool>* cancel = nullptr;
};

struct StrokePoint {
    cv::Vec3f position;     // voxel coordinates
    cv::Vec3f gradient;     // ∇F there (the normal is −∇F/|∇F|)
    float texcoord = 0.0f;  // arc length / total length
};

struct Stroke {
    std::uint32_t first = 0;  // into Strokes::points
    std::uint32_t count = 0;
    cv::Vec3f cone_axis;    // mean outward normal
    float cone_cos = 1.0f;  // cosine of the cone's half-angle (all normals within it)
    bool cross = false;     // a cross-hatch (minimum-curvature direction)
};

struct StrokeStats {
    std::uint64_t steps = 0;      // accepted steps
    std::uint64_t rejected = 0;   // steps the error control repeated smaller
    std::uint64_t too_short = 0;  // seeds that gave no stroke
};

struct Strokes {
    std::vector<StrokePoint> points;
    std::vector<Stroke> strokes;

    std::size_t bytes() const {
        return points.size() * sizeof(StrokePoint) + strokes.size() * sizeof(Stroke);
    }
};

// Strokes as they are kept for drawing (SPEC §4: the paper kept 20K–50K
// strokes in at most 1/8 of the volume's memory): 16 bytes a point, 12 a
// stroke. A point is four words: x | y << 16 and z | texcoord << 16 (unorm16,
// positions over 0..dims−1), the outward normal in octahedral snorm16 × 2,
// and its stroke's index. A stroke is three: first point, count | cross <<
// 31, and the cone: its axis in octahedral snorm8 × 2 (low half), the
// cosine of its half-angle in snorm16 (high half).
struct PackedStrokes {
    std::vector<std::uint32_t> points;   // 4 words each
    std::vector<std::uint32_t> strokes;  // 3 words each

    std::size_t point_count() const { return points.size() / 4; }
    std::size_t stroke_count() const { return strokes.size() / 3; }
    std::size_t bytes() const { return (points.size() + strokes.size()) * sizeof(std::uint32_t); }
};
PackedStrokes pack_strokes(const Strokes& strokes, std::array<int, 3> dims);
// The inverse, for tests: gradients come back as unit outward normals negated
// (−n, so that they point up the field as gradients do).
Strokes unpack_strokes(const PackedStrokes& packed, std::array<int, 3> dims);

// One stroke from `seed` (not stored: points only), for tests and callers.
std::vector<StrokePoint> trace_stroke(const CurvatureField& field, const cv::Vec3f& seed,
                                      const StrokeSettings& settings, bool minimum,
                                      StrokeStats* stats = nullptr);

Strokes trace_strokes(const CurvatureField& field, const std::vector<cv::Vec3f>& seeds,
                      const StrokeSettings& settings, StrokeStats* stats = nullptr);

}  // namespace vvr::pipeline
