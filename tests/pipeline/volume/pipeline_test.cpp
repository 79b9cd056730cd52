#include <gtest/gtest.h>

#include <filesystem>
#include <functional>
#include <new>
#include <thread>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "vvr/pipeline/source/synthetic.hpp"
#include "vvr/pipeline/volume/pipeline.hpp"

namespace vvr::pipeline {
namespace {

std::unique_ptr<Source> synthetic(const std::string& spec, config::InputSettings input = {}) {
    auto source = open_source("synthetic:" + spec, input);
    EXPECT_TRUE(source.ok()) << source.error().message;
    return source.ok() ? std::move(source).value() : nullptr;
}

std::vector<BrickPtr> run_all(Pipeline& pipe) {
    std::vector<BrickPtr> bricks;
    pipe.start();
    while (auto b = pipe.next_brick()) bricks.push_back(*b);
    pipe.stop();
    EXPECT_TRUE(pipe.status().ok());
    return bricks;
}

std::vector<FieldFramePtr> frames_of(const std::vector<BrickPtr>& bricks) {
    std::vector<FieldFramePtr> frames;
    for (const auto& b : bricks) frames.insert(frames.end(), b->frames.begin(), b->frames.end());
    return frames;
}

PipelineOptions options(config::FlowMethod method, int workers) {
    PipelineOptions o;
    o.pipeline.flow.method = method;
    o.pipeline.workers = workers;
    return o;
}

TEST(Pipeline, FrameOrderIsRestoredWithSeveralWorkers) {
    auto o = options(config::FlowMethod::hs, 4);
    o.pipeline.brick_seconds = 0.4;  // 10 frames at 25 fps
    o.pipeline.queue_capacity = 3;
    auto pipe = Pipeline::create(synthetic("translate?seconds=3&vx=1&vy=0"), o);
    ASSERT_TRUE(pipe.ok()) << pipe.error().message;
    EXPECT_FALSE((*pipe)->drops_when_behind());
    const auto bricks = run_all(**pipe);
    ASSERT_EQ(bricks.size(), 8u);  // 75 frames: 7 × 10 + 5
    EXPECT_TRUE(bricks.back()->partial);
    EXPECT_EQ(bricks.back()->frame_count, 5);

    auto scene = parse_synthetic_scene("translate?seconds=3&vx=1&vy=0");
    ASSERT_TRUE(scene.ok());
    const auto frames = frames_of(bricks);
    ASSERT_EQ(frames.size(), 75u);
    cv::Mat expected;
    for (std::size_t i = 0; i < frames.size(); ++i) {
        const FieldFrame& f = *frames[i];
        EXPECT_EQ(f.index, static_cast<std::int64_t>(i));
        EXPECT_EQ(f.frame->seq, static_cast<std::int64_t>(i));
        (*scene)->render(f.frame->seq, expected);
        EXPECT_EQ(cv::norm(f.frame->colour, expected, cv::NORM_INF), 0.0) << "frame " << i;
        const cv::Mat flow = f.flow.unpack();
        ASSERT_EQ(flow.type(), CV_32FC2);
        // Frame t's flow is the motion from t to t+1: about (1, 0) in the
        // interior; the last frame has no successor and no flow.
        const cv::Vec2f centre = flow.at<cv::Vec2f>(flow.rows / 2, flow.cols / 2);
        if (i + 1 < frames.size()) {
            EXPECT_NEAR(centre[0], 1.0f, 0.2f) << "frame " << i;
            EXPECT_NEAR(centre[1], 0.0f, 0.2f) << "frame " << i;
            EXPECT_FALSE(f.seeds.empty());
        } else {
            EXPECT_EQ(cv::countNonZero(flow.reshape(1)), 0);
            EXPECT_TRUE(f.seeds.empty());
        }
    }
    const PipelineStats stats = (*pipe)->stats();
    EXPECT_EQ(stats.frames_in, 75u);
    EXPECT_EQ(stats.frames_out, 75u);
    EXPECT_EQ(stats.dropped, 0u);
    EXPECT_EQ(stats.bricks, 8u);
    EXPECT_GT(stats.flow_ms_per_frame, 0.0);
}

TEST(Pipeline, FilesNeverDropEvenWithSlowWorkers) {
    auto o = options(config::FlowMethod::hs, 1);
    o.pipeline.flow.iterations = 400;  // much slower than reading frames
    o.pipeline.queue_capacity = 1;
    auto pipe = Pipeline::create(synthetic("translate?seconds=1&width=128&height=96"), o);
    ASSERT_TRUE(pipe.ok());
    const auto frames = frames_of(run_all(**pipe));
    EXPECT_EQ(frames.size(), 25u);
    EXPECT_EQ((*pipe)->stats().dropped, 0u);
}

TEST(Pipeline, LivePacedSourceThatOutrunsTheWorkersDropsOldestAndCounts) {
    auto o = options(config::FlowMethod::hs, 1);
    o.pipeline.flow.iterations = 3000;  // tens of ms per frame
    o.pipeline.queue_capacity = 2;
    o.pace = config::Pacing::realtime;
    auto pipe = Pipeline::create(synthetic("translate?seconds=0.5&fps=200"), o);
    ASSERT_TRUE(pipe.ok());
    EXPECT_TRUE((*pipe)->drops_when_behind());
    const auto frames = frames_of(run_all(**pipe));
    const PipelineStats stats = (*pipe)->stats();
    EXPECT_EQ(stats.frames_in, 100u);
    EXPECT_GT(stats.dropped, 10u);
    EXPECT_EQ(stats.frames_out + stats.dropped, stats.frames_in);
    ASSERT_EQ(frames.size(), stats.frames_out);
    // What survives is in order, with logical indices without gaps.
    for (std::size_t i = 0; i < frames.size(); ++i) {
        EXPECT_EQ(frames[i]->index, static_cast<std::int64_t>(i));
        if (i > 0) {
            EXPECT_GT(frames[i]->frame->seq, frames[i - 1]->frame->seq);
        }
    }
    // Drop-oldest keeps the newest: the stream's last frame is delivered.
    EXPECT_EQ(frames.back()->frame->seq, 99);
}

TEST(Pipeline, MaxFramesAndStopOnAnEndlessSource) {
    config::InputSettings looping;
    looping.loop = true;
    auto o = options(config::FlowMethod::hs, 2);
    o.pipeline.flow.iterations = 5;
    o.max_frames = 40;
    auto limited = Pipeline::create(synthetic("translate?seconds=1", looping), o);
    ASSERT_TRUE(limited.ok());
    EXPECT_EQ(frames_of(run_all(**limited)).size(), 40u);

    o.max_frames = 0;
    auto endless = Pipeline::create(synthetic("translate?seconds=1", looping), o);
    ASSERT_TRUE(endless.ok());
    (*endless)->start();
    for (int i = 0; i < 2; ++i) ASSERT_TRUE((*endless)->next_brick().has_value());
    const auto t0 = Clock::now();
    (*endless)->stop();
    EXPECT_LT(Clock::now() - t0, std::chrono::seconds(2));
    EXPECT_FALSE((*endless)->next_brick().has_value());
}

TEST(Pipeline, DownscalesToTheWorkingSize) {
    auto o = options(config::FlowMethod::hs, 2);
    o.pipeline.flow.iterations = 5;
    o.max_frames = 3;
    auto pipe = Pipeline::create(synthetic("translate?width=768&height=576"), o);
    ASSERT_TRUE(pipe.ok());
    EXPECT_EQ((*pipe)->working_size(), cv::Size(384, 288));
    const auto frames = frames_of(run_all(**pipe));
    ASSERT_EQ(frames.size(), 3u);
    EXPECT_EQ(frames[0]->frame->colour.size(), cv::Size(384, 288));
    EXPECT_EQ(frames[0]->flow.size(), cv::Size(384, 288));
    EXPECT_EQ(frames[0]->moving.size(), cv::Size(384, 288));
}

TEST(Pipeline, WithoutFlowFramesHaveZeroFlowAndNoSeeds) {
    auto o = options(config::FlowMethod::hs, 2);
    o.compute_flow = false;
    auto pipe = Pipeline::create(synthetic("translate?seconds=0.4&vx=2"), o);
    ASSERT_TRUE(pipe.ok());
    const auto frames = frames_of(run_all(**pipe));
    ASSERT_EQ(frames.size(), 10u);
    for (const auto& f : frames) {
        EXPECT_EQ(f->flow.size(), cv::Size(384, 288));
        EXPECT_EQ(cv::countNonZero(f->flow.unpack().reshape(1)), 0);
        EXPECT_TRUE(f->seeds.empty());
        EXPECT_FALSE(f->moving.empty());
        EXPECT_FALSE(f->stationary.empty());
    }
}

TEST(Pipeline, LiveEdgeDeliversTheGrowingBrickBeforeItIsComplete) {
    auto o = options(config::FlowMethod::hs, 2);
    o.compute_flow = false;
    o.pipeline.brick_seconds = 0.4;  // 10 frames at 25 fps
    o.pace = config::Pacing::realtime;
    o.live_edge_hz = 10.0;  // every 2.5 frames of a 25 fps source
    auto pipe = Pipeline::create(synthetic("translate?seconds=1.2&vx=2"), o);
    ASSERT_TRUE(pipe.ok());
    const auto bricks = run_all(**pipe);
    std::vector<BrickPtr> complete;
    std::int64_t index = 0;
    int shown = 0;  // frames of brick `index` delivered so far
    int growing = 0;
    for (const auto& b : bricks) {
        ASSERT_EQ(b->index, index) << "bricks come in order, each complete before the next";
        EXPECT_GT(b->frame_count, shown) << "brick " << b->index << " grows";
        ASSERT_EQ(static_cast<int>(b->frames.size()), b->frame_count);
        if (b->growing) {
            ++growing;
            EXPECT_TRUE(b->partial);
            EXPECT_LT(b->frame_count, 10);
            shown = b->frame_count;
            continue;
        }
        complete.push_back(b);
        shown = 0;
        ++index;
    }
    ASSERT_EQ(complete.size(), 3u);  // 10 + 10 + 10 frames
    EXPECT_GE(growing, 3);           // ~3 per brick at 10 Hz over 0.4 s bricks
    EXPECT_EQ((*pipe)->stats().growing_bricks, static_cast<std::uint64_t>(growing));
    EXPECT_EQ((*pipe)->stats().bricks, 3u);
    EXPECT_EQ((*pipe)->stats().frames_out, 30u);
    // A snapshot's frames are the complete brick's first frames, not copies.
    for (const auto& b : bricks) {
        if (!b->growing) continue;
        const Brick& full = *complete[static_cast<std::size_t>(b->index)];
        for (int i = 0; i < b->frame_count; ++i) {
            EXPECT_EQ(b->frames[static_cast<std::size_t>(i)].get(),
                      full.frames[static_cast<std::size_t>(i)].get());
        }
    }
}

TEST(Pipeline, NoLiveEdgeByDefault) {
    auto o = options(config::FlowMethod::hs, 2);
    o.compute_flow = false;
    o.pipeline.brick_seconds = 0.2;
    auto pipe = Pipeline::create(synthetic("translate?seconds=0.6&vx=2"), o);
    ASSERT_TRUE(pipe.ok());
    for (const auto& b : run_all(**pipe)) EXPECT_FALSE(b->growing);
    EXPECT_EQ((*pipe)->stats().growing_bricks, 0u);
}

// A source that fails at frame `at` the way a library can: by throwing.
class ThrowingSource final : public Source {
  public:
    ThrowingSource(std::unique_ptr<Source> inner, std::int64_t at, std::function<void()> thrower)
        : inner_(std::move(inner)), at_(at), thrower_(std::move(thrower)) {}
    const SourceInfo& info() const override { return inner_->info(); }
    Result<std::optional<Frame>> next() override {
        if (read_++ == at_) thrower_();
        return inner_->next();
    }

