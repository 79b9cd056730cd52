// Runs the `vvr` executable as a user would and checks what it prints, writes
// and returns.

#include <gtest/gtest.h>
#include <sys/wait.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "fake_camera.hpp"
#include "stream_servers.hpp"
#include "vvr/pipeline/source/synthetic.hpp"

namespace {

namespace fs = std::filesystem;

struct CommandResult {
    int rc = -1;
    std::string output;  // stdout and stderr
};

// `env` (e.g. "NAME=value ") goes before the executable.
CommandResult run(const std::string& args, const std::string& env = "") {
    const std::string command = env + std::string(VVR_EXE) + " " + args + " 2>&1";
    CommandResult r;
    FILE* pipe = popen(command.c_str(), "r");
    if (!pipe) return r;
    char buffer[4096];
    while (std::size_t n = std::fread(buffer, 1, sizeof buffer, pipe)) r.output.append(buffer, n);
    const int status = pclose(pipe);
    r.rc = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    return r;
}

class VvrCli : public ::testing::Test {
  protected:
    void SetUp() override {
        dir_ = fs::temp_directory_path() /
               (std::string("vvr_cli_") +
                ::testing::UnitTest::GetInstance()->current_test_info()->name());
        fs::remove_all(dir_);
        fs::create_directories(dir_);
    }
    void TearDown() override { fs::remove_all(dir_); }

    std::string path(const std::string& name) const { return (dir_ / name).string(); }

