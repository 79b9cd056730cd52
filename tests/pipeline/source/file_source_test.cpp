#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <random>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "vvr/pipeline/source/source.hpp"

namespace vvr::pipeline {
namespace {

namespace fs = std::filesystem;

class FileSourceTest : public ::testing::Test {
  protected:
    void SetUp() override {
        dir_ = fs::temp_directory_path() /
               ("vvr_file_source_" +
                std::to_string(::testing::UnitTest::GetInstance()->random_seed()) + "_" +
                ::testing::UnitTest::GetInstance()->current_test_info()->name());
        fs::create_directories(dir_);
    }
    void TearDown() override { fs::remove_all(dir_); }

    // A frame whose content encodes its number, so order can be checked after decoding.
    static cv::Mat test_frame(int i, cv::Size size) {
        cv::Mat image(size, CV_8UC3, cv::Scalar(40, 80, 120));
        cv::rectangle(image, cv::Rect(8 + 4 * i, 16, 24, 24), cv::Scalar(250, 250, 250),
                      cv::FILLED);
        return image;
    }

    std::string write_video(const std::string& name, int fourcc, double fps, int frames,
                            cv::Size size) {
        const std::string path = (dir_ / name).string();
        cv::VideoWriter writer(path, fourcc, fps, size);
        EXPECT_TRUE(writer.isOpened()) << path;
        for (int i = 0; i < frames; ++i) writer.write(test_frame(i, size));
        writer.release();
        return path;
    }

    static std::vector<Frame> read_all(Source& source, int limit = 10000) {
        std::vector<Frame> frames;
        while (static_cast<int>(frames.size()) < limit) {
            auto next = source.next();
            EXPECT_TRUE(next.ok()) << next.error().message;
            if (!next.ok() || !next->has_value()) break;
            frames.push_back(std::move(**next));
        }
        return frames;
    }

    static Error open_error(const std::string& input) {
        auto source = open_source(input, {});
        EXPECT_FALSE(source.ok()) << input;
        return source.ok() ? Error{} : source.error();
    }

