#pragma once

// What the benchmarks share. Their set-up throws when it fails; a benchmark
// that catches it skips with the message (SkipWithError), one that does not
// stops the run.

#include <stdexcept>
#include <utility>

#include "vvr/config/result.hpp"

namespace vvr::bench {

// r's value, or its error's message thrown.
template <typename T>
T take(Result<T> r) {
    if (!r) throw std::runtime_error(r.error().message);
    return std::move(r).value();
}

// s's error's message thrown, if it has one.
inline void check(const Status& s) {
    if (!s) throw std::runtime_error(s.error().message);
}

}  // namespace vvr::bench
