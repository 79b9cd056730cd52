// Frame pairs with exact flow, for scoring optical flow (tests, benchmarks).

#include <cmath>

#include <opencv2/imgproc.hpp>

#include "vvr/pipeline/synthetic.hpp"

namespace vvr::pipeline {

FlowPair scene_flow_pair(const SyntheticScene& scene, std::int64_t t) {
    FlowPair p;
    cv::Mat bgr;
    scene.render(t, bgr);
    cv::cvtColor(bgr, p.prev, cv::COLOR_BGR2GRAY);
    scene.render(t + 1, bgr);
    cv::cvtColor(bgr, p.next, cv::COLOR_BGR2GRAY);
    scene.true_flow(t, p.truth);
    scene.valid_mask(t, p.valid);
    return p;
}

FlowPair warped_texture_pair(cv::Size size, double amplitude, std::uint64_t seed) {
    cv::RNG rng(seed);
    const double scale = size.width / 384.0;

    // 1/f-like: octaves of blurred noise, coarser ones stronger.
    cv::Mat texture = cv::Mat::zeros(size, CV_32F);
    cv::Scalar mean;
    cv::Scalar sd;
    for (int octave = 0; octave < 6; ++octave) {
        cv::Mat n(size, CV_32F);
        rng.fill(n, cv::RNG::NORMAL, 0.0, 1.0);
        cv::GaussianBlur(n, n, {0, 0}, scale * std::pow(2.0, octave), 0, cv::BORDER_REFLECT);
        cv::meanStdDev(n, mean, sd);
        texture += n * (std::pow(1.6, octave) / sd[0]);
    }
    cv::meanStdDev(texture, mean, sd);
    texture = (texture - mean[0]) * (25.0 / sd[0]);

    // Soft-edged patches: the edges real scenes have and blurred noise lacks.
    cv::Mat patches = cv::Mat::zeros(size, CV_32F);
    for (int i = 0; i < 25; ++i) {
        const cv::Point c(rng.uniform(0, size.width), rng.uniform(0, size.height));
        const int r = rng.uniform(8, std::max(9, size.width / 8));
        const float v = rng.uniform(-50.f, 50.f);
        if (i % 2) {
            cv::circle(patches, c, r, v, cv::FILLED, cv::LINE_AA);
        } else {
            cv::rectangle(patches, cv::Rect(c.x - r, c.y - r / 2, 2 * r, r), v, cv::FILLED);
        }
    }
    cv::GaussianBlur(patches, patches, {0, 0}, scale);
    texture += patches + 128.0;

    // A smooth field w; prev samples T at p + w(p), so prev's pixel p is at
    // p + w(p) in next.
    FlowPair p;
    p.truth.create(size, CV_32FC2);
    cv::Mat map(size, CV_32FC2);
    for (int y = 0; y < size.height; ++y) {
        for (int x = 0; x < size.width; ++x) {
            const double X = (x - size.width / 2.0) / size.width;
            const double Y = (y - size.height / 2.0) / size.height;
            const double u = amplitude * (0.6 * std::sin(2 * CV_PI * (0.7 * X + 0.3 * Y) + 0.4) +
                                          0.4 * std::cos(2 * CV_PI * 1.3 * Y));
            const double v = amplitude * (0.5 * std::cos(2 * CV_PI * (0.5 * X - 0.8 * Y) + 1.1) +
                                          0.5 * std::sin(2 * CV_PI * 1.1 * X));
            p.truth.at<cv::Vec2f>(y, x) = {static_cast<float>(u), static_cast<float>(v)};
            map.at<cv::Vec2f>(y, x) = {static_cast<float>(x + u), static_cast<float>(y + v)};
        }
    }
    cv::Mat warped;
    cv::remap(texture, warped, map, cv::noArray(), cv::INTER_CUBIC, cv::BORDER_REFLECT);
    warped.convertTo(p.prev, CV_8U);
    texture.convertTo(p.next, CV_8U);

    // Valid: away from the border, and the target inside the image.
    p.valid = cv::Mat::zeros(size, CV_8U);
    const int margin = static_cast<int>(std::ceil(amplitude)) + 4;
    for (int y = margin; y < size.height - margin; ++y) {
        for (int x = margin; x < size.width - margin; ++x) {
            const auto f = p.truth.at<cv::Vec2f>(y, x);
            if (x + f[0] >= 2 && x + f[0] <= size.width - 3 && y + f[1] >= 2 &&
                y + f[1] <= size.height - 3) {
                p.valid.at<std::uint8_t>(y, x) = 255;
            }
        }
    }
    return p;
}

}  // namespace vvr::pipeline
