#pragma once

// Frames carry steady-clock times (immune to clock changes); clients compare
// with their wall clocks. Converts one into the other, now.

#include <chrono>

namespace vvr::server {

inline double unix_ms(std::chrono::system_clock::time_point t) {
    return std::chrono::duration<double, std::milli>(t.time_since_epoch()).count();
}

// The Unix time (ms) of a steady-clock instant.
inline double unix_ms_of(std::chrono::steady_clock::time_point t) {
    const auto now_steady = std::chrono::steady_clock::now();
    return unix_ms(std::chrono::system_clock::now()) -
           std::chrono::duration<double, std::milli>(now_steady - t).count();
}

}  // namespace vvr::server