    fs::path dir_;
};

TEST_F(VvrCli, VersionAndHelp) {
    const CommandResult version = run("--version");
    EXPECT_EQ(version.rc, 0);
    EXPECT_NE(version.output.find("vvr 0."), std::string::npos) << version.output;
    const CommandResult help = run("--help");
    EXPECT_EQ(help.rc, 0);
    EXPECT_NE(help.output.find("process"), std::string::npos);
    EXPECT_NE(help.output.find("flow"), std::string::npos);
    EXPECT_EQ(run("process --help").rc, 0);
}

TEST_F(VvrCli, UsageErrorsExitTwo) {
    EXPECT_EQ(run("").rc, 2);
    EXPECT_EQ(run("frobnicate").rc, 2);
    EXPECT_EQ(run("process").rc, 2);
    EXPECT_EQ(run("process synthetic:left-box --flow lucas").rc, 2);
    const CommandResult bad_param = run("process 'synthetic:left-box?widht=100'");
    EXPECT_EQ(bad_param.rc, 2);
    EXPECT_NE(bad_param.output.find("widht"), std::string::npos) << bad_param.output;
}

TEST_F(VvrCli, ConfigErrorsExitTwoAndNameTheKey) {
    std::ofstream(path("bad.json")) << R"({"pipeline": {"flow": {"iterations": 0}, "wrkers": 2}})";
    const CommandResult r = run("process synthetic:translate --config " + path("bad.json"));
    EXPECT_EQ(r.rc, 2);
    EXPECT_NE(r.output.find("/pipeline/flow/iterations: must be in [1, 10000], got 0"),
              std::string::npos)
        << r.output;
    EXPECT_NE(r.output.find("/pipeline/wrkers: unknown key"), std::string::npos) << r.output;
    const CommandResult missing = run("process synthetic:translate --config " + path("none.json"));
    EXPECT_EQ(missing.rc, 1);
    EXPECT_NE(missing.output.find(path("none.json")), std::string::npos);
}

TEST_F(VvrCli, BadInputsExitOneAndNameTheFile) {
    const CommandResult missing = run("process " + path("missing.avi"));
    EXPECT_EQ(missing.rc, 1);
    EXPECT_NE(missing.output.find(path("missing.avi") + ": no such file"), std::string::npos)
        << missing.output;

    std::ofstream(path("empty.mp4")).close();
    const CommandResult empty = run("process " + path("empty.mp4"));
    EXPECT_EQ(empty.rc, 1);
    EXPECT_NE(empty.output.find(path("empty.mp4") + ": file is empty"), std::string::npos);

    std::mt19937 rng(1);
    std::ofstream noise(path("noise.avi"), std::ios::binary);
    for (int i = 0; i < 100000; ++i) noise.put(static_cast<char>(rng()));
    noise.close();
    const CommandResult random = run("process " + path("noise.avi"));
    EXPECT_EQ(random.rc, 1);
    EXPECT_NE(random.output.find(path("noise.avi") + ": "), std::string::npos) << random.output;

    const CommandResult camera = run("process v4l2:/dev/video-missing");
    EXPECT_EQ(camera.rc, 1);
    EXPECT_NE(camera.output.find("v4l2:/dev/video-missing: no such device"), std::string::npos);
}

std::string fake_camera(const std::string& config) { return vvr::test::fake_camera_prefix(config); }

TEST_F(VvrCli, ProcessAndRenderFromACamera) {
    const std::string camera =
        fake_camera("width=320;height=240;fps=100;formats=YUYV,MJPG;corrupt_at=5");
    const CommandResult r =
        run("process v4l2:/dev/video-fake0 --max-frames 60 --no-progress --out " + dir_.string(),
            camera);
    ASSERT_EQ(r.rc, 0) << r.output;
    EXPECT_NE(r.output.find("/dev/video-fake0: MJPG 320x240 at 100.0 fps"), std::string::npos)
        << "MJPG preferred\n"
        << r.output;
    std::ifstream in(path("summary.json"));
    const auto summary = nlohmann::json::parse(in);
    // A camera is live: frames the pipeline has no room for are dropped, and counted.
    EXPECT_GT(summary["frames"].get<int>(), 0);
    EXPECT_EQ(summary["frames"].get<int>() + summary["dropped"].get<int>(), 60) << summary.dump();
    EXPECT_EQ(summary["corrupt"], 1) << "the corrupt MJPEG frame is skipped and counted";
    EXPECT_EQ(summary["input"], "v4l2:/dev/video-fake0");
    EXPECT_EQ(summary["width"], 320);

    std::ofstream(path("yuyv.json")) << R"({"input": {"capture": {"formats": ["YUYV"]}}})";
    const CommandResult image =
        run("render v4l2:/dev/video-fake0 --to 80 --size 320x240 "
            "--config " +
                path("yuyv.json") + " --out " + path("cam.png"),
            camera);
    ASSERT_EQ(image.rc, 0) << image.output;
    EXPECT_NE(image.output.find("YUYV 320x240"), std::string::npos) << image.output;
    EXPECT_EQ(cv::imread(path("cam.png")).size(), cv::Size(320, 240));

    const CommandResult output = run("process v4l2:/dev/video-fake0", fake_camera("not_capture=1"));
    EXPECT_EQ(output.rc, 1);
    EXPECT_NE(output.output.find("v4l2:/dev/video-fake0: not a capture device"), std::string::npos)
        << output.output;
    const CommandResult denied = run("process v4l2:/dev/video-fake0", fake_camera("deny=1"));
    EXPECT_EQ(denied.rc, 1);
    EXPECT_NE(denied.output.find("permission denied"), std::string::npos) << denied.output;
    std::ofstream(path("bad.json")) << R"({"input": {"capture": {"formats": ["RGB3"]}}})";
    const CommandResult bad = run("process v4l2:/dev/video-fake0 --config " + path("bad.json"));
    EXPECT_EQ(bad.rc, 2);
    EXPECT_NE(bad.output.find("/input/capture/formats/0"), std::string::npos) << bad.output;
}

// v4l2:auto and a scan find the machine's cameras: the fake stands in for
// /dev/video0 and /dev/video1.
TEST_F(VvrCli, AutoTakesTheFirstCaptureDevice) {
    const std::string cameras =
        fake_camera("path=/dev/video;devices=2;width=160;height=120;fps=100");
    const CommandResult r = run("process v4l2:auto --max-frames 20 --no-progress --json", cameras);
    ASSERT_EQ(r.rc, 0) << r.output;
    const auto summary = nlohmann::json::parse(r.output.substr(r.output.find("{\n")));
    EXPECT_EQ(summary["input"], "v4l2:/dev/video0");
    EXPECT_EQ(summary["width"], 160);

    const CommandResult list = run("devices --json", cameras);
    ASSERT_EQ(list.rc, 0) << list.output;
    const auto devices = nlohmann::json::parse(list.output.substr(list.output.find('[')));
    ASSERT_GE(devices.size(), 2u) << list.output;
    EXPECT_EQ(devices[0]["path"], "/dev/video0");
    EXPECT_EQ(devices[1]["path"], "/dev/video1");

    const CommandResult none =
        run("process v4l2:auto", fake_camera("path=/dev/video;devices=64;not_capture=1"));
    EXPECT_EQ(none.rc, 1);
    EXPECT_NE(none.output.find("v4l2:auto: no capture device among /dev/video0..63 "
                               "(/dev/video0: not a capture device"),
              std::string::npos)
        << none.output;
}

TEST_F(VvrCli, DevicesListsFormatsSizesAndRates) {
    const CommandResult r =
        run("devices /dev/video-fake0 /dev/video-fake1 --json",
            fake_camera("devices=2;formats=MJPG,GREY;width=352;height=288;fps=15"));
    ASSERT_EQ(r.rc, 0) << r.output;
    const auto list = nlohmann::json::parse(r.output.substr(r.output.find('[')));
    ASSERT_EQ(list.size(), 2u);
    EXPECT_EQ(list[1]["path"], "/dev/video-fake1");
    EXPECT_EQ(list[0]["card"], "vvr fake camera");
    ASSERT_EQ(list[0]["formats"].size(), 2u);
    EXPECT_EQ(list[0]["formats"][0]["fourcc"], "MJPG");
    EXPECT_EQ(list[0]["formats"][1]["fourcc"], "GREY");
    EXPECT_EQ(list[0]["formats"][0]["sizes"][0]["width"], 352);
    EXPECT_EQ(list[0]["formats"][0]["sizes"][0]["fps"][0], 15.0);
    const CommandResult text = run("devices /dev/video-fake0", fake_camera("formats=YUYV"));
    ASSERT_EQ(text.rc, 0) << text.output;
    EXPECT_NE(text.output.find("  YUYV  YUYV 4:2:2\n    640x480  30 fps"), std::string::npos)
        << text.output;
    const CommandResult missing = run("devices /dev/video-fake7", fake_camera("devices=1"));
    EXPECT_EQ(missing.rc, 1);
    EXPECT_NE(missing.output.find("/dev/video-fake7: no such device"), std::string::npos);
}

TEST_F(VvrCli, ProbeSaysWhatANetworkCameraOffers) {
    vvr::test::RtspServer camera(
        vvr::test::scene_frames("rotate?width=352&height=288&fps=15&seconds=2"), 15);
    ASSERT_TRUE(camera.start());
    const CommandResult r = run("probe --json " + camera.url());
    ASSERT_EQ(r.rc, 0) << r.output;
    const auto probe = nlohmann::json::parse(r.output.substr(r.output.find('{')));
    EXPECT_EQ(probe["url"], camera.url());
    EXPECT_EQ(probe["codec"], "h264");
    EXPECT_EQ(probe["width"], 352);
    EXPECT_EQ(probe["height"], 288);
    EXPECT_NEAR(probe["fps"].get<double>(), 15.0, 0.1);
    const CommandResult text = run("probe " + camera.url());
    ASSERT_EQ(text.rc, 0) << text.output;
    EXPECT_NE(text.output.find("size     352x288"), std::string::npos) << text.output;
    // Nobody there: exit 1, the URL named with its password masked.
    const CommandResult refused = run("probe --timeout 2 rtsp://admin:pw1234@127.0.0.1:" +
                                      std::to_string(vvr::test::free_port()) + "/live");
    EXPECT_EQ(refused.rc, 1) << refused.output;
    EXPECT_NE(refused.output.find("rtsp://admin:***@127.0.0.1:"), std::string::npos)
        << refused.output;
    EXPECT_EQ(refused.output.find("pw1234"), std::string::npos) << refused.output;
    EXPECT_EQ(run("probe clip.mp4").rc, 2);
}

TEST_F(VvrCli, ProcessLeftBoxSeedsFollowTheStory) {
    const CommandResult r = run("process synthetic:left-box --no-progress --out " + dir_.string());
    ASSERT_EQ(r.rc, 0) << r.output;
    std::ifstream in(path("summary.json"));
    ASSERT_TRUE(in) << "no summary.json";
    const nlohmann::json summary = nlohmann::json::parse(in);

    auto scene = vvr::pipeline::parse_synthetic_scene("left-box");
    ASSERT_TRUE(scene.ok()) << scene.error().message;
    const std::int64_t n = (*scene)->frame_count();
    const int m = static_cast<int>(std::lround(3.0 * (*scene)->params().fps));

    EXPECT_EQ(summary["input"], "synthetic:left-box");
    EXPECT_EQ(summary["width"], 384);
    EXPECT_EQ(summary["height"], 288);
    EXPECT_EQ(summary["frames"], n);
    EXPECT_EQ(summary["dropped"], 0);
    const auto& bricks = summary["bricks"];
    ASSERT_EQ(static_cast<std::int64_t>(bricks.size()), (n + m - 1) / m);
    EXPECT_GT(summary["timing"]["flow_ms_per_frame"].get<double>(), 0.0);

    // Per frame: seeds where the scene says something moves, none where nothing does.
    std::int64_t moving = 0;
    std::int64_t moving_with_seeds = 0;
    std::int64_t next_first = 0;
    for (const auto& b : bricks) {
        EXPECT_EQ(b["first_frame"], next_first);
        const bool last = b["index"] == bricks.size() - 1;
        EXPECT_EQ(b["partial"], last && n % m != 0);
        EXPECT_EQ(b["frame_count"], last && n % m ? n % m : m);
        ASSERT_EQ(b["frame_seeds"].size(), b["frame_count"].get<std::size_t>());
        std::size_t seeds = 0;
        for (std::size_t k = 0; k < b["frame_seeds"].size(); ++k) {
            const std::int64_t t = next_first + static_cast<std::int64_t>(k);
            const std::size_t count = b["frame_seeds"][k];
            seeds += count;
            switch ((*scene)->stage(t)) {
                case vvr::pipeline::Stage::entering:
                case vvr::pipeline::Stage::moving:
                case vvr::pipeline::Stage::exiting:
                    ++moving;
                    moving_with_seeds += count > 0;
                    break;
                default:
                    EXPECT_EQ(count, 0u)
                        << "frame " << t << " (" << vvr::pipeline::to_string((*scene)->stage(t))
                        << ") has seeds";
            }
        }
        EXPECT_EQ(b["seeds"], seeds);
        next_first += b["frame_count"].get<std::int64_t>();
        // One flow picture per brick.
        char name[32];
        std::snprintf(name, sizeof name, "brick_%04d.png", b["index"].get<int>());
        const cv::Mat image = cv::imread(path(name));
        EXPECT_EQ(image.cols, 384) << name;
        EXPECT_EQ(image.rows, 288) << name;
    }
    ASSERT_GT(moving, 0);
    // A figure that only just shows at the edge of the frame may not reach a
    // grid point; everywhere else motion must seed.
    EXPECT_GE(static_cast<double>(moving_with_seeds), 0.97 * static_cast<double>(moving))
        << moving_with_seeds << " of " << moving << " moving frames have seeds";
}

TEST_F(VvrCli, ProcessHonoursFlags) {
    const CommandResult r =
        run("process 'synthetic:translate?seconds=2' --json --brick-seconds 0.5 "
            "--max-frames 30 --flow hs");
    ASSERT_EQ(r.rc, 0) << r.output;
    const auto start = r.output.find('{');
    ASSERT_NE(start, std::string::npos) << r.output;
    const nlohmann::json summary = nlohmann::json::parse(r.output.substr(start));
    EXPECT_EQ(summary["frames"], 30);
    ASSERT_EQ(summary["bricks"].size(), 3u);  // 13 + 13 + 4 at 25 fps
    EXPECT_EQ(summary["bricks"][0]["frame_count"], 13);
    EXPECT_EQ(summary["bricks"][2]["frame_count"], 4);
    EXPECT_TRUE(summary["bricks"][2]["partial"].get<bool>());
}

TEST_F(VvrCli, FlowWritesMiddleburyFile) {
    auto scene = vvr::pipeline::parse_synthetic_scene("translate?vx=1.5&vy=-0.5");
    ASSERT_TRUE(scene.ok()) << scene.error().message;
    cv::Mat a;
    cv::Mat b;
    (*scene)->render(0, a);
    (*scene)->render(1, b);
    ASSERT_TRUE(cv::imwrite(path("a.png"), a));
    ASSERT_TRUE(cv::imwrite(path("b.png"), b));
    const CommandResult r =
        run("flow " + path("a.png") + " " + path("b.png") + " --out " + path("ab.flo"));
    ASSERT_EQ(r.rc, 0) << r.output;
    // Middlebury .flo: "PIEH", width, height, then u, v float pairs.
    std::ifstream in(path("ab.flo"), std::ios::binary);
    char magic[4];
    std::int32_t w = 0;
    std::int32_t h = 0;
    in.read(magic, 4);
    in.read(reinterpret_cast<char*>(&w), 4);
    in.read(reinterpret_cast<char*>(&h), 4);
    ASSERT_TRUE(in);
    EXPECT_EQ(std::string(magic, 4), "PIEH");
    EXPECT_EQ(w, a.cols);
    EXPECT_EQ(h, a.rows);
    std::vector<float> uv(static_cast<std::size_t>(w) * static_cast<std::size_t>(h) * 2);
    in.read(reinterpret_cast<char*>(uv.data()), static_cast<std::streamsize>(uv.size() * 4));
    ASSERT_TRUE(in);
    // The centre pixel moves by (1.5, -0.5).
    const std::size_t centre = (static_cast<std::size_t>(h / 2) * static_cast<std::size_t>(w) +
                                static_cast<std::size_t>(w / 2)) *
                               2;
    EXPECT_NEAR(uv[centre], 1.5f, 0.15f);
    EXPECT_NEAR(uv[centre + 1], -0.5f, 0.15f);

    EXPECT_EQ(
        run("flow " + path("a.png") + " " + path("missing.png") + " --out " + path("x.flo")).rc, 1);
    EXPECT_EQ(run("flow " + path("a.png") + " " + path("b.png") + " --out " + path("x.flo") +
                  " --method dis --alpha2 5")
                  .rc,
              2);
}

}  // namespace

