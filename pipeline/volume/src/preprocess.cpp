#include "vvr/pipeline/volume/preprocess.hpp"

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

namespace vvr::pipeline {

cv::Size working_size(cv::Size source, int max_width, int max_height) {
    double scale = 1.0;
    if (max_width > 0) scale = std::min(scale, static_cast<double>(max_width) / source.width);
    if (max_height > 0) scale = std::min(scale, static_cast<double>(max_height) / source.height);
    if (scale >= 1.0) return source;
    return {std::max(1, static_cast<int>(std::lround(source.width * scale))),
            std::max(1, static_cast<int>(std::lround(source.height * scale)))};
}

Result<Preprocessor> Preprocessor::create(const config::PipelineSettings& settings,
                                          cv::Size source_size, double fps) {
    Preprocessor p;
    p.settings_ = settings;
    p.source_size_ = source_size;
    p.size_ = working_size(source_size, settings.max_width, settings.max_height);

    auto object_field =
        ObjectField::create(settings.object_field, settings.presmooth_sigma, p.size_, fps);
    if (!object_field) return object_field.error();
    p.object_field_ = std::move(object_field).value();
    return p;
}

PreparedFramePtr Preprocessor::process(Frame frame) {
    PreparedFramePtr prepared = prepare(std::move(frame));
    ObjectMasks masks = object_fields(*prepared);
    auto out = std::make_shared<PreparedFrame>(*prepared);
    out->moving = std::move(masks.moving);
    out->stationary = std::move(masks.stationary);
    if (flow_needs_fields()) cv::max(out->moving, out->stationary, out->flow_input);
    return out;
}

ObjectMasks Preprocessor::object_fields(const PreparedFrame& prepared) {
    return object_field_->update(prepared.smoothed, prepared.frame->colour);  // SPEC §2
}

PreparedFramePtr Preprocessor::prepare(Frame frame) {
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
    out->flow_input = out->smoothed;
    out->frame = std::make_shared<const Frame>(std::move(frame));
    return out;
}

}  // namespace vvr::pipeline
