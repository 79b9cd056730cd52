#pragma once

// The environment that preloads the fake V4L2 driver (tests/v4l2fake) into
// an executable under test, configured as given (its VVR_V4L2FAKE syntax).

#include <cstdlib>
#include <string>
#include <vector>

namespace vvr::test {

inline std::vector<std::string> fake_camera_env(const std::string& config) {
    // ASan wants its runtime first in the preload order; the fake comes first here.
    const char* asan = std::getenv("ASAN_OPTIONS");
    return {std::string("LD_PRELOAD=") + VVR_V4L2FAKE_LIB, "VVR_V4L2FAKE=" + config,
            "ASAN_OPTIONS=" + (asan ? std::string(asan) + ":" : "") + "verify_asan_link_order=0"};
}

// The same as a shell command prefix ("A='…' B='…' ").
inline std::string fake_camera_prefix(const std::string& config) {
    std::string prefix;
    for (const std::string& e : fake_camera_env(config)) {
        const std::size_t eq = e.find('=');
        prefix += e.substr(0, eq + 1) + "'" + e.substr(eq + 1) + "' ";
    }
    return prefix;
}

}  // namespace vvr::test