TEST_F(VvrCli, RenderInfoNamesTheRenderer) {
    const CommandResult r = run("render --info");
    ASSERT_EQ(r.rc, 0) << r.output;
    EXPECT_NE(r.output.find("renderer:"), std::string::npos) << r.output;
    EXPECT_NE(r.output.find("OpenGL 4."), std::string::npos) << r.output;
    EXPECT_NE(r.output.find("3D texture"), std::string::npos) << r.output;
}

TEST_F(VvrCli, RenderWritesTheHorseshoeAndTheBox) {
    // A red background, so what is volume and what is not can be told apart.
    std::ofstream(path("red.json")) << R"({"render": {"background": [1, 0, 0]}})";
    const std::string common =
        "render 'synthetic:left-box?width=192&height=144' --to 250 "
        "--size 320x240 --config " +
        path("red.json");
    const CommandResult horseshoe = run(common + " --out " + path("h.png"));
    ASSERT_EQ(horseshoe.rc, 0) << horseshoe.output;
    EXPECT_NE(horseshoe.output.find("frames [0, 250)"), std::string::npos) << horseshoe.output;
    // Into a folder that is not there yet: it is made.
    const CommandResult box =
        run(common + " --layout box --field intensity --span none --out " + path("new/b.jpg"));
    ASSERT_EQ(box.rc, 0) << box.output;

    const cv::Mat h = cv::imread(path("h.png"));
    const cv::Mat b = cv::imread(path("new/b.jpg"));
    ASSERT_EQ(h.size(), cv::Size(320, 240));
    ASSERT_EQ(b.size(), cv::Size(320, 240));
    auto red = [](const cv::Mat& image, int x, int y) {
        const cv::Vec3b px = image.at<cv::Vec3b>(y, x);
        return px[2] > 230 && px[1] < 25 && px[0] < 25;
    };
    EXPECT_TRUE(red(h, 0, 0));
    EXPECT_TRUE(red(b, 0, 0));
    auto volume_pixels = [&](const cv::Mat& image) {
        int n = 0;
        for (int y = 0; y < image.rows; ++y) {
            for (int x = 0; x < image.cols; ++x) n += !red(image, x, y);
        }
        return static_cast<double>(n) / static_cast<double>(image.total());
    };
    // The default view shows the whole volume, well inside the image.
    EXPECT_GT(volume_pixels(h), 0.10);
    EXPECT_LT(volume_pixels(h), 0.60);
    EXPECT_GT(volume_pixels(b), 0.10);
    EXPECT_LT(volume_pixels(b), 0.60);
    // The horseshoe's inner hole shows the background under its apex.
    EXPECT_TRUE(red(h, 160, 160));

    // Time labels are drawn into the image unless --no-labels.
    const std::size_t at = horseshoe.output.find(" time labels");
    ASSERT_NE(at, std::string::npos) << horseshoe.output;
    EXPECT_GT(std::stoi(horseshoe.output.substr(horseshoe.output.rfind(' ', at - 1) + 1)), 0)
        << horseshoe.output;
    const CommandResult bare = run(common + " --no-labels --out " + path("bare.png"));
    ASSERT_EQ(bare.rc, 0) << bare.output;
    EXPECT_NE(bare.output.find(", 0 time labels"), std::string::npos) << bare.output;
    EXPECT_GT(cv::norm(h, cv::imread(path("bare.png")), cv::NORM_L1), 1e4) << "the labels show";
}

