// The production V4L2 capture code (pipeline/source/src/v4l2_device.cpp) against the fake
// camera (v4l2fake.cpp), which this executable preloads into itself.

#include <gtest/gtest.h>

#include <chrono>
#include <string>
#include <thread>

#include <linux/videodev2.h>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "fake_camera.hpp"
#include "vvr/pipeline/source/synthetic.hpp"
#include "vvr/pipeline/source/v4l2.hpp"
#include "vvr/pipeline/volume/pipeline.hpp"

namespace {

using namespace std::chrono_literals;
using vvr::pipeline::CaptureFormat;
using vvr::pipeline::V4l2Buffer;
using vvr::pipeline::V4l2Device;
using vvr::pipeline::V4l2Request;
using vvr::test::configure_fake_camera;
using vvr::test::kFakeCamera;

V4l2Device open_device() {
    auto d = V4l2Device::open(kFakeCamera);
    if (!d) ADD_FAILURE() << d.error().message;
    return std::move(d).value();
}

// The next filled buffer within `timeout`, copied out and given back.
struct Captured {
    std::vector<std::uint8_t> bytes;
    std::uint32_t sequence = 0;
    double timestamp_s = 0.0;
};
std::optional<Captured> capture(V4l2Device& d, std::chrono::milliseconds timeout = 2000ms) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < deadline) {
        auto b = d.dequeue(100ms);
        if (!b) {
            ADD_FAILURE() << b.error().message;
            return std::nullopt;
        }
        if (!*b) continue;
        Captured c{{(*b)->data, (*b)->data + (*b)->bytes}, (*b)->sequence, (*b)->timestamp_s};
        EXPECT_TRUE(d.requeue(**b));
        return c;
    }
    return std::nullopt;
}

cv::Mat scene_frame(int width, int height, std::int64_t t) {
    auto scene = vvr::pipeline::parse_synthetic_scene("left-box?width=" + std::to_string(width) +
                                                      "&height=" + std::to_string(height));
    EXPECT_TRUE(scene);
    cv::Mat bgr;
    (*scene)->render(t % (*scene)->frame_count(), bgr);
    return bgr;
}

double mean_abs_diff(const cv::Mat& a, const cv::Mat& b) {
    cv::Mat d;
    cv::absdiff(a, b, d);
    const cv::Scalar m = cv::mean(d);
    return (m[0] + m[1] + m[2]) / 3.0;
}

struct FormatCase {
    const char* name;
    double tolerance;  // mean absolute difference from the scene, grey levels
};

class EachFormat : public ::testing::TestWithParam<FormatCase> {};

TEST_P(EachFormat, CapturedFramesMatchTheScene) {
    const FormatCase c = GetParam();
    configure_fake_camera(std::string("formats=") + c.name + ";width=320;height=240;fps=60");
    V4l2Device d = open_device();
    auto info = d.describe();
    ASSERT_TRUE(info) << info.error().message;
    EXPECT_EQ(info->card, "vvr fake camera");
    ASSERT_EQ(info->formats.size(), 1u);
    EXPECT_EQ(vvr::pipeline::fourcc_name(info->formats[0].fourcc), c.name);
    ASSERT_EQ(info->formats[0].sizes.size(), 1u);
    EXPECT_EQ(info->formats[0].sizes[0].width, 320);
    ASSERT_EQ(info->formats[0].sizes[0].fps.size(), 1u);
    EXPECT_NEAR(info->formats[0].sizes[0].fps[0], 60.0, 1e-9);

    V4l2Request request;
    request.width = 320;
    request.height = 240;
    request.fps = 60;
    request.fourccs = {vvr::pipeline::fourcc_of(c.name)};
    auto format = d.configure(request);
    ASSERT_TRUE(format) << format.error().message;
    EXPECT_EQ(format->width, 320);
    EXPECT_EQ(format->height, 240);
    EXPECT_NEAR(format->fps, 60.0, 1e-9);
    ASSERT_TRUE(d.start(4));
    for (int i = 0; i < 4; ++i) {
        auto frame = capture(d);
        ASSERT_TRUE(frame) << "frame " << i;
        cv::Mat bgr;
        const vvr::Status s =
            vvr::pipeline::convert_capture(*format, frame->bytes.data(), frame->bytes.size(), bgr);
        ASSERT_TRUE(s) << s.error().message;
        ASSERT_EQ(bgr.size(), cv::Size(320, 240));
        cv::Mat expected = scene_frame(320, 240, frame->sequence);
        if (std::string(c.name) == "GREY") {
            cv::cvtColor(expected, expected, cv::COLOR_BGR2GRAY);
            cv::cvtColor(expected, expected, cv::COLOR_GRAY2BGR);
        }
        EXPECT_LT(mean_abs_diff(bgr, expected), c.tolerance) << c.name << " frame " << i;
        EXPECT_GT(frame->timestamp_s, 0.0);
    }
}

