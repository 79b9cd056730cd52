// Video files and image sequences through OpenCV's videoio (FFmpeg and the
// image-sequence backend).

#include <cmath>
#include <filesystem>

#include <spdlog/spdlog.h>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "vvr/pipeline/source/source.hpp"

namespace vvr::pipeline {
namespace {

namespace fs = std::filesystem;

bool is_image_sequence(const std::string& path) { return path.find('%') != std::string::npos; }

class FileSource final : public Source {
  public:
    static Result<std::unique_ptr<Source>> open(const std::string& path,
                                                const config::InputSettings& settings) {
        auto source = std::unique_ptr<FileSource>(new FileSource(path, settings));
        if (Status s = source->open_capture(); !s) return s.error();
        source->info_.seekable = !is_image_sequence(path);
        // Decode one frame now: a file OpenCV "opens" may still hold no video.
        auto first = source->read_frame();
        if (!first) return first.error();
        if (!first->has_value()) return input_error(path + ": no decodable video frames");
        source->pending_ = std::move(*first);
        const cv::Mat& colour = source->pending_->colour;
        source->info_.width = colour.cols;
        source->info_.height = colour.rows;
        std::unique_ptr<Source> out = std::move(source);
        return out;
    }

    const SourceInfo& info() const override { return info_; }

    Result<std::optional<Frame>> next() override {
        if (pending_) {
            std::optional<Frame> frame = std::move(pending_);
            pending_.reset();
            return frame;
        }
        auto frame = read_frame();
        if (!frame || frame->has_value() || !settings_.loop || frames_this_pass_ == 0) return frame;
        // End of a pass while looping: start again; seq and time go on.
        if (Status s = open_capture(); !s) return s.error();
        return read_frame();
    }

    Status seek(std::int64_t position) override {
        if (!info_.seekable) return usage_error(path_ + ": an image sequence cannot seek");
        if (position < 0 || (info_.pass_frames && position >= *info_.pass_frames)) {
            return usage_error(
                path_ + ": seek to frame " + std::to_string(position) + ": outside [0, " +
                (info_.pass_frames ? std::to_string(*info_.pass_frames) : "?") + ")");
        }
        pending_.reset();
        try {
            // FFmpeg seeks to the keyframe before and decodes up to the frame.
            if (!capture_.set(cv::CAP_PROP_POS_FRAMES, static_cast<double>(position))) {
                return input_error(path_ + ": cannot seek to frame " + std::to_string(position));
            }
        } catch (const cv::Exception& e) {
            return input_error(path_ + ": seek to frame " + std::to_string(position) + ": " +
                               e.what());
        }
        seq_ = position;
        frames_this_pass_ = position;
        return {};
    }

  private:
    FileSource(std::string path, const config::InputSettings& settings)
        : path_(std::move(path)), settings_(settings) {
        info_.name = path_;
    }

    Status open_capture() {
        frames_this_pass_ = 0;
        if (!is_image_sequence(path_)) {
            std::error_code ec;
            const auto status = fs::status(path_, ec);
            if (!fs::exists(status)) return input_error(path_ + ": no such file");
            if (fs::is_directory(status)) {
                return input_error(path_ +
                                   ": is a directory (for an image sequence give a "
                                   "pattern such as " +
                                   path_ + "/frame_%04d.png)");
            }
            opened_bytes_ = fs::is_regular_file(status) ? fs::file_size(path_, ec) : 0;
            if (ec) opened_bytes_ = 0;
            if (fs::is_regular_file(status) && opened_bytes_ == 0) {
                return input_error(path_ + ": file is empty");
            }
        }
        capture_.release();
        // FFmpeg decodes every container we care about; letting OpenCV probe
        // its other backends (GStreamer) only adds their error spew.
        const int api = is_image_sequence(path_) ? cv::CAP_IMAGES : cv::CAP_FFMPEG;
        try {
            if (!capture_.open(path_, api)) {
                return input_error(path_ + (is_image_sequence(path_)
                                                ? ": no images match this pattern"
                                                : ": cannot decode (not a video or image "
                                                  "file OpenCV/FFmpeg can read)"));
            }
        } catch (const cv::Exception& e) {
            return input_error(path_ + ": cannot open: " + e.what());
        }
        if (!fps_known_) {
            // Image sequences have no frame rate (OpenCV reports 1 fps for them).
            const double fps = is_image_sequence(path_) ? 0.0 : capture_.get(cv::CAP_PROP_FPS);
            if (std::isfinite(fps) && fps > 0.0 && fps <= 1000.0) {
                info_.fps = fps;
            } else {
                info_.fps = settings_.fallback_fps;
                spdlog::info("{}: no frame rate in the file; using {} fps", path_, info_.fps);
            }
            const double count = capture_.get(cv::CAP_PROP_FRAME_COUNT);
            if (std::isfinite(count) && count > 0) {
                info_.pass_frames = static_cast<std::int64_t>(count);
                if (!settings_.loop) info_.frame_count = info_.pass_frames;
            }
            fps_known_ = true;
        }
        return {};
    }

