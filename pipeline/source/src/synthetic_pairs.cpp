// Frame pairs with exact flow, for scoring optical flow (tests, benchmarks).

#include <algorithm>
#include <cmath>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "vvr/pipeline/source/synthetic.hpp"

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

namespace {

// The smooth field of warped_texture_pair at pixel (x, y), up to about `amplitude`.
cv::Vec2f smooth_field(cv::Size size, double amplitude, int x, int y) {
    const double X = (x - size.width / 2.0) / size.width;
    const double Y = (y - size.height / 2.0) / size.height;
    const double u = amplitude * (0.6 * std::sin(2 * CV_PI * (0.7 * X + 0.3 * Y) + 0.4) +
                                  0.4 * std::cos(2 * CV_PI * 1.3 * Y));
    const double v = amplitude * (0.5 * std::cos(2 * CV_PI * (0.5 * X - 0.8 * Y) + 1.1) +
                                  0.5 * std::sin(2 * CV_PI * 1.1 * X));
    return {static_cast<float>(u), static_cast<float>(v)};
}

}  // namespace

cv::Mat natural_texture(cv::Size size, std::uint64_t seed) {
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
    return texture;
}

FlowPair warped_texture_pair(cv::Size size, double amplitude, std::uint64_t seed) {
    const cv::Mat texture = natural_texture(size, seed);

    // A smooth field w; prev samples T at p + w(p), so prev's pixel p is at
    // p + w(p) in next.
    FlowPair p;
    p.truth.create(size, CV_32FC2);
    cv::Mat map(size, CV_32FC2);
    for (int y = 0; y < size.height; ++y) {
        for (int x = 0; x < size.width; ++x) {
            const cv::Vec2f f = smooth_field(size, amplitude, x, y);
            p.truth.at<cv::Vec2f>(y, x) = f;
            map.at<cv::Vec2f>(y, x) = {static_cast<float>(x) + f[0], static_cast<float>(y) + f[1]};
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

namespace {

// A rigid object of layered_pair: a shape at frame t = 0, moving by `shift`
// and turning by `angle` about `centre` from t = 0 to t = 1.
struct Layer {
    cv::Point2d centre;
    cv::Point2d radii;  // ellipse radii, or half sides of a square
    bool square = false;
    cv::Point2d shift;
    double angle = 0.0;

    // Where the point p of frame 0 is at frame 1.
    cv::Point2d forward(cv::Point2d p) const {
        const double c = std::cos(angle), s = std::sin(angle);
        const cv::Point2d d = p - centre;
        return centre + shift + cv::Point2d(c * d.x - s * d.y, s * d.x + c * d.y);
    }
    // Where the point q of frame 1 was at frame 0.
    cv::Point2d backward(cv::Point2d q) const {
        const double c = std::cos(angle), s = std::sin(angle);
        const cv::Point2d d = q - centre - shift;
        return centre + cv::Point2d(c * d.x + s * d.y, -s * d.x + c * d.y);
    }
    // Coverage of the frame-0 point p: 1 inside, 0 outside, a ramp of about
    // one pixel across the outline (anti-aliasing).
    double alpha(cv::Point2d p) const {
        const cv::Point2d d = p - centre;
        double inside;  // signed distance to the outline, approximately, > 0 inside
        if (square) {
            inside = std::min(radii.x - std::abs(d.x), radii.y - std::abs(d.y));
        } else {
            const double r = std::hypot(d.x / radii.x, d.y / radii.y);
            inside = (1.0 - r) * std::min(radii.x, radii.y);
        }
        return std::clamp(inside + 0.5, 0.0, 1.0);
    }
};

cv::Mat as_float(const cv::Mat& m) {
    CV_Assert(m.type() == CV_8UC1 || m.type() == CV_32FC1);
    cv::Mat f;
    m.convertTo(f, CV_32F);
    return f;
}

}  // namespace

FlowPair layered_pair(const cv::Mat& background, const cv::Mat& foreground,
                      const LayeredPairParams& params) {
    CV_Assert(background.size() == foreground.size() && !background.empty());
    const cv::Size size = background.size();
    const cv::Mat bg = as_float(background);
    const cv::Mat fg = as_float(foreground);
    const double w = size.width;
    const double h = size.height;

    std::vector<Layer> layers;  // back to front, after the background
    {
        Layer e;
        e.centre = {params.ellipse_centre.x * w, params.ellipse_centre.y * h};
        e.radii = {params.ellipse_radii.x * w, params.ellipse_radii.y * h};
        e.shift = params.shift;
        e.angle = params.rotation;
        layers.push_back(e);
    }
    if (params.square_side > 0.0) {
        Layer s;
        s.square = true;
        s.centre = {params.square_centre.x * w, params.square_centre.y * h};
        s.radii = {params.square_side * w / 2, params.square_side * w / 2};
        s.shift = params.square_shift;
        layers.push_back(s);
    }

    // Frame 0: the background warped by the smooth field, the objects in place.
    // Frame 1: the background as it is, the objects sampled back at frame 0.
    cv::Mat bg_map(size, CV_32FC2);
    for (int y = 0; y < size.height; ++y) {
        for (int x = 0; x < size.width; ++x) {
            const cv::Vec2f f = smooth_field(size, params.amplitude, x, y);
            bg_map.at<cv::Vec2f>(y, x) = {static_cast<float>(x) + f[0],
                                          static_cast<float>(y) + f[1]};
        }
    }
    cv::Mat prev, next = bg.clone();
    cv::remap(bg, prev, bg_map, cv::noArray(), cv::INTER_CUBIC, cv::BORDER_REFLECT);
    FlowPair p;
    p.truth.create(size, CV_32FC2);
    cv::Mat top(size, CV_32S, cv::Scalar(-1));  // topmost covering layer at frame 0, -1: background
    cv::Mat mixed = cv::Mat::zeros(size, CV_8U);
    for (int y = 0; y < size.height; ++y) {
        for (int x = 0; x < size.width; ++x) {
            p.truth.at<cv::Vec2f>(y, x) = smooth_field(size, params.amplitude, x, y);
        }
    }
    for (std::size_t k = 0; k < layers.size(); ++k) {
        const Layer& l = layers[k];
        cv::Mat map1(size, CV_32FC2);
        for (int y = 0; y < size.height; ++y) {
            for (int x = 0; x < size.width; ++x) {
                const cv::Point2d b = l.backward({static_cast<double>(x), static_cast<double>(y)});
                map1.at<cv::Vec2f>(y, x) = {static_cast<float>(b.x), static_cast<float>(b.y)};
            }
        }
        cv::Mat fg1;
        cv::remap(fg, fg1, map1, cv::noArray(), cv::INTER_CUBIC, cv::BORDER_REFLECT);
        for (int y = 0; y < size.height; ++y) {
            for (int x = 0; x < size.width; ++x) {
                const cv::Point2d q(x, y);
                const double a0 = l.alpha(q);
                const double a1 = l.alpha(l.backward(q));
                float& p0 = prev.at<float>(y, x);
                float& p1 = next.at<float>(y, x);
                p0 = static_cast<float>(a0 * fg.at<float>(y, x) + (1.0 - a0) * p0);
                p1 = static_cast<float>(a1 * fg1.at<float>(y, x) + (1.0 - a1) * p1);
                if (a0 > 0.0 && a0 < 1.0) mixed.at<std::uint8_t>(y, x) = 255;
                if (a0 >= 0.5) {
                    const cv::Point2d to = l.forward(q);
                    p.truth.at<cv::Vec2f>(y, x) = {static_cast<float>(to.x - x),
                                                   static_cast<float>(to.y - y)};
                    top.at<int>(y, x) = static_cast<int>(k);
                }
            }
        }
    }
    prev.convertTo(p.prev, CV_8U);
    next.convertTo(p.next, CV_8U);

    // Valid: not near an outline, not hidden in frame 1 by a layer above the
    // pixel's own, the target inside the frame, away from the border.
    cv::dilate(mixed, mixed, cv::Mat::ones(3, 3, CV_8U));
    double largest = params.amplitude;
    for (const Layer& l : layers) largest = std::max(largest, cv::norm(l.shift));
    const int margin = static_cast<int>(std::ceil(largest)) + 4;
    p.valid = cv::Mat::zeros(size, CV_8U);
    for (int y = margin; y < size.height - margin; ++y) {
        for (int x = margin; x < size.width - margin; ++x) {
            if (mixed.at<std::uint8_t>(y, x)) continue;
            const auto f = p.truth.at<cv::Vec2f>(y, x);
            const cv::Point2d to(x + f[0], y + f[1]);
            if (to.x < 2 || to.x > w - 3 || to.y < 2 || to.y > h - 3) continue;
            bool hidden = false;
            for (std::size_t k = static_cast<std::size_t>(top.at<int>(y, x) + 1);
                 k < layers.size() && !hidden; ++k) {
                // Any coverage, with a pixel of slack for the anti-aliased edge.
                hidden = layers[k].alpha(layers[k].backward(to)) > 0.0 ||
                         layers[k].alpha(layers[k].backward(to + cv::Point2d(1, 0))) > 0.0 ||
                         layers[k].alpha(layers[k].backward(to - cv::Point2d(1, 0))) > 0.0 ||
                         layers[k].alpha(layers[k].backward(to + cv::Point2d(0, 1))) > 0.0 ||
                         layers[k].alpha(layers[k].backward(to - cv::Point2d(0, 1))) > 0.0;
            }
            if (!hidden) p.valid.at<std::uint8_t>(y, x) = 255;
        }
    }
    return p;
}

FlowPair layered_texture_pair(cv::Size size, const LayeredPairParams& params, std::uint64_t seed) {
    cv::Mat background = natural_texture(size, seed);
    const cv::Mat foreground = natural_texture(size, seed + 1);
    // The top quarter almost flat: a faint vertical gradient and 5% of the texture.
    const int band = size.height / 4;
    for (int y = 0; y < size.height; ++y) {
        const double t = std::clamp((y - band) / (0.05 * size.height) + 0.5, 0.0, 1.0);
        const double detail = 0.05 + 0.95 * t;
        float* row = background.ptr<float>(y);
        for (int x = 0; x < size.width; ++x) {
            const double flat = 150.0 + 20.0 * y / size.height;
            row[x] = static_cast<float>(detail * row[x] + (1.0 - detail) * flat);
        }
    }
    return layered_pair(background, foreground, params);
}

FlowPair degraded(FlowPair pair, double noise, double gain, double bias, std::uint64_t seed) {
    cv::RNG rng(seed);
    for (cv::Mat* m : {&pair.prev, &pair.next}) {
        cv::Mat f;
        m->convertTo(f, CV_32F, m == &pair.next ? gain : 1.0, m == &pair.next ? bias : 0.0);
        if (noise > 0.0) {
            cv::Mat n(f.size(), CV_32F);
            rng.fill(n, cv::RNG::NORMAL, 0.0, noise);
            f += n;
        }
        *m = cv::Mat();  // the caller's frames may share the data
        f.convertTo(*m, CV_8U);
    }
    return pair;
}

}  // namespace vvr::pipeline