// Flow geometry alone (a transparent volume on black): glyphs and
// streamlines from the seeds, thinned by --seeds, moved by --phase.
TEST_F(VvrCli, RenderDrawsFlowGeometry) {
    std::ofstream(path("clear.json")) << R"({"render": {"background": [0, 0, 0], "span": "none",
        "transfer_function": {"points": [{"value": 0, "r": 0, "g": 0, "b": 0, "a": 0},
                                          {"value": 1, "r": 0, "g": 0, "b": 0, "a": 0}]}}})";
    const std::string common =
        "render 'synthetic:rotate?seconds=2&width=96&height=72' "
        "--size 320x240 --grid 8 --min-flow 0.2 --config " +
        path("clear.json");
    const auto count = [](const std::string& output, const std::string& what) {
        const std::size_t at = output.find(" " + what);
        if (at == std::string::npos) return -1;
        const std::size_t start = output.rfind(' ', at - 1) + 1;
        return std::stoi(output.substr(start, at - start));
    };
    const CommandResult all = run(common + " --glyphs --streamlines 10 --out " + path("all.png"));
    ASSERT_EQ(all.rc, 0) << all.output;
    const int glyphs = count(all.output, "glyphs,");
    EXPECT_GT(glyphs, 100) << all.output;
    EXPECT_EQ(count(all.output, "streamlines"), glyphs) << "both from every 5th frame";
    // Ten seeds per frame: 50 frames, every 5th.
    const CommandResult few = run(common + " --glyphs --seeds first:10 --out " + path("few.png"));
    ASSERT_EQ(few.rc, 0) << few.output;
    EXPECT_EQ(count(few.output, "glyphs,"), 10 * 10) << few.output;
    EXPECT_EQ(count(few.output, "streamlines"), 0);
    const cv::Mat none = cv::Mat::zeros(240, 320, CV_8UC3);
    const cv::Mat image = cv::imread(path("all.png"));
    ASSERT_EQ(image.size(), none.size());
    EXPECT_GT(cv::countNonZero(image.reshape(1)), 2000) << "the geometry shows";
    // The trace texture moves with the phase.
    const std::string lines = common + " --streamlines 20 --trace-texture --out ";
    ASSERT_EQ(run(lines + path("p0.png")).rc, 0);
    ASSERT_EQ(run(lines + path("p1.png") + " --phase 0.5").rc, 0);
    EXPECT_GT(cv::norm(cv::imread(path("p0.png")), cv::imread(path("p1.png")), cv::NORM_L1), 1e4);
    const CommandResult bad = run(common + " --seeds some:3 --out " + path("x.png"));
    EXPECT_EQ(bad.rc, 2);
    EXPECT_NE(bad.output.find("--seeds"), std::string::npos) << bad.output;
}

