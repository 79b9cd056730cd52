// The render thread's scheduler on a simulated clock: sources that always
// want an image, sources that want one a second (wall tiles), and a slow one.

#include "vvr/server/render_scheduler.hpp"

#include <gtest/gtest.h>

#include <vector>

namespace {

using vvr::server::RenderScheduler;
using Clock = RenderScheduler::Clock;
using namespace std::chrono_literals;

struct Source {
    Clock::duration cost;      // one render
    Clock::duration period{};  // zero: always due; else due this long after its last image
    Clock::time_point last{};
    int images = 0;
    Clock::duration busy{};
};

// Runs the render loop for `span`: the scheduler picks among the due
// sources, the clock moves by the picked render's cost (or to the next due
// time or the budget's wait), and the scheduler is charged.
void simulate(RenderScheduler& scheduler, std::vector<Source>& sources, Clock::duration span) {
    Clock::time_point now{1h};
    const Clock::time_point end = now + span;
    while (now < end) {
        std::vector<std::size_t> due;
        Clock::time_point next = end;
        for (std::size_t i = 0; i < sources.size(); ++i) {
            const Source& s = sources[i];
            const bool is_due =
                s.period == Clock::duration::zero() || s.images == 0 || now - s.last >= s.period;
            if (is_due) {
                due.push_back(i);
            } else {
                next = std::min(next, s.last + s.period);
            }
        }
        if (const auto wait = scheduler.wait(now); wait > Clock::duration::zero()) {
            now += wait;
            continue;
        }
        const auto pick = scheduler.pick(due, now);
        if (!pick) {
            now = next;
            continue;
        }
        Source& s = sources[*pick];
        now += s.cost;
        s.last = now;
        ++s.images;
        s.busy += s.cost;
        scheduler.charge(*pick, s.cost, now);
    }
}

double seconds(Clock::duration d) { return std::chrono::duration<double>(d).count(); }

TEST(RenderScheduler, EachSourceGetsAnEqualShareOfTheTimeWhateverItsRendersCost) {
    RenderScheduler scheduler(2, 1.0);
    std::vector<Source> sources{{10ms}, {200ms}};
    simulate(scheduler, sources, 20s);
    // Each half of the 20 s, within one slow render.
    EXPECT_NEAR(seconds(sources[0].busy), 10.0, 0.5);
    EXPECT_NEAR(seconds(sources[1].busy), 10.0, 0.5);
    // Taking turns would give the fast source one image per 210 ms (95 in
    // 20 s); its share gives it ten times as many.
    EXPECT_GE(sources[0].images, 950);
    EXPECT_GE(sources[1].images, 47);
}

TEST(RenderScheduler, ASlowSourceTakesNoMoreThanItsShareFromTheOthers) {
    RenderScheduler scheduler(4, 1.0);
    std::vector<Source> sources{{500ms}, {20ms}, {20ms}, {20ms}};
    simulate(scheduler, sources, 30s);
    for (std::size_t i = 1; i < sources.size(); ++i) {
        // A quarter of 30 s is 7.5 s, 375 images; within one slow render.
        EXPECT_GE(seconds(sources[i].busy), 7.5 - 0.5) << "source " << i;
        EXPECT_GE(sources[i].images, 350) << "source " << i;
    }
    EXPECT_LE(seconds(sources[0].busy), 7.5 + 0.5);
}

TEST(RenderScheduler, TilesKeepTheirRateBesideSourcesThatAlwaysWantImages) {
    RenderScheduler scheduler(4, 1.0);
    // Two viewers whose images always are due, slow ones; two tiles at 1 Hz.
    std::vector<Source> sources{{300ms}, {300ms}, {40ms, 1s}, {40ms, 1s}};
    simulate(scheduler, sources, 20s);
    for (std::size_t i = 2; i < sources.size(); ++i) {
        // At most one slow render's wait before each: ≥ 20 / 1.34 images.
        EXPECT_GE(sources[i].images, 14) << "tile " << i;
        EXPECT_LE(sources[i].images, 20) << "tile " << i << " faster than its rate";
    }
    // The viewers share what the tiles leave.
    EXPECT_NEAR(seconds(sources[0].busy), seconds(sources[1].busy), 0.35);
}

TEST(RenderScheduler, RenderingStaysWithinTheBudget) {
    RenderScheduler scheduler(2, 0.5);
    std::vector<Source> sources{{30ms}, {70ms}};
    simulate(scheduler, sources, 20s);
    const double busy = seconds(sources[0].busy + sources[1].busy);
    // Half of 20 s, plus the burst saved at the start and one render.
    EXPECT_LE(busy, 10.0 + 0.25 + 0.07);
    EXPECT_GE(busy, 10.0 - 0.1) << "the budget is used, not wasted";
    EXPECT_NEAR(seconds(sources[0].busy), seconds(sources[1].busy), 0.2);
}

// A source whose one render takes longer than the others' use lately still
// renders while the others always want images: it waits, it is not starved.
TEST(RenderScheduler, ARenderLongerThanEveryonesUseStillComes) {
    RenderScheduler scheduler(3, 1.0);
    std::vector<Source> sources{{4s}, {50ms}, {50ms}};
    simulate(scheduler, sources, 60s);
    // It goes once it has waited kPatience: about one 4 s image in 8 s.
    EXPECT_GE(sources[0].images, 6) << "the 4 s source";
    EXPECT_LE(sources[0].images, 9) << "the 4 s source";
    // The others share the rest.
    EXPECT_GE(sources[1].images, 250);
    EXPECT_GE(sources[2].images, 250);
}

// Uploads are spent from the budget but are no source's share.
TEST(RenderScheduler, UploadsCountAgainstTheBudgetButNoSourcesShare) {
    RenderScheduler scheduler(2, 0.5);
    Clock::time_point now{1h};
    scheduler.spend(2s, now);
    EXPECT_EQ(scheduler.usage(0, now), 0.0);
    EXPECT_EQ(scheduler.usage(1, now), 0.0);
    // 2 s of work at half the thread: (2 − 0.25 s burst) / 0.5 to wait.
    EXPECT_NEAR(seconds(scheduler.wait(now)), 3.5, 1e-6);
    EXPECT_EQ(scheduler.wait(now + 4s), Clock::duration::zero());
}

TEST(RenderScheduler, UsageIsTheShareOfTheThreadLately) {
    RenderScheduler scheduler(2, 1.0);
    Clock::time_point now{1h};
    // Source 0 renders 100 ms of every 400 ms for long enough to settle.
    for (int i = 0; i < 100; ++i) {
        now += 400ms;
        scheduler.charge(0, 100ms, now);
    }
    EXPECT_NEAR(scheduler.usage(0, now), 0.25, 0.06);
    EXPECT_EQ(scheduler.usage(1, now), 0.0);
    EXPECT_LT(scheduler.usage(0, now + 10s), 0.01) << "and it fades once it stops";
    const std::vector<std::size_t> both{0, 1};
    EXPECT_EQ(scheduler.pick(both, now), 1u) << "the idle source goes first";
    EXPECT_FALSE(scheduler.pick({}, now));
}

}  // namespace
