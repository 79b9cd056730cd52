#include "vvr/pipeline/source/source.hpp"

#include <cctype>
#include <filesystem>

#include <opencv2/imgproc.hpp>

#include "vvr/pipeline/source/network.hpp"
#include "vvr/pipeline/source/recording.hpp"
#include "vvr/pipeline/source/synthetic.hpp"
#include "vvr/pipeline/source/v4l2.hpp"

namespace vvr::pipeline {
namespace {

constexpr std::string_view kSyntheticPrefix = "synthetic:";
constexpr std::string_view kV4l2Prefix = "v4l2:";

// The stop flag of the thread's source reader (none elsewhere).
thread_local const std::atomic<bool>* t_source_stop = nullptr;

// Frames of a synthetic scene; loops when asked, otherwise ends after the scene.
class SyntheticSource final : public Source {
  public:
    SyntheticSource(std::unique_ptr<SyntheticScene> scene, std::string name, bool loop)
        : scene_(std::move(scene)), loop_(loop) {
        const SceneParams& p = scene_->params();
        info_.name = std::move(name);
        info_.width = p.width;
        info_.height = p.height;
        info_.fps = p.fps;
        if (!loop_) info_.frame_count = scene_->frame_count();
        info_.pass_frames = scene_->frame_count();
        info_.seekable = true;
    }

    const SourceInfo& info() const override { return info_; }

    Result<std::optional<Frame>> next() override {
        if (!loop_ && seq_ >= scene_->frame_count()) return std::optional<Frame>{};
        Frame frame;
        frame.seq = seq_;
        frame.timestamp_s = static_cast<double>(seq_) / info_.fps;
        scene_->render(seq_ % scene_->frame_count(), frame.colour);
        cv::cvtColor(frame.colour, frame.grey, cv::COLOR_BGR2GRAY);
        ++seq_;
        return std::optional<Frame>(std::move(frame));
    }

    Status seek(std::int64_t position) override {
        if (position < 0 || position >= scene_->frame_count()) {
            return usage_error(info_.name + ": seek to frame " + std::to_string(position) +
                               ": outside [0, " + std::to_string(scene_->frame_count()) + ")");
        }
        seq_ = position;
        return {};
    }

  private:
    std::unique_ptr<SyntheticScene> scene_;
    SourceInfo info_;
    bool loop_;
    std::int64_t seq_ = 0;
};

}  // namespace

bool is_device_input(std::string_view input) { return input.starts_with(kV4l2Prefix); }

Status check_device_input(std::string_view input) {
    const std::string_view device = input.substr(kV4l2Prefix.size());
    if (device != "auto" && !device.starts_with("/")) {
        return usage_error(std::string(input) +
                           ": expected a device path or auto, e.g. v4l2:/dev/video0");
    }
    return {};
}

bool is_live_input(std::string_view input) {
    return is_device_input(input) || is_network_input(input);
}

Status check_live_input(std::string_view input, const config::InputSettings& settings) {
    if (is_network_input(input)) return check_network_input(input, settings.network);
    return check_device_input(input);
}

std::string display_input(std::string_view input) {
    return is_network_input(input) ? mask_url(input) : std::string(input);
}

bool source_stop_requested() { return t_source_stop != nullptr && t_source_stop->load(); }

SourceStopScope::SourceStopScope(const std::atomic<bool>& stop) : previous_(t_source_stop) {
    t_source_stop = &stop;
}

SourceStopScope::~SourceStopScope() { t_source_stop = previous_; }

Status Source::seek(std::int64_t /*position*/) {
    return usage_error(info().name + ": this source cannot seek");
}

Result<std::unique_ptr<Source>> open_synthetic_source(std::string_view spec,
                                                      const config::InputSettings& settings) {
    auto scene = parse_synthetic_scene(spec);
    if (!scene) return scene.error();
    std::unique_ptr<Source> source = std::make_unique<SyntheticSource>(
        std::move(scene).value(), std::string(kSyntheticPrefix) + std::string(spec), settings.loop);
    return source;
}

std::string input_id(std::string_view input) {
    std::string id;
    if (input.starts_with(kSyntheticPrefix)) {
        id = std::string(
            input.substr(kSyntheticPrefix.size(), input.find('?') == std::string_view::npos
                                                      ? std::string_view::npos
                                                      : input.find('?') - kSyntheticPrefix.size()));
    } else if (auto recording = is_recording_input(input) ? parse_recording_input(input)
                                                          : Result<RecordingInput>(usage_error(""));
               recording) {
        id = recording->source;
    } else {
        std::string_view path = input.substr(0, input.find_first_of("?#"));
        while (!path.empty() && path.back() == '/') path.remove_suffix(1);
        id = std::filesystem::path(std::string(path)).stem().string();
    }
    for (char& c : id) {
        if (!std::isalnum(static_cast<unsigned char>(c)) && c != '_' && c != '-') c = '-';
    }
    if (id.size() > 32) id.resize(32);
    return id;
}

Result<std::unique_ptr<Source>> open_source(std::string_view input,
                                            const config::InputSettings& settings) {
    if (input.empty())
        return usage_error(
            "input: empty; expected a file, synthetic:NAME, v4l2:DEVICE, rtsp://... "
            "(http://...) or recordings:DIR?source=ID");
    if (input.starts_with(kSyntheticPrefix)) {
        return open_synthetic_source(input.substr(kSyntheticPrefix.size()), settings);
    }
    if (is_device_input(input)) {
        if (Status s = check_device_input(input); !s) return s.error();
        return open_v4l2_source(input.substr(kV4l2Prefix.size()), settings.capture);
    }
    if (is_network_input(input)) return open_network_source(input, settings);
    if (is_recording_input(input)) {
        auto recording = parse_recording_input(input);
        if (!recording) return recording.error();
        return open_recording_source(*recording, settings);
    }
    return open_file_source(std::string(input), settings);
}

}  // namespace vvr::pipeline