// The illustration modes on the video volume: the object field's iso-surface
// toon shaded and outlined, or hatched.
TEST_F(VvrCli, RenderIllustratesTheObjectsTubes) {
    const std::string common = "render synthetic:left-box --to 150 --size 320x240 --span none ";
    ASSERT_EQ(run(common + "--out " + path("volume.png")).rc, 0);
    const CommandResult toon =
        run(common + "--mode toon+silhouette --iso 0.3 --out " + path("toon.png"));
    ASSERT_EQ(toon.rc, 0) << toon.output;
    const CommandResult hatched =
        run(common + "--mode hatching+surface --iso 0.3 --out " + path("hatched.png"));
    ASSERT_EQ(hatched.rc, 0) << hatched.output;
    const std::size_t at = hatched.output.find("hatching: ");
    ASSERT_NE(at, std::string::npos) << hatched.output;
    EXPECT_GT(std::stoi(hatched.output.substr(at + 10)), 50) << hatched.output;
    const cv::Mat volume = cv::imread(path("volume.png"));
    const cv::Mat toon_image = cv::imread(path("toon.png"));
    const cv::Mat hatched_image = cv::imread(path("hatched.png"));
    ASSERT_EQ(toon_image.size(), cv::Size(320, 240));
    EXPECT_GT(cv::norm(volume, toon_image, cv::NORM_L1), 1e4);
    EXPECT_GT(cv::norm(toon_image, hatched_image, cv::NORM_L1), 1e4);
    const CommandResult bad = run(common + "--mode toon --iso 2 --out " + path("x.png"));
    EXPECT_EQ(bad.rc, 2);
    EXPECT_NE(bad.output.find("--iso"), std::string::npos) << bad.output;
}

