#pragma once

// Which source the render thread renders next, and when (README "The wall").
// Every source with an image due (its viewer's image or its wall tile) asks;
// the source that used least of the render thread's time lately goes first,
// so each gets an equal share of it, and one that needs less leaves the rest
// to the others (max-min fair). A source whose images are slow gets its
// share, not more: another source's rate falls by at most what the slow
// one's share takes. The time spent rendering stays under `budget` (a
// fraction of the thread's time, /stream/render_budget): when it is used up,
// the next render waits.
//
// Thread-compatible; the render thread owns one. Times are given, never read,
// so a test runs it on a simulated clock.

#include <chrono>
#include <cstddef>
#include <optional>
#include <span>
#include <vector>

namespace vvr::server {

class RenderScheduler {
  public:
    using Clock = std::chrono::steady_clock;

    // `budget` in (0, 1]; 1: the thread may render all the time.
    RenderScheduler(std::size_t sources, double budget);

    // Of the sources in `due`, the one to render now (none when `due` is
    // empty): one waiting kPatience since its last image, else the least
    // used lately (counting half its next render); ties to the one served
    // longest ago.
    std::optional<std::size_t> pick(std::span<const std::size_t> due, Clock::time_point now) const;
    // How long to wait before the next render so the budget holds (zero: now).
    Clock::duration wait(Clock::time_point now) const;
    // `source` rendered for `took`, ending at `now`: its share and the budget.
    void charge(std::size_t source, Clock::duration took, Clock::time_point now);
    // Work every source must have done (its bricks into its ring), not a
    // choice between them: the budget only, so a source whose bricks are
    // large is not also left the fewest images.
    void spend(Clock::duration took, Clock::time_point now);

    // A source's use of the thread lately, in seconds per second.
    double usage(std::size_t source, Clock::time_point now) const;
    double budget() const { return budget_; }

    // How far back "lately" reaches: use decays by e every kMemory.
    static constexpr std::chrono::seconds kMemory{2};
    // A source due this long after its last image goes first, whatever its use.
    static constexpr std::chrono::seconds kPatience{4};
    // The most render time saved up while idle, as a time at the budget's rate.
    static constexpr std::chrono::milliseconds kBurst{500};

  private:
    struct Use {
        double seconds = 0.0;  // decayed to `at`
        Clock::time_point at{};
        double last_cost = 0.0;    // seconds, the last render
        std::uint64_t served = 0;  // the order of the last render
    };
    double decayed(const Use& u, Clock::time_point now) const;
    double credit(Clock::time_point now) const;

    double budget_;
    std::vector<Use> use_;
    std::uint64_t serial_ = 0;
    // The budget as a bucket of render seconds: filled at `budget_` per
    // second up to kBurst's worth, emptied by each render.
    double credit_s_;
    Clock::time_point credit_at_{};
};

}  // namespace vvr::server