    fs::path dir_;
};

TEST_F(FileSourceTest, VideoReadsBackWithSizeCountAndFps) {
    const cv::Size size(160, 120);
    const std::string path =
        write_video("clip.avi", cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 12.5, 20, size);
    auto source = open_source(path, {});
    ASSERT_TRUE(source.ok()) << source.error().message;
    const SourceInfo& info = (*source)->info();
    EXPECT_EQ(info.width, 160);
    EXPECT_EQ(info.height, 120);
    EXPECT_DOUBLE_EQ(info.fps, 12.5);
    EXPECT_FALSE(info.live);
    ASSERT_TRUE(info.frame_count.has_value());
    EXPECT_EQ(*info.frame_count, 20);

    const auto frames = read_all(**source);
    ASSERT_EQ(frames.size(), 20u);
    for (std::size_t i = 0; i < frames.size(); ++i) {
        const Frame& f = frames[i];
        EXPECT_EQ(f.seq, static_cast<std::int64_t>(i));
        EXPECT_DOUBLE_EQ(f.timestamp_s, static_cast<double>(i) / 12.5);
        ASSERT_EQ(f.colour.type(), CV_8UC3);
        ASSERT_EQ(f.grey.type(), CV_8UC1);
        EXPECT_EQ(f.grey.size(), size);
        // The bright square of frame i starts at x = 8 + 4i.
        const int x = 8 + 4 * static_cast<int>(i) + 12;
        EXPECT_GT(f.grey.at<std::uint8_t>(28, x), 200) << "frame " << i;
        EXPECT_LT(f.grey.at<std::uint8_t>(28, x - 14), 120) << "frame " << i;
    }
    // After the end: still a clean end.
    auto after = (*source)->next();
    ASSERT_TRUE(after.ok());
    EXPECT_FALSE(after->has_value());
}

TEST_F(FileSourceTest, LoopRestartsWithContinuousSequenceNumbers) {
    const std::string path =
        write_video("loop.avi", cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 25, 5, {64, 48});
    config::InputSettings settings;
    settings.loop = true;
    auto source = open_source(path, settings);
    ASSERT_TRUE(source.ok()) << source.error().message;
    EXPECT_FALSE((*source)->info().frame_count.has_value());
    const auto frames = read_all(**source, 12);
    ASSERT_EQ(frames.size(), 12u);
    for (std::size_t i = 0; i < frames.size(); ++i)
        EXPECT_EQ(frames[i].seq, static_cast<std::int64_t>(i));
    // Frame 5 is frame 0 again.
    EXPECT_EQ(cv::norm(frames[5].grey, frames[0].grey, cv::NORM_INF), 0.0);
}

TEST_F(FileSourceTest, SeekGivesTheFrameReadingWouldReach) {
    // FFV1 with keyframes far apart: the seek decodes forward from a keyframe.
    const std::string path =
        write_video("seek.mkv", cv::VideoWriter::fourcc('F', 'F', 'V', '1'), 25, 40, {96, 64});
    config::InputSettings settings;
    settings.loop = true;
    auto reader = open_source(path, settings);
    ASSERT_TRUE(reader.ok()) << reader.error().message;
    EXPECT_TRUE((*reader)->info().seekable);
    EXPECT_EQ((*reader)->info().pass_frames, 40) << "known while looping too";
    const auto frames = read_all(**reader, 40);
    ASSERT_EQ(frames.size(), 40u);
    auto seeker = open_source(path, settings);
    ASSERT_TRUE(seeker.ok());
    for (const int position : {27, 3, 39, 0}) {
        ASSERT_TRUE((*seeker)->seek(position)) << position;
        auto f = (*seeker)->next();
        ASSERT_TRUE(f.ok() && f->has_value()) << position;
        EXPECT_EQ((*f)->seq, position);
        EXPECT_DOUBLE_EQ((*f)->timestamp_s, position / 25.0);
        EXPECT_EQ(
            cv::norm((*f)->grey, frames[static_cast<std::size_t>(position)].grey, cv::NORM_INF),
            0.0)
            << "frame " << position;
    }
    EXPECT_FALSE((*seeker)->seek(40)) << "past the end";
    // After the last frame a looping file starts again at frame 0.
    ASSERT_TRUE((*seeker)->seek(39));
    ASSERT_TRUE((*seeker)->next());
    auto wrapped = (*seeker)->next();
    ASSERT_TRUE(wrapped.ok() && wrapped->has_value());
    EXPECT_EQ(cv::norm((*wrapped)->grey, frames[0].grey, cv::NORM_INF), 0.0);
}

TEST_F(FileSourceTest, ImageSequenceUsesFallbackFps) {
    for (int i = 0; i < 6; ++i) {
        char name[32];
        std::snprintf(name, sizeof name, "frame_%04d.png", i);
        ASSERT_TRUE(cv::imwrite((dir_ / name).string(), test_frame(i, {96, 64})));
    }
    config::InputSettings settings;
    settings.fallback_fps = 10.0;
    auto source = open_source((dir_ / "frame_%04d.png").string(), settings);
    ASSERT_TRUE(source.ok()) << source.error().message;
    EXPECT_DOUBLE_EQ((*source)->info().fps, 10.0);
    const auto frames = read_all(**source);
    ASSERT_EQ(frames.size(), 6u);
    // PNG is lossless: frames are exact.
    for (int i = 0; i < 6; ++i) {
        EXPECT_EQ(cv::norm(frames[static_cast<std::size_t>(i)].colour, test_frame(i, {96, 64}),
                           cv::NORM_INF),
                  0.0);
    }
}

TEST_F(FileSourceTest, MissingFileIsAClearInputError) {
    const std::string path = (dir_ / "nope.mp4").string();
    const Error e = open_error(path);
    EXPECT_EQ(e.kind, ErrorKind::input);
    EXPECT_EQ(e.message, path + ": no such file");
}

TEST_F(FileSourceTest, EmptyFileIsAClearInputError) {
    const std::string path = (dir_ / "empty.avi").string();
    std::ofstream(path).close();
    const Error e = open_error(path);
    EXPECT_EQ(e.kind, ErrorKind::input);
    EXPECT_EQ(e.message, path + ": file is empty");
}

TEST_F(FileSourceTest, RandomBytesAreAClearInputError) {
    const std::string path = (dir_ / "random.mp4").string();
    std::mt19937 rng(42);
    std::ofstream out(path, std::ios::binary);
    for (int i = 0; i < 65536; ++i) out.put(static_cast<char>(rng() & 0xff));
    out.close();
    const Error e = open_error(path);
    EXPECT_EQ(e.kind, ErrorKind::input);
    EXPECT_EQ(e.message.rfind(path + ": ", 0), 0u) << e.message;
}

TEST_F(FileSourceTest, DirectoryAndEmptyPatternAreInputErrors) {
    const Error dir = open_error(dir_.string());
    EXPECT_EQ(dir.kind, ErrorKind::input);
    EXPECT_NE(dir.message.find("is a directory"), std::string::npos);
    const Error pattern = open_error((dir_ / "none_%04d.png").string());
    EXPECT_EQ(pattern.kind, ErrorKind::input);
    EXPECT_NE(pattern.message.find("none_%04d.png"), std::string::npos);
}

TEST_F(FileSourceTest, V4l2ErrorsNameTheDevice) {
    const Error missing = open_error("v4l2:/dev/video-does-not-exist");
    EXPECT_EQ(missing.kind, ErrorKind::input);
    EXPECT_EQ(missing.message, "v4l2:/dev/video-does-not-exist: no such device");
    const Error not_v4l2 = open_error("v4l2:/dev/null");
    EXPECT_EQ(not_v4l2.kind, ErrorKind::input);
    EXPECT_NE(not_v4l2.message.find("v4l2:/dev/null: not a V4L2 device"), std::string::npos)
        << not_v4l2.message;
    EXPECT_EQ(open_error("v4l2:").kind, ErrorKind::usage);
}

}  // namespace
}  // namespace vvr::pipeline
