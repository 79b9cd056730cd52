// Recording a network camera's packets (recorder.hpp) from GStreamer's RTSP
// server on loopback: segments that play back as the scene, retention by size
// and age, a segment cut short that still reads, a folder that cannot be used.

#include <gtest/gtest.h>

#include <chrono>
#include <fstream>
#include <thread>

#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "loopback.hpp"
#include "stream_servers.hpp"
#include "vvr/pipeline/record/clip.hpp"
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
    int record(Recorder& recorder, double seconds) { return record({&recorder}, seconds); }

    int record(const std::vector<Recorder*>& recorders, double seconds) {
        config::InputSettings settings;
        auto source = open_network_source(server_->url(), settings);
        EXPECT_TRUE(source) << source.error().message;
        if (!source) return 0;
        EXPECT_TRUE((*source)->set_packet_sink([&](const EncodedPacket& p) {
            for (Recorder* r : recorders) r->push(p);
        }));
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
            alike += like_the_scene(f);
        }
        return {frames, alike};
    }

    bool like_the_scene(const cv::Mat& frame) const {
        cv::Mat grey;
        cv::cvtColor(frame, grey, cv::COLOR_BGR2GRAY);
        double best = 1e9;
        for (const cv::Mat& s : scene_) {
            cv::Mat sg;
            cv::cvtColor(s, sg, cv::COLOR_BGR2GRAY);
            cv::Mat d;
            cv::absdiff(sg, grey, d);
            best = std::min(best, cv::mean(d)[0]);
        }
        return best < 8.0;
    }

    static std::uint64_t bytes_in(const fs::path& dir) {
        std::uint64_t total = 0;
        for (const auto& e : fs::directory_iterator(dir))
            if (e.path().extension() == ".mkv") total += fs::file_size(e.path());
        return total;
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
        auto recorder = Recorder::start({dir_, 0.9, 24.0, 0, 512, {}});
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
        auto recorder = Recorder::start({dir_, 0.9, 24.0, 60000, 512, {}});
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
        auto recorder = Recorder::start({dir_, 0.9, 1e-6, 0, 512, {}});
        ASSERT_TRUE(recorder) << recorder.error().message;
        record(**recorder, 2.5);
    }
    kept = list_segments(dir_);
    EXPECT_EQ(kept.size(), 1u);
}

