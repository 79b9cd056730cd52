// Recording a network camera's packets (recorder.hpp) from GStreamer's RTSP
// server on loopback: segments that play back as the scene, retention by size
// and age, a segment cut short that still reads, a folder that cannot be used.

#include <gtest/gtest.h>

#include <chrono>
#include <fstream>

#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "stream_servers.hpp"
#include "vvr/pipeline/record/recorder.hpp"
#include "vvr/pipeline/source/network.hpp"

namespace vvr::pipeline {
namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;

class RecorderTest : public ::testing::Test {
  protected:
    void SetUp() override {
        dir_ = fs::temp_directory_path() /
               ("vvr_record_" +
                std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
        fs::remove_all(dir_);
        scene_ = test::scene_frames("rotate?width=320&height=240&fps=25&seconds=2");
        server_ = std::make_unique<test::RtspServer>(scene_);
        ASSERT_TRUE(server_->start());
    }
    void TearDown() override { fs::remove_all(dir_); }

    // Reads the camera for `seconds`, each packet into `recorder`; the frames read.
    int record(Recorder& recorder, double seconds) {
        config::InputSettings settings;
        auto source = open_network_source(server_->url(), settings);
        EXPECT_TRUE(source) << source.error().message;
        if (!source) return 0;
        EXPECT_TRUE((*source)->set_packet_sink([&](const EncodedPacket& p) { recorder.push(p); }));
        const auto end = std::chrono::steady_clock::now() +
                         std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                             std::chrono::duration<double>(seconds));
        int frames = 0;
        while (std::chrono::steady_clock::now() < end) {
            auto f = (*source)->next();
            EXPECT_TRUE(f && f->has_value());
            if (!f || !f->has_value()) break;
            ++frames;
        }
        return frames;
    }

    // The frames of a segment file that decode, and how many are like a scene frame.
    std::pair<int, int> play(const fs::path& file) const {
        cv::VideoCapture in(file.string(), cv::CAP_FFMPEG);
        int frames = 0;
        int alike = 0;
        cv::Mat f;
        while (in.read(f)) {
            ++frames;
            cv::Mat grey;
            cv::cvtColor(f, grey, cv::COLOR_BGR2GRAY);
            double best = 1e9;
            for (const cv::Mat& s : scene_) {
                cv::Mat sg;
                cv::cvtColor(s, sg, cv::COLOR_BGR2GRAY);
                cv::Mat d;
                cv::absdiff(sg, grey, d);
                best = std::min(best, cv::mean(d)[0]);
            }
            alike += best < 8.0;
        }
        return {frames, alike};
    }

