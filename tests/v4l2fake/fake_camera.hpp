#pragma once

// The fake V4L2 camera (v4l2fake.cpp) as tests and benchmarks set it up:
// preloaded into an executable under test or into this one, configured as
// given (its VVR_V4L2FAKE syntax). VVR_V4L2FAKE_LIB names the built library
// (the fake_camera CMake target defines it).

#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

namespace vvr::test {

// The fake's first device, under its default path.
inline constexpr const char* kFakeCamera = "/dev/video-fake0";

// ASAN_OPTIONS that let ASan run with the fake ahead of its runtime in the
// preload order (ASan wants to be first and otherwise refuses to start).
inline std::string asan_options_behind_fake() {
    const char* asan = std::getenv("ASAN_OPTIONS");
    const std::string options = asan ? asan : "";
    return options + (options.empty() ? "" : ":") + "verify_asan_link_order=0";
}

// The environment that preloads the fake into an executable under test.
inline std::vector<std::string> fake_camera_env(const std::string& config) {
    return {std::string("LD_PRELOAD=") + VVR_V4L2FAKE_LIB, "VVR_V4L2FAKE=" + config,
            "ASAN_OPTIONS=" + asan_options_behind_fake()};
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

// With the fake in this process: the configuration its next open reads.
inline void configure_fake_camera(const std::string& config) {
    setenv("VVR_V4L2FAKE", config.c_str(), 1);
}

// For main() of an executable that talks to the fake itself: runs it again
// with the fake preloaded, unless it already is. Returns once it is, true;
// false (with the reason printed) when the executable cannot be run again.
inline bool preload_fake_camera(char** argv) {
    const char* preload = std::getenv("LD_PRELOAD");
    if (preload != nullptr && std::strstr(preload, VVR_V4L2FAKE_LIB) != nullptr) return true;
    std::string p = VVR_V4L2FAKE_LIB;
    if (preload != nullptr && *preload != 0) p += std::string(":") + preload;
    setenv("LD_PRELOAD", p.c_str(), 1);
#if defined(__SANITIZE_ADDRESS__)
    setenv("ASAN_OPTIONS", asan_options_behind_fake().c_str(), 1);
#endif
    execv("/proc/self/exe", argv);
    std::perror("execv /proc/self/exe");
    return false;
}

}  // namespace vvr::test
