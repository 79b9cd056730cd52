// The syntax of recordings: times as the API and inputs take them, and the
// recordings:DIR?source=ID&from=&to= input.

#include <gtest/gtest.h>

#include "vvr/pipeline/source/recording.hpp"
#include "vvr/pipeline/source/source.hpp"

namespace vvr::pipeline {
namespace {

TEST(WallTime, IsoTimesAndUnixMillisecondsAreTheSameInstant) {
    // 2026-12-24T23:56:57Z is 1798156617 s after the epoch.
    EXPECT_EQ(parse_wall_time("2026-12-24T23:56:57Z"), 1798156617000);
    EXPECT_EQ(parse_wall_time("2026-12-24T23:56:57"), 1798156617000) << "no zone: UTC";
    EXPECT_EQ(parse_wall_time("1798156617000"), 1798156617000);
    EXPECT_EQ(parse_wall_time("2026-12-24T23:56:57.25Z"), 1798156617250);
    EXPECT_EQ(parse_wall_time("2026-12-25T00:56:57.123+01:00"), 1798156617123);
    EXPECT_EQ(parse_wall_time("2026-12-24T23:56:57 01:00"), 1798153017000)
        << "a '+' that a query turned into a space";
    EXPECT_EQ(parse_wall_time("2026-12-24T18:56:57-05:00"), 1798156617000);
    EXPECT_EQ(format_wall_time(1798156617123), "2026-12-24T23:56:57.123Z");
    EXPECT_EQ(parse_wall_time(format_wall_time(1798156617005)), 1798156617005);
    for (const char* bad :
         {"", "yesterday", "2026-13-01T00:00:00Z", "2026-12-24 23:56", "2026-12-24T23:56:57Q",
          "2026-12-24T23:56:57.Z", "-5", "2026-12-24T25:00:00Z", "2026-12-24T23:56:57+1:00"}) {
        EXPECT_FALSE(parse_wall_time(bad)) << bad;
    }
}

TEST(RecordingInputSyntax, NamesTheFolderTheSourceAndTheRange) {
    auto in = parse_recording_input(
        "recordings:/var/rec?source=door&from=2026-12-24T23:00:00Z&to="
        "1798156617000");
    ASSERT_TRUE(in) << in.error().message;
    EXPECT_EQ(in->dir, "/var/rec");
    EXPECT_EQ(in->source, "door");
    EXPECT_EQ(in->source_dir(), "/var/rec/door");
    EXPECT_EQ(in->from_unix_ms, 1798153200000);
    EXPECT_EQ(in->to_unix_ms, 1798156617000);
    auto open_ended = parse_recording_input("recordings:rec?source=door");
    ASSERT_TRUE(open_ended);
    EXPECT_FALSE(open_ended->from_unix_ms);
    EXPECT_FALSE(open_ended->to_unix_ms);

    const std::pair<const char*, const char*> bad[] = {
        {"recordings:?source=door", "no folder"},
        {"recordings:rec", "no source"},
        {"recordings:rec?source=a/b", "source \"a/b\" is not a source id"},
        {"recordings:rec?source=door&from=soon", "from \"soon\" is not a time"},
        {"recordings:rec?source=door&speed=2", "unknown parameter \"speed\""},
        {"recordings:rec?source=door&from=2000&to=1000", "to is not after from"},
    };
    for (const auto& [input, why] : bad) {
        auto r = parse_recording_input(input);
        ASSERT_FALSE(r) << input;
        EXPECT_EQ(r.error().kind, ErrorKind::usage);
        EXPECT_NE(r.error().message.find(std::string(input) + ": " + why), std::string::npos)
            << r.error().message;
    }
}

TEST(InputId, IsAShortNameFitForIdsAndFileNames) {
    EXPECT_EQ(input_id("synthetic:fall?seconds=4"), "fall");
    EXPECT_EQ(input_id("recordings:/var/rec?source=door&from=1"), "door");
    EXPECT_EQ(input_id("/data/real/S1 Fall_13.mp4"), "S1-Fall_13");
    EXPECT_EQ(input_id("v4l2:/dev/video0"), "video0");
    EXPECT_EQ(input_id("rtsp://user:pw@cam.lan:554/live/main?x=1"), "main");
    EXPECT_EQ(input_id("rtsp://cam.lan/"), "cam");
    EXPECT_EQ(input_id(std::string(40, 'a') + ".mp4").size(), 32u);
}

}  // namespace
}  // namespace vvr::pipeline