    Result<std::optional<Frame>> read_frame() {
        cv::Mat image;
        try {
            if (!capture_.read(image) || image.empty()) {
                if (Status s = check_not_truncated(); !s) return s.error();
                return std::optional<Frame>{};
            }
        } catch (const cv::Exception& e) {
            return input_error(path_ + ": frame " + std::to_string(seq_) + ": " + e.what());
        }
        Frame frame;
        frame.seq = seq_;
        frame.timestamp_s = static_cast<double>(seq_) / info_.fps;
        switch (image.channels()) {
            case 1:
                frame.grey = image;
                cv::cvtColor(image, frame.colour, cv::COLOR_GRAY2BGR);
                break;
            case 3:
                frame.colour = image;
                cv::cvtColor(image, frame.grey, cv::COLOR_BGR2GRAY);
                break;
            case 4:
                cv::cvtColor(image, frame.colour, cv::COLOR_BGRA2BGR);
                cv::cvtColor(frame.colour, frame.grey, cv::COLOR_BGR2GRAY);
                break;
            default:
                return input_error(path_ + ": frame " + std::to_string(seq_) + ": " +
                                   std::to_string(image.channels()) + " channels not supported");
        }
        if (frame.colour.depth() != CV_8U) {
            return input_error(path_ + ": frame " + std::to_string(seq_) +
                               ": only 8-bit video is supported");
        }
        if (info_.width != 0 &&
            (frame.colour.cols != info_.width || frame.colour.rows != info_.height)) {
            return input_error(path_ + ": frame " + std::to_string(seq_) + ": size changed from " +
                               std::to_string(info_.width) + "x" + std::to_string(info_.height) +
                               " to " + std::to_string(frame.colour.cols) + "x" +
                               std::to_string(frame.colour.rows));
        }
        ++seq_;
        ++frames_this_pass_;
        return std::optional<Frame>(std::move(frame));
    }

    // A file that ends earlier than it did when opened was cut short while
    // being read (a recording rewritten in place, a full disk): an error, not
    // the end of the video.
    Status check_not_truncated() const {
        if (opened_bytes_ == 0) return {};
        std::error_code ec;
        const std::uintmax_t now = fs::file_size(path_, ec);
        if (ec) return input_error(path_ + ": frame " + std::to_string(seq_) + ": " + ec.message());
        if (now >= opened_bytes_) return {};
        return input_error(path_ + ": frame " + std::to_string(seq_) +
                           ": the file was truncated while being read (" + std::to_string(now) +
                           " bytes, " + std::to_string(opened_bytes_) + " when opened)");
    }

    std::string path_;
    config::InputSettings settings_;
    SourceInfo info_;
    cv::VideoCapture capture_;
    std::optional<Frame> pending_;  // the frame decoded by open()
    std::int64_t seq_ = 0;
    std::int64_t frames_this_pass_ = 0;
    bool fps_known_ = false;
    std::uintmax_t opened_bytes_ = 0;  // the file's size when opened (0: not a plain file)
};

}  // namespace

Result<std::unique_ptr<Source>> open_file_source(const std::string& path,
                                                 const config::InputSettings& settings) {
    return FileSource::open(path, settings);
}

}  // namespace vvr::pipeline