TEST_F(VvrCli, RenderUsageErrorsExitTwo) {
    const std::string scene = "render 'synthetic:left-box?width=96&height=72' ";
    EXPECT_EQ(run("render synthetic:left-box").rc, 2);  // no --out
    const CommandResult ext = run(scene + "--out " + path("x.bmp"));
    EXPECT_EQ(ext.rc, 2);
    EXPECT_NE(ext.output.find("x.bmp: expected a .png, .jpg or .jpeg file"), std::string::npos)
        << ext.output;
    const CommandResult size = run(scene + "--size 800 --out " + path("x.png"));
    EXPECT_EQ(size.rc, 2);
    EXPECT_NE(size.output.find("--size 800"), std::string::npos) << size.output;
    EXPECT_EQ(run(scene + "--from 20 --to 10 --out " + path("x.png")).rc, 2);
    EXPECT_EQ(run(scene + "--layout ring --out " + path("x.png")).rc, 2);
    const CommandResult wide = run(scene + "--from 0 --to 400 --bricks 1 --out " + path("x.png"));
    EXPECT_EQ(wide.rc, 2);
    EXPECT_NE(wide.output.find("do not fit the ring"), std::string::npos) << wide.output;
    const CommandResult past =
        run("render 'synthetic:translate?seconds=2&width=96&height=72' "
            "--to 80 --out " +
            path("x.png"));
    EXPECT_EQ(past.rc, 2);
    EXPECT_NE(past.output.find("has only 50 frames"), std::string::npos) << past.output;
    std::ofstream(path("bad.json")) << R"({"render": {"span": "sometimes"}})";
    const CommandResult config =
        run(scene + "--config " + path("bad.json") + " --out " + path("x.png"));
    EXPECT_EQ(config.rc, 2);
    EXPECT_NE(config.output.find("/render/span"), std::string::npos) << config.output;
    EXPECT_FALSE(fs::exists(path("x.png")));
}

