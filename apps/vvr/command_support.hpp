#pragma once

// What the commands of `vvr` share: exit codes, the config, the EGL context
// and image output of the commands that render, and opening an input with its
// pipeline.

#include <memory>
#include <string>

#include <opencv2/core/mat.hpp>

#include "vvr/config/result.hpp"
#include "vvr/config/settings.hpp"
#include "vvr/pipeline/volume/pipeline.hpp"
#include "vvr/render/gl/egl_context.hpp"

namespace vvr::app {

// 2 for a usage or config error, 1 for any other.
int exit_code(const Error& error);

// Reads --config FILE, or the built-in defaults (the same as config/vvr.json).
Result<config::VvrConfig> load_config(const std::string& path);

// --size WxH, the EGL context for --egl, and writing the image (1 and a
// logged error when that fails).
Result<cv::Size> parse_image_size(const std::string& text);
Result<render::EglContext> make_context(const std::string& platform);
int write_image(const std::string& path, const cv::Mat& image);

// Opens `input` and the pipeline that reads it; the error is the source's or
// the pipeline's.
Result<std::unique_ptr<pipeline::Pipeline>> open_pipeline(const std::string& input,
                                                          const config::InputSettings& settings,
                                                          const pipeline::PipelineOptions& options);

}  // namespace vvr::app
