#include "vvr/server/render_scheduler.hpp"

#include <algorithm>
#include <cmath>

namespace vvr::server {
namespace {

double seconds(RenderScheduler::Clock::duration d) {
    return std::chrono::duration<double>(d).count();
}

}  // namespace

RenderScheduler::RenderScheduler(std::size_t sources, double budget)
    : budget_(std::clamp(budget, 1e-3, 1.0)), use_(sources), credit_s_(budget_ * seconds(kBurst)) {}

double RenderScheduler::decayed(const Use& u, Clock::time_point now) const {
    if (u.seconds == 0.0) return 0.0;
    const double dt = std::max(0.0, seconds(now - u.at));
    return u.seconds * std::exp(-dt / seconds(kMemory));
}

double RenderScheduler::credit(Clock::time_point now) const {
    const double refill = credit_at_ == Clock::time_point{}
                              ? 0.0
                              : budget_ * std::max(0.0, seconds(now - credit_at_));
    return std::min(credit_s_ + refill, budget_ * seconds(kBurst));
}

std::optional<std::size_t> RenderScheduler::pick(std::span<const std::size_t> due,
                                                 Clock::time_point now) const {
    std::optional<std::size_t> best;
    double best_use = 0.0;
    for (const std::size_t s : due) {
        // Its use halfway through the render it asks for (as long as its
        // last): compared before, a slow source's renders would outweigh
        // the others' on average; compared after, they would fall short.
        // One that has waited kPatience since its last image goes first
        // (the longest waiting of them), so a render longer than everyone's
        // use lately still comes.
        const Use& use = use_.at(s);
        const bool overdue = use.served != 0 && now - use.at >= kPatience;
        const double u = overdue ? -seconds(now - use.at) : decayed(use, now) + 0.5 * use.last_cost;
        if (!best || u < best_use || (u == best_use && use_[s].served < use_[*best].served)) {
            best = s;
            best_use = u;
        }
    }
    return best;
}

RenderScheduler::Clock::duration RenderScheduler::wait(Clock::time_point now) const {
    if (budget_ >= 1.0) return Clock::duration::zero();
    const double c = credit(now);
    if (c >= 0.0) return Clock::duration::zero();
    return std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(-c / budget_));
}

void RenderScheduler::charge(std::size_t source, Clock::duration took, Clock::time_point now) {
    Use& u = use_.at(source);
    u.seconds = decayed(u, now) + seconds(took);
    u.last_cost = seconds(took);
    u.at = now;
    u.served = ++serial_;
    spend(took, now);
}

void RenderScheduler::spend(Clock::duration took, Clock::time_point now) {
    credit_s_ = credit(now) - seconds(took);
    credit_at_ = now;
}

double RenderScheduler::usage(std::size_t source, Clock::time_point now) const {
    // The decayed sum over a memory of kMemory is a rate times kMemory.
    return decayed(use_.at(source), now) / seconds(kMemory);
}

}  // namespace vvr::server
