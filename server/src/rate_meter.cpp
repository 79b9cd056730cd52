#include "vvr/server/rate_meter.hpp"

namespace vvr::server {

void RateMeter::add(Clock::time_point t, double count) {
    events_.push_back({t, count});
    trim(t);
}

void RateMeter::trim(Clock::time_point now) const {
    while (!events_.empty() && now - events_.front().t > window_) events_.pop_front();
}

double RateMeter::rate(Clock::time_point now) const {
    trim(now);
    if (events_.size() < 2) return 0.0;
    // The first event opens the interval; the others happened inside it.
    double count = 0.0;
    for (std::size_t i = 1; i < events_.size(); ++i) count += events_[i].count;
    const auto span = events_.back().t - events_.front().t;
    // A stream that stopped (a pause, a stall) decays: once the silence is
    // longer than two mean intervals, it counts.
    const auto mean_interval = span / static_cast<long>(events_.size() - 1);
    const auto end = now - events_.back().t > 2 * mean_interval ? now : events_.back().t;
    const double seconds = std::chrono::duration<double>(end - events_.front().t).count();
    return seconds > 0.0 ? count / seconds : 0.0;
}

}  // namespace vvr::server
