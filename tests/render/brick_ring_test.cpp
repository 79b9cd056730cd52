#include <gtest/gtest.h>

#include "gl/gl_test_support.hpp"
#include "render_test_support.hpp"
#include "vvr/render/brick_ring.hpp"

namespace vvr::render {
namespace {

using testing::GlTest;
using testing::make_brick;

constexpr int kK = 3;
constexpr int kM = 4;
const cv::Size kSize(16, 8);

std::uint8_t frame_value(std::int64_t f, int, int) { return static_cast<std::uint8_t>(10 + f); }

RingSettings settings() {
    RingSettings s;
    s.bricks = kK;
    s.frames_per_brick = kM;
    s.span_stride = 2;
    s.field = config::RenderField::intensity;
    return s;
}

class BrickRingTest : public GlTest {};

TEST(BrickRingSettings, SpanStrideDividesTheBrick) {
    EXPECT_EQ(span_stride_for(75, 25), 25);
    EXPECT_EQ(span_stride_for(75, 30), 25);
    EXPECT_EQ(span_stride_for(75, 1000), 75);
    EXPECT_EQ(span_stride_for(7, 3), 1);
}

// What the daemon checks against the GPU's limits and memory budget before it
// starts is the ring the render thread then makes.
TEST(BrickRingSettings, TheRingOfTheRenderSettingsAndItsGpuMemory) {
    config::RenderSettings render;  // 5 bricks, span every 1 s
    render.field = config::RenderField::flow;
    const RingSettings ring = ring_settings_for(render, 75, 25.0);
    EXPECT_EQ(ring.bricks, 5);
    EXPECT_EQ(ring.frames_per_brick, 75);
    EXPECT_EQ(ring.span_stride, 25);
    EXPECT_EQ(ring.field, config::RenderField::flow);
    EXPECT_EQ(ring.window_frames(), 375);  // what is drawn: k·m
    EXPECT_EQ(ring.slots(), 6);            // k complete bricks and the growing one
    EXPECT_EQ(ring.frames(), 450);
    EXPECT_EQ(ring.colour_layers(), 19);  // every 25th of 450 and the newest
    // 384x288: 450 R8 slices and 19 RGBA8 layers.
    EXPECT_EQ(ring.gpu_bytes({384, 288}), 384u * 288u * (450u + 4u * 19u));
    EXPECT_EQ(ring_settings_for(render, 30, 10.0).span_stride, 10);
}

TEST_F(BrickRingTest, SlotsHoldTheNewestBricksAndOneSlotIsUploadedPerBrick) {
    auto ring = BrickRing::create(kSize, settings());
    ASSERT_TRUE(ring.ok()) << ring.error().message;
    EXPECT_EQ(ring->end_frame(), 0);
    for (int j = 0; j < kK + 3; ++j) {
        const auto before = ring->stats();
        ASSERT_TRUE(ring->push(make_brick(j, kM, kSize, frame_value)).ok());
        EXPECT_EQ(ring->stats().slot_uploads, before.slot_uploads + 1);
        const std::uint64_t scalar = static_cast<std::uint64_t>(kM) * kSize.area();
        const std::uint64_t colour = 4ull * kSize.area() * (kM / 2 + 1);  // stride frames + newest
        EXPECT_EQ(ring->stats().bytes_uploaded - before.bytes_uploaded, scalar + colour);
    }
    // k + 1 slots: bricks 2, 3, 4, 5 are resident, frames [8, 24).
    EXPECT_EQ(ring->first_frame(), 2 * kM);
    EXPECT_EQ(ring->end_frame(), (kK + 3) * kM);
    ASSERT_EQ(ring->resident().size(), static_cast<std::size_t>(kK + 1));
    EXPECT_EQ(ring->resident().front()->index, 2);

    // Slice z holds frame f with f mod ((k+1)·m) = z: slot j mod (k+1) has brick j.
    std::vector<std::uint8_t> texels(static_cast<std::size_t>(kSize.area()) * (kK + 1) * kM);
    glGetTextureImage(ring->volume().id(), 0, GL_RED, GL_UNSIGNED_BYTE,
                      static_cast<GLsizei>(texels.size()), texels.data());
    for (int z = 0; z < (kK + 1) * kM; ++z) {
        const int slot = z / kM;
        const int brick = slot + (slot < 2 ? kK + 1 : 0);  // slots 0, 1: bricks 4, 5; 2, 3: 2, 3
        const std::int64_t f = brick * kM + z % kM;
        EXPECT_EQ(texels[static_cast<std::size_t>(z) * kSize.area() + 5], frame_value(f, 0, 0))
            << "slice " << z;
    }
    // Colour layers: stride frames of the resident range, and the newest.
    EXPECT_EQ(ring->colour_layer(7), -1);  // no longer resident
    EXPECT_EQ(ring->colour_layer(9), -1);  // not a stride frame
    EXPECT_GE(ring->colour_layer(8), 0);
    EXPECT_EQ(ring->colour_layer(23), ring->newest_layer());
    std::vector<std::uint8_t> rgba(4 * static_cast<std::size_t>(kSize.area()));
    glGetTextureSubImage(ring->colours().id(), 0, 0, 0, ring->colour_layer(16), kSize.width,
                         kSize.height, 1, GL_RGBA, GL_UNSIGNED_BYTE,
                         static_cast<GLsizei>(rgba.size()), rgba.data());
    EXPECT_EQ(rgba[0], frame_value(16, 0, 0));
    glGetTextureSubImage(ring->colours().id(), 0, 0, 0, ring->newest_layer(), kSize.width,
                         kSize.height, 1, GL_RGBA, GL_UNSIGNED_BYTE,
                         static_cast<GLsizei>(rgba.size()), rgba.data());
    EXPECT_EQ(rgba[0], frame_value(23, 0, 0));
}

TEST_F(BrickRingTest, PartialBrickAndGapsAndBadBricks) {
    auto ring = BrickRing::create(kSize, settings());
    ASSERT_TRUE(ring.ok());
    ASSERT_TRUE(ring->push(make_brick(0, kM, kSize, frame_value)).ok());
    ASSERT_TRUE(ring->push(make_brick(1, kM, kSize, frame_value, 3)).ok());  // partial
    EXPECT_EQ(ring->end_frame(), kM + 3);
    EXPECT_EQ(ring->colour_layer(kM + 2), ring->newest_layer());
    // A gap in the brick numbers starts afresh.
    ASSERT_TRUE(ring->push(make_brick(7, kM, kSize, frame_value)).ok());
    EXPECT_EQ(ring->first_frame(), 7 * kM);
    EXPECT_EQ(ring->resident().size(), 1u);
    // Frames of another size are refused, naming the brick.
    const Status wrong = ring->push(make_brick(8, kM, {8, 8}, frame_value));
    ASSERT_FALSE(wrong.ok());
    EXPECT_NE(wrong.error().message.find("brick 8"), std::string::npos);
}

TEST_F(BrickRingTest, TheNewestBrickGrowsInPlaceUploadingOnlyItsNewFrames) {
    auto ring = BrickRing::create(kSize, settings());
    ASSERT_TRUE(ring.ok());
    ASSERT_TRUE(ring->push(make_brick(0, kM, kSize, frame_value)).ok());
    const std::uint64_t area = static_cast<std::uint64_t>(kSize.area());
    for (const int count : {1, 3, kM}) {  // brick 1 grows: 1, 3, then all m frames
        const auto before = ring->stats();
        const auto version = ring->version();
        ASSERT_TRUE(ring->push(make_brick(1, kM, kSize, frame_value, count)).ok());
        EXPECT_EQ(ring->end_frame(), kM + count);
        EXPECT_EQ(ring->first_frame(), 0);
        EXPECT_NE(ring->version(), version);
        EXPECT_EQ(ring->colour_layer(kM + count - 1), ring->newest_layer());
        if (count == 1) continue;  // the first push of brick 1 is a new slot
        EXPECT_EQ(ring->stats().slot_uploads, before.slot_uploads);
        EXPECT_EQ(ring->stats().bricks_grown, before.bricks_grown + 1);
        const int gained = count == 3 ? 2 : kM - 3;
        EXPECT_EQ(ring->stats().frames_uploaded - before.frames_uploaded,
                  static_cast<std::uint64_t>(gained));
        // The gained slices, their stride frames' colours and the newest colour frame.
        std::uint64_t colour_frames = 1;
        for (int f = kM + count - gained; f < kM + count; ++f) colour_frames += f % 2 == 0;
        EXPECT_EQ(ring->stats().bytes_uploaded - before.bytes_uploaded,
                  gained * area + 4 * area * colour_frames);
    }
    ASSERT_EQ(ring->resident().size(), 2u);
    // Brick 1's slot holds all its frames, the early ones from the first pushes.
    std::vector<std::uint8_t> texels(static_cast<std::size_t>(area) * (kK + 1) * kM);
    glGetTextureImage(ring->volume().id(), 0, GL_RED, GL_UNSIGNED_BYTE,
                      static_cast<GLsizei>(texels.size()), texels.data());
    for (int f = kM; f < 2 * kM; ++f) {
        EXPECT_EQ(texels[static_cast<std::size_t>(f) * area + 5], frame_value(f, 0, 0)) << f;
    }
    // The next brick goes on as usual; a brick that shrinks is refused.
    ASSERT_TRUE(ring->push(make_brick(2, kM, kSize, frame_value, 2)).ok());
    const Status shrunk = ring->push(make_brick(2, kM, kSize, frame_value, 1));
    ASSERT_FALSE(shrunk.ok());
    EXPECT_NE(shrunk.error().message.find("fewer than the 2 already in the ring"),
              std::string::npos)
        << shrunk.error().message;
}

TEST_F(BrickRingTest, GrowingKeepsTheMacroCellsRight) {
    // m = 12 has cells of 6 frames: brick 1 (slot 1 of 3) owns cells 2 and 3.
    RingSettings s = settings();
    s.bricks = 2;
    s.frames_per_brick = 12;
    s.span_stride = 12;
    auto ring = BrickRing::create(kSize, s);
    ASSERT_TRUE(ring.ok());
    ASSERT_EQ(ring->cells().cell_t(), 6);
    ASSERT_TRUE(ring->push(make_brick(0, 12, kSize, frame_value)).ok());
    ASSERT_TRUE(ring->push(make_brick(1, 12, kSize, frame_value)).ok());
    ASSERT_TRUE(ring->push(make_brick(2, 12, kSize, frame_value)).ok());
    // Brick 3 takes slot 0 over from brick 0 and grows: 3, 8, then 12 frames.
    struct Expect {
        int count;
        int lo0, hi0, lo1, hi1;  // cells 0 and 1; frame f has the value 10 + f
    };
    for (const Expect e :
         {Expect{3, 0, 48, 0, 0}, Expect{8, 46, 51, 0, 53}, Expect{12, 46, 51, 52, 57}}) {
        ASSERT_TRUE(ring->push(make_brick(3, 12, kSize, frame_value, e.count)).ok());
        const MacroCells& cells = ring->cells();
        EXPECT_EQ(cells.min(0, 0, 0), e.lo0) << e.count << " frames";
        EXPECT_EQ(cells.max(0, 0, 0), e.hi0) << e.count << " frames";
        EXPECT_EQ(cells.min(0, 0, 1), e.lo1) << e.count << " frames";
        EXPECT_EQ(cells.max(0, 0, 1), e.hi1) << e.count << " frames";
        // Brick 1's cells are untouched.
        EXPECT_EQ(cells.min(0, 0, 2), 22);
        EXPECT_EQ(cells.max(0, 0, 3), 33);
    }
}

TEST_F(BrickRingTest, ChangingTheFieldUploadsTheResidentBricksAgain) {
    auto ring = BrickRing::create(kSize, settings());
    ASSERT_TRUE(ring.ok());
    auto brick = make_brick(0, kM, kSize, frame_value);
    // Flow of 2 px/frame everywhere: at flow_max 4 it is 128 in the field.
    for (auto& f : brick->frames) {
        std::const_pointer_cast<pipeline::FieldFrame>(f)->flow =
            pipeline::PackedFlow::pack(cv::Mat(kSize, CV_32FC2, cv::Scalar(2.0f, 0.0f)));
    }
    ASSERT_TRUE(ring->push(brick).ok());
    ASSERT_TRUE(ring->set_field(config::RenderField::flow, 4.0f).ok());
    EXPECT_EQ(ring->stats().slot_uploads, 2u);
    std::uint8_t texel = 0;
    glGetTextureSubImage(ring->volume().id(), 0, 3, 2, 1, 1, 1, 1, GL_RED, GL_UNSIGNED_BYTE, 1,
                         &texel);
    EXPECT_EQ(texel, 128);
}

}  // namespace
}  // namespace vvr::render
