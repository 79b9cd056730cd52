#include "vvr/pipeline/source/source.hpp"

#include <atomic>
#include <thread>

#include <gtest/gtest.h>

namespace vvr::pipeline {
namespace {

// The flag a camera's wait for a frame checks: set per thread by whoever reads
// the source (a pipeline's source thread), and only there.
TEST(SourceStopScope, SetsTheFlagThisThreadReadsAndRestoresTheOuterOne) {
    EXPECT_FALSE(source_stop_requested()) << "no scope: never asked to stop";
    std::atomic<bool> outer{false};
    std::atomic<bool> inner{false};
    {
        const SourceStopScope scope(outer);
        EXPECT_FALSE(source_stop_requested());
        outer = true;
        EXPECT_TRUE(source_stop_requested());
        bool seen_elsewhere = true;
        std::thread other([&] { seen_elsewhere = source_stop_requested(); });
        other.join();
        EXPECT_FALSE(seen_elsewhere) << "another thread has its own flag";
        {
            const SourceStopScope nested(inner);
            EXPECT_FALSE(source_stop_requested());
        }
        EXPECT_TRUE(source_stop_requested()) << "the outer scope's flag again";
    }
    EXPECT_FALSE(source_stop_requested());
}

}  // namespace
}  // namespace vvr::pipeline
