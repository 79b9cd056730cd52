#pragma once

// Events per second over the last few seconds (frames in, images out).
// Thread-compatible.

#include <chrono>
#include <deque>

namespace vvr::server {

class RateMeter {
  public:
    using Clock = std::chrono::steady_clock;

    explicit RateMeter(Clock::duration window = std::chrono::seconds(3)) : window_(window) {}

    void add(Clock::time_point t, double count = 1.0);
    // Events per second in the window ending at `now`; 0 with fewer than two events.
    double rate(Clock::time_point now) const;

  private:
    struct Event {
        Clock::time_point t;
        double count;
    };
    void trim(Clock::time_point now) const;

    Clock::duration window_;
    mutable std::deque<Event> events_;
};

}  // namespace vvr::server
