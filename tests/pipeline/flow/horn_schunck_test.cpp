// The fast Horn–Schunck (SPEC §2) and the hs-pyramid building blocks against
// plain reference loops, for every instruction-set copy the CPU can run, odd
// sizes and one or two threads: hs against Horn and Schunck's equations (cube
// derivatives), the warped variant against central differences.

#include "vvr/pipeline/flow/horn_schunck.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "vvr/pipeline/flow/estimator.hpp"

namespace vvr::pipeline {
namespace {

// OpenCV's own thread pool (TBB here) is not instrumented for ThreadSanitizer
// and shows up as false races; our threads are what these tests exercise.
const bool kOpenCvSerial = (cv::setNumThreads(1), true);

// A smooth random texture, intensities 0..255.
cv::Mat texture(cv::Size size, int seed, double blur = 1.5) {
    cv::Mat noise(size, CV_32F);
    cv::RNG rng(static_cast<std::uint64_t>(seed));
    rng.fill(noise, cv::RNG::UNIFORM, 0.0, 255.0);
    cv::GaussianBlur(noise, noise, {0, 0}, blur, 0, cv::BORDER_REFLECT);
    cv::normalize(noise, noise, 10.0, 245.0, cv::NORM_MINMAX);
    return noise;
}

// `image` moved by (dx, dy) (bilinear, reflected border).
cv::Mat shifted(const cv::Mat& image, double dx, double dy) {
    cv::Mat m = (cv::Mat_<double>(2, 3) << 1, 0, dx, 0, 1, dy);
    cv::Mat out;
    cv::warpAffine(image, out, m, image.size(), cv::INTER_LINEAR, cv::BORDER_REFLECT);
    return out;
}

cv::Mat to_u8(const cv::Mat& f) {
    cv::Mat u8;
    f.convertTo(u8, CV_8U);
    return u8;
}

// Derivative planes (CV_64F) of a frame pair, and the iteration on them.
struct Derivatives {
    cv::Mat ex, ey, et;
};

// Horn and Schunck's estimate, their equations written out with E(i, j, k)
// the intensity at row i, column j of frame k (k: prev, k + 1: next) and
// replicated borders: each derivative is the mean of the four first
// differences along its axis in the cube of rows i, i+1, columns j, j+1 and
// both frames. It belongs to the cube's centre, stored at (i, j).
Derivatives cube_derivatives(const cv::Mat& prev, const cv::Mat& next) {
    const int w = prev.cols;
    const int h = prev.rows;
    cv::Mat frames[2];
    prev.convertTo(frames[0], CV_64F);
    next.convertTo(frames[1], CV_64F);
    auto e = [&](int i, int j, int k) {
        return frames[k].at<double>(std::min(i, h - 1), std::min(j, w - 1));
    };
    Derivatives d{cv::Mat(h, w, CV_64F), cv::Mat(h, w, CV_64F), cv::Mat(h, w, CV_64F)};
    for (int i = 0; i < h; ++i) {
        for (int j = 0; j < w; ++j) {
            d.ex.at<double>(i, j) =
                0.25 * (e(i, j + 1, 0) - e(i, j, 0) + e(i + 1, j + 1, 0) - e(i + 1, j, 0) +
                        e(i, j + 1, 1) - e(i, j, 1) + e(i + 1, j + 1, 1) - e(i + 1, j, 1));
            d.ey.at<double>(i, j) =
                0.25 * (e(i + 1, j, 0) - e(i, j, 0) + e(i + 1, j + 1, 0) - e(i, j + 1, 0) +
                        e(i + 1, j, 1) - e(i, j, 1) + e(i + 1, j + 1, 1) - e(i, j + 1, 1));
            d.et.at<double>(i, j) =
                0.25 * (e(i, j, 1) - e(i, j, 0) + e(i + 1, j, 1) - e(i + 1, j, 0) + e(i, j + 1, 1) -
                        e(i, j + 1, 0) + e(i + 1, j + 1, 1) - e(i + 1, j + 1, 0));
        }
    }
    return d;
}

// hs-pyramid's estimate at the pixel: central differences of the mean frame,
// I_t = next − prev, replicated borders.
Derivatives central_derivatives(const cv::Mat& prev, const cv::Mat& next) {
    const int w = prev.cols;
    const int h = prev.rows;
    cv::Mat p, n;
    prev.convertTo(p, CV_64F);
    next.convertTo(n, CV_64F);
    auto at = [&](const cv::Mat& m, int y, int x) {
        return m.at<double>(std::clamp(y, 0, h - 1), std::clamp(x, 0, w - 1));
    };
    Derivatives d{cv::Mat(h, w, CV_64F), cv::Mat(h, w, CV_64F), cv::Mat(h, w, CV_64F)};
    for (int y = 0; y < h; ++y) {
        for (int x = 0; x < w; ++x) {
            auto mean = [&](int yy, int xx) { return 0.5 * (at(p, yy, xx) + at(n, yy, xx)); };
            d.ex.at<double>(y, x) = 0.5 * (mean(y, x + 1) - mean(y, x - 1));
            d.ey.at<double>(y, x) = 0.5 * (mean(y + 1, x) - mean(y - 1, x));
            d.et.at<double>(y, x) = n.at<double>(y, x) - p.at<double>(y, x);
        }
    }
    return d;
}

// SPEC §2 written out directly, in double: Jacobi updates with the 1/6 and
// 1/12 weights and replicated borders. With `initial` the data term is
// linearised around it (I_t' = I_t − I_x u0 − I_y v0, no data term where
// p + w0(p) leaves the image) and the iteration starts from it.
cv::Mat naive_iteration(Derivatives d, float alpha2, int iterations, const cv::Mat& initial = {}) {
    const int w = d.ex.cols;
    const int h = d.ex.rows;
    auto at = [&](const cv::Mat& m, int y, int x) {
        return m.at<double>(std::clamp(y, 0, h - 1), std::clamp(x, 0, w - 1));
    };
    cv::Mat u = cv::Mat::zeros(h, w, CV_64F), v = cv::Mat::zeros(h, w, CV_64F);
    cv::Mat data = cv::Mat::ones(h, w, CV_64F);
    if (!initial.empty()) {
        for (int y = 0; y < h; ++y) {
            for (int x = 0; x < w; ++x) {
                const auto f = initial.at<cv::Vec2f>(y, x);
                u.at<double>(y, x) = f[0];
                v.at<double>(y, x) = f[1];
                d.et.at<double>(y, x) -=
                    d.ex.at<double>(y, x) * f[0] + d.ey.at<double>(y, x) * f[1];
                const double wx = x + static_cast<double>(f[0]);
                const double wy = y + static_cast<double>(f[1]);
                if (wx < 0 || wx > w - 1 || wy < 0 || wy > h - 1) data.at<double>(y, x) = 0.0;
            }
        }
    }
    for (int k = 0; k < iterations; ++k) {
        cv::Mat un(h, w, CV_64F), vn(h, w, CV_64F);
        for (int y = 0; y < h; ++y) {
            for (int x = 0; x < w; ++x) {
                auto avg = [&](const cv::Mat& m) {
                    return (at(m, y - 1, x) + at(m, y + 1, x) + at(m, y, x - 1) + at(m, y, x + 1)) /
                               6.0 +
                           (at(m, y - 1, x - 1) + at(m, y - 1, x + 1) + at(m, y + 1, x - 1) +
                            at(m, y + 1, x + 1)) /
                               12.0;
                };
                const double ub = avg(u);
                const double vb = avg(v);
                const double gx = d.ex.at<double>(y, x) * data.at<double>(y, x);
                const double gy = d.ey.at<double>(y, x) * data.at<double>(y, x);
                const double gt = d.et.at<double>(y, x) * data.at<double>(y, x);
                const double t = (gx * ub + gy * vb + gt) / (alpha2 + gx * gx + gy * gy);
                un.at<double>(y, x) = ub - gx * t;
                vn.at<double>(y, x) = vb - gy * t;
            }
        }
        u = un;
        v = vn;
    }
    cv::Mat out(h, w, CV_32FC2);
    for (int y = 0; y < h; ++y) {
        for (int x = 0; x < w; ++x) {
            out.at<cv::Vec2f>(y, x) = {static_cast<float>(u.at<double>(y, x)),
                                       static_cast<float>(v.at<double>(y, x))};
        }
    }
    return out;
}

// The paper's Horn–Schunck, the reference of horn_schunck() (hs).
cv::Mat naive_horn_schunck(const cv::Mat& prev, const cv::Mat& next, float alpha2, int iterations) {
    return naive_iteration(cube_derivatives(prev, next), alpha2, iterations);
}

// The reference of horn_schunck_warped() (hs-pyramid).
cv::Mat naive_warped(const cv::Mat& prev, const cv::Mat& next, float alpha2, int iterations,
                     const cv::Mat& initial) {
    return naive_iteration(central_derivatives(prev, next), alpha2, iterations, initial);
}

double max_abs_diff(const cv::Mat& a, const cv::Mat& b) { return cv::norm(a, b, cv::NORM_INF); }

std::vector<HsIsa> supported_isas() {
    std::vector<HsIsa> isas;
    for (HsIsa isa : {HsIsa::generic, HsIsa::avx2, HsIsa::avx512}) {
        if (hs_isa_supported(isa)) isas.push_back(isa);
    }
    return isas;
}

// Largest flow difference allowed against the reference: float against
// double over 60 iterations (SPEC §2 accuracy is a tenth of a pixel at best).
constexpr double kTolerance = 1e-4;

TEST(HornSchunckTest, BestIsaIsSupported) {
    EXPECT_TRUE(hs_isa_supported(hs_best_isa()));
    EXPECT_TRUE(hs_isa_supported(HsIsa::generic));
    EXPECT_STREQ(to_string(HsIsa::avx512), "avx512");
}

TEST(HornSchunckTest, MatchesNaiveLoopForOddSizesThreadsAndIsas) {
    const std::vector<cv::Size> sizes = {{1, 1}, {5, 3}, {17, 9}, {37, 23}, {100, 7}, {161, 97}};
    for (const cv::Size size : sizes) {
        const cv::Mat a = texture(size, size.width);
        const cv::Mat b = shifted(a, 0.6, -0.3);
        const cv::Mat a8 = to_u8(a), b8 = to_u8(b);
        const cv::Mat expected = naive_horn_schunck(a8, b8, 100.0f, 60);
        const cv::Mat expected_f = naive_horn_schunck(a, b, 100.0f, 60);
        for (const int threads : {1, 2}) {
            HornSchunckWorkspace ws(threads);
            for (const HsIsa isa : supported_isas()) {
                SCOPED_TRACE(std::to_string(size.width) + "x" + std::to_string(size.height) +
                             " threads=" + std::to_string(threads) + " isa=" + to_string(isa));
                HornSchunckParams params;
                params.isa = isa;
                cv::Mat flow;
                horn_schunck(a8, b8, flow, params, ws);
                ASSERT_EQ(flow.type(), CV_32FC2);
                ASSERT_EQ(flow.size(), size);
                EXPECT_LT(max_abs_diff(flow, expected), kTolerance);
                horn_schunck(a, b, flow, params, ws);
                EXPECT_LT(max_abs_diff(flow, expected_f), kTolerance);
            }
        }
    }
}

TEST(HornSchunckTest, MatchesNaiveLoopAtWorkingResolution) {
    const cv::Mat a = texture({384, 288}, 3);
    const cv::Mat a8 = to_u8(a), b8 = to_u8(shifted(a, 0.4, 0.7));
    const cv::Mat expected = naive_horn_schunck(a8, b8, 100.0f, 60);
    // The flow is non-trivial, so a wrong result cannot hide in the tolerance.
    EXPECT_GT(cv::norm(expected, cv::NORM_INF), 0.5);
    for (const int threads : {1, 2}) {
        HornSchunckWorkspace ws(threads);
        cv::Mat flow;
        horn_schunck(a8, b8, flow, {}, ws);
        EXPECT_LT(max_abs_diff(flow, expected), kTolerance) << "threads=" << threads;
    }
}

TEST(HornSchunckTest, OtherParametersAndReuse) {
    const cv::Mat a = texture({57, 41}, 5);
    const cv::Mat a8 = to_u8(a), b8 = to_u8(shifted(a, -0.8, 0.2));
    HornSchunckWorkspace ws(2);
    for (const int iterations : {0, 1, 2, 3, 7}) {
        for (const float alpha2 : {1.0f, 100.0f, 2500.0f}) {
            SCOPED_TRACE("iterations=" + std::to_string(iterations) +
                         " alpha2=" + std::to_string(alpha2));
            cv::Mat flow;
            horn_schunck(a8, b8, flow, {alpha2, iterations}, ws);
            EXPECT_LT(max_abs_diff(flow, naive_horn_schunck(a8, b8, alpha2, iterations)),
                      kTolerance);
        }
    }
    // A smaller frame after a larger one reuses the buffers.
    const cv::Mat small8 = a8(cv::Rect(3, 2, 20, 11)).clone();
    const cv::Mat small_next = b8(cv::Rect(3, 2, 20, 11)).clone();
    cv::Mat flow;
    horn_schunck(small8, small_next, flow, {}, ws);
    EXPECT_LT(max_abs_diff(flow, naive_horn_schunck(small8, small_next, 100.0f, 60)), kTolerance);
}

// Mean over the pixels of |a − b| (endpoint difference) and of |a|.
double mean_endpoint_difference(const cv::Mat& a, const cv::Mat& b) {
    cv::Mat d = a - b, mag;
    std::array<cv::Mat, 2> c;
    cv::split(d, c.data());
    cv::magnitude(c[0], c[1], mag);
    return cv::mean(mag)[0];
}
double mean_magnitude(const cv::Mat& flow) {
    return mean_endpoint_difference(flow, cv::Mat::zeros(flow.size(), flow.type()));
}

// `image` turned by `degrees` and scaled by `scale` about its centre.
cv::Mat rotated(const cv::Mat& image, double degrees, double scale = 1.0) {
    const cv::Point2f centre(0.5f * static_cast<float>(image.cols - 1),
                             0.5f * static_cast<float>(image.rows - 1));
    cv::Mat out;
    cv::warpAffine(image, out, cv::getRotationMatrix2D(centre, degrees, scale), image.size(),
                   cv::INTER_LINEAR, cv::BORDER_REFLECT);
    return out;
}

// hs as the pipeline runs it (the factory, /pipeline/flow/alpha2 and
// iterations at the paper's 100 and 60) against the paper written out: the
// mean endpoint difference stays within 1% of the reference's mean flow. The
// same iteration on central differences, hs' earlier estimate, is more than
// 1% away on every pair, so the check tells the two estimates apart.
TEST(HornSchunckTest, HsMatchesThePapersCubeDerivativesOnSyntheticPairs) {
    struct Pair {
        std::string name;
        cv::Mat prev, next;
    };
    const cv::Mat t = texture({120, 90}, 31, 2.0);
    const cv::Mat r = texture({97, 61}, 32, 2.0);
    const std::vector<Pair> pairs = {
        {"translation", to_u8(t), to_u8(shifted(t, 0.6, -0.3))},
        {"rotation", to_u8(r), to_u8(rotated(r, 1.2))},
        {"zoom", to_u8(t), to_u8(rotated(t, 0.0, 1.015))},
    };
    config::FlowSettings settings;
    settings.method = config::FlowMethod::hs;
    ASSERT_EQ(settings.alpha2, 100.0f);
    ASSERT_EQ(settings.iterations, 60);
    for (const Pair& p : pairs) {
        const cv::Mat reference =
            naive_horn_schunck(p.prev, p.next, settings.alpha2, settings.iterations);
        const double scale = mean_magnitude(reference);
        EXPECT_GT(scale, 0.3) << p.name;  // a real flow, not a vanishing one
        const cv::Mat central = naive_iteration(central_derivatives(p.prev, p.next),
                                                settings.alpha2, settings.iterations);
        const double central_difference = mean_endpoint_difference(central, reference);
        EXPECT_GT(central_difference, 0.01 * scale) << p.name;
        for (const int threads : {1, 2}) {
            settings.threads = threads;
            cv::Mat flow;
            make_flow_estimator(settings)->compute(p.prev, p.next, flow);
            ASSERT_EQ(flow.type(), CV_32FC2);
            ASSERT_EQ(flow.size(), p.prev.size());
            const double difference = mean_endpoint_difference(flow, reference);
            EXPECT_LE(difference, 0.01 * scale) << p.name << " threads=" << threads;
            std::printf(
                "[ hs vs paper ] %-11s threads=%d  mean |flow| %.4f px  difference %.2e px"
                " (%.4f%%; central differences: %.2f%%)\n",
                p.name.c_str(), threads, scale, difference, 100.0 * difference / scale,
                100.0 * central_difference / scale);
        }
    }
    // The reference itself measures the motion: the translation in the interior.
    const cv::Mat reference =
        naive_horn_schunck(pairs[0].prev, pairs[0].next, settings.alpha2, settings.iterations);
    const cv::Scalar mean = cv::mean(reference(cv::Rect(10, 10, 100, 70)));
    EXPECT_NEAR(mean[0], 0.6, 0.06);
    EXPECT_NEAR(mean[1], -0.3, 0.03);
}

// A smooth initial flow field, large enough to leave the image at the borders.
cv::Mat smooth_flow(cv::Size size, double amplitude) {
    cv::Mat flow(size, CV_32FC2);
    for (int y = 0; y < size.height; ++y) {
        for (int x = 0; x < size.width; ++x) {
            flow.at<cv::Vec2f>(y, x) = {
                static_cast<float>(amplitude * std::sin(0.05 * x + 0.3)),
                static_cast<float>(amplitude * std::cos(0.07 * y - 0.2 * std::sin(0.03 * x)))};
        }
    }
    return flow;
}

TEST(HornSchunckTest, WarpedVariantMatchesNaiveLoop) {
    for (const cv::Size size : {cv::Size(23, 19), cv::Size(96, 64)}) {
        const cv::Mat a = texture(size, 11);
        const cv::Mat b = texture(size, 12);  // stands in for next warped by the initial flow
        const cv::Mat initial = smooth_flow(size, 3.0);
        const cv::Mat expected = naive_warped(a, b, 30.0f, 25, initial);
        for (const int threads : {1, 2}) {
            HornSchunckWorkspace ws(threads);
            for (const HsIsa isa : supported_isas()) {
                SCOPED_TRACE(std::to_string(size.width) + " threads=" + std::to_string(threads) +
                             " isa=" + to_string(isa));
                HornSchunckParams params{30.0f, 25, isa};
                cv::Mat flow = initial.clone();
                horn_schunck_warped(a, b, flow, params, ws);
                EXPECT_LT(max_abs_diff(flow, expected), kTolerance);

                FlowPlanes planes;
                planes.from_interleaved(initial);
                horn_schunck_warped(a, b, planes, params, ws);
                planes.to_interleaved(flow);
                EXPECT_LT(max_abs_diff(flow, expected), kTolerance);
            }
            // One pass only (the initial flow is copied first) and none at all.
            for (const int iterations : {0, 1, 2}) {
                FlowPlanes planes;
                planes.from_interleaved(initial);
                horn_schunck_warped(a, b, planes, {30.0f, iterations}, ws);
                cv::Mat flow;
                planes.to_interleaved(flow);
                EXPECT_LT(max_abs_diff(flow, naive_warped(a, b, 30.0f, iterations, initial)),
                          kTolerance);
            }
        }
    }
}

// The weighted variant (hs-pyramid) written out directly, in double: the data
// term of naive_warped linearised around `initial`, made robust by the
// Charbonnier factor of the residual next − prev (eps > 0), and the smoothness
// term over the four edge neighbours with the given edge weights.
cv::Mat naive_weighted(const cv::Mat& prev, const cv::Mat& next, float alpha2, int iterations,
                       const cv::Mat& initial, const cv::Mat& right, const cv::Mat& down,
                       float eps) {
    const int w = prev.cols;
    const int h = prev.rows;
    auto at = [&](const cv::Mat& m, int y, int x) {
        return static_cast<double>(m.at<float>(std::clamp(y, 0, h - 1), std::clamp(x, 0, w - 1)));
    };
    cv::Mat ix(h, w, CV_64F), iy(h, w, CV_64F), it(h, w, CV_64F), lambda(h, w, CV_64F);
    cv::Mat u(h, w, CV_64F), v(h, w, CV_64F);
    for (int y = 0; y < h; ++y) {
        for (int x = 0; x < w; ++x) {
            auto mean = [&](int yy, int xx) { return 0.5 * (at(prev, yy, xx) + at(next, yy, xx)); };
            const double gx = 0.5 * (mean(y, x + 1) - mean(y, x - 1));
            const double gy = 0.5 * (mean(y + 1, x) - mean(y - 1, x));
            const double r = at(next, y, x) - at(prev, y, x);
            const auto f = initial.at<cv::Vec2f>(y, x);
            u.at<double>(y, x) = f[0];
            v.at<double>(y, x) = f[1];
            const double wx = x + static_cast<double>(f[0]);
            const double wy = y + static_cast<double>(f[1]);
            const double data = (wx < 0 || wx > w - 1 || wy < 0 || wy > h - 1) ? 0.0 : 1.0;
            ix.at<double>(y, x) = gx * data;
            iy.at<double>(y, x) = gy * data;
            it.at<double>(y, x) = (r - gx * f[0] - gy * f[1]) * data;
            double sum = 0.0;
            if (x + 1 < w) sum += right.at<float>(y, x);
            if (x > 0) sum += right.at<float>(y, x - 1);
            if (y + 1 < h) sum += down.at<float>(y, x);
            if (y > 0) sum += down.at<float>(y - 1, x);
            const double psi = eps > 0.0f ? std::sqrt(r * r + double{eps} * eps) / eps : 1.0;
            lambda.at<double>(y, x) = alpha2 * sum / 4.0 * psi;
        }
    }
    for (int k = 0; k < iterations; ++k) {
        cv::Mat un(h, w, CV_64F), vn(h, w, CV_64F);
        for (int y = 0; y < h; ++y) {
            for (int x = 0; x < w; ++x) {
                double su = 0.0, sv = 0.0, sw = 0.0;
                auto add = [&](double weight, int yy, int xx) {
                    su += weight * u.at<double>(yy, xx);
                    sv += weight * v.at<double>(yy, xx);
                    sw += weight;
                };
                if (x + 1 < w) add(right.at<float>(y, x), y, x + 1);
                if (x > 0) add(right.at<float>(y, x - 1), y, x - 1);
                if (y + 1 < h) add(down.at<float>(y, x), y + 1, x);
                if (y > 0) add(down.at<float>(y - 1, x), y - 1, x);
                const double ub = sw > 0.0 ? su / sw : 0.0;
                const double vb = sw > 0.0 ? sv / sw : 0.0;
                const double gx = ix.at<double>(y, x), gy = iy.at<double>(y, x);
                const double t = (gx * ub + gy * vb + it.at<double>(y, x)) /
                                 (lambda.at<double>(y, x) + gx * gx + gy * gy);
                un.at<double>(y, x) = ub - gx * t;
                vn.at<double>(y, x) = vb - gy * t;
            }
        }
        u = un;
        v = vn;
    }
    cv::Mat out(h, w, CV_32FC2);
    for (int y = 0; y < h; ++y) {
        for (int x = 0; x < w; ++x) {
            out.at<cv::Vec2f>(y, x) = {static_cast<float>(u.at<double>(y, x)),
                                       static_cast<float>(v.at<double>(y, x))};
        }
    }
    return out;
}

TEST(HornSchunckTest, WeightedRobustVariantMatchesNaiveLoop) {
    for (const cv::Size size : {cv::Size(1, 1), cv::Size(23, 19), cv::Size(96, 64)}) {
        const cv::Mat a = texture(size, 13);
        const cv::Mat b = texture(size, 14);
        const cv::Mat initial = smooth_flow(size, 3.0);
        // Edge weights in [0.05, 1], none across the last column and row.
        FlowPlanes weights;
        weights.create(size);
        cv::RNG rng(6);
        rng.fill(weights.u(), cv::RNG::UNIFORM, 0.05, 1.0);
        rng.fill(weights.v(), cv::RNG::UNIFORM, 0.05, 1.0);
        weights.u().col(size.width - 1).setTo(0.0f);
        weights.v().row(size.height - 1).setTo(0.0f);
        for (const float eps : {0.0f, 4.0f}) {
            const cv::Mat expected =
                naive_weighted(a, b, 100.0f, 25, initial, weights.u(), weights.v(), eps);
            // Weights and robustness change the result (the test can tell).
            if (size.width > 1) {
                EXPECT_GT(max_abs_diff(expected, naive_warped(a, b, 100.0f, 25, initial)), 0.05);
            }
            const double scale = cv::norm(expected, cv::NORM_INF);
            for (const int threads : {1, 2}) {
                HornSchunckWorkspace ws(threads);
                for (const HsIsa isa : supported_isas()) {
                    SCOPED_TRACE(std::to_string(size.width) + " eps=" + std::to_string(eps) +
                                 " threads=" + std::to_string(threads) + " isa=" + to_string(isa));
                    HornSchunckParams params{100.0f, 25, isa};
                    params.robust_eps = eps;
                    FlowPlanes planes;
                    planes.from_interleaved(initial);
                    horn_schunck_warped(a, b, planes, params, ws, &weights);
                    cv::Mat flow;
                    planes.to_interleaved(flow);
                    // AVX2 and AVX-512 keep the fixed planes in half precision
                    // (11 significant bits): errors relative to the flow.
                    const double tolerance = isa == HsIsa::generic
                                                 ? kTolerance * std::max(1.0, scale)
                                                 : 3e-3 * scale + kTolerance;
                    EXPECT_LT(max_abs_diff(flow, expected), tolerance);
                }
            }
        }
    }
}

TEST(FlowPlanesTest, InterleavedRoundTrip) {
    const cv::Mat flow = smooth_flow({37, 5}, 2.0);
    FlowPlanes planes;
    planes.from_interleaved(flow);
    EXPECT_EQ(planes.size(), flow.size());
    EXPECT_EQ(planes.u().step % 64, 0u);
    EXPECT_EQ(reinterpret_cast<std::uintptr_t>(planes.u().data) % 64, 0u);
    EXPECT_FLOAT_EQ(planes.v().at<float>(4, 36), flow.at<cv::Vec2f>(4, 36)[1]);
    cv::Mat back;
    planes.to_interleaved(back);
    EXPECT_EQ(max_abs_diff(back, flow), 0.0);
}

// --- hs-pyramid building blocks ---------------------------------------------

float bilinear_reference(const cv::Mat& img, double x, double y) {
    x = std::clamp(x, 0.0, img.cols - 1.0);
    y = std::clamp(y, 0.0, img.rows - 1.0);
    const int x0 = static_cast<int>(x), y0 = static_cast<int>(y);
    const int x1 = std::min(x0 + 1, img.cols - 1), y1 = std::min(y0 + 1, img.rows - 1);
    const double fx = x - x0, fy = y - y0;
    auto p = [&](int yy, int xx) { return static_cast<double>(img.at<float>(yy, xx)); };
    return static_cast<float>((1 - fy) * ((1 - fx) * p(y0, x0) + fx * p(y0, x1)) +
                              fy * ((1 - fx) * p(y1, x0) + fx * p(y1, x1)));
}

TEST(PyramidBlocksTest, WarpMatchesBilinearReference) {
    for (const cv::Size size :
         {cv::Size(1, 1), cv::Size(2, 3), cv::Size(45, 31), cv::Size(100, 40)}) {
        const cv::Mat img = texture(size, 21);
        // Smooth flow (the permute path) plus a few wild vectors (the gathers)
        // and some leaving the image (clamping).
        cv::Mat flow = smooth_flow(size, 2.5);
        cv::RNG rng(4);
        for (int i = 0; i < size.area() / 10; ++i) {
            flow.at<cv::Vec2f>(rng.uniform(0, size.height), rng.uniform(0, size.width)) = {
                rng.uniform(-40.f, 40.f), rng.uniform(-40.f, 40.f)};
        }
        FlowPlanes planes;
        planes.from_interleaved(flow);
        for (const int threads : {1, 2}) {
            HornSchunckWorkspace ws(threads);
            for (const HsIsa isa : supported_isas()) {
                SCOPED_TRACE(std::to_string(size.width) + " isa=" + to_string(isa));
                cv::Mat warped;
                warp_bilinear(img, planes, warped, ws, isa);
                ASSERT_EQ(warped.type(), CV_32FC1);
                double worst = 0.0;
                for (int y = 0; y < size.height; ++y) {
                    for (int x = 0; x < size.width; ++x) {
                        const auto f = flow.at<cv::Vec2f>(y, x);
                        const float e = bilinear_reference(img, x + static_cast<double>(f[0]),
                                                           y + static_cast<double>(f[1]));
                        worst = std::max(worst,
                                         std::abs(static_cast<double>(warped.at<float>(y, x) - e)));
                    }
                }
                EXPECT_LT(worst, 1e-3);  // grey levels 0..255
            }
        }
    }
}

TEST(PyramidBlocksTest, MedianMatchesReference) {
    for (const cv::Size size :
         {cv::Size(1, 1), cv::Size(4, 2), cv::Size(33, 17), cv::Size(70, 9)}) {
        cv::Mat flow(size, CV_32FC2);
        cv::RNG rng(9);
        rng.fill(flow, cv::RNG::UNIFORM, -5.0, 5.0);
        FlowPlanes in, out;
        in.from_interleaved(flow);
        std::array<cv::Mat, 2> channels;
        cv::split(flow, channels.data());
        for (const HsIsa isa : supported_isas()) {
            HornSchunckWorkspace ws(2);
            SCOPED_TRACE(std::to_string(size.width) + " isa=" + to_string(isa));
            // Aperture 3 is OpenCV's 3×3 median (replicated border as well).
            median_filter(in, out, 3, ws, isa);
            for (int c = 0; c < 2; ++c) {
                cv::Mat expected;
                cv::medianBlur(channels[static_cast<std::size_t>(c)], expected, 3);
                EXPECT_EQ(max_abs_diff(c == 0 ? out.u() : out.v(), expected), 0.0);
            }
            // Apertures 5 and up: the median of the nine samples at offsets
            // {-d, 0, d}², d = aperture / 2.
            for (const int aperture : {5, 11, 15}) {
                median_filter(in, out, aperture, ws, isa);
                const int d = aperture / 2;
                for (int y = 0; y < size.height; ++y) {
                    for (int x = 0; x < size.width; ++x) {
                        for (int c = 0; c < 2; ++c) {
                            std::vector<float> s;
                            for (int dy = -d; dy <= d; dy += d) {
                                for (int dx = -d; dx <= d; dx += d) {
                                    s.push_back(flow.at<cv::Vec2f>(
                                        std::clamp(y + dy, 0, size.height - 1),
                                        std::clamp(x + dx, 0, size.width - 1))[c]);
                                }
                            }
                            std::nth_element(s.begin(), s.begin() + 4, s.end());
                            const cv::Mat& plane = c == 0 ? out.u() : out.v();
                            ASSERT_EQ(plane.at<float>(y, x), s[4])
                                << x << "," << y << " aperture " << aperture;
                        }
                    }
                }
            }
        }
    }
}

TEST(PyramidBlocksTest, UpsampleFollowsPyrDownGeometry) {
    for (const cv::Size fine :
         {cv::Size(2, 2), cv::Size(9, 7), cv::Size(40, 30), cv::Size(77, 51)}) {
        const cv::Size coarse((fine.width + 1) / 2, (fine.height + 1) / 2);
        cv::Mat flow(coarse, CV_32FC2);
        cv::RNG rng(2);
        rng.fill(flow, cv::RNG::UNIFORM, -3.0, 3.0);
        FlowPlanes c, f;
        c.from_interleaved(flow);
        HornSchunckWorkspace ws(2);
        upsample_flow(c, fine, f, ws);
        ASSERT_EQ(f.size(), fine);
        // Coarse pixel i sits at fine pixel 2i; values double with the pixel size.
        double worst = 0.0;
        for (int y = 0; y < fine.height; ++y) {
            for (int x = 0; x < fine.width; ++x) {
                const double cx = std::min(x / 2.0, coarse.width - 1.0);
                const double cy = std::min(y / 2.0, coarse.height - 1.0);
                for (int ch = 0; ch < 2; ++ch) {
                    cv::Mat plane;
                    cv::extractChannel(flow, plane, ch);
                    const double e = 2.0 * bilinear_reference(plane, cx, cy);
                    const cv::Mat& got = ch == 0 ? f.u() : f.v();
                    worst = std::max(worst, std::abs(got.at<float>(y, x) - e));
                }
            }
        }
        EXPECT_LT(worst, 1e-5) << fine.width << "x" << fine.height;
    }
}

TEST(HsPyramidTest, ThreadsGiveIdenticalResults) {
    // Bands recompute their halos exactly, so the split cannot change a bit.
    const cv::Mat a = texture({200, 150}, 8, 2.0);
    const cv::Mat a8 = to_u8(a), b8 = to_u8(shifted(a, 3.3, -1.7));
    config::HsPyramidSettings settings;
    cv::Mat one, two;
    HsPyramid(settings, 1).compute(a8, b8, one);
    HsPyramid(settings, 2).compute(a8, b8, two);
    ASSERT_EQ(one.type(), CV_32FC2);
    EXPECT_EQ(max_abs_diff(one, two), 0.0);
    // Every kernel copy agrees closely. They differ in FMA contraction and in
    // the precision of the weighted iteration's fixed planes (half with AVX2
    // and AVX-512, float in the generic copy), which the median filters and
    // the robust weights can turn into a few larger local differences.
    for (const HsIsa isa : supported_isas()) {
        cv::Mat other;
        HsPyramid(settings, 2, isa).compute(a8, b8, other);
        cv::Mat diff = cv::abs(one - other);
        EXPECT_LT(cv::mean(diff.reshape(1))[0], 5e-3) << to_string(isa);
        EXPECT_LT(max_abs_diff(one, other), 0.5) << to_string(isa);
    }
}

TEST(HsPyramidTest, LevelsFollowSettings) {
    config::HsPyramidSettings s;
    EXPECT_EQ(HsPyramid(s, 1).levels_for({384, 288}), 5);  // 288, 144, 72, 36, 18
    s.min_size = 40;
    EXPECT_EQ(HsPyramid(s, 1).levels_for({384, 288}), 3);
    s.levels = 2;
    EXPECT_EQ(HsPyramid(s, 1).levels_for({384, 288}), 2);
    EXPECT_EQ(HsPyramid(s, 1).levels_for({20, 20}), 1);
}

}  // namespace
}  // namespace vvr::pipeline
