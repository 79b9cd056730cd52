#include <gtest/gtest.h>

#include <atomic>
#include <thread>

#include "vvr/pipeline/volume/bounded_queue.hpp"
#include "vvr/pipeline/volume/brick.hpp"

namespace vvr::pipeline {
namespace {

FrameFields field_frame(std::int64_t index) {
    auto frame = std::make_shared<Frame>();
    frame->seq = index;
    frame->grey = cv::Mat(3, 4, CV_8UC1, cv::Scalar(static_cast<double>(index % 256)));
    frame->colour = cv::Mat(3, 4, CV_8UC3, cv::Scalar::all(static_cast<double>(index % 256)));
    FrameFields f;
    f.frame = std::move(frame);
    f.index = index;
    f.moving = cv::Mat::zeros(3, 4, CV_8UC1);
    f.flow = cv::Mat::zeros(3, 4, CV_32FC2);
    f.mean_flow = static_cast<float>(index);
    f.seeds.resize(static_cast<std::size_t>(index % 3));
    return f;
}

TEST(Bricker, FramesPerBrickRoundsSecondsTimesFps) {
    EXPECT_EQ(frames_per_brick(3.0, 25.0), 75);
    EXPECT_EQ(frames_per_brick(3.0, 29.97), 90);
    EXPECT_EQ(frames_per_brick(0.01, 25.0), 1);  // never empty
}

TEST(Bricker, BoundariesAndPartialLastBrick) {
    Bricker bricker(4);
    std::vector<Brick> bricks;
    for (std::int64_t i = 0; i < 10; ++i) {
        if (auto b = bricker.add(field_frame(i))) bricks.push_back(std::move(*b));
    }
    ASSERT_EQ(bricks.size(), 2u);
    auto last = bricker.finish();
    ASSERT_TRUE(last.has_value());
    bricks.push_back(std::move(*last));
    EXPECT_FALSE(bricker.finish().has_value());

    for (std::size_t j = 0; j < bricks.size(); ++j) {
        EXPECT_EQ(bricks[j].index, static_cast<std::int64_t>(j));
        EXPECT_EQ(bricks[j].first_frame, static_cast<std::int64_t>(4 * j));
        EXPECT_EQ(bricks[j].frame_count, static_cast<int>(bricks[j].frames.size()));
        for (int k = 0; k < bricks[j].frame_count; ++k) {
            EXPECT_EQ(bricks[j].frames[static_cast<std::size_t>(k)]->index,
                      bricks[j].first_frame + k);
        }
    }
    EXPECT_EQ(bricks[0].frame_count, 4);
    EXPECT_FALSE(bricks[0].partial);
    EXPECT_EQ(bricks[2].frame_count, 2);
    EXPECT_TRUE(bricks[2].partial);
    EXPECT_FLOAT_EQ(bricks[1].mean_flow(), (4 + 5 + 6 + 7) / 4.0f);
    EXPECT_EQ(bricks[1].seed_count(), 1u + 2u + 0u + 1u);
}

TEST(Bricker, SnapshotsShowTheGrowingBrickOnceItGainsFrames) {
    Bricker bricker(3);
    EXPECT_FALSE(bricker.snapshot().has_value());  // nothing yet
    EXPECT_FALSE(bricker.add(field_frame(0)).has_value());
    EXPECT_FALSE(bricker.add(field_frame(1)).has_value());
    auto first = bricker.snapshot();
    ASSERT_TRUE(first.has_value());
    EXPECT_EQ(first->index, 0);
    EXPECT_EQ(first->frame_count, 2);
    EXPECT_TRUE(first->growing);
    EXPECT_TRUE(first->partial);
    EXPECT_FALSE(bricker.snapshot().has_value());  // no new frame since
    auto complete = bricker.add(field_frame(2));
    ASSERT_TRUE(complete.has_value());
    EXPECT_FALSE(complete->growing);
    EXPECT_EQ(complete->frames[1].get(), first->frames[1].get());  // shared, not copied
    EXPECT_FALSE(bricker.snapshot().has_value());  // the next brick has no frames yet
    EXPECT_FALSE(bricker.add(field_frame(3)).has_value());
    auto next = bricker.snapshot();
    ASSERT_TRUE(next.has_value());
    EXPECT_EQ(next->index, 1);
    EXPECT_EQ(next->first_frame, 3);
    EXPECT_EQ(next->frame_count, 1);
}

TEST(Bricker, ExactMultipleHasNoPartialBrick) {
    Bricker bricker(5);
    int complete = 0;
    for (std::int64_t i = 0; i < 15; ++i) complete += bricker.add(field_frame(i)).has_value();
    EXPECT_EQ(complete, 3);
    EXPECT_FALSE(bricker.finish().has_value());
}

TEST(BoundedQueue, BlockPolicyLosesNothing) {
    BoundedQueue<int> q(2, Overflow::block);
    std::thread producer([&] {
        for (int i = 0; i < 1000; ++i) ASSERT_TRUE(q.push(i));
        q.close();
    });
    int expected = 0;
    while (auto v = q.pop()) EXPECT_EQ(*v, expected++);
    producer.join();
    EXPECT_EQ(expected, 1000);
    EXPECT_EQ(q.dropped(), 0u);
}

TEST(BoundedQueue, DropOldestKeepsTheNewestAndCounts) {
    BoundedQueue<int> q(3, Overflow::drop_oldest);
    for (int i = 0; i < 10; ++i) EXPECT_TRUE(q.push(i));
    EXPECT_EQ(q.dropped(), 7u);
    q.close();
    std::vector<int> got;
    while (auto v = q.pop()) got.push_back(*v);
    EXPECT_EQ(got, (std::vector<int>{7, 8, 9}));
}

TEST(BoundedQueue, DropNewestKeepsTheOldestAndCounts) {
    BoundedQueue<int> q(3, Overflow::drop_newest);
    for (int i = 0; i < 10; ++i) EXPECT_EQ(q.push(i), i < 3);
    EXPECT_EQ(q.dropped(), 7u);
    q.close();
    std::vector<int> got;
    while (auto v = q.pop()) got.push_back(*v);
    EXPECT_EQ(got, (std::vector<int>{0, 1, 2}));
}

TEST(BoundedQueue, CloseWakesEveryWaiter) {
    BoundedQueue<int> empty(1, Overflow::block);
    BoundedQueue<int> full(1, Overflow::block);
    ASSERT_TRUE(full.push(0));
    std::atomic<int> woken{0};
    std::vector<std::thread> waiters;
    for (int i = 0; i < 3; ++i) {
        waiters.emplace_back([&] {
            EXPECT_FALSE(empty.pop().has_value());
            ++woken;
        });
        waiters.emplace_back([&] {
            EXPECT_FALSE(full.push(1));  // blocked until close, then refused
            ++woken;
        });
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    empty.close();
    full.close();
    for (auto& t : waiters) t.join();
    EXPECT_EQ(woken, 6);
    EXPECT_EQ(full.pop().value_or(-1), 0);  // what was queued is still drained
}

TEST(BoundedQueue, PopNumberedCountsWithoutGaps) {
    BoundedQueue<int> q(8, Overflow::drop_oldest);
    for (int i = 0; i < 12; ++i) q.push(i);  // 0..3 dropped
    q.close();
    std::uint64_t expected = 0;
    while (auto item = q.pop_numbered()) {
        EXPECT_EQ(item->first, expected++);
        EXPECT_EQ(item->second, static_cast<int>(item->first) + 4);
    }
    EXPECT_EQ(expected, 8u);
}

}  // namespace
}  // namespace vvr::pipeline