TEST_F(VvrCli, RenderWithoutEglExitsOneAndSaysWhy) {
    // GLVND with no vendor library: no EGL implementation at all.
    const std::string no_egl = "__EGL_VENDOR_LIBRARY_FILENAMES=" + path("none.json") + " ";
    const CommandResult r = run(
        "render 'synthetic:translate?seconds=1&width=64&height=48' --out " + path("x.png"), no_egl);
    EXPECT_EQ(r.rc, 1);
    EXPECT_NE(r.output.find("EGL: no display could be created"), std::string::npos) << r.output;
    EXPECT_FALSE(fs::exists(path("x.png")));
    EXPECT_EQ(run("render --info", no_egl).rc, 1);
    // A missing input is an input error before any EGL work.
    const CommandResult missing = run("render " + path("missing.avi") + " --out " + path("x.png"));
    EXPECT_EQ(missing.rc, 1);
    EXPECT_NE(missing.output.find(path("missing.avi") + ": no such file"), std::string::npos);
}

// vvr illustrate: every mode on a synthetic volume; a raw file; errors.
TEST_F(VvrCli, IllustrateDrawsEveryModeOfSyntheticAndRawVolumes) {
    for (const char* mode :
         {"toon", "silhouette", "toon+silhouette", "hatching", "hatching+surface"}) {
        const std::string out = path(std::string("torus_") + mode + ".png");
        const CommandResult r =
            run("illustrate --volume synthetic:torus --synthetic-size 48 "
                "--size 200x150 --mode " +
                std::string(mode) + " --out " + out);
        ASSERT_EQ(r.rc, 0) << mode << "\n" << r.output;
        const cv::Mat image = cv::imread(out);
        ASSERT_EQ(image.size(), cv::Size(200, 150)) << mode;
        cv::Mat grey;
        cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY);
        EXPECT_GT(cv::countNonZero(grey < 250), 100) << mode << ": something drawn on the paper";
    }
    const CommandResult hatched =
        run("illustrate --volume synthetic:molecule --synthetic-size 48 --iso 0.25 --mode hatching "
            "--cross-hatch --json --size 64x64 --out " +
            path("m.png"));
    ASSERT_EQ(hatched.rc, 0) << hatched.output;
    const auto summary = nlohmann::json::parse(hatched.output.substr(hatched.output.find("{\n")));
    EXPECT_GT(summary["strokes"].get<int>(), 100);
    EXPECT_GT(summary["points"].get<int>(), summary["strokes"].get<int>());
    EXPECT_LE(summary["strokes"].get<int>(), 2 * summary["seeds"].get<int>());
    EXPECT_TRUE(summary["timing"].contains("preprocess_ms"));

    // A u8 raw file: a ball of 200 in 32³ zeros.
    std::vector<unsigned char> voxels(32 * 32 * 32, 0);
    for (int z = 0; z < 32; ++z)
        for (int y = 0; y < 32; ++y)
            for (int x = 0; x < 32; ++x) {
                const double d = std::hypot(std::hypot(x - 15.5, y - 15.5), z - 15.5);
                voxels[static_cast<std::size_t>((z * 32 + y) * 32 + x)] =
                    static_cast<unsigned char>(std::clamp(200.0 - 40.0 * (d - 10.0), 0.0, 200.0));
            }
    std::ofstream(path("ball.raw"), std::ios::binary)
        .write(reinterpret_cast<const char*>(voxels.data()),
               static_cast<std::streamsize>(voxels.size()));
    const CommandResult raw =
        run("illustrate --volume " + path("ball.raw") +
            " --dims 32x32x32 --iso 0.4 --mode toon --size 64x64 --out " + path("ball.png"));
    ASSERT_EQ(raw.rc, 0) << raw.output;
    EXPECT_EQ(cv::imread(path("ball.png")).size(), cv::Size(64, 64));

    const CommandResult wrong = run("illustrate --volume " + path("ball.raw") +
                                    " --dims 32x32x8 --type u16 --out " + path("x.png"));
    EXPECT_EQ(wrong.rc, 1);
    EXPECT_NE(wrong.output.find(path("ball.raw") + ": 32768 bytes, but 32x32x8 u16 voxels need "
                                                   "16384"),
              std::string::npos)
        << wrong.output;
    const CommandResult short_file =
        run("illustrate --volume " + path("ball.raw") + " --dims 32x32x33 --out " + path("x.png"));
    EXPECT_EQ(short_file.rc, 1);
    EXPECT_NE(short_file.output.find("32x32x33 u8 voxels need 33792"), std::string::npos)
        << short_file.output;
    const CommandResult no_dims =
        run("illustrate --volume " + path("ball.raw") + " --out " + path("x.png"));
    EXPECT_EQ(no_dims.rc, 2);
    EXPECT_NE(no_dims.output.find("needs its size (--dims XxYxZ)"), std::string::npos);
    const CommandResult bad_dims =
        run("illustrate --volume " + path("ball.raw") + " --dims 32x32 --out " + path("x.png"));
    EXPECT_EQ(bad_dims.rc, 2);
    EXPECT_NE(bad_dims.output.find("volume size '32x32'"), std::string::npos);
    const CommandResult unknown = run("illustrate --volume synthetic:cube --out " + path("x.png"));
    EXPECT_EQ(unknown.rc, 2);
    EXPECT_NE(unknown.output.find("synthetic volume 'cube': expected one of sphere, cylinder, "
                                  "torus, molecule"),
              std::string::npos)
        << unknown.output;
    const CommandResult reference =
        run("illustrate --volume synthetic:torus --mode hatching "
            "--reference spiral --out " +
            path("x.png"));
    EXPECT_EQ(reference.rc, 2);
    EXPECT_NE(reference.output.find("reference field 'spiral'"), std::string::npos);
    EXPECT_EQ(run("illustrate --volume synthetic:torus --mode sketch --out " + path("x.png")).rc,
              2);
    EXPECT_FALSE(fs::exists(path("x.png")));
}