    fs::path dir_;
    std::vector<cv::Mat> scene_;
    std::unique_ptr<test::RtspServer> server_;
};

TEST_F(RecorderTest, SegmentsAreTheStreamRemuxedAndIndexed) {
    const double t0 =
        std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
    int frames = 0;
    {
        auto recorder = Recorder::start({dir_, 0.9, 24.0, 0, 512});
        ASSERT_TRUE(recorder) << recorder.error().message;
        frames = record(**recorder, 3.5);
        const RecorderStats st = (*recorder)->stats();
        EXPECT_TRUE(st.recording) << st.reason;
        EXPECT_EQ(st.packets_dropped, 0u);
    }
    const auto segments = list_segments(dir_);
    // A keyframe each second, segments from the first keyframe 0.9 s on: one a second.
    ASSERT_GE(segments.size(), 2u);
    ASSERT_LE(segments.size(), 4u);
    int played = 0;
    for (std::size_t i = 0; i < segments.size(); ++i) {
        const Segment& s = segments[i];
        EXPECT_GE(s.start_unix_ms, static_cast<std::int64_t>(t0 * 1000) - 1000) << s.file;
        EXPECT_GT(s.end_unix_ms, s.start_unix_ms) << s.file;
        if (i > 0) {
            EXPECT_GE(s.start_unix_ms, segments[i - 1].end_unix_ms - 100) << s.file;
        }
        EXPECT_EQ(s.bytes, fs::file_size(dir_ / s.file)) << s.file;
        const auto [n, alike] = play(dir_ / s.file);
        EXPECT_EQ(static_cast<std::uint64_t>(n), s.packets) << s.file;
        EXPECT_EQ(alike, n) << s.file << ": frames unlike the scene";
        played += n;
    }
    // Everything from the first keyframe on is in the segments.
    EXPECT_GE(played, frames - 25);
    EXPECT_LE(played, frames);
}

TEST_F(RecorderTest, TheOldestSegmentsGoFirstWhenOverTheSizeOrAge) {
    {
        // Each 1 s segment of this stream is some tens of KB: 60 KB keeps one or two.
        auto recorder = Recorder::start({dir_, 0.9, 24.0, 60000, 512});
        ASSERT_TRUE(recorder) << recorder.error().message;
        record(**recorder, 4.5);
        EXPECT_GE((*recorder)->stats().deleted, 1u);
        EXPECT_GE((*recorder)->stats().segments, 3u);
    }
    auto kept = list_segments(dir_);
    ASSERT_GE(kept.size(), 1u);
    std::uint64_t total = 0;
    for (const Segment& s : kept) total += s.bytes;
    EXPECT_LE(total, 60000u + kept.back().bytes);
    std::size_t files = 0;
    for (const auto& e : fs::directory_iterator(dir_)) files += e.path().extension() == ".mkv";
    EXPECT_EQ(files, kept.size()) << "deleted segments are gone from the folder too";

    // Age: a new recorder with a retention of a few milliseconds keeps only its newest.
    {
        auto recorder = Recorder::start({dir_, 0.9, 1e-6, 0, 512});
        ASSERT_TRUE(recorder) << recorder.error().message;
        record(**recorder, 2.5);
    }
    kept = list_segments(dir_);
    EXPECT_EQ(kept.size(), 1u);
}

TEST_F(RecorderTest, ASegmentCutShortStillReadsUpToTheCut) {
    {
        auto recorder = Recorder::start({dir_, 60.0, 24.0, 0, 512});
        ASSERT_TRUE(recorder) << recorder.error().message;
        record(**recorder, 3.0);
    }
    auto segments = list_segments(dir_);
    ASSERT_EQ(segments.size(), 1u);
    const fs::path file = dir_ / segments[0].file;
    const auto [whole, alike] = play(file);
    ASSERT_GT(whole, 50);
    EXPECT_EQ(alike, whole);
    // Power lost two thirds into the file: no cues, no index line.
    fs::resize_file(file, fs::file_size(file) * 2 / 3);
    fs::remove(dir_ / "index.jsonl");
    const auto [cut, cut_alike] = play(file);
    EXPECT_GE(cut, whole / 2) << "the frames before the cut read";
    EXPECT_LT(cut, whole);
    EXPECT_EQ(cut_alike, cut);
    // The folder still lists it, its end read from what is left.
    segments = list_segments(dir_);
    ASSERT_EQ(segments.size(), 1u);
    EXPECT_GT(segments[0].end_unix_ms - segments[0].start_unix_ms, 1000);
    EXPECT_EQ(segments[0].packets, static_cast<std::uint64_t>(cut));
}

TEST_F(RecorderTest, AFolderThatCannotBeUsedIsAnErrorNamingIt) {
    std::ofstream(dir_.string() + ".file") << "not a folder";
    auto recorder = Recorder::start({dir_.string() + ".file/cam", 60.0, 24.0, 0, 512});
    ASSERT_FALSE(recorder);
    EXPECT_NE(recorder.error().message.find(dir_.string() + ".file/cam"), std::string::npos)
        << recorder.error().message;
    fs::remove(dir_.string() + ".file");
}

}  // namespace
}  // namespace vvr::pipeline