INSTANTIATE_TEST_SUITE_P(V4l2, EachFormat,
                         ::testing::Values(FormatCase{"YUYV", 2.5}, FormatCase{"NV12", 2.5},
                                           FormatCase{"GREY", 0.6}, FormatCase{"MJPG", 3.0}),
                         [](const auto& p) { return std::string(p.param.name); });

// The driver decides: a size it substitutes, a format it will not set.
TEST(V4l2, UsesWhatTheDriverSet) {
    configure_fake_camera("formats=MJPG,YUYV;width=320;height=240;substitute=160x120;refuse=MJPG");
    V4l2Device d = open_device();
    V4l2Request request;
    request.width = 640;
    request.height = 480;
    request.fourccs = {V4L2_PIX_FMT_MJPEG, V4L2_PIX_FMT_YUYV};
    auto format = d.configure(request);
    ASSERT_TRUE(format) << format.error().message;
    EXPECT_EQ(vvr::pipeline::fourcc_name(format->fourcc), "YUYV") << "MJPG was refused";
    EXPECT_EQ(format->width, 160);
    EXPECT_EQ(format->height, 120);
    EXPECT_EQ(format->bytes_per_line, 320);
    ASSERT_TRUE(d.start(4));
    auto frame = capture(d);
    ASSERT_TRUE(frame);
    cv::Mat bgr;
    ASSERT_TRUE(
        vvr::pipeline::convert_capture(*format, frame->bytes.data(), frame->bytes.size(), bgr));
    EXPECT_EQ(bgr.size(), cv::Size(160, 120));
    EXPECT_LT(mean_abs_diff(bgr, scene_frame(160, 120, frame->sequence)), 2.5);
}

TEST(V4l2, ErrorsNameTheDeviceAndTheProblem) {
    configure_fake_camera("devices=1");
    auto missing = V4l2Device::open("/dev/video-fake3");
    ASSERT_FALSE(missing);
    EXPECT_EQ(missing.error().message, "/dev/video-fake3: no such device");
    configure_fake_camera("deny=1");
    auto denied = V4l2Device::open(kFakeCamera);
    ASSERT_FALSE(denied);
    EXPECT_NE(denied.error().message.find("/dev/video-fake0: permission denied"), std::string::npos)
        << denied.error().message;
    configure_fake_camera("not_capture=1");
    auto output = V4l2Device::open(kFakeCamera);
    ASSERT_FALSE(output);
    EXPECT_NE(output.error().message.find("/dev/video-fake0: not a capture device"),
              std::string::npos)
        << output.error().message;
    configure_fake_camera("formats=GREY");
    V4l2Device d = open_device();
    V4l2Request request;
    request.fourccs = {V4L2_PIX_FMT_MJPEG};
    auto format = d.configure(request);
    ASSERT_FALSE(format);
    EXPECT_NE(format.error().message.find("none of the pixel formats MJPG is offered (the device "
                                          "has GREY)"),
              std::string::npos)
        << format.error().message;
}

TEST(V4l2, AnUnpluggedDeviceIsLostAndComesBack) {
    configure_fake_camera("width=160;height=120;fps=100;unplug_after=3;replug_after_ms=300");
    {
        V4l2Device d = open_device();
        ASSERT_TRUE(d.configure({160, 120, 100, {V4L2_PIX_FMT_YUYV}, 4}));
        ASSERT_TRUE(d.start(4));
        int frames = 0;
        std::string error;
        for (int i = 0; i < 50 && error.empty(); ++i) {
            auto b = d.dequeue(100ms);
            if (!b) {
                error = b.error().message;
            } else if (*b) {
                ++frames;
                ASSERT_TRUE(d.requeue(**b));
            }
        }
        EXPECT_EQ(frames, 3);
        EXPECT_NE(error.find("/dev/video-fake0: device lost"), std::string::npos) << error;
        auto gone = V4l2Device::open(kFakeCamera);
        ASSERT_FALSE(gone);
        EXPECT_NE(gone.error().message.find("no such device"), std::string::npos);
    }  // closed while lost
    std::this_thread::sleep_for(400ms);
    V4l2Device back = open_device();
    ASSERT_TRUE(back.configure({160, 120, 100, {V4L2_PIX_FMT_YUYV}, 4}));
    ASSERT_TRUE(back.start(4));
    EXPECT_TRUE(capture(back)) << "frames again once it is back";
}

