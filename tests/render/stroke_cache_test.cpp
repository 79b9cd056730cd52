// Hatching strokes of the video volume per brick (render/stroke_cache.hpp):
// built for each complete brick from its field, kept while it stays
// resident, rebuilt when the iso-value changes; they lie on the brick's
// iso-surface.

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <thread>

#include "render_test_support.hpp"
#include "vvr/pipeline/illustration/scalar_volume.hpp"
#include "vvr/render/stroke_cache.hpp"

namespace vvr::render {
namespace {

// A disc of radius 12 px standing still: a tube along time, 128 on its wall.
std::uint8_t tube(std::int64_t, int x, int y) {
    const double d = std::hypot(x - 31.5, y - 23.5) - 12.0;
    return static_cast<std::uint8_t>(std::clamp(128.0 - 10.0 * d, 0.0, 255.0));
}

TEST(StrokeCache, BuildsEachCompleteBrickOnceAndOnItsSurface) {
    const cv::Size size(64, 48);
    std::vector<pipeline::BrickPtr> resident;
    for (int j = 0; j < 3; ++j) resident.push_back(testing::make_brick(j, 12, size, tube));
    auto growing = testing::make_brick(3, 12, size, tube, 5);
    std::const_pointer_cast<pipeline::Brick>(growing)->growing = true;
    resident.push_back(growing);

    StrokeCache cache;
    StrokeParams params;
    params.iso = 0.5f;
    const auto& first = cache.update(resident, params);
    ASSERT_EQ(first.size(), 3u) << "the growing brick gets none yet";
    EXPECT_EQ(cache.last().built, 3);
    for (const auto& b : first) {
        EXPECT_EQ(b->frames, 12);
        EXPECT_EQ(b->dims, (std::array<int, 3>{32, 24, 12})) << "half the frame size";
        ASSERT_GT(b->counts.size(), 20u);
        // On the tube's wall (radius 12 px = 6 voxels), just in front of it.
        const pipeline::Strokes strokes = pipeline::unpack_strokes(b->packed, b->dims);
        for (const pipeline::StrokePoint& p : strokes.points) {
            const double r =
                std::hypot((p.position[0] + 0.5) * 2 - 32.0, (p.position[1] + 0.5) * 2 - 24.0);
            ASSERT_NEAR(r, 12.0, 2.5) << "pixels from the axis";
        }
    }
    const std::uint64_t oldest = first.front()->version;

    // The ring advances: the oldest brick leaves, the growing one completes.
    resident.erase(resident.begin());
    resident.back() = testing::make_brick(3, 12, size, tube);
    const auto& second = cache.update(resident, params);
    ASSERT_EQ(second.size(), 3u);
    EXPECT_EQ(cache.last().built, 1) << "only the brick that completed";
    for (const auto& b : second) EXPECT_NE(b->version, oldest);

    params.iso = 0.3f;
    cache.update(resident, params);
    EXPECT_EQ(cache.last().built, 3) << "another iso-value: everything again";
}

// The daemon's way: builds on their own threads, the render never waits;
// two sources' rings (bricks with the same frame numbers, other iso-values)
// share the cache without rebuilding each other's.
TEST(StrokeCache, AsynchronousBuildsAndTwoRingsInOneCache) {
    const cv::Size size(64, 48);
    std::vector<pipeline::BrickPtr> a, b;
    for (int j = 0; j < 2; ++j) {
        a.push_back(testing::make_brick(j, 12, size, tube));
        b.push_back(testing::make_brick(j, 12, size, tube));
    }
    StrokeCache cache(true);
    StrokeParams pa, pb;
    pa.iso = 0.5f;
    pb.iso = 0.4f;
    EXPECT_EQ(cache.update(a, pa).size(), 0u) << "the render did not wait for the builds";
    cache.update(b, pb);  // may take a's builds already, if they are done
    int taken = cache.last().built;
    // As the daemon does: render again until every build is taken.
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
    while (cache.pending() > 0 && std::chrono::steady_clock::now() < deadline) {
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
        cache.update(a, pa);
        taken += cache.last().built;
    }
    ASSERT_EQ(cache.pending(), 0);
    EXPECT_EQ(taken, 4) << "each ring's builds taken once";
    ASSERT_EQ(cache.update(a, pa).size(), 2u);
    ASSERT_EQ(cache.update(b, pb).size(), 2u);
    const std::uint64_t version = cache.update(a, pa).front()->version;
    cache.update(b, pb);
    EXPECT_EQ(cache.last().built, 0);
    EXPECT_EQ(cache.update(a, pa).front()->version, version) << "kept, not rebuilt";
}

// A client changing the iso-value again and again: each change supersedes
// the builds of the one before, the threads stay as many as configured, and
// what is shown in the end is built for the last value.
TEST(StrokeCache, ChangesSupersedeBuildsAndAtMostMaxBuildsRun) {
    const cv::Size size(64, 48);
    std::vector<pipeline::BrickPtr> bricks;
    for (int j = 0; j < 4; ++j) bricks.push_back(testing::make_brick(j, 12, size, tube));
    StrokeCache cache(true, 2);
    StrokeParams p;
    for (int i = 0; i < 20; ++i) {
        p.iso = 0.3f + 0.01f * static_cast<float>(i);
        cache.update(bricks, p);
        EXPECT_LE(cache.running(), 2);
        EXPECT_LE(cache.pending(), 4) << "one build a brick, whatever came before";
    }
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
    while (cache.pending() > 0 && std::chrono::steady_clock::now() < deadline) {
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
        cache.update(bricks, p);
        EXPECT_LE(cache.running(), 2);
    }
    ASSERT_EQ(cache.pending(), 0);
    EXPECT_LE(cache.peak_running(), 2);
    EXPECT_GE(cache.peak_running(), 1);
    const auto& shown = cache.update(bricks, p);
    EXPECT_EQ(shown.size(), 4u) << "every brick, for the last iso-value";
    for (std::size_t j = 0; j < bricks.size(); ++j) {
        const auto expected = StrokeCache::build(*bricks[j], p);
        EXPECT_EQ(shown[j]->packed.points, expected->packed.points) << "brick " << j;
    }
}

// Superseded builds that were still waiting never run.
TEST(StrokeCache, SupersededWaitingBuildsNeverStart) {
    const cv::Size size(64, 48);
    std::vector<pipeline::BrickPtr> bricks;
    for (int j = 0; j < 6; ++j) bricks.push_back(testing::make_brick(j, 12, size, tube));
    StrokeCache cache(true, 1);
    StrokeParams p;
    p.iso = 0.5f;
    cache.update(bricks, p);
    p.iso = 0.45f;
    cache.update(bricks, p);  // at once: at most one of the first six has started
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
    while (cache.pending() > 0 && std::chrono::steady_clock::now() < deadline) {
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
        cache.update(bricks, p);
    }
    ASSERT_EQ(cache.pending(), 0);
    EXPECT_LE(cache.builds_started(), 6 + 1);
    EXPECT_EQ(cache.update(bricks, p).size(), 6u);
}

// Stopping with builds waiting and running returns within a stage of a build.
TEST(StrokeCache, DestroyedWithBuildsInFlightItStopsPromptly) {
    const cv::Size size(192, 144);
    std::vector<pipeline::BrickPtr> bricks;
    for (int j = 0; j < 8; ++j) bricks.push_back(testing::make_brick(j, 25, size, tube));
    auto cache = std::make_unique<StrokeCache>(true, 2);
    cache->update(bricks, StrokeParams{});
    while (cache->running() == 0) std::this_thread::sleep_for(std::chrono::milliseconds(1));
    const auto t0 = std::chrono::steady_clock::now();
    cache.reset();
    EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(2));
}

}  // namespace
}  // namespace vvr::render