TEST_F(RecorderTest, ASegmentCutShortStillReadsUpToTheCut) {
    {
        auto recorder = Recorder::start({dir_, 60.0, 24.0, 0, 512, {}});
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
    // A recorder started on the folder puts it back into the index.
    { ASSERT_TRUE(Recorder::start({dir_, 60.0, 24.0, 0, 512, {}})); }
    std::ifstream index(dir_ / "index.jsonl");
    const std::string lines((std::istreambuf_iterator<char>(index)), {});
    EXPECT_NE(lines.find(segments[0].file), std::string::npos) << lines;
}

TEST_F(RecorderTest, ABudgetSharedByTwoRecordersDeletesTheOldestOfBoth) {
    auto budget = std::make_shared<RecordingBudget>(100000);
    std::uint64_t deleted = 0;
    {
        auto a = Recorder::start({dir_ / "a", 0.9, 24.0, 0, 512, budget});
        auto b = Recorder::start({dir_ / "b", 0.9, 24.0, 0, 512, budget});
        ASSERT_TRUE(a && b);
        record({a->get(), b->get()}, 5.5);
        deleted = (*a)->stats().deleted + (*b)->stats().deleted;
    }
    std::uint64_t newest = 0;
    for (const char* d : {"a", "b"})
        newest = std::max(newest, list_segments(dir_ / d).back().bytes);
    // Each 1 s segment is some tens of KB: five seconds twice is well over 100 KB.
    EXPECT_GE(deleted, 2u);
    const std::uint64_t total = bytes_in(dir_ / "a") + bytes_in(dir_ / "b");
    EXPECT_LE(total, 100000u + 2 * newest) << "over the budget by more than the newest of each";
    EXPECT_GE(list_segments(dir_ / "a").size(), 1u);
    EXPECT_GE(list_segments(dir_ / "b").size(), 1u);
    // The oldest went first, whichever recorder wrote it: what is left of
    // each is the same stretch of time.
    const auto a = list_segments(dir_ / "a");
    const auto b = list_segments(dir_ / "b");
    EXPECT_LE(std::abs(a.front().start_unix_ms - b.front().start_unix_ms), 1500);
}

TEST_F(RecorderTest, AClipStartsAtTheKeyframeBeforeItsRangeAndPlaysAsTheScene) {
    {
        auto recorder = Recorder::start({dir_, 0.9, 24.0, 0, 512, {}});
        ASSERT_TRUE(recorder) << recorder.error().message;
        record(**recorder, 4.5);
    }
    const auto segments = list_segments(dir_);
    ASSERT_GE(segments.size(), 3u);
    const std::int64_t from = segments[0].start_unix_ms + 1300;
    const std::int64_t to = from + 1500;
    auto clip = ClipReader::open(dir_, segments, from, to);
    ASSERT_TRUE(clip) << clip.error().message;
    std::string bytes;
    int reads = 0;
    for (;;) {
        auto more = (*clip)->read(bytes, 4096);
        ASSERT_TRUE(more) << more.error().message;
        ++reads;
        if (!*more) break;
    }
    EXPECT_GT(reads, 3) << "the clip is made as it is read";
    std::ofstream(dir_ / "clip.mkv", std::ios::binary) << bytes;
    const auto [frames, alike] = play(dir_ / "clip.mkv");
    // 1.5 s, and up to a second before it back to a keyframe, at 25 fps.
    EXPECT_GE(frames, 37 - 2);
    EXPECT_LE(frames, 63 + 2);
    EXPECT_EQ(alike, frames);
    EXPECT_LE((*clip)->start_unix_ms(), from);
    EXPECT_GT((*clip)->start_unix_ms(), from - 1100);

    const auto none = ClipReader::open(dir_, segments, 1000, 2000);
    ASSERT_FALSE(none);
    EXPECT_EQ(none.error().kind, ErrorKind::usage);
    EXPECT_NE(none.error().message.find("no recording between 1970-01-01T00:00:01.000Z"),
              std::string::npos)
        << none.error().message;
}

TEST_F(RecorderTest, ARecordingReadsBackAsASourceWithItsWallTimes) {
    {
        auto recorder = Recorder::start({dir_ / "cam", 0.9, 24.0, 0, 512, {}});
        ASSERT_TRUE(recorder) << recorder.error().message;
        record(**recorder, 4.5);
    }
    const auto segments = list_segments(dir_ / "cam");
    ASSERT_GE(segments.size(), 3u);
    const std::int64_t from = segments[0].start_unix_ms + 500;
    const std::int64_t to = from + 2000;
    const std::string input = "recordings:" + dir_.string() +
                              "?source=cam&from=" + format_wall_time(from) +
                              "&to=" + std::to_string(to);
    auto source = open_source(input, config::InputSettings{});
    ASSERT_TRUE(source) << source.error().message;
    EXPECT_EQ((*source)->info().width, 320);
    EXPECT_EQ((*source)->info().height, 240);
    EXPECT_FALSE((*source)->info().live);
    int frames = 0;
    double last = 0.0;
    for (;;) {
        auto f = (*source)->next();
        ASSERT_TRUE(f) << f.error().message;
        if (!f->has_value()) break;
        const Frame& frame = **f;
        EXPECT_TRUE(frame.camera_clock);
        EXPECT_GE(frame.timestamp_s * 1000.0, static_cast<double>(from) - 1.0);
        EXPECT_LE(frame.timestamp_s * 1000.0, static_cast<double>(to) + 1.0);
        EXPECT_GT(frame.timestamp_s, last) << "frame " << frame.seq;
        EXPECT_TRUE(like_the_scene(frame.colour)) << "frame " << frame.seq;
        last = frame.timestamp_s;
        ++frames;
    }
    // Two seconds at 25 fps, across segment boundaries.
    EXPECT_GE(frames, 50 - 3);
    EXPECT_LE(frames, 50 + 2);

    const auto before =
        open_source("recordings:" + dir_.string() +
                        "?source=cam&from=2000-01-01T00:00:00Z&to=2000-01-02T00:00:00Z",
                    config::InputSettings{});
    ASSERT_FALSE(before);
    EXPECT_NE(before.error().message.find("no recording between 2000-01-01T00:00:00.000Z"),
              std::string::npos)
        << before.error().message;
    const auto other = open_source("recordings:" + dir_.string() + "?source=door", {});
    ASSERT_FALSE(other);
    EXPECT_NE(other.error().message.find("no recording of source door"), std::string::npos)
        << other.error().message;
}

TEST_F(RecorderTest, ADiskThatDoesNotKeepUpStopsRecordingWithTheReason) {
    // Four seconds of packets (a keyframe a second), then all at once into a
    // queue of two: the writer cannot keep up, recording stops, and push()
    // never waits.
    std::vector<EncodedPacket> packets;
    {
        config::InputSettings settings;
        auto source = open_network_source(server_->url(), settings);
        ASSERT_TRUE(source) << source.error().message;
        ASSERT_TRUE(
            (*source)->set_packet_sink([&](const EncodedPacket& p) { packets.push_back(p); }));
        while (packets.size() < 100) {
            auto f = (*source)->next();
            ASSERT_TRUE(f && f->has_value());
        }
    }
    RecordOptions options{dir_, 0.9, 24.0, 0, 2, {}};
    options.resume_after_s = 0.5;
    auto recorder = Recorder::start(options);
    ASSERT_TRUE(recorder) << recorder.error().message;
    const auto t0 = std::chrono::steady_clock::now();
    for (const EncodedPacket& p : packets) (*recorder)->push(p);
    EXPECT_LT(std::chrono::steady_clock::now() - t0, 100ms) << "push() waited for the disk";
    RecorderStats st = (*recorder)->stats();
    EXPECT_FALSE(st.recording);
    EXPECT_NE(st.reason.find("the disk does not keep up (2 packets waiting)"), std::string::npos)
        << st.reason;
    EXPECT_GT(st.packets_dropped, 0u);
    // Once the queue is empty: every packet written or counted as dropped.
    ASSERT_TRUE(test::eventually([&] {
        st = (*recorder)->stats();
        return st.packets_written + st.packets_dropped == packets.size();
    })) << st.packets_written
        << " written, " << st.packets_dropped << " dropped";

    // Half a second later it tries again: at a pace the disk keeps up with,
    // it records, from a keyframe, in a segment of its own.
    std::this_thread::sleep_for(600ms);
    const std::uint64_t written = st.packets_written;
    for (EncodedPacket p : packets) {
        p.arrival_unix_s += 10.0;  // as if they came now
        (*recorder)->push(p);
        std::this_thread::sleep_for(5ms);
    }
    ASSERT_TRUE(test::eventually([&] {
        st = (*recorder)->stats();
        return st.packets_written >= written + 50;
    })) << st.packets_written
        << " written; " << st.reason;
    EXPECT_TRUE(st.recording) << st.reason;
    EXPECT_EQ(st.resumed, 1u);
    EXPECT_TRUE(st.reason.empty()) << st.reason;
    recorder->reset();
    const auto segments = list_segments(dir_);
    ASSERT_GE(segments.size(), 2u);
    for (const Segment& s : segments) {
        const auto [n, alike] = play(dir_ / s.file);
        EXPECT_EQ(static_cast<std::uint64_t>(n), s.packets) << s.file;
        EXPECT_EQ(alike, n) << s.file;
    }
}

TEST_F(RecorderTest, AFolderThatCannotBeUsedIsAnErrorNamingIt) {
    std::ofstream(dir_.string() + ".file") << "not a folder";
    auto recorder = Recorder::start({dir_.string() + ".file/cam", 60.0, 24.0, 0, 512, {}});
    ASSERT_FALSE(recorder);
    EXPECT_NE(recorder.error().message.find(dir_.string() + ".file/cam"), std::string::npos)
        << recorder.error().message;
    fs::remove(dir_.string() + ".file");
}

}  // namespace
}  // namespace vvr::pipeline