  private:
    std::unique_ptr<Source> inner_;
    std::int64_t at_;
    std::function<void()> thrower_;
    std::int64_t read_ = 0;
};

// A fault on a pipeline thread ends its stream with an error naming the
// source and the thread; it does not terminate the process.
TEST(PipelineFaults, AnExceptionInTheSourceEndsTheStreamWithAnError) {
    struct Case {
        std::function<void()> thrower;
        std::string expected;
    };
    const std::vector<Case> cases = {
        {[] { throw std::bad_alloc(); }, "source thread: out of memory"},
        {[] {
             cv::Mat empty;
             cv::Mat grey;
             cv::cvtColor(empty, grey, cv::COLOR_BGR2GRAY);
         },
         "source thread: OpenCV"},
        {[] { throw 42; }, "source thread: unknown exception"},
    };
    for (const Case& c : cases) {
        auto o = options(config::FlowMethod::hs, 2);
        o.pipeline.flow.iterations = 5;
        o.pipeline.brick_seconds = 0.4;
        o.log_errors = false;
        auto pipe = Pipeline::create(
            std::make_unique<ThrowingSource>(synthetic("translate?seconds=4"), 30, c.thrower), o);
        ASSERT_TRUE(pipe.ok());
        (*pipe)->start();
        std::int64_t last = -1;
        while (auto b = (*pipe)->next_brick()) {
            for (const auto& f : (*b)->frames) {
                EXPECT_LT(f->frame->seq, 30) << "nothing after the fault";
                last = std::max(last, f->frame->seq);
            }
        }
        (*pipe)->stop();
        const Status status = (*pipe)->status();
        ASSERT_FALSE(status.ok()) << c.expected;
        EXPECT_EQ(status.error().kind, ErrorKind::runtime);
        EXPECT_EQ(status.error().message.rfind("synthetic:translate?seconds=4: ", 0), 0u)
            << status.error().message;
        EXPECT_NE(status.error().message.find(c.expected), std::string::npos)
            << status.error().message;
        EXPECT_NE(status.error().message.back(), '\n');
        EXPECT_LT(last, 30);
    }
}

// Real-time pacing at a very low rate: stop() does not wait for the next frame.
TEST(Pipeline, StopEndsARealTimeWaitAtOnce) {
    auto o = options(config::FlowMethod::hs, 1);
    o.pipeline.flow.iterations = 5;
    o.pace = config::Pacing::realtime;
    auto pipe = Pipeline::create(synthetic("translate?fps=0.2&seconds=100"), o);
    ASSERT_TRUE(pipe.ok());
    (*pipe)->start();
    std::this_thread::sleep_for(std::chrono::milliseconds(300));  // frame 1 is due in 5 s
    const auto t0 = Clock::now();
    (*pipe)->stop();
    EXPECT_LT(Clock::now() - t0, std::chrono::seconds(1));
    EXPECT_TRUE((*pipe)->status().ok());
}

TEST(WorkingSize, FitsKeepingAspectAndNeverUpscales) {
    EXPECT_EQ(working_size({1920, 1080}, 384, 288), cv::Size(384, 216));
    EXPECT_EQ(working_size({640, 480}, 384, 288), cv::Size(384, 288));
    EXPECT_EQ(working_size({320, 240}, 384, 288), cv::Size(320, 240));
    EXPECT_EQ(working_size({640, 480}, 0, 0), cv::Size(640, 480));
}

class PreprocessTest : public ::testing::Test {
  protected:
    static Frame frame_of(const cv::Mat& grey, std::int64_t seq) {
        Frame f;
        f.seq = seq;
        f.grey = grey.clone();
        cv::cvtColor(grey, f.colour, cv::COLOR_GRAY2BGR);
        return f;
    }
};

TEST_F(PreprocessTest, ObjectFieldAgainstFirstFrameAndIgnoreMask) {
    config::PipelineSettings s;
    s.presmooth_sigma = 0.0f;
    const std::string mask_path =
        (std::filesystem::temp_directory_path() / "vvr_preprocess_mask.png").string();
    cv::Mat mask = cv::Mat::zeros(48, 64, CV_8UC1);
    mask(cv::Rect(0, 0, 16, 48)).setTo(255);  // a "tree" on the left
    ASSERT_TRUE(cv::imwrite(mask_path, mask));
    s.object_field.ignore_mask = mask_path;
    s.object_field.reference = config::ReferenceMode::first_frame;
    auto pre = Preprocessor::create(s, {64, 48}, 25.0);
    ASSERT_TRUE(pre.ok()) << pre.error().message;

    cv::Mat background(48, 64, CV_8UC1, cv::Scalar(100));
    const auto first = pre->process(frame_of(background, 0));
    EXPECT_EQ(cv::countNonZero(first->moving), 0);

    cv::Mat scene = background.clone();
    scene(cv::Rect(30, 10, 10, 10)).setTo(180);  // an object appears
    scene(cv::Rect(2, 2, 8, 8)).setTo(0);        // the tree sways: ignored
    const auto second = pre->process(frame_of(scene, 1));
    EXPECT_EQ(second->moving.at<std::uint8_t>(15, 35), 80);
    EXPECT_EQ(cv::countNonZero(second->moving), 100);
    EXPECT_EQ(second->flow_input.data, second->smoothed.data);  // intensity by default
    std::filesystem::remove(mask_path);
}

TEST_F(PreprocessTest, RunningAverageForgetsWhatStays) {
    config::PipelineSettings s;
    s.presmooth_sigma = 0.0f;
    s.object_field.reference = config::ReferenceMode::running_average;
    s.object_field.adapt_rate = 0.2f;
    s.flow.input = config::FlowInput::object;
    auto pre = Preprocessor::create(s, {32, 32}, 25.0);
    ASSERT_TRUE(pre.ok());
    pre->process(frame_of(cv::Mat(32, 32, CV_8UC1, cv::Scalar(50)), 0));
    const cv::Mat parked(32, 32, CV_8UC1, cv::Scalar(150));
    const auto arrived = pre->process(frame_of(parked, 1));
    EXPECT_EQ(arrived->moving.at<std::uint8_t>(5, 5), 100);
    EXPECT_EQ(cv::countNonZero(arrived->flow_input != arrived->moving), 0);
    PreparedFramePtr later;
    for (int i = 2; i < 40; ++i) later = pre->process(frame_of(parked, i));
    EXPECT_LT(later->moving.at<std::uint8_t>(5, 5), 2);  // 100 · 0.8^38 ≈ 0
}

TEST_F(PreprocessTest, MissingReferenceImageNamesKeyAndFile) {
    config::PipelineSettings s;
    s.object_field.reference = config::ReferenceMode::image;
    s.object_field.reference_image = "/nonexistent/empty.png";
    auto pre = Preprocessor::create(s, {64, 48}, 25.0);
    ASSERT_FALSE(pre.ok());
    EXPECT_EQ(pre.error().kind, ErrorKind::input);
    EXPECT_NE(pre.error().message.find("/pipeline/object_field/reference_image"),
              std::string::npos);
    EXPECT_NE(pre.error().message.find("/nonexistent/empty.png"), std::string::npos);
}

}  // namespace
}  // namespace vvr::pipeline