TEST(V4l2, AStalledDeviceDeliversNothingAndSpuriousEagainIsNotAnError) {
    configure_fake_camera("width=160;height=120;fps=100;stall_after=2;eagain_every=2");
    V4l2Device d = open_device();
    ASSERT_TRUE(d.configure({160, 120, 100, {V4L2_PIX_FMT_GREY}, 4}));
    ASSERT_TRUE(d.start(4));
    EXPECT_TRUE(capture(d));
    EXPECT_TRUE(capture(d));
    EXPECT_FALSE(capture(d, 300ms)) << "stalled after two frames";
}

// What a driver sets is not trusted: a line length shorter than a row, or a
// frame size no camera has, is an error naming it, never a crash.
TEST(V4l2, ABogusLineLengthOrFrameSizeIsAnError) {
    std::vector<std::uint8_t> bytes(640 * 480 * 2, 128);
    cv::Mat bgr;
    vvr::pipeline::CaptureFormat f;
    f.width = 640;
    f.height = 480;
    for (const char* name : {"YUYV", "GREY", "NV12"}) {
        f.fourcc = vvr::pipeline::fourcc_of(name);
        f.bytes_per_line = 100;
        const vvr::Status s = vvr::pipeline::convert_capture(f, bytes.data(), bytes.size(), bgr);
        ASSERT_FALSE(s) << name;
        EXPECT_NE(s.error().message.find("bytes per line 100"), std::string::npos)
            << s.error().message;
        f.bytes_per_line = std::string(name) == "YUYV" ? 1280 : 640;
        EXPECT_TRUE(vvr::pipeline::convert_capture(f, bytes.data(), bytes.size(), bgr)) << name;
    }
    f.fourcc = vvr::pipeline::fourcc_of("GREY");
    f.width = 100000;
    f.height = 2;
    f.bytes_per_line = 100000;
    const vvr::Status huge = vvr::pipeline::convert_capture(f, bytes.data(), bytes.size(), bgr);
    ASSERT_FALSE(huge);
    EXPECT_NE(huge.error().message.find("out of range"), std::string::npos);
}

TEST(V4l2, ACorruptMjpegFrameIsAnErrorOfThatFrameOnly) {
    configure_fake_camera("formats=MJPG;width=160;height=120;fps=100;corrupt_at=1");
    V4l2Device d = open_device();
    auto format = d.configure({160, 120, 100, {V4L2_PIX_FMT_MJPEG}, 4});
    ASSERT_TRUE(format);
    ASSERT_TRUE(d.start(4));
    for (std::uint32_t i = 0; i < 3; ++i) {
        auto frame = capture(d);
        ASSERT_TRUE(frame);
        ASSERT_EQ(frame->sequence, i);
        cv::Mat bgr;
        const vvr::Status s =
            vvr::pipeline::convert_capture(*format, frame->bytes.data(), frame->bytes.size(), bgr);
        if (i == 1) {
            ASSERT_FALSE(s);
            EXPECT_NE(s.error().message.find("corrupt MJPEG frame"), std::string::npos)
                << s.error().message;
        } else {
            EXPECT_TRUE(s) << s.error().message;
        }
    }
}

TEST(V4l2, StopAndStartAgainOnTheSameDevice) {
    configure_fake_camera("width=160;height=120;fps=100");
    V4l2Device d = open_device();
    ASSERT_TRUE(d.configure({160, 120, 100, {V4L2_PIX_FMT_NV12}, 4}));
    ASSERT_TRUE(d.start(3));
    EXPECT_TRUE(capture(d));
    d.stop();
    auto format = d.configure({160, 120, 100, {V4L2_PIX_FMT_YUYV}, 4});
    ASSERT_TRUE(format) << format.error().message;
    EXPECT_EQ(vvr::pipeline::fourcc_name(format->fourcc), "YUYV");
    ASSERT_TRUE(d.start(4));
    EXPECT_TRUE(capture(d));
}

