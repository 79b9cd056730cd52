#include "command_support.hpp"

#include <cstdio>

#include <spdlog/spdlog.h>
#include <opencv2/imgcodecs.hpp>

#include "vvr/config/config.hpp"

namespace vvr::app {

int exit_code(const Error& error) { return error.kind == ErrorKind::usage ? 2 : 1; }

Result<config::VvrConfig> load_config(const std::string& path) {
    if (path.empty()) return config::VvrConfig{};
    return config::load_config_file(path);
}

Result<cv::Size> parse_image_size(const std::string& text) {
    int w = 0;
    int h = 0;
    char tail = 0;
    if (std::sscanf(text.c_str(), "%dx%d%c", &w, &h, &tail) != 2 || w < 16 || h < 16 || w > 8192 ||
        h > 8192) {
        return usage_error("--size " + text + ": expected WxH with 16 <= W, H <= 8192");
    }
    return cv::Size(w, h);
}

Result<render::EglContext> make_context(const std::string& platform) {
    auto p = render::parse_egl_platform(platform);
    if (!p) return p.error();
    render::EglOptions options;
    options.platform = *p;
    return render::EglContext::create(options);
}

int write_image(const std::string& path, const cv::Mat& image) {
    try {
        if (!cv::imwrite(path, image)) {
            spdlog::error("{}: cannot write image", path);
            return 1;
        }
    } catch (const cv::Exception& e) {
        spdlog::error("{}: {}", path, e.what());
        return 1;
    }
    return 0;
}

Result<std::unique_ptr<pipeline::Pipeline>> open_pipeline(
    const std::string& input, const config::InputSettings& settings,
    const pipeline::PipelineOptions& options) {
    auto source = pipeline::open_source(input, settings);
    if (!source) return source.error();
    return pipeline::Pipeline::create(std::move(source).value(), options);
}

}  // namespace vvr::app
