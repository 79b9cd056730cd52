// vvr flow: optical flow between two images, written as a Middlebury .flo file.

#include <spdlog/spdlog.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "command_support.hpp"
#include "commands.hpp"
#include "vvr/pipeline/flow/estimator.hpp"
#include "vvr/pipeline/flow/flow_io.hpp"

namespace vvr::app {
namespace {

Result<cv::Mat> read_grey(const std::string& path) {
    cv::Mat image;
    try {
        image = cv::imread(path, cv::IMREAD_GRAYSCALE);
    } catch (const cv::Exception& e) {
        return input_error(path + ": " + e.what());
    }
    if (image.empty()) return input_error(path + ": cannot read image (missing or not an image)");
    return image;
}

}  // namespace

int run_flow(const FlowArgs& args) {
    auto config = load_config(args.config_path);
    if (!config) {
        spdlog::error("{}", config.error().message);
        return exit_code(config.error());
    }
    config::FlowSettings flow = config->pipeline.flow;
    if (args.method) {
        auto method = pipeline::parse_flow_method(*args.method);
        if (!method) {
            spdlog::error("--method: {}", method.error().message);
            return 2;
        }
        flow.method = *method;
    }
    // --alpha2 and --iterations are hs' /pipeline/flow/alpha2 and /iterations.
    // hs-pyramid has keys of its own: the flags set its coarse levels'
    // /pipeline/flow/pyramid/alpha2 and /iterations (per warp); the finest
    // level keeps finest_alpha2 and finest_iterations from the config. The log
    // names the values in effect.
    const bool hs = flow.method == config::FlowMethod::hs;
    const bool pyramid = flow.method == config::FlowMethod::hs_pyramid;
    if ((args.alpha2 || args.iterations) && !hs && !pyramid) {
        spdlog::error(
            "--alpha2 and --iterations apply to hs (/pipeline/flow/alpha2, /iterations) and to "
            "the coarse levels of hs-pyramid (/pipeline/flow/pyramid/alpha2, /iterations), not {}",
            pipeline::to_string(flow.method));
        return 2;
    }
    if (args.alpha2) (hs ? flow.alpha2 : flow.pyramid.alpha2) = static_cast<float>(*args.alpha2);
    if (args.iterations) (hs ? flow.iterations : flow.pyramid.iterations) = *args.iterations;
    const char* const from_alpha2 = args.alpha2 ? " (--alpha2)" : "";
    const char* const from_iterations = args.iterations ? " (--iterations)" : "";
    if (hs) {
        spdlog::info("hs: α² {}{}, {} iterations{} (/pipeline/flow/alpha2, /iterations)",
                     flow.alpha2, from_alpha2, flow.iterations, from_iterations);
    } else if (pyramid) {
        spdlog::info(
            "hs-pyramid: coarse levels α² {}{}, {} iterations per warp{} (/pipeline/flow/pyramid/"
            "alpha2, /iterations); finest level α² {}, {} iterations (/pipeline/flow/pyramid/"
            "finest_alpha2, /finest_iterations, from the config only)",
            flow.pyramid.alpha2, from_alpha2, flow.pyramid.iterations, from_iterations,
            flow.pyramid.finest_alpha2, flow.pyramid.finest_iterations);
    }

    auto a = read_grey(args.frame_a);
    if (!a) {
        spdlog::error("{}", a.error().message);
        return 1;
    }
    auto b = read_grey(args.frame_b);
    if (!b) {
        spdlog::error("{}", b.error().message);
        return 1;
    }
    if (a->size() != b->size()) {
        spdlog::error("{}: size {}x{} differs from {}: {}x{}", args.frame_b, b->cols, b->rows,
                      args.frame_a, a->cols, a->rows);
        return 1;
    }
    const double sigma = args.presmooth.value_or(config->pipeline.presmooth_sigma);
    if (sigma > 0.0) {
        cv::GaussianBlur(*a, *a, {0, 0}, sigma, 0, cv::BORDER_REPLICATE);
        cv::GaussianBlur(*b, *b, {0, 0}, sigma, 0, cv::BORDER_REPLICATE);
    }
    cv::Mat field;
    pipeline::make_flow_estimator(flow)->compute(*a, *b, field);
    if (Status s = pipeline::write_flo(args.out, field); !s) {
        spdlog::error("{}", s.error().message);
        return 1;
    }
    spdlog::info("{}: {}x{} flow ({}) written", args.out, field.cols, field.rows,
                 pipeline::to_string(flow.method));
    return 0;
}

}  // namespace vvr::app
