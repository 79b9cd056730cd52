#include "vvr/pipeline/analysis/object_field.hpp"

#include <string>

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

Result<ObjectField> ObjectField::create(const config::ObjectFieldSettings& settings,
                                        float presmooth_sigma, cv::Size size, double fps) {
    ObjectField field;
    field.settings_ = settings;
    field.size_ = size;
    if (!settings.ignore_mask.empty()) {
        auto mask = load_grey(settings.ignore_mask, "/pipeline/object_field/ignore_mask", size);
        if (!mask) return mask.error();
        cv::threshold(*mask, field.ignore_, 0, 255, cv::THRESH_BINARY);
    }
    if (settings.reference == config::ReferenceMode::image) {
        auto ref =
            load_grey(settings.reference_image, "/pipeline/object_field/reference_image", size);
        if (!ref) return ref.error();
        // The reference gets the same presmoothing as the frames it is compared with.
        if (presmooth_sigma > 0.0f) {
            cv::GaussianBlur(*ref, *ref, {0, 0}, presmooth_sigma);
        }
        ref->convertTo(field.reference_, CV_32F);
    }
    if (settings.reference == config::ReferenceMode::background) {
        auto model = BackgroundModel::create(settings, size, fps);
        if (!model) return model.error();
        field.background_ = std::move(model).value();
    } else {
        field.nothing_ = cv::Mat::zeros(size, CV_8UC1);
    }
    return field;
}

ObjectMasks ObjectField::update(const cv::Mat& smoothed, const cv::Mat& colour) {
    VVR_CHECK(smoothed.size() == size_ && smoothed.type() == CV_8UC1,
              "object field: frame size or type differs");
    if (background_) return background_->update(colour, smoothed, ignore_);
    if (reference_.empty()) smoothed.convertTo(reference_, CV_32F);
    smoothed.convertTo(scratch_, CV_32F);
    cv::Mat diff;
    cv::absdiff(scratch_, reference_, diff);
    cv::Mat object;
    diff.convertTo(object, CV_8U);
    if (settings_.reference == config::ReferenceMode::running_average) {
        // R += rate · (I − R): a background model that forgets slowly, so a
        // parked car becomes background while a walking person does not.
        cv::accumulateWeighted(scratch_, reference_, settings_.adapt_rate);
    }
    if (!ignore_.empty()) object.setTo(0, ignore_);
    // Frames are immutable once published, so they can share the zeros.
    return {object, nothing_};
}

}  // namespace vvr::pipeline
