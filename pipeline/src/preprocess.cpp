#include "vvr/pipeline/preprocess.hpp"

#include <algorithm>
#include <cmath>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace vvr::pipeline {
namespace {

Result<cv::Mat> load_grey(const std::string& path, const char* key, cv::Size size) {
    cv::Mat image;
    try {
        image = cv::imread(path, cv::IMREAD_GRAYSCALE);
    } catch (const cv::Exception& e) {
        return input_error(std::string(key) + ": " + path + ": " + e.what());
    }
    if (image.empty()) return input_error(std::string(key) + ": " + path + ": cannot read image");
    if (image.size() != size) {
        cv::resize(image, image, size, 0, 0, cv::INTER_AREA);
    }
    return image;
}

}  // namespace

cv::Size working_size(cv::Size source, int max_width, int max_height) {
    double scale = 1.0;
    if (max_width > 0) scale = std::min(scale, static_cast<double>(max_width) / source.width);
    if (max_height > 0) scale = std::min(scale, static_cast<double>(max_height) / source.height);
    if (scale >= 1.0) return source;
    return {std::max(1, static_cast<int>(std::lround(source.width * scale))),
            std::max(1, static_cast<int>(std::lround(source.height * scale)))};
}

Result<Preprocessor> Preprocessor::create(const config::PipelineSettings& settings,
                                          cv::Size source_size) {
    Preprocessor p;
    p.settings_ = settings;
    p.source_size_ = source_size;
    p.size_ = working_size(source_size, settings.max_width, settings.max_height);

    const auto& object = settings.object_field;
    if (!object.ignore_mask.empty()) {
        auto mask = load_grey(object.ignore_mask, "/pipeline/object_field/ignore_mask", p.size_);
        if (!mask) return mask.error();
        cv::threshold(*mask, p.ignore_, 0, 255, cv::THRESH_BINARY);
    }
    if (object.reference == config::ReferenceMode::image) {
        auto ref =
            load_grey(object.reference_image, "/pipeline/object_field/reference_image", p.size_);
        if (!ref) return ref.error();
        // The reference gets the same presmoothing as the frames it is compared with.
        if (settings.presmooth_sigma > 0.0f) {
            cv::GaussianBlur(*ref, *ref, {0, 0}, settings.presmooth_sigma);
        }
        ref->convertTo(p.reference_, CV_32F);
    }
    return p;
}

PreparedFramePtr Preprocessor::process(Frame frame) {
    VVR_CHECK(frame.colour.size() == source_size_, "frame size differs from the source's");
    auto out = std::make_shared<PreparedFrame>();
    if (size_ != source_size_) {
        // INTER_AREA averages, so downscaling does not alias fine texture.
        cv::Mat colour;
        cv::Mat grey;
        cv::resize(frame.colour, colour, size_, 0, 0, cv::INTER_AREA);
        cv::resize(frame.grey, grey, size_, 0, 0, cv::INTER_AREA);
        frame.colour = colour;
        frame.grey = grey;
    }
    if (settings_.presmooth_sigma > 0.0f) {
        cv::GaussianBlur(frame.grey, out->smoothed, {0, 0}, settings_.presmooth_sigma, 0,
                         cv::BORDER_REPLICATE);
    } else {
        out->smoothed = frame.grey;
    }

    // Object field (SPEC §2): |I − R|.
    const auto& object = settings_.object_field;
    if (reference_.empty()) out->smoothed.convertTo(reference_, CV_32F);
    out->smoothed.convertTo(scratch_, CV_32F);
    cv::Mat diff;
    cv::absdiff(scratch_, reference_, diff);
    diff.convertTo(out->object, CV_8U);
    if (object.reference == config::ReferenceMode::running_average) {
        // R += rate · (I − R): a background model that forgets slowly, so a
        // parked car becomes background while a walking person does not.
        cv::accumulateWeighted(scratch_, reference_, object.adapt_rate);
    }
    if (!ignore_.empty()) out->object.setTo(0, ignore_);

    out->flow_input =
        settings_.flow.input == config::FlowInput::object ? out->object : out->smoothed;
    out->frame = std::make_shared<const Frame>(std::move(frame));
    return out;
}

}  // namespace vvr::pipeline