// The camera as a pipeline source: frames with the driver's size and
// timestamps, corrupt frames skipped, silence an error that says so.
TEST(V4l2Source, SkipsCorruptFramesAndReportsSilence) {
    configure_fake_camera("formats=MJPG;width=320;height=240;fps=50;corrupt_at=1;stall_after=4");
    vvr::config::CaptureSettings settings;
    settings.no_signal_s = 0.4;
    auto source = vvr::pipeline::open_v4l2_source(kFakeCamera, settings);
    ASSERT_TRUE(source) << source.error().message;
    const auto& info = (*source)->info();
    EXPECT_EQ(info.name, "v4l2:/dev/video-fake0");
    EXPECT_EQ(info.width, 320);
    EXPECT_EQ(info.height, 240);
    EXPECT_NEAR(info.fps, 50.0, 1e-9);
    EXPECT_TRUE(info.live);
    double last = 0.0;
    for (int i = 0; i < 3; ++i) {  // frames 0, 2, 3 of the camera: 1 is corrupt
        auto frame = (*source)->next();
        ASSERT_TRUE(frame) << frame.error().message;
        ASSERT_TRUE(*frame);
        EXPECT_EQ((*frame)->seq, i);
        EXPECT_EQ((*frame)->colour.size(), cv::Size(320, 240));
        EXPECT_EQ((*frame)->grey.type(), CV_8UC1);
        EXPECT_GT((*frame)->timestamp_s, last);
        last = (*frame)->timestamp_s;
    }
    auto silent = (*source)->next();
    ASSERT_FALSE(silent);
    EXPECT_EQ(silent.error().message, "v4l2:/dev/video-fake0: no frame for 0.4 s (no signal)");
}

TEST(V4l2Source, ALostCameraIsAnInputErrorNamingIt) {
    configure_fake_camera("width=160;height=120;fps=100;unplug_after=2");
    auto source = vvr::pipeline::open_v4l2_source(kFakeCamera, {});
    ASSERT_TRUE(source) << source.error().message;
    EXPECT_TRUE((*source)->next());
    EXPECT_TRUE((*source)->next());
    auto lost = (*source)->next();
    ASSERT_FALSE(lost);
    EXPECT_EQ(lost.error().kind, vvr::ErrorKind::input);
    EXPECT_NE(lost.error().message.find("v4l2:/dev/video-fake0: device lost"), std::string::npos)
        << lost.error().message;
}

// A camera does not wait for us: when the pipeline falls behind (here its
// bricks are not taken for a while) the oldest frames waiting for flow are
// dropped and counted, and the camera keeps being read at its own rate.
TEST(V4l2Source, APipelineThatFallsBehindDropsTheOldestFramesAndCountsThem) {
    configure_fake_camera("width=160;height=120;fps=200;formats=YUYV");
    vvr::config::CaptureSettings capture;
    capture.width = 160;
    capture.height = 120;
    capture.fps = 200.0;
    auto source = vvr::pipeline::open_v4l2_source(kFakeCamera, capture);
    ASSERT_TRUE(source) << source.error().message;
    vvr::pipeline::PipelineOptions options;
    options.pipeline.brick_seconds = 0.1;  // 20 frames
    options.pipeline.queue_capacity = 2;
    auto pipe = vvr::pipeline::Pipeline::create(std::move(source).value(), options);
    ASSERT_TRUE(pipe) << pipe.error().message;
    EXPECT_TRUE((*pipe)->drops_when_behind());
    (*pipe)->start();
    std::this_thread::sleep_for(1500ms);  // 300 frames at 200 fps; nobody takes bricks
    const vvr::pipeline::PipelineStats behind = (*pipe)->stats();
    // Stalled stages hold a few bricks' frames at most; the rest were dropped.
    EXPECT_GT(behind.frames_in, 150u) << "the camera is read at its own rate";
    EXPECT_GT(behind.dropped, behind.frames_in / 2) << behind.frames_in << " read";
    // What is delivered is in order, with the gaps the drops left.
    std::int64_t last = -1;
    bool gap = false;
    for (int b = 0; b < 8; ++b) {
        auto brick = (*pipe)->next_brick();
        ASSERT_TRUE(brick);
        for (const auto& f : (*brick)->frames) {
            EXPECT_GT(f->frame->seq, last);
            gap = gap || (last >= 0 && f->frame->seq > last + 1);
            last = f->frame->seq;
        }
    }
    EXPECT_TRUE(gap) << "frames were dropped between the delivered ones";
    (*pipe)->stop();
}

}  // namespace

// Runs itself again with the fake camera preloaded, unless it already is.
int main(int argc, char** argv) {
    if (!vvr::test::preload_fake_camera(argv)) return 1;
    ::testing::InitGoogleTest(&argc, argv);
    return RUN_ALL_TESTS();
}
