#pragma once

// What the benchmarks share. Their set-up throws when it fails; a benchmark
// that catches it skips with the message (SkipWithError), one that does not
// stops the run.

#include <cstdlib>
#include <stdexcept>
#include <string>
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

// Real footage for the benchmarks: $VVR_VTEST, else OpenCV's vtest.avi as
// Debian's opencv-doc installs it (768×576, 10 fps, people walking in a hall).
inline std::string vtest_path() {
    const char* env = std::getenv("VVR_VTEST");
    return env ? env : "/usr/share/doc/opencv-doc/examples/data/vtest.avi";
}

// The skip message of a benchmark whose footage is missing.
inline constexpr const char* kNoVtest = "vtest.avi not found (set VVR_VTEST or install opencv-doc)";

}  // namespace vvr::bench
