// Flow geometry on the CPU: glyph orientation and streamlines (SPEC §3).

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <set>
#include <tuple>

#include <opencv2/core.hpp>

#include "vvr/pipeline/source/synthetic.hpp"
#include "vvr/pipeline/volume/seeds.hpp"
#include "vvr/render/flow_geometry.hpp"

namespace {

using namespace vvr::render;
using vvr::pipeline::FieldFrame;
using vvr::pipeline::FieldFramePtr;
using vvr::pipeline::PackedFlow;

constexpr int kW = 192;
constexpr int kH = 144;

std::vector<FieldFramePtr> constant_frames(int n, cv::Vec2f v) {
    std::vector<FieldFramePtr> frames;
    for (int i = 0; i < n; ++i) {
        auto f = std::make_shared<FieldFrame>();
        f->index = i;
        f->flow = PackedFlow::pack(cv::Mat(kH, kW, CV_32FC2, cv::Scalar(v[0], v[1])));
        frames.push_back(f);
    }
    return frames;
}

// Frames of the rotate scene with its exact flow and the pipeline's seeds.
std::vector<FieldFramePtr> rotate_frames(int n) {
    auto scene = vvr::pipeline::parse_synthetic_scene("rotate?width=192&height=144");
    EXPECT_TRUE(scene) << scene.error().message;
    std::vector<FieldFramePtr> frames;
    vvr::config::SeedSettings seeds;
    seeds.grid = 8;
    seeds.min_flow = 0.3f;
    for (int i = 0; i < n; ++i) {
        auto f = std::make_shared<FieldFrame>();
        f->index = i;
        cv::Mat flow;
        (*scene)->true_flow(i, flow);
        f->flow = PackedFlow::pack(flow);
        f->seeds = vvr::pipeline::generate_seeds(flow, seeds);
        frames.push_back(f);
    }
    return frames;
}

VolumeGeometry geometry_for(vvr::config::Layout layout) {
    vvr::config::RenderSettings s;
    s.layout = layout;
    return make_geometry(s, kW, kH);
}

double angle_deg(const glm::vec3& a, const glm::vec3& b) {
    const double c = glm::dot(glm::normalize(a), glm::normalize(b));
    return std::acos(std::clamp(c, -1.0, 1.0)) * 180.0 / 3.14159265358979;
}

TEST(FlowVolume, SamplesTheFrameFlowInCSpace) {
    const FlowVolume volume(constant_frames(10, {3.0f, -1.5f}), 100, 0.0f);
    EXPECT_EQ(volume.end(), 110);
    const auto v = volume.sample({0.5f, 0.5f, 0.5f});
    ASSERT_TRUE(v);
    EXPECT_NEAR(v->x, 3.0f / kW, 1e-7f);
    EXPECT_NEAR(v->y, 1.5f / kH, 1e-7f) << "y_C points up, image rows down";
    EXPECT_FLOAT_EQ(v->z, 0.0f);
    EXPECT_FALSE(volume.sample({1.1f, 0.5f, 0.5f}));
    // The newest frame sits at the open end, t_C just above 0; the oldest near 1.
    EXPECT_NEAR(volume.c_of(0, 0, 109).z, 0.05f, 1e-6f);
    EXPECT_NEAR(volume.c_of(0, 0, 100).z, 0.95f, 1e-6f);
    const FlowVolume moving(constant_frames(10, {0, 0}), 0, 2.0f);
    EXPECT_NEAR(moving.sample({0.5f, 0.5f, 0.5f})->z, -0.2f, 1e-6f) << "v_t frames per frame";
}

TEST(FlowVolume, InterpolatesBetweenFrames) {
    auto frames = constant_frames(2, {0, 0});
    auto last = std::make_shared<FieldFrame>(*frames[1]);
    last->flow = PackedFlow::pack(cv::Mat(kH, kW, CV_32FC2, cv::Scalar(4.0f, 0.0f)));
    frames[1] = last;
    const FlowVolume volume(frames, 0, 0.0f);
    // Halfway between frame 0 (t_C 0.75) and frame 1 (t_C 0.25).
    EXPECT_NEAR(volume.sample({0.5f, 0.5f, 0.5f})->x * kW, 2.0f, 1e-5f);
    EXPECT_NEAR(volume.sample({0.5f, 0.5f, 0.25f})->x * kW, 4.0f, 1e-5f);
}

// On the spinning disc every glyph is tangent to its circle about the disc's
// centre; in P-space the expected direction is the image of that tangent
// under Eq. 1, taken by finite differences (independent of the basis code).
TEST(Glyphs, AreTangentToTheRotationInBoxAndHorseshoe) {
    const FlowVolume volume(rotate_frames(6), 0, 0.0f);
    const float cx = 0.5f * (kW - 1);
    const float cy = 0.5f * (kH - 1);
    for (const auto layout : {vvr::config::Layout::box, vvr::config::Layout::horseshoe}) {
        const VolumeGeometry g = geometry_for(layout);
        const std::vector<Glyph> glyphs = build_glyphs(volume, g);
        ASSERT_GT(glyphs.size(), 100u);
        std::vector<double> errors;
        std::size_t i = 0;
        for (const auto& frame : volume.frames()) {
            for (const auto& s : frame->seeds) {
                // Clockwise on screen (y down): (x, y) → (−(y − cy), x − cx).
                const glm::vec2 tangent(-(s.y - cy), s.x - cx);
                const glm::vec3 c = volume.c_of(s.x, s.y, frame->index);
                const float eps = 1e-3f;
                const glm::vec3 dc(eps * tangent.x / kW, -eps * tangent.y / kH, 0.0f);
                const glm::vec3 expected = c_to_p(g, c + dc) - c_to_p(g, c - dc);
                const Glyph& glyph = glyphs[i++];
                EXPECT_LT(glm::length(glyph.position - c_to_p(g, c)), 1e-5f);
                errors.push_back(angle_deg(glyph.direction, expected));
            }
        }
        ASSERT_EQ(i, glyphs.size());
        // Every third frame only: frames 0 and 3 of 0..5.
        const auto every3 = build_glyphs(volume, g, 3);
        EXPECT_EQ(every3.size(),
                  volume.frames()[0]->seeds.size() + volume.frames()[3]->seeds.size());
        std::sort(errors.begin(), errors.end());
        EXPECT_LT(errors[errors.size() / 2], 5.0)
            << (layout == vvr::config::Layout::box ? "box" : "horseshoe");
        EXPECT_LT(errors[errors.size() * 9 / 10], 10.0);
    }
}

TEST(Streamlines, AConstantFieldGivesAStraightSegment) {
    const FlowVolume volume(constant_frames(8, {2.0f, 1.0f}), 0, 0.0f);
    const VolumeGeometry g = geometry_for(vvr::config::Layout::box);
    StreamlineParams params;
    params.steps = 12;
    params.dt = 1.5f;
    const glm::vec3 seed = volume.c_of(60, 50, 4);
    const Streamline line = trace_streamline(volume, g, seed, params);
    ASSERT_EQ(line.points.size(), 13u);
    const glm::vec3 step_c = params.dt * flow_to_c({2.0f, 1.0f}, 0.0f, kW, kH, 8);
    const float expected = params.steps * glm::length(vector_to_p(g, seed, step_c));
    const glm::vec3 chord = line.points.back() - line.points.front();
    EXPECT_NEAR(glm::length(chord), expected, 1e-4f * expected);
    float path = 0.0f;
    for (std::size_t i = 1; i < line.points.size(); ++i) {
        path += glm::length(line.points[i] - line.points[i - 1]);
    }
    EXPECT_NEAR(path, glm::length(chord), 1e-4f * expected) << "straight: path equals chord";
    EXPECT_FLOAT_EQ(line.texcoord.front(), 0.0f);
    EXPECT_FLOAT_EQ(line.texcoord.back(), 1.0f);
    EXPECT_TRUE(std::is_sorted(line.texcoord.begin(), line.texcoord.end()));
}

TEST(Streamlines, StopOutsideTheVolumeAndWhereFlowVanishes) {
    const FlowVolume volume(constant_frames(4, {8.0f, 0.0f}), 0, 0.0f);
    const VolumeGeometry g = geometry_for(vvr::config::Layout::box);
    StreamlineParams params;
    params.steps = 100;
    // From x = 150 at 8 px a step the trace leaves the 192-px frame after 5 steps.
    EXPECT_EQ(trace_streamline(volume, g, volume.c_of(150, 70, 1), params).points.size(), 6u);
    const FlowVolume still(constant_frames(4, {0.0f, 0.0f}), 0, 0.0f);
    EXPECT_EQ(trace_streamline(still, g, still.c_of(50, 50, 1), params).points.size(), 1u);
}

TEST(Streamlines, StayNearTheirCircleOnTheSpinningDisc) {
    const FlowVolume volume(rotate_frames(4), 0, 0.0f);
    const VolumeGeometry g = geometry_for(vvr::config::Layout::box);
    StreamlineParams params;
    params.steps = 15;
    const float cx = 0.5f * (kW - 1);
    const float cy = 0.5f * (kH - 1);
    const float r0 = 30.0f;
    const Streamline line = trace_streamline(volume, g, volume.c_of(cx + r0, cy, 2), params);
    ASSERT_EQ(line.points.size(), 16u);
    std::vector<glm::vec2> pixels;
    for (const glm::vec3& p : line.points) {
        const auto c = p_to_c(g, p);
        ASSERT_TRUE(c);
        pixels.emplace_back(c->x * kW - 0.5f, (1.0f - c->y) * kH - 0.5f);
        EXPECT_NEAR(std::hypot(pixels.back().x - cx, pixels.back().y - cy), r0, 0.5f);
    }
    // And it went round: 15 frames at r0 ω ≈ 0.52 px/frame is about 7.8 px of arc.
    EXPECT_GT(glm::length(pixels.back() - pixels.front()), 6.0f);
    EXPECT_GT(pixels.back().y, pixels.front().y) << "clockwise on screen: down from the right";
}

namespace cache_tests {

using vvr::pipeline::Brick;
using vvr::pipeline::BrickPtr;

// Bricks of m frames from the spinning disc, numbered from `first_brick`.
std::vector<BrickPtr> rotate_bricks(int count, int m, int first_brick = 0) {
    const std::vector<FieldFramePtr> frames = rotate_frames((first_brick + count) * m);
    std::vector<BrickPtr> bricks;
    for (int j = first_brick; j < first_brick + count; ++j) {
        auto b = std::make_shared<Brick>();
        b->index = j;
        b->first_frame = static_cast<std::int64_t>(j) * m;
        b->frame_count = m;
        b->frames.assign(frames.begin() + j * m, frames.begin() + (j + 1) * m);
        bricks.push_back(b);
    }
    return bricks;
}

FlowGeometryParams both(int steps) {
    FlowGeometryParams p;
    p.glyphs = true;
    p.glyph_every = 2;
    p.lines.steps = steps;
    p.line_every = 3;
    return p;
}

TEST(SeedTable, HoldsEachPointOnceWithAFlagPerBrick) {
    SeedTable table;
    const std::uint32_t a = table.use(8, 12, 0);
    EXPECT_EQ(table.use(8, 12, 0), a) << "the same point in another frame";
    EXPECT_EQ(table.use(8, 12, 5), a) << "... and in another brick";
    const std::uint32_t b = table.use(16, 12, 5);
    EXPECT_NE(a, b);
    EXPECT_EQ(table.points_in_use(), 2u);
    EXPECT_TRUE(table.used_by(a, 0));
    EXPECT_TRUE(table.used_by(a, 5));
    EXPECT_FALSE(table.used_by(b, 0));
    table.release(5);
    EXPECT_TRUE(table.used_by(a, 0));
    EXPECT_FALSE(table.used_by(a, 5));
    EXPECT_EQ(table.points_in_use(), 1u) << "b was only brick 5's";
    // Its index is reused for the next new point.
    EXPECT_EQ(table.use(40, 40, 1), b);
    EXPECT_EQ(table.point(b), glm::u16vec2(40, 40));
    EXPECT_EQ(table.size(), 2u);
}

// The ring advances: only the new brick is built, the oldest's geometry is
// dropped, and the bricks in between keep theirs (same records, rebased).
TEST(FlowGeometryCache, FollowsTheRingBuildingOnlyNewBricks) {
    const std::vector<BrickPtr> bricks = rotate_bricks(4, 6);
    FlowGeometryCache cache;
    const std::vector<BrickPtr> first(bricks.begin(), bricks.begin() + 3);
    const FlowGeometry before = cache.update(first, both(5));
    EXPECT_EQ(cache.stats().bricks_built, 3u);
    ASSERT_FALSE(before.glyphs.empty());
    ASSERT_FALSE(before.line_first.empty());
    EXPECT_EQ(before.base, 0);
    // Glyphs of every 2nd frame, lines from every 3rd: frames 0, 2, ..., 16 and 0, 3, ..., 15.
    std::size_t glyph_seeds = 0;
    for (int f = 0; f < 18; f += 2) glyph_seeds += first[f / 6]->frames[f % 6]->seeds.size();
    EXPECT_EQ(before.glyphs.size(), glyph_seeds);
    // Shared seeds: far fewer points than seed uses.
    EXPECT_LT(cache.seeds().points_in_use() * 3, cache.stats().seed_uses);

    const std::uint64_t version = before.version;
    EXPECT_EQ(cache.update(first, both(5)).version, version) << "nothing new: nothing rebuilt";
    EXPECT_EQ(cache.stats().bricks_built, 3u);

    const std::vector<BrickPtr> next(bricks.begin() + 1, bricks.end());
    const FlowGeometry after = cache.update(next, both(5));
    EXPECT_EQ(cache.stats().bricks_built, 4u) << "brick 3 alone";
    EXPECT_EQ(cache.stats().bricks_dropped, 1u) << "brick 0";
    EXPECT_NE(after.version, version);
    EXPECT_EQ(after.base, 6);
    // Bricks 1 and 2 kept their glyphs: the same records, φ moved by the new base.
    std::vector<std::tuple<float, float, float, float>> kept_before;
    std::vector<std::tuple<float, float, float, float>> kept_after;
    for (const GlyphRecord& g : before.glyphs) {
        if (g.phi < 6.0f) continue;
        const glm::vec2 p = before.seed_points[g.seed];
        kept_before.emplace_back(p.x, p.y, g.phi - 6.0f, g.u);
    }
    for (const GlyphRecord& g : after.glyphs) {
        if (g.phi >= 12.0f) continue;
        const glm::vec2 p = after.seed_points[g.seed];
        kept_after.emplace_back(p.x, p.y, g.phi, g.u);
    }
    EXPECT_EQ(kept_before, kept_after);
    // Every line is the vertices [first, first + count), one after the other.
    std::int32_t expected_first = 0;
    for (std::size_t i = 0; i < after.line_first.size(); ++i) {
        EXPECT_EQ(after.line_first[i], expected_first);
        expected_first += after.line_count[i];
    }
    EXPECT_EQ(static_cast<std::size_t>(expected_first), after.vertices.size());

    // Other parameters: everything again.
    cache.update(next, both(8));
    EXPECT_EQ(cache.stats().bricks_built, 7u);
}

// Whatever a client asks for (long lines from every seed), a brick's
// geometry stays within its bounds: lines and glyphs from every k-th seed.
TEST(FlowGeometryCache, LongLinesFromEverySeedStayWithinTheBounds) {
    const std::vector<BrickPtr> bricks = rotate_bricks(2, 6);
    FlowGeometryParams unbounded = both(200);
    unbounded.lines.min_flow = 0.0f;
    unbounded.max_glyphs = 1 << 30;
    unbounded.max_line_vertices = 1 << 30;
    FlowGeometryCache reference;
    const FlowGeometry all = reference.update(bricks, unbounded);
    EXPECT_EQ(reference.stats().bricks_thinned, 0u);

    FlowGeometryParams bounded = unbounded;
    bounded.max_glyphs = 10;
    bounded.max_line_vertices = 1000;
    ASSERT_GT(all.vertices.size(), 2u * bounded.max_line_vertices) << "the bound must bite";
    ASSERT_GT(all.glyphs.size(), 2u * bounded.max_glyphs);
    FlowGeometryCache cache;
    const FlowGeometry few = cache.update(bricks, bounded);
    EXPECT_EQ(cache.stats().bricks_thinned, 2u);
    EXPECT_LE(few.glyphs.size(), 2u * bounded.max_glyphs) << "two bricks";
    EXPECT_GT(few.glyphs.size(), 0u);
    EXPECT_LE(few.vertices.size(), 2u * bounded.max_line_vertices);
    EXPECT_GT(few.line_first.size(), 1u) << "still lines, from fewer seeds";
    // Spread over the seeds, not the first ones only: glyphs in every frame that has any.
    std::set<float> frames_with_glyphs;
    for (const GlyphRecord& g : few.glyphs) frames_with_glyphs.insert(g.phi);
    EXPECT_GT(frames_with_glyphs.size(), 1u);
}

TEST(FlowGeometryCache, RebuildsTheGrowingBrickAlone) {
    const std::vector<BrickPtr> bricks = rotate_bricks(3, 6);
    FlowGeometryCache cache;
    auto growing = std::make_shared<Brick>(*bricks[2]);
    growing->frame_count = 3;
    growing->frames.resize(3);
    growing->growing = growing->partial = true;
    cache.update({bricks[0], bricks[1], growing}, both(4));
    EXPECT_EQ(cache.stats().bricks_built, 3u);
    const FlowGeometry& full = cache.update({bricks[0], bricks[1], bricks[2]}, both(4));
    EXPECT_EQ(cache.stats().bricks_built, 4u);
    EXPECT_EQ(cache.stats().bricks_dropped, 1u) << "the growing snapshot";
    float newest = 0.0f;
    for (const GlyphRecord& g : full.glyphs) newest = std::max(newest, g.phi);
    EXPECT_EQ(newest, 16.0f) << "frames 12..17, every 2nd: up to 16";
}

// With v_t ≠ 0 a trace moves through time, across into the next brick.
TEST(FlowGeometryCache, TracesWithVtCrossBrickBoundaries) {
    const std::vector<BrickPtr> bricks = rotate_bricks(2, 6);
    FlowGeometryParams p = both(8);
    p.glyphs = false;
    p.vt = 1.0f;
    FlowGeometryCache cache;
    const FlowGeometry& g = cache.update(bricks, p);
    float furthest = 0.0f;
    for (std::size_t i = 0; i < g.line_first.size(); ++i) {
        const TraceVertex& seed = g.vertices[static_cast<std::size_t>(g.line_first[i])];
        const TraceVertex& last =
            g.vertices[static_cast<std::size_t>(g.line_first[i] + g.line_count[i] - 1)];
        EXPECT_NEAR(last.point.z - seed.point.z, static_cast<float>(g.line_count[i] - 1), 1e-4f)
            << "φ grows by Δt v_t = 1 a step";
        if (seed.point.z < 6.0f) furthest = std::max(furthest, last.point.z);
    }
    EXPECT_GT(furthest, 6.0f) << "a line of brick 0 reaches brick 1's frames";

    // Built before brick 1 arrived, brick 0's lines end with its frames; when
    // brick 1 comes (growing, then complete) brick 0 is built again once.
    FlowGeometryCache alone;
    const auto reach_of_brick0 = [](const FlowGeometry& geometry) {
        float last = 0.0f;
        for (std::size_t i = 0; i < geometry.line_first.size(); ++i) {
            const auto first = static_cast<std::size_t>(geometry.line_first[i]);
            if (geometry.vertices[first].point.z >= 6.0f) continue;
            last = std::max(
                last,
                geometry.vertices[first + static_cast<std::size_t>(geometry.line_count[i] - 1)]
                    .point.z);
        }
        return last;
    };
    EXPECT_LE(reach_of_brick0(alone.update({bricks[0]}, p)), 5.5f);
    auto growing = std::make_shared<Brick>(*bricks[1]);
    growing->growing = growing->partial = true;
    alone.update({bricks[0], growing}, p);
    EXPECT_EQ(alone.stats().bricks_built, 2u) << "a growing neighbour does not count";
    EXPECT_GT(reach_of_brick0(alone.update(bricks, p)), 6.0f);
    EXPECT_EQ(alone.stats().bricks_built, 4u) << "brick 1 complete, and brick 0 again";
    // Without v_t the lines stay in their frames: nothing is built again.
    FlowGeometryParams still = p;
    still.vt = 0.0f;
    FlowGeometryCache flat;
    flat.update({bricks[0]}, still);
    flat.update(bricks, still);
    EXPECT_EQ(flat.stats().bricks_built, 2u);
}

}  // namespace cache_tests

}  // namespace