// The fall scene's events through the whole pipeline (flow included): vvr
// events prints them, vvr process --out writes events.json and a thumbnail per event.
// The events of the frames shown are marked on the volume: a ring in the
// type's colour (fell: BGR 0, 109, 255) at each place, none with --no-markers.
TEST_F(VvrCli, RenderMarksTheEventsOfTheFramesShown) {
    const std::string common = "render synthetic:fall --to 300 --size 480x360 --no-labels";
    const CommandResult marked = run(common + " --out " + path("marked.png"));
    ASSERT_EQ(marked.rc, 0) << marked.output;
    // The figure enters (2.1 s) and falls (5.9 s) in the 12 s shown.
    EXPECT_NE(marked.output.find(", 2 event markers"), std::string::npos) << marked.output;
    const CommandResult bare = run(common + " --no-markers --out " + path("bare.png"));
    ASSERT_EQ(bare.rc, 0) << bare.output;
    EXPECT_NE(bare.output.find(", 0 event markers"), std::string::npos) << bare.output;
    const auto fell_pixels = [](const cv::Mat& bgr) {
        cv::Mat near;
        cv::inRange(bgr, cv::Scalar(0, 90, 230), cv::Scalar(30, 130, 255), near);
        return cv::countNonZero(near);
    };
    const cv::Mat m = cv::imread(path("marked.png"));
    const cv::Mat b = cv::imread(path("bare.png"));
    ASSERT_FALSE(m.empty());
    ASSERT_FALSE(b.empty());
    EXPECT_GT(fell_pixels(m), fell_pixels(b) + 30) << "no fell ring";
}

TEST_F(VvrCli, EventsOfTheFallSceneAreTabledAndWritten) {
    const CommandResult events = run("events synthetic:fall");
    ASSERT_EQ(events.rc, 0) << events.output;
    EXPECT_NE(events.output.find("entered"), std::string::npos) << events.output;
    EXPECT_NE(events.output.find("fell"), std::string::npos) << events.output;
    EXPECT_NE(events.output.find("left_scene"), std::string::npos) << events.output;

    const CommandResult process = run("process synthetic:fall --no-progress --out " + path("out"));
    ASSERT_EQ(process.rc, 0) << process.output;
    std::ifstream in(path("out/events.json"));
    ASSERT_TRUE(in.good());
    const nlohmann::json j = nlohmann::json::parse(in);
    ASSERT_TRUE(j["events"].is_array());
    bool fell = false;
    for (const auto& e : j["events"]) {
        EXPECT_TRUE(e["id"].is_string());
        EXPECT_EQ(e["bbox"].size(), 4u);
        if (e["type"] == "fell") {
            fell = true;
            EXPECT_NEAR(e["start_s"].get<double>(), 5.92, 1.0);
        }
        if (e["type"] != "scene_empty") {
            EXPECT_TRUE(fs::exists(path("out/events/" + e["id"].get<std::string>() + ".jpg")))
                << e["id"];
        }
    }
    EXPECT_TRUE(fell) << j.dump(2);
}
