// The synthetic scenes. Everything a frame needs that does not depend on t
// (textures, backgrounds, the story's key frames, the stage of every frame) is
// built in the constructor; render/true_flow/valid_mask only read it.
//
// Textures are sums of sinusoids evaluated at continuous coordinates, so a
// moved texture is exactly the texture at moved coordinates (no resampling):
// the flow ground truth holds to floating-point precision. Wavelengths stay
// well above 2 px, so sampling does not alias.

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <iterator>
#include <limits>
#include <numbers>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/core/hal/intrin.hpp>

#include "synthetic_scenes.hpp"

namespace vvr::pipeline::detail {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kInf = std::numeric_limits<double>::infinity();

// ---------------------------------------------------------------------------
// Random numbers: splitmix64, fully specified, so a seed gives the same scene
// on every platform and standard library (std distributions are not).

std::uint64_t mix64(std::uint64_t z) {
    z += 0x9e3779b97f4a7c15ULL;
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
}

// Independent streams per purpose: textures of each object, noise.
std::uint64_t derive(std::uint64_t seed, std::uint64_t salt) { return mix64(seed ^ mix64(salt)); }

class Rng {
  public:
    explicit Rng(std::uint64_t seed) : state_(seed) {}
    double uniform() { return static_cast<double>(next() >> 11) * 0x1.0p-53; }
    double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }

  private:
    std::uint64_t next() { return mix64(state_++); }
    std::uint64_t state_;
};

enum Salt : std::uint64_t {
    kSaltNoise = 1,
    kSaltBackground = 2,
    kSaltPattern = 3,
    kSaltFigure = 4,
    kSaltBox = 5,
    kSaltBag = 6,
    kSaltSuitcase = 7,
};

// ---------------------------------------------------------------------------
// Textures: amp * sin(kx x + ky y + phase).

struct Wave {
    double kx, ky, phase, amp;
};

// `count` waves, random orientation and phase, wavelengths log-uniform in
// [lambda_min, lambda_max] px, amplitude ∝ sqrt(wavelength) (coarse structure
// dominates but fine detail stays for gradients), scaled to the given RMS.
std::vector<Wave> make_waves(std::uint64_t seed, int count, double lambda_min, double lambda_max,
                             double rms) {
    Rng rng(seed);
    std::vector<Wave> waves;
    double power = 0.0;
    for (int i = 0; i < count; ++i) {
        const double theta = rng.uniform(0.0, kPi);
        const double lambda = lambda_min * std::pow(lambda_max / lambda_min, rng.uniform());
        const double k = 2.0 * kPi / lambda;
        const double amp = std::sqrt(lambda) * rng.uniform(0.5, 1.0);
        waves.push_back(
            {k * std::cos(theta), k * std::sin(theta), rng.uniform(0.0, 2.0 * kPi), amp});
        power += 0.5 * amp * amp;
    }
    const double scale = rms / std::sqrt(power);
    for (auto& w : waves) w.amp *= scale;
    return waves;
}

// out(y, x) = Σ waves at (x - ox, y - oy), out CV_32FC1 of the frame's size.
// Separable: sin(a + b) = sin a cos b + cos a sin b with a from the column and
// b from the row, so the per-pixel cost is two multiply-adds per wave. Rows are
// padded to whole SIMD vectors so that every pixel takes the same arithmetic
// path: a pattern shifted by whole pixels then gives bit-identical values.
void eval_waves(const std::vector<Wave>& waves, double ox, double oy, cv::Mat& out) {
    constexpr int lanes = cv::v_float32x4::nlanes;
    const int w = out.cols;
    const int h = out.rows;
    const int wp = (w + lanes - 1) / lanes * lanes;
    const std::size_t n = waves.size();
    // Column tables interleaved per wave: sin a, cos a; row tables: amp cos b, amp sin b.
    std::vector<float> cols(2 * n * wp, 0.0f), rows(2 * n * h), acc(wp);
    for (std::size_t k = 0; k < n; ++k) {
        for (int x = 0; x < w; ++x) {
            const double a = waves[k].kx * (x - ox);
            cols[(2 * k) * wp + x] = static_cast<float>(std::sin(a));
            cols[(2 * k + 1) * wp + x] = static_cast<float>(std::cos(a));
        }
        for (int y = 0; y < h; ++y) {
            const double b = waves[k].ky * (y - oy) + waves[k].phase;
            rows[y * 2 * n + 2 * k] = static_cast<float>(waves[k].amp * std::cos(b));
            rows[y * 2 * n + 2 * k + 1] = static_cast<float>(waves[k].amp * std::sin(b));
        }
    }
    for (int y = 0; y < h; ++y) {
        const float* r = &rows[y * 2 * n];
        for (int x = 0; x < wp; x += lanes) {
            cv::v_float32x4 sum = cv::v_setzero_f32();
            for (std::size_t j = 0; j < 2 * n; ++j) {
                sum = cv::v_fma(cv::v_load(&cols[j * wp + x]), cv::v_setall_f32(r[j]), sum);
            }
            cv::v_store(&acc[x], sum);
        }
        std::copy(acc.begin(), acc.begin() + w, out.ptr<float>(y));
    }
}

// ---------------------------------------------------------------------------
// Noise: a table of standard normal quantiles indexed by 16 random bits, so
// a frame's noise costs one hash per four pixels and depends on (seed, t,
// pixel) only.

const std::vector<float>& normal_table() {
    static const std::vector<float> table = [] {
        constexpr int n = 65536;
        std::vector<float> t(n);
        double z = 0.0;
        // Upper half by Newton on Φ(z) = p, each from the previous root (Φ is
        // concave there, so the iterates approach from below); lower half by
        // symmetry, which also makes the mean exactly zero.
        for (int i = n / 2; i < n; ++i) {
            const double p = (i + 0.5) / n;
            for (int it = 0; it < 20; ++it) {
                const double cdf = 0.5 * std::erfc(-z / std::numbers::sqrt2);
                const double pdf = std::exp(-0.5 * z * z) / std::sqrt(2.0 * kPi);
                const double step = (p - cdf) / pdf;
                z += step;
                if (std::abs(step) < 1e-12) break;
            }
            t[i] = static_cast<float>(z);
            t[n - 1 - i] = static_cast<float>(-z);
        }
        return t;
    }();
    return table;
}

void add_noise(cv::Mat& bgr, double sigma, std::uint64_t key) {
    if (sigma <= 0.0) return;
    const float* table = normal_table().data();
    const float s = static_cast<float>(sigma);
    for (int y = 0; y < bgr.rows; ++y) {
        std::uint8_t* p = bgr.ptr<std::uint8_t>(y);
        std::uint64_t r = 0;
        for (int x = 0; x < bgr.cols; ++x, p += 3) {
            const std::uint64_t i = static_cast<std::uint64_t>(y) * bgr.cols + x;
            if (x == 0 || (i & 3) == 0) r = mix64(key + (i >> 2) * 0x9e3779b97f4a7c15ULL);
            const int n = cvRound(s * table[(r >> (16 * (i & 3))) & 0xffff]);
            for (int c = 0; c < 3; ++c) p[c] = cv::saturate_cast<std::uint8_t>(p[c] + n);
        }
    }
}

std::uint64_t noise_key(std::uint64_t seed, std::int64_t t) {
    return mix64(derive(seed, kSaltNoise) + static_cast<std::uint64_t>(t));
}

// ---------------------------------------------------------------------------
// Rigid shapes.

// world = R(theta) * local + t. Pixel centres are at integer coordinates.
struct Rigid {
    double c = 1.0, s = 0.0, tx = 0.0, ty = 0.0;

    // Turned by theta about the local point `pivot`, which lands at `at`.
    static Rigid about(double theta, cv::Point2d pivot, cv::Point2d at) {
        Rigid r;
        r.c = std::cos(theta);
        r.s = std::sin(theta);
        r.tx = at.x - (r.c * pivot.x - r.s * pivot.y);
        r.ty = at.y - (r.s * pivot.x + r.c * pivot.y);
        return r;
    }
    cv::Point2d apply(cv::Point2d q) const {
        return {c * q.x - s * q.y + tx, s * q.x + c * q.y + ty};
    }
    cv::Point2d inverse(cv::Point2d p) const {
        const double dx = p.x - tx;
        const double dy = p.y - ty;
        return {c * dx + s * dy, -s * dx + c * dy};
    }
    bool same_rotation(const Rigid& o) const { return c == o.c && s == o.s; }
    bool operator==(const Rigid&) const = default;
};

struct RoundRect {
    double cx, cy, hx, hy, r;  // centre, half sizes, corner radius
};

struct Circle {
    double cx, cy, r;
};

double sd_round_rect(const RoundRect& b, double x, double y) {
    const double qx = std::abs(x - b.cx) - (b.hx - b.r);
    const double qy = std::abs(y - b.cy) - (b.hy - b.r);
    const double ox = std::max(qx, 0.0);
    const double oy = std::max(qy, 0.0);
    return std::sqrt(ox * ox + oy * oy) + std::min(std::max(qx, qy), 0.0) - b.r;
}

double sd_circle(const Circle& c, double x, double y) {
    return std::hypot(x - c.cx, y - c.cy) - c.r;
}

float clamp01(double v) { return static_cast<float>(std::clamp(v, 0.0, 1.0)); }

// Inclusive pixel range, clipped to the frame.
struct PixelRect {
    int x0, y0, x1, y1;
    bool empty() const { return x0 > x1 || y0 > y1; }
};

constexpr int kMaxSpriteWaves = 16;

// A rigid textured object: a rounded rectangle ("body") and/or a circle
// ("head") in local coordinates, coloured by zones and modulated by a texture
// in local coordinates, so it moves with the object. Edges are anti-aliased
// from the signed distance d: coverage = clamp(0.5 - d, 0, 1).
struct Sprite {
    std::optional<RoundRect> body;
    std::optional<Circle> head;
    cv::Vec3f head_colour, upper_colour, lower_colour, stripe_colour;  // BGR
    double split_y = 0.0;      // body zone: local y < split_y is upper
    double stripe_half = 0.0;  // > 0: a vertical stripe |x| < stripe_half
    std::vector<Wave> waves;   // texture: colour * (1 + Σ waves)

    double distance(double x, double y) const {
        const double db = body ? sd_round_rect(*body, x, y) : kInf;
        const double dh = head ? sd_circle(*head, x, y) : kInf;
        return std::min(db, dh);
    }

    // Local bounding box: x0, y0, x1, y1.
    std::array<double, 4> bounds() const {
        std::array<double, 4> b = {kInf, kInf, -kInf, -kInf};
        const auto add = [&b](double x0, double y0, double x1, double y1) {
            b = {std::min(b[0], x0), std::min(b[1], y0), std::max(b[2], x1), std::max(b[3], y1)};
        };
        if (body)
            add(body->cx - body->hx, body->cy - body->hy, body->cx + body->hx, body->cy + body->hy);
        if (head)
            add(head->cx - head->r, head->cy - head->r, head->cx + head->r, head->cy + head->r);
        return b;
    }

    // World bounding box of the shape at `pose`: x0, y0, x1, y1.
    std::array<double, 4> world_bounds(const Rigid& pose) const {
        const auto b = bounds();
        std::array<double, 4> w = {kInf, kInf, -kInf, -kInf};
        for (const double x : {b[0], b[2]}) {
            for (const double y : {b[1], b[3]}) {
                const cv::Point2d p = pose.apply({x, y});
                w = {std::min(w[0], p.x), std::min(w[1], p.y), std::max(w[2], p.x),
                     std::max(w[3], p.y)};
            }
        }
        return w;
    }

    // Columns of row y within `margin` of the shape's bounding circle, inside
    // `r`: skips the corners of a turned or round shape's bounding box.
    std::pair<int, int> row_span(const Rigid& pose, const PixelRect& r, int y,
                                 double margin) const {
        const auto b = bounds();
        const cv::Point2d c = pose.apply({0.5 * (b[0] + b[2]), 0.5 * (b[1] + b[3])});
        const double radius = 0.5 * std::hypot(b[2] - b[0], b[3] - b[1]) + margin;
        const double dy = y - c.y;
        if (std::abs(dy) > radius) return {r.x0, r.x0 - 1};
        const double half = std::sqrt(radius * radius - dy * dy);
        return {std::max(r.x0, static_cast<int>(std::floor(c.x - half))),
                std::min(r.x1, static_cast<int>(std::ceil(c.x + half)))};
    }

    PixelRect pixels(const Rigid& pose, double margin, cv::Size frame) const {
        const auto w = world_bounds(pose);
        return {std::max(0, static_cast<int>(std::floor(w[0] - margin))),
                std::max(0, static_cast<int>(std::floor(w[1] - margin))),
                std::min(frame.width - 1, static_cast<int>(std::ceil(w[2] + margin))),
                std::min(frame.height - 1, static_cast<int>(std::ceil(w[3] + margin)))};
    }

    // Some pixel of the frame is touched (coverage > 0).
    bool visible(const Rigid& pose, cv::Size frame) const {
        const PixelRect r = pixels(pose, 1.0, frame);
        for (int y = r.y0; y <= r.y1; ++y) {
            for (int x = r.x0; x <= r.x1; ++x) {
                const cv::Point2d q = pose.inverse({double(x), double(y)});
                if (distance(q.x, q.y) < 0.5) return true;
            }
        }
        return false;
    }

    // Part of the shape lies outside the image area [-0.5, size - 0.5].
    bool cut_by_border(const Rigid& pose, cv::Size frame) const {
        const auto w = world_bounds(pose);
        return w[0] < -0.5 || w[1] < -0.5 || w[2] > frame.width - 0.5 || w[3] > frame.height - 0.5;
    }

    // Largest displacement of a shape point from pose0 to pose1 (at a bounding
    // box corner: the displacement of a rigid motion is affine in the point).
    double max_displacement(const Rigid& pose0, const Rigid& pose1) const {
        const auto b = bounds();
        double m = 0.0;
        for (const double x : {b[0], b[2]}) {
            for (const double y : {b[1], b[3]}) {
                m = std::max(m, cv::norm(pose1.apply({x, y}) - pose0.apply({x, y})));
            }
        }
        return m;
    }

    void draw(const Rigid& pose, cv::Mat& bgr) const {
        const PixelRect r = pixels(pose, 1.0, bgr.size());
        if (r.empty()) return;
        const std::size_t n = std::min<std::size_t>(waves.size(), kMaxSpriteWaves);
        // Along a row the local coordinates advance by (c, -s) per pixel, so
        // each wave's phase advances by a constant: rotate a phasor instead of
        // calling sin per pixel.
        std::array<double, kMaxSpriteWaves> step_re{}, step_im{}, z_re{}, z_im{};
        for (std::size_t k = 0; k < n; ++k) {
            const double dphi = waves[k].kx * pose.c - waves[k].ky * pose.s;
            step_re[k] = std::cos(dphi);
            step_im[k] = std::sin(dphi);
        }
        for (int y = r.y0; y <= r.y1; ++y) {
            const auto [xa, xb] = row_span(pose, r, y, 1.0);
            const cv::Point2d q0 = pose.inverse({double(xa), double(y)});
            for (std::size_t k = 0; k < n; ++k) {
                const double phi = waves[k].kx * q0.x + waves[k].ky * q0.y + waves[k].phase;
                z_re[k] = std::cos(phi);
                z_im[k] = std::sin(phi);
            }
            std::uint8_t* px = bgr.ptr<std::uint8_t>(y) + 3 * xa;
            for (int i = 0; i <= xb - xa; ++i, px += 3) {
                const double qx = q0.x + i * pose.c;
                const double qy = q0.y - i * pose.s;
                const double db = body ? sd_round_rect(*body, qx, qy) : kInf;
                const double dh = head ? sd_circle(*head, qx, qy) : kInf;
                const double d = std::min(db, dh);
                if (d < 0.5) {
                    double tex = 0.0;
                    for (std::size_t k = 0; k < n; ++k) tex += waves[k].amp * z_im[k];
                    cv::Vec3f colour = upper_colour;
                    if (body) {
                        // Zone edges ramp over 2 px so that they do not alias either.
                        colour +=
                            (lower_colour - upper_colour) * clamp01(0.5 + 0.5 * (qy - split_y));
                        if (stripe_half > 0.0) {
                            colour += (stripe_colour - colour) *
                                      clamp01(0.5 + 0.5 * (stripe_half - std::abs(qx)));
                        }
                    }
                    if (head) {
                        const float wh = body ? clamp01(0.5 + 0.5 * (db - dh)) : 1.0f;
                        colour += (head_colour - colour) * wh;
                    }
                    const float f = static_cast<float>(std::clamp(1.0 + tex, 0.15, 1.85));
                    const float cov = clamp01(0.5 - d);
                    for (int c = 0; c < 3; ++c) {
                        const float v = px[c] + (colour[c] * f - px[c]) * cov;
                        px[c] = cv::saturate_cast<std::uint8_t>(v);
                    }
                }
                for (std::size_t k = 0; k < n; ++k) {
                    const double re = z_re[k] * step_re[k] - z_im[k] * step_im[k];
                    z_im[k] = z_re[k] * step_im[k] + z_im[k] * step_re[k];
                    z_re[k] = re;
                }
            }
        }
    }

    // Calls f(x, y, q) for the pixels near the shape at `pose` (within `margin`
    // px of its bounding box and bounding circle), q the pixel centre in local
    // coordinates.
    template <typename F>
    void each_pixel(const Rigid& pose, double margin, cv::Size frame, F&& f) const {
        const PixelRect r = pixels(pose, margin, frame);
        for (int y = r.y0; y <= r.y1; ++y) {
            const auto [xa, xb] = row_span(pose, r, y, margin);
            for (int x = xa; x <= xb; ++x) f(x, y, pose.inverse({double(x), double(y)}));
        }
    }

    // Writes the motion pose0 -> pose1 into `flow` (CV_32FC2) where the shape
    // touches a pixel at pose0: exact zeros when it does not move, the exact
    // translation when it does not turn.
    void write_flow(const Rigid& pose0, const Rigid& pose1, cv::Mat& flow) const {
        const bool translation = pose0.same_rotation(pose1);
        const cv::Vec2f shift(static_cast<float>(pose1.tx - pose0.tx),
                              static_cast<float>(pose1.ty - pose0.ty));
        each_pixel(pose0, 1.0, flow.size(), [&](int x, int y, cv::Point2d q) {
            if (distance(q.x, q.y) >= 0.5) return;
            cv::Vec2f& f = flow.at<cv::Vec2f>(y, x);
            if (translation) {
                f = shift;
            } else {
                const cv::Point2d d = pose1.apply(q) - cv::Point2d(x, y);
                f = cv::Vec2f(static_cast<float>(d.x), static_cast<float>(d.y));
            }
        });
    }

    // Clears `mask` within `band` px of the outline.
    void clear_outline(const Rigid& pose, double band, cv::Mat& mask) const {
        each_pixel(pose, band + 1.0, mask.size(), [&](int x, int y, cv::Point2d q) {
            if (std::abs(distance(q.x, q.y)) < band) mask.at<std::uint8_t>(y, x) = 0;
        });
    }

    // Sets `mask` (CV_8UC1) to `value` where the shape covers at least half of
    // a pixel: d <= 0, as draw's coverage is 0.5 - d.
    void fill(const Rigid& pose, std::uint8_t value, cv::Mat& mask) const {
        each_pixel(pose, 1.0, mask.size(), [&](int x, int y, cv::Point2d q) {
            if (distance(q.x, q.y) <= 0.0) mask.at<std::uint8_t>(y, x) = value;
        });
    }
};

void check_frame(std::int64_t t, std::int64_t frames) {
    VVR_CHECK(t >= 0 && t < frames, "frame index out of range");
}

// Valid pixels: all but a border of `border` px.
void border_mask(cv::Size size, int border, cv::Mat& mask) {
    mask.create(size, CV_8UC1);
    mask.setTo(0);
    const cv::Rect inner(border, border, size.width - 2 * border, size.height - 2 * border);
    if (inner.width > 0 && inner.height > 0) mask(inner).setTo(255);
}

// ---------------------------------------------------------------------------
// translate

class TranslateScene final : public SyntheticScene {
  public:
    TranslateScene(const SceneParams& params, double vx, double vy) : vx_(vx), vy_(vy) {
        params_ = params;
        frame_count_ = std::llround(params.seconds * params.fps);
        waves_ = make_waves(derive(params.seed, kSaltPattern), 24, 6.0, 96.0, 30.0);
    }

    std::string_view name() const override { return "translate"; }

    void render(std::int64_t t, cv::Mat& bgr) const override {
        check_frame(t, frame_count_);
        draw(t, bgr);
        add_noise(bgr, params_.noise, noise_key(params_.seed, t));
    }

    void render_empty(cv::Mat& bgr) const override { draw(0, bgr); }

    void true_flow(std::int64_t t, cv::Mat& flow) const override {
        check_frame(t, frame_count_);
        flow.create(params_.height, params_.width, CV_32FC2);
        const bool moves = t + 1 < frame_count_;
        flow.setTo(moves ? cv::Scalar(vx_, vy_) : cv::Scalar(0, 0));
    }

    void valid_mask(std::int64_t t, cv::Mat& mask) const override {
        check_frame(t, frame_count_);
        const int speed = static_cast<int>(std::ceil(std::max(std::abs(vx_), std::abs(vy_))));
        border_mask({params_.width, params_.height}, 4 + speed, mask);
    }

    Stage stage(std::int64_t t) const override {
        check_frame(t, frame_count_);
        const bool moves = t + 1 < frame_count_ && (vx_ != 0.0 || vy_ != 0.0);
        return moves ? Stage::moving : Stage::still;
    }

  private:
    // The pattern at time t is the pattern at 0 moved by t (vx, vy).
    void draw(std::int64_t t, cv::Mat& bgr) const {
        cv::Mat lum(params_.height, params_.width, CV_32FC1);
        eval_waves(waves_, vx_ * static_cast<double>(t), vy_ * static_cast<double>(t), lum);
        bgr.create(params_.height, params_.width, CV_8UC3);
        for (int y = 0; y < lum.rows; ++y) {
            const float* l = lum.ptr<float>(y);
            std::uint8_t* p = bgr.ptr<std::uint8_t>(y);
            for (int x = 0; x < lum.cols; ++x, p += 3) {
                // Slightly tinted grey; the clamp at 4 σ from the mean almost never acts.
                const float g = std::clamp(128.0f + l[x], 0.0f, 255.0f);
                p[0] = cv::saturate_cast<std::uint8_t>(0.85f * g + 19.0f);
                p[1] = cv::saturate_cast<std::uint8_t>(g);
                p[2] = cv::saturate_cast<std::uint8_t>(0.92f * g + 10.0f);
            }
        }
    }

    double vx_, vy_;
    std::vector<Wave> waves_;
};

// A static textured background: base colour plus a texture of the given RMS.
cv::Mat textured_background(cv::Size size, std::uint64_t seed, cv::Vec3f base, double rms) {
    cv::Mat tex(size, CV_32FC1);
    eval_waves(make_waves(seed, 16, 6.0, 64.0, rms), 0.0, 0.0, tex);
    cv::Mat bgr(size, CV_8UC3);
    for (int y = 0; y < size.height; ++y) {
        const float* t = tex.ptr<float>(y);
        auto* p = bgr.ptr<cv::Vec3b>(y);
        for (int x = 0; x < size.width; ++x) {
            for (int c = 0; c < 3; ++c) p[x][c] = cv::saturate_cast<std::uint8_t>(base[c] + t[x]);
        }
    }
    return bgr;
}

// ---------------------------------------------------------------------------
// rotate

class RotateScene final : public SyntheticScene {
  public:
    RotateScene(const SceneParams& params, double omega, double radius) : omega_(omega) {
        params_ = params;
        frame_count_ = std::llround(params.seconds * params.fps);
        const cv::Size size(params.width, params.height);
        background_ =
            textured_background(size, derive(params.seed, kSaltBackground), {105, 112, 120}, 22.0);
        disc_.head = Circle{0.0, 0.0, radius};
        disc_.head_colour = disc_.upper_colour = {120, 132, 150};
        disc_.waves = make_waves(derive(params.seed, kSaltPattern), 12, 6.0, 48.0, 0.28);
        centre_ = {0.5 * (params.width - 1), 0.5 * (params.height - 1)};
        chord_ = 2.0 * radius * std::abs(std::sin(0.5 * omega));
    }

    std::string_view name() const override { return "rotate"; }

    void render(std::int64_t t, cv::Mat& bgr) const override {
        check_frame(t, frame_count_);
        background_.copyTo(bgr);
        disc_.draw(pose(t), bgr);
        add_noise(bgr, params_.noise, noise_key(params_.seed, t));
    }

    void render_empty(cv::Mat& bgr) const override { background_.copyTo(bgr); }

    void true_flow(std::int64_t t, cv::Mat& flow) const override {
        check_frame(t, frame_count_);
        flow.create(params_.height, params_.width, CV_32FC2);
        flow.setTo(cv::Scalar(0, 0));
        if (moves(t)) disc_.write_flow(pose(t), pose(t + 1), flow);
    }

    void valid_mask(std::int64_t t, cv::Mat& mask) const override {
        check_frame(t, frame_count_);
        border_mask(background_.size(), 4, mask);
        disc_.clear_outline(pose(t), 2.0 + (moves(t) ? chord_ : 0.0), mask);
    }

    Stage stage(std::int64_t t) const override {
        check_frame(t, frame_count_);
        return moves(t) ? Stage::moving : Stage::still;
    }

  private:
    bool moves(std::int64_t t) const { return t + 1 < frame_count_ && omega_ != 0.0; }
    Rigid pose(std::int64_t t) const {
        return Rigid::about(omega_ * static_cast<double>(t), {0.0, 0.0}, centre_);
    }

    double omega_;
    double chord_;  // displacement of the rim per frame
    cv::Point2d centre_;
    cv::Mat background_;
    Sprite disc_;
};

// ---------------------------------------------------------------------------
// Stories (left-box, fall, crowd-start, lights, left-bag): figures, each
// optionally with a box, posed at key frames and interpolated between them.

struct State {
    double theta = 0.0;  // figure's turn about its pivot (its front foot)
    cv::Point2d pivot;   // where the figure's pivot is
    cv::Point2d box;     // where the box's bottom centre is
    bool operator==(const State&) const = default;
};

enum class Ease { linear, fall };
enum class Leg { none, in, out };  // walking into or out of view

// A key frame; ease and leg describe the segment to the next key.
struct Key {
    std::int64_t frame;
    State state;
    Ease ease;
    Leg leg;
};

// A step of a story: a motion of fixed duration to `target`, or a pause whose
// length is its share of whatever time the motions leave.
struct Beat {
    bool move;
    State target;        // move
    double seconds;      // move: duration; pause: length at the default duration
    double min_seconds;  // pause
    Ease ease;
    Leg leg;
};

Beat pause(double nominal, double minimum) {
    return {false, {}, nominal, minimum, Ease::linear, Leg::none};
}
Beat move(State target, double seconds, Ease ease = Ease::linear, Leg leg = Leg::none) {
    return {true, target, seconds, 0.0, ease, leg};
}

// Lays the beats out on `frames` frames. Fails, giving the shortest duration
// that fits, when the motions and the pauses' minimums do not fit.
bool plan_story(const std::vector<Beat>& beats, State start, double fps, std::int64_t frames,
                std::vector<Key>& keys, double& min_seconds) {
    std::int64_t motion = 0;
    std::int64_t min_pause = 0;
    double weights = 0.0;
    std::vector<std::int64_t> length(beats.size());
    for (std::size_t i = 0; i < beats.size(); ++i) {
        if (beats[i].move) {
            length[i] = std::max<std::int64_t>(1, std::llround(beats[i].seconds * fps));
            motion += length[i];
        } else {
            length[i] = std::max<std::int64_t>(
                1, static_cast<std::int64_t>(std::ceil(beats[i].min_seconds * fps)));
            min_pause += length[i];
            weights += beats[i].seconds - beats[i].min_seconds;
        }
    }
    if (frames < motion + min_pause) {
        min_seconds = std::ceil(10.0 * (motion + min_pause) / fps) / 10.0;
        return false;
    }
    // Pauses get their minimum plus a share of the spare frames by weight
    // (nominal - minimum); the last pause takes the rounding remainder.
    const std::int64_t spare = frames - motion - min_pause;
    std::int64_t given = 0;
    std::size_t last_pause = 0;
    for (std::size_t i = 0; i < beats.size(); ++i) {
        if (beats[i].move) continue;
        const double w = (beats[i].seconds - beats[i].min_seconds) / weights;
        const auto extra = static_cast<std::int64_t>(std::floor(spare * w));
        length[i] += extra;
        given += extra;
        last_pause = i;
    }
    length[last_pause] += spare - given;

    keys.clear();
    std::int64_t frame = 0;
    State state = start;
    for (std::size_t i = 0; i < beats.size(); ++i) {
        keys.push_back({frame, state, beats[i].ease, beats[i].leg});
        frame += length[i];
        if (beats[i].move) state = beats[i].target;
    }
    keys.push_back({frame, state, Ease::linear, Leg::none});
    VVR_CHECK(frame == frames);
    return true;
}

// Proportions of the figure and the box, in units of the frame height.
struct Figure {
    double body_w = 0.11, body_h = 0.33, corner = 0.04, head_r = 0.045;
    double box_w = 0.10, box_h = 0.085;
    // Carried box's bottom centre from the feet: in front of the body and
    // narrower, so the figure, not the box, leads into view.
    double carry_dx = 0.0, carry_up = 0.14;
    double floor_y = 0.86;  // feet on the floor
    double speed = 0.2;     // walking, per second
};

// The figure's leading edge starts, and its trailing edge ends, this far
// beyond the outermost pixel centres, just out of view (a shape touches pixel
// 0 once its edge passes -0.5), so the first entering and the last exiting
// frame show a whole step of it, not a sliver.
constexpr double kOutOfView = 0.51;

Sprite make_figure(double h, const Figure& f, std::uint64_t seed, cv::Vec3f shirt) {
    Sprite s;
    // Local origin at the feet (bottom centre), y down as in the image.
    s.body =
        RoundRect{0.0, -0.5 * f.body_h * h, 0.5 * f.body_w * h, 0.5 * f.body_h * h, f.corner * h};
    s.head = Circle{0.0, -(f.body_h + 0.8 * f.head_r) * h, f.head_r * h};
    s.upper_colour = shirt;
    s.lower_colour = {110, 70, 45};  // trousers
    s.head_colour = {125, 155, 205};
    s.split_y = -0.45 * f.body_h * h;
    s.waves = make_waves(seed, 8, 5.0, 24.0, 0.2);
    return s;
}

// A box-like object: width, height and corner radius in units of the frame
// height; BGR colours of the object and of a vertical stripe across it (tape,
// a strap).
struct Look {
    double w, h, corner;
    cv::Vec3f colour, stripe;
};

Look cardboard(const Figure& f) {
    return {f.box_w, f.box_h, 0.01, {70, 140, 195}, {150, 185, 210}};
}
// Carried things are narrower than the figure (Figure::body_w), so that they
// come into view after it and are out of view with it.
const Look kBag = {0.10, 0.09, 0.025, {50, 50, 150}, {30, 30, 90}};
const Look kSuitcase = {0.10, 0.12, 0.015, {60, 110, 50}, {40, 70, 30}};

Sprite make_box(double h, const Look& look, std::uint64_t seed) {
    Sprite s;
    // Local origin at the bottom centre.
    s.body = RoundRect{0.0, -0.5 * look.h * h, 0.5 * look.w * h, 0.5 * look.h * h, look.corner * h};
    s.upper_colour = s.lower_colour = look.colour;
    s.stripe_colour = look.stripe;
    s.stripe_half = 0.12 * look.w * h;
    s.waves = make_waves(seed, 6, 4.0, 14.0, 0.15);
    return s;
}

// A room: wall, skirting, floor and a door, mildly textured.
cv::Mat room_background(cv::Size size, std::uint64_t seed) {
    const double w = size.width;
    const double h = size.height;
    cv::Mat tex(size, CV_32FC1);
    eval_waves(make_waves(seed, 14, 6.0, 100.0, 5.0), 0.0, 0.0, tex);
    const cv::Vec3f wall(168, 176, 182), skirting(70, 76, 84), floor(96, 104, 112),
        door(80, 100, 128);
    const double floor_y = 0.58 * h, skirting_y = floor_y - 0.02 * h;
    const double door_x0 = 0.72 * w, door_x1 = 0.84 * w, door_y0 = 0.18 * h;
    // Coverage of [a, b] by the pixel centred at v: anti-aliased region edges.
    const auto inside = [](double v, double a, double b) {
        return clamp01(std::min(v - a, b - v) + 0.5);
    };
    cv::Mat bgr(size, CV_8UC3);
    for (int y = 0; y < size.height; ++y) {
        const float* t = tex.ptr<float>(y);
        auto* p = bgr.ptr<cv::Vec3b>(y);
        for (int x = 0; x < size.width; ++x) {
            cv::Vec3f c = wall;
            c += (door - c) * (inside(x, door_x0, door_x1) * inside(y, door_y0, floor_y));
            c += (skirting - c) * inside(y, skirting_y, floor_y);
            c += (floor - c) * inside(y, floor_y, h + 1.0);
            for (int k = 0; k < 3; ++k) p[x][k] = cv::saturate_cast<std::uint8_t>(c[k] + t[x]);
        }
    }
    return bgr;
}

// What a story's box is to the truth masks (SyntheticScene::truth_masks).
enum class Prop {
    brought,   // comes in carried by its figure; at rest once put down for good
    resident,  // at rest at its place from frame 0 until its figure carries it off
};

constexpr std::int64_t kNever = std::numeric_limits<std::int64_t>::max();

// One figure of a story and the box it handles, if any, posed at key frames.
struct Actor {
    std::string name;  // milestones "<name>_in", "<name>_gone"
    Sprite figure;
    cv::Point2d pivot;  // local: the front foot
    std::optional<Sprite> box;
    Prop prop = Prop::brought;
    std::vector<Key> keys;
    // Derived from the keys by StoryScene.
    std::int64_t in = kNever;          // first frame the figure is seen after walking in
    std::int64_t gone = kNever;        // first frame it is out of view after walking out
    std::int64_t box_rests = kNever;   // brought: first frame the box is at its last place
    std::int64_t box_leaves = kNever;  // resident: first frame the box is off its first place
};

// A global brightness change, in grey levels added to every channel: `step`
// from frame step_frame on, and `ramp` more, linearly from ramp_from to ramp_to.
struct Lighting {
    std::int64_t step_frame = kNever;
    double step = 0.0;
    std::int64_t ramp_from = kNever;
    std::int64_t ramp_to = kNever;
    double ramp = 0.0;

    double offset(std::int64_t t) const {
        const double o = t >= step_frame ? step : 0.0;
        if (t >= ramp_to) return o + ramp;
        if (t <= ramp_from) return o;
        return o +
               ramp * static_cast<double>(t - ramp_from) / static_cast<double>(ramp_to - ramp_from);
    }
};

// The stories: figures in a room, each with its own key frames, drawn in
// their order (the later in front), each figure with its box in front of it.
class StoryScene final : public SyntheticScene {
  public:
    StoryScene(std::string_view name, const SceneParams& params, std::vector<Actor> actors,
               const Lighting& lighting)
        : name_(name), actors_(std::move(actors)), lighting_(lighting) {
        params_ = params;
        frame_count_ = std::llround(params.seconds * params.fps);
        background_ =
            room_background({params.width, params.height}, derive(params.seed, kSaltBackground));
        for (Actor& a : actors_) {
            derive_times(a);
            if (a.in != kNever) add_milestone(a.name + "_in", a.in);
            if (a.gone != kNever) add_milestone(a.name + "_gone", a.gone);
        }
        plan_stages();
    }

    std::string_view name() const override { return name_; }

    void render(std::int64_t t, cv::Mat& bgr) const override {
        check_frame(t, frame_count_);
        background_.copyTo(bgr);
        for (const Actor& a : actors_) {
            const State s = state_at(a, t);
            a.figure.draw(figure_pose(a, s), bgr);
            if (a.box) a.box->draw(box_pose(s), bgr);
        }
        const double light = lighting_.offset(t);
        if (light != 0.0) bgr.convertTo(bgr, -1, 1.0, light);
        add_noise(bgr, params_.noise, noise_key(params_.seed, t));
    }

    void render_empty(cv::Mat& bgr) const override { background_.copyTo(bgr); }

    void true_flow(std::int64_t t, cv::Mat& flow) const override {
        check_frame(t, frame_count_);
        flow.create(params_.height, params_.width, CV_32FC2);
        flow.setTo(cv::Scalar(0, 0));
        if (t + 1 >= frame_count_) return;
        const bool moves = std::any_of(actors_.begin(), actors_.end(), [&](const Actor& a) {
            return state_at(a, t) != state_at(a, t + 1);
        });
        if (!moves) return;
        // In drawing order, so the topmost shape's (possibly zero) motion wins.
        for (const Actor& a : actors_) {
            const State s0 = state_at(a, t);
            const State s1 = state_at(a, t + 1);
            a.figure.write_flow(figure_pose(a, s0), figure_pose(a, s1), flow);
            if (a.box) a.box->write_flow(box_pose(s0), box_pose(s1), flow);
        }
    }

    void valid_mask(std::int64_t t, cv::Mat& mask) const override {
        check_frame(t, frame_count_);
        border_mask(background_.size(), 4, mask);
        double reach = 0.0;
        for (const Actor& a : actors_) {
            const State s0 = state_at(a, t);
            const State s1 = t + 1 < frame_count_ ? state_at(a, t + 1) : s0;
            reach =
                std::max(reach, a.figure.max_displacement(figure_pose(a, s0), figure_pose(a, s1)));
            if (a.box) reach = std::max(reach, a.box->max_displacement(box_pose(s0), box_pose(s1)));
        }
        for (const Actor& a : actors_) {
            const State s = state_at(a, t);
            a.figure.clear_outline(figure_pose(a, s), 2.0 + reach, mask);
            if (a.box) a.box->clear_outline(box_pose(s), 2.0 + reach, mask);
        }
    }

    bool truth_masks(std::int64_t t, cv::Mat& moving, cv::Mat& stationary) const override {
        check_frame(t, frame_count_);
        // Each pixel takes the class of the topmost shape covering it; the
        // places that resident boxes have left lie below everything.
        enum : std::uint8_t { kBackground, kMoving, kStationary };
        cv::Mat cls(params_.height, params_.width, CV_8UC1, cv::Scalar(kBackground));
        for (const Actor& a : actors_) {
            if (a.box && a.prop == Prop::resident && t >= a.box_leaves) {
                a.box->fill(box_pose(a.keys.front().state), kStationary, cls);
            }
        }
        for (const Actor& a : actors_) {
            const State s = state_at(a, t);
            a.figure.fill(figure_pose(a, s), kMoving, cls);
            if (!a.box) continue;
            // A resident box at its place is part of frame 0's background.
            const bool carried = a.prop == Prop::brought ? t < a.box_rests : t >= a.box_leaves;
            const std::uint8_t c = carried                   ? kMoving
                                   : a.prop == Prop::brought ? kStationary
                                                             : kBackground;
            a.box->fill(box_pose(s), c, cls);
        }
        cv::compare(cls, kMoving, moving, cv::CMP_EQ);
        cv::compare(cls, kStationary, stationary, cv::CMP_EQ);
        return true;
    }

    std::vector<std::pair<std::string, double>> milestones() const override { return milestones_; }

    std::vector<TrueEvent> true_events(const TrueEventRules& rules) const override {
        const double fps = params_.fps;
        const auto frames = [fps](double s) { return std::llround(s * fps); };
        const auto at = [&](std::int64_t t) {
            return std::clamp<std::int64_t>(t, 0, frame_count_ - 1);
        };
        const cv::Rect frame_rect(0, 0, params_.width, params_.height);
        const auto clipped = [&](const std::array<double, 4>& w) {
            const cv::Point tl(static_cast<int>(std::floor(w[0] + 0.5)),
                               static_cast<int>(std::floor(w[1] + 0.5)));
            const cv::Point br(static_cast<int>(std::ceil(w[2] + 0.5)),
                               static_cast<int>(std::ceil(w[3] + 0.5)));
            return cv::Rect(tl, br) & frame_rect;
        };
        const auto figure_box = [&](const Actor& a, std::int64_t t) {
            return clipped(a.figure.world_bounds(figure_pose(a, state_at(a, at(t)))));
        };
        const auto box_box = [&](const Actor& a, const State& s) {
            return clipped(a.box->world_bounds(box_pose(s)));
        };
        const auto seen = [&](const Actor& a, std::int64_t t) {
            return a.figure.visible(figure_pose(a, state_at(a, t)), frame_rect.size());
        };
        std::vector<TrueEvent> out;
        const auto add = [&](const char* type, std::int64_t frame, cv::Rect box) {
            if (frame < frame_count_) out.push_back({type, static_cast<double>(frame) / fps, box});
        };
        // Frames with some figure in view, as [from, to) runs per figure.
        std::vector<std::pair<std::int64_t, std::int64_t>> in_view;
        for (const Actor& a : actors_) {
            const bool from_start = seen(a, 0);
            if (!from_start && a.in != kNever) {
                add("entered", a.in, figure_box(a, a.in + frames(rules.min_track_s)));
            }
            if (a.gone != kNever) add("left_scene", a.gone, figure_box(a, a.gone - frames(0.5)));
            if (from_start || a.in != kNever) in_view.emplace_back(from_start ? 0 : a.in, a.gone);

            // Still spells: runs of keys with one pose of the figure (setting
            // down what it carries is no step).
            const auto pose = [](const State& x) { return std::pair(x.theta, x.pivot); };
            bool walked = false;
            for (std::size_t i = 0; i + 1 < a.keys.size(); ++i) {
                const Key& k = a.keys[i];
                if (pose(k.state) != pose(a.keys[i + 1].state)) {
                    walked = walked || k.state.pivot != a.keys[i + 1].state.pivot;
                    if (k.ease == Ease::fall) {
                        add("fell", k.frame, figure_box(a, a.keys[i + 1].frame));
                    }
                    continue;
                }
                std::size_t j = i + 1;
                while (j + 1 < a.keys.size() && pose(a.keys[j + 1].state) == pose(k.state)) ++j;
                const std::int64_t end = j + 1 < a.keys.size() ? a.keys[j].frame : frame_count_;
                if (walked && k.state.theta == 0.0 && seen(a, k.frame) &&
                    end - k.frame >= frames(rules.stopped_after_s)) {
                    add("stopped", k.frame, figure_box(a, k.frame));
                }
                i = j - 1;
            }

            if (!a.box) continue;
            if (a.prop == Prop::resident) {
                if (a.box_leaves != kNever) {
                    add("removed", a.box_leaves, box_box(a, a.keys.front().state));
                }
                continue;
            }
            if (a.box_rests == kNever) continue;
            const cv::Rect place = box_box(a, a.keys.back().state);
            if (place.empty()) continue;
            // The figure clears the place when it covers none of its pixels.
            cv::Mat cover(frame_rect.size(), CV_8UC1);
            const auto covers = [&](std::int64_t t) {
                cover.setTo(0);
                a.figure.fill(figure_pose(a, state_at(a, t)), 255, cover);
                return cv::countNonZero(cover(place)) > 0;
            };
            std::int64_t t = a.box_rests;
            while (t < frame_count_ && seen(a, t) && covers(t)) ++t;
            if (t >= frame_count_) continue;
            add("left_behind", t, place);
            const double radius = rules.attended_radius * params_.width;
            const cv::Point2d centre = (place.tl() + place.br()) * 0.5;
            while (t < frame_count_ && seen(a, t)) {
                const cv::Rect f = figure_box(a, t);
                if (cv::norm((cv::Point2d(f.tl()) + cv::Point2d(f.br())) * 0.5 - centre) > radius)
                    break;
                ++t;
            }
            add("abandoned", t + frames(rules.abandoned_after_s), place);
        }
        // scene_empty: the first frame of each run of no figure in view that
        // follows one with some and lasts empty_after_s.
        std::sort(in_view.begin(), in_view.end());
        std::int64_t covered = -1;  // in view up to here
        for (std::size_t i = 0; i <= in_view.size(); ++i) {
            const std::int64_t next = i < in_view.size() ? in_view[i].first : kNever;
            if (covered >= 0 && covered != kNever && next > covered &&
                std::min(next, frame_count_) - covered >= frames(rules.empty_after_s)) {
                add("scene_empty", covered, frame_rect);
            }
            if (i < in_view.size()) covered = std::max(covered, in_view[i].second);
        }
        std::stable_sort(out.begin(), out.end(),
                         [](const TrueEvent& x, const TrueEvent& y) { return x.t < y.t; });
        return out;
    }

    Stage stage(std::int64_t t) const override {
        check_frame(t, frame_count_);
        const auto it = std::upper_bound(runs_.begin(), runs_.end(), t,
                                         [](std::int64_t f, const Run& r) { return f < r.first; });
        return std::prev(it)->stage;
    }

    // For the builders: the actors with their derived frames, and the story's
    // own milestones (kept in time order).
    const Actor& actor(std::size_t i) const { return actors_.at(i); }
    void add_milestone(std::string name, std::int64_t frame) {
        VVR_CHECK(frame != kNever, "milestone never reached");
        const double seconds = static_cast<double>(frame) / params_.fps;
        const auto at = std::upper_bound(
            milestones_.begin(), milestones_.end(), seconds,
            [](double s, const std::pair<std::string, double>& m) { return s < m.second; });
        milestones_.emplace(at, std::move(name), seconds);
    }

  private:
    static Rigid figure_pose(const Actor& a, const State& s) {
        return Rigid::about(s.theta, a.pivot, s.pivot);
    }
    static Rigid box_pose(const State& s) { return Rigid::about(0.0, {0.0, 0.0}, s.box); }

    static std::size_t segment(const Actor& a, std::int64_t t) {
        const auto it = std::upper_bound(a.keys.begin(), a.keys.end(), t,
                                         [](std::int64_t f, const Key& k) { return f < k.frame; });
        return static_cast<std::size_t>(it - a.keys.begin()) - 1;
    }

    static State state_at(const Actor& actor, std::int64_t t) {
        const std::size_t i = segment(actor, t);
        if (i + 1 >= actor.keys.size()) return actor.keys.back().state;
        const Key& k0 = actor.keys[i];
        const Key& k1 = actor.keys[i + 1];
        const double u =
            static_cast<double>(t - k0.frame) / static_cast<double>(k1.frame - k0.frame);
        // The fall speeds up; v(0) is half the mean so the first frame still moves ~3 px.
        const double e = k0.ease == Ease::fall ? 0.5 * u + 0.5 * u * u : u;
        // a + (b - a) e: exactly a where nothing changes.
        const auto lerp = [e](double a, double b) { return a + (b - a) * e; };
        return {
            lerp(k0.state.theta, k1.state.theta),
            {lerp(k0.state.pivot.x, k1.state.pivot.x), lerp(k0.state.pivot.y, k1.state.pivot.y)},
            {lerp(k0.state.box.x, k1.state.box.x), lerp(k0.state.box.y, k1.state.box.y)}};
    }

    void derive_times(Actor& a) const {
        const cv::Size size(params_.width, params_.height);
        const auto seen = [&](std::int64_t t) {
            return a.figure.visible(figure_pose(a, state_at(a, t)), size);
        };
        const std::vector<Key>& keys = a.keys;
        for (std::size_t i = 0; i + 1 < keys.size(); ++i) {
            if (keys[i].leg == Leg::in && a.in == kNever) {
                std::int64_t t = keys[i].frame;
                while (t < keys[i + 1].frame && !seen(t)) ++t;
                a.in = t;
            } else if (keys[i].leg == Leg::out) {
                std::int64_t t = keys[i + 1].frame;  // out of view: kOutOfView
                while (t > keys[i].frame && !seen(t - 1)) --t;
                a.gone = t;
            }
        }
        if (!a.box) return;
        if (a.prop == Prop::brought) {
            std::size_t i = keys.size() - 1;
            while (i > 0 && keys[i - 1].state.box == keys.back().state.box) --i;
            a.box_rests = keys[i].frame;
        } else {
            for (std::size_t i = 0; i + 1 < keys.size(); ++i) {
                if (keys[i + 1].state.box != keys[i].state.box) {
                    a.box_leaves = keys[i].frame + 1;
                    break;
                }
            }
        }
    }

    // From the same geometry as true_flow: motion stages exactly where a shape
    // touching the frame at t moves by t+1. Of several figures, one entering
    // makes the stage entering, else one exiting makes it exiting.
    Stage classify(std::int64_t t) const {
        const cv::Size size(params_.width, params_.height);
        bool entering = false, exiting = false, moving = false, figure_in_view = false,
             left_behind = false;
        for (const Actor& a : actors_) {
            const State s0 = state_at(a, t);
            const State s1 = t + 1 < frame_count_ ? state_at(a, t + 1) : s0;
            const bool figure_moves = s0.theta != s1.theta || s0.pivot != s1.pivot;
            const bool box_moves = a.box && s0.box != s1.box;
            const bool figure_seen = a.figure.visible(figure_pose(a, s0), size);
            const bool box_seen = a.box && a.box->visible(box_pose(s0), size);
            figure_in_view = figure_in_view || figure_seen;
            left_behind = left_behind || (box_seen && a.prop == Prop::brought && t >= a.box_rests);
            if ((figure_moves && figure_seen) || (box_moves && box_seen)) {
                const bool cut =
                    (figure_seen && a.figure.cut_by_border(figure_pose(a, s0), size)) ||
                    (box_seen && a.box->cut_by_border(box_pose(s0), size));
                const Leg leg = a.keys[segment(a, t)].leg;
                entering = entering || (cut && leg == Leg::in);
                exiting = exiting || (cut && leg == Leg::out);
                moving = moving || !cut || leg == Leg::none;
            } else if (!figure_seen && figure_moves && a.figure.visible(figure_pose(a, s1), size)) {
                // Comes into view by t+1: nothing of it moves in frame t (its
                // true flow is zero), but the operator sees the figure appear.
                entering = true;
            }
        }
        if (entering) return Stage::entering;
        if (exiting) return Stage::exiting;
        if (moving) return Stage::moving;
        if (figure_in_view) return Stage::still;
        return left_behind ? Stage::object_left : Stage::empty;
    }

    void plan_stages() {
        const auto add = [this](std::int64_t t, Stage stage) {
            if (runs_.empty() || runs_.back().stage != stage) runs_.push_back({t, stage});
        };
        std::vector<std::int64_t> cuts;
        for (const Actor& a : actors_) {
            for (const Key& k : a.keys) cuts.push_back(std::min(k.frame, frame_count_));
        }
        std::sort(cuts.begin(), cuts.end());
        cuts.erase(std::unique(cuts.begin(), cuts.end()), cuts.end());
        for (std::size_t i = 0; i + 1 < cuts.size(); ++i) {
            const std::int64_t f0 = cuts[i];
            const std::int64_t f1 = cuts[i + 1];
            const bool paused = std::all_of(actors_.begin(), actors_.end(), [&](const Actor& a) {
                const std::size_t k = segment(a, f0);
                return k + 1 >= a.keys.size() || a.keys[k].state == a.keys[k + 1].state;
            });
            if (paused) {
                // Every figure pauses: nothing moves up to and including frame
                // f1, so one stage holds for all its frames.
                add(f0, classify(f0));
            } else {
                for (std::int64_t t = f0; t < f1; ++t) add(t, classify(t));
            }
        }
        VVR_CHECK(!runs_.empty() && runs_.front().first == 0);
    }

    std::string_view name_;
    std::vector<Actor> actors_;
    Lighting lighting_;
    std::vector<std::pair<std::string, double>> milestones_;
    // Stage of every frame as runs (a story may have millions of frames).
    struct Run {
        std::int64_t first;
        Stage stage;
    };
    std::vector<Run> runs_;
    cv::Mat background_;
};

std::string too_short(std::string_view scene, const SceneParams& p, double min_seconds) {
    return "seconds=" + format_number(p.seconds) + ": expected at least " +
           format_number(min_seconds) + " for the " + std::string(scene) + " story at " +
           std::to_string(p.width) + "x" + std::to_string(p.height) +
           " and fps=" + format_number(p.fps);
}

// One figure's part in a story: its beats from `start`, what it looks like
// and the box it handles.
struct Part {
    std::string name;
    State start;
    std::vector<Beat> beats;
    Sprite figure;
    std::optional<Sprite> box = std::nullopt;
    Prop prop = Prop::brought;
};

// Lays out every part on the scene's frames; too short for any of them is an
// error giving the shortest duration that fits all.
std::unique_ptr<StoryScene> build_story(std::string_view name, const SceneParams& p,
                                        std::vector<Part> parts, cv::Point2d pivot,
                                        const Lighting& lighting,
                                        std::vector<std::string>& errors) {
    const std::int64_t frames = std::llround(p.seconds * p.fps);
    std::vector<Actor> actors;
    double min_seconds = 0.0;
    for (Part& part : parts) {
        Actor a;
        a.name = std::move(part.name);
        a.figure = std::move(part.figure);
        a.pivot = pivot;
        a.box = std::move(part.box);
        a.prop = part.prop;
        double need = 0.0;
        if (!plan_story(part.beats, part.start, p.fps, frames, a.keys, need)) {
            min_seconds = std::max(min_seconds, need);
        }
        actors.push_back(std::move(a));
    }
    if (min_seconds > 0.0) {
        errors.push_back(too_short(name, p, min_seconds));
        return nullptr;
    }
    return std::make_unique<StoryScene>(name, p, std::move(actors), lighting);
}

// Where the stories' figures stand and walk: the figure's proportions at the
// frame's height. x is the centre of the feet, y their height in px.
struct Walk {
    explicit Walk(const SceneParams& p)
        : h(p.height), w(p.width), half(0.5 * f.body_w * h), speed(f.speed * h) {}

    State at(double x, double y, cv::Point2d box = {}) const {
        return State{0.0, {x + half, y}, box};  // the pivot is the front foot
    }
    // Bottom centre of a box carried by the figure at (x, y).
    cv::Point2d carried(double x, double y) const {
        return {x + f.carry_dx * h, y - f.carry_up * h};
    }
    double left_out() const { return -half - kOutOfView; }
    double right_out() const { return w - 1.0 + kOutOfView + half; }
    double walk_seconds(const State& from, const State& to) const {
        return cv::norm(to.pivot - from.pivot) / speed;
    }
    cv::Point2d pivot() const { return {half, 0.0}; }

    const Figure f{};
    double h, w, half, speed;
};

// A part's beats in absolute time: waits until a time, walks at the walking
// speed, timed motions. part() ends it with a pause that takes whatever time
// the scene has left, so `seconds` stretches only the end of such a story.
class Timeline {
  public:
    Timeline(const Walk& walk, const State& start) : walk_(walk), start_(start), state_(start) {}

    Timeline& wait_until(double seconds) {
        VVR_CHECK(seconds >= now_, "a story's timeline goes back in time");
        if (seconds > now_) beats_.push_back(pause(seconds - now_, seconds - now_));
        now_ = seconds;
        return *this;
    }
    Timeline& go(const State& to, double seconds, Leg leg = Leg::none) {
        beats_.push_back(move(to, seconds, Ease::linear, leg));
        state_ = to;
        now_ += seconds;
        return *this;
    }
    Timeline& walk_to(const State& to, Leg leg = Leg::none) {
        return go(to, walk_.walk_seconds(state_, to), leg);
    }
    // From just out of view on one side to just out of view on the other.
    Timeline& walk_across() {
        const double y = state_.pivot.y;
        const bool rightwards = state_.pivot.x < 0.5 * walk_.w;
        walk_to(walk_.at(0.5 * (walk_.w - 1.0), y), Leg::in);
        return walk_to(walk_.at(rightwards ? walk_.right_out() : walk_.left_out(), y), Leg::out);
    }

    Part part(std::string name, Sprite figure, std::optional<Sprite> box = std::nullopt,
              Prop prop = Prop::brought) {
        beats_.push_back(pause(1.0, 0.2));
        return {std::move(name),   start_,         std::move(beats_),
                std::move(figure), std::move(box), prop};
    }

  private:
    const Walk& walk_;
    State start_;
    State state_;
    double now_ = 0.0;
    std::vector<Beat> beats_;
};

// The figure of the i-th person of a story with several (its own texture).
Sprite person(const SceneParams& p, std::uint64_t i, cv::Vec3f shirt) {
    return make_figure(p.height, Figure{}, derive(derive(p.seed, kSaltFigure), i), shirt);
}

// left-box: walk in with the box (left to right), stop, lower the box to the
// floor, walk round behind it (up a little, along, down), walk out; the box
// stays. Pauses (nominal s at the default 40 s): 4 empty, 3 still, 3 still,
// 20 object_left.
std::unique_ptr<SyntheticScene> build_left_box(const SceneParams& p,
                                               std::vector<std::string>& errors) {
    const Walk wk(p);
    const Figure& f = wk.f;
    const double h = wk.h;
    const double floor_y = f.floor_y * h;

    const double x_start = wk.left_out();
    const double x_stop = 0.40 * wk.w;
    const State s0 = wk.at(x_start, floor_y, wk.carried(x_start, floor_y));
    const State s1 = wk.at(x_stop, floor_y, wk.carried(x_stop, floor_y));
    const cv::Point2d box_down(x_stop + f.carry_dx * h, floor_y);
    const State s2 = wk.at(x_stop, floor_y, box_down);
    const double rise = 0.07 * h;  // "behind" the box: farther away, higher in the image
    const double step = 0.10 * h;
    const double x_clear = box_down.x + 0.5 * f.box_w * h + wk.half + 0.02 * h;
    const State s3 = wk.at(x_stop + step, floor_y - rise, box_down);
    const State s4 = wk.at(x_clear, floor_y - rise, box_down);
    const State s5 = wk.at(x_clear + step, floor_y, box_down);
    const State s6 = wk.at(wk.right_out(), floor_y, box_down);

    std::vector<Part> parts;
    parts.push_back({"figure",
                     s0,
                     {
                         pause(4.0, 0.2),
                         move(s1, wk.walk_seconds(s0, s1), Ease::linear, Leg::in),
                         pause(3.0, 0.2),
                         move(s2, 1.0),  // lowering the box
                         pause(3.0, 0.2),
                         move(s3, wk.walk_seconds(s2, s3)),
                         move(s4, wk.walk_seconds(s3, s4)),
                         move(s5, wk.walk_seconds(s4, s5)),
                         move(s6, wk.walk_seconds(s5, s6), Ease::linear, Leg::out),
                         pause(20.0, 0.2),
                     },
                     make_figure(h, f, derive(p.seed, kSaltFigure), {60, 55, 180}),
                     make_box(h, cardboard(f), derive(p.seed, kSaltBox))});
    auto scene = build_story("left-box", p, std::move(parts), wk.pivot(), {}, errors);
    if (scene) scene->add_milestone("box_down", scene->actor(0).box_rests);
    return scene;
}

// fall: walk in, stand, fall forward about the front foot (1 s, speeding up),
// lie, get up (2 s), stand, walk out. Pauses (nominal s at the default 30 s):
// 2 empty, 1.5 still, 8 still (lying; at least 1 s), 1.5 still, 6 empty.
std::unique_ptr<SyntheticScene> build_fall(const SceneParams& p, std::vector<std::string>& errors) {
    const Walk wk(p);
    const double floor_y = wk.f.floor_y * wk.h;
    const State s0 = wk.at(wk.left_out(), floor_y);
    const State s1 = wk.at(0.30 * wk.w, floor_y);
    const State lying{0.5 * kPi, s1.pivot, {}};
    const State s3 = wk.at(wk.right_out(), floor_y);
    std::vector<Part> parts;
    parts.push_back({"figure",
                     s0,
                     {
                         pause(2.0, 0.2),
                         move(s1, wk.walk_seconds(s0, s1), Ease::linear, Leg::in),
                         pause(1.5, 0.2),
                         move(lying, 1.0, Ease::fall),
                         pause(8.0, 1.0),
                         move(s1, 2.0),  // getting up
                         pause(1.5, 0.2),
                         move(s3, wk.walk_seconds(s1, s3), Ease::linear, Leg::out),
                         pause(6.0, 0.2),
                     },
                     make_figure(wk.h, wk.f, derive(p.seed, kSaltFigure), {70, 140, 60})});
    auto scene = build_story("fall", p, std::move(parts), wk.pivot(), {}, errors);
    if (scene) {
        scene->add_milestone("fallen", scene->actor(0).keys[4].frame);  // the fall's end
        scene->add_milestone("up", scene->actor(0).keys[6].frame);      // standing again
    }
    return scene;
}

// crowd-start: four people stand in view from frame 0 and leave one after
// another; later a fifth walks through.
std::unique_ptr<SyntheticScene> build_crowd_start(const SceneParams& p,
                                                  std::vector<std::string>& errors) {
    const Walk wk(p);
    struct Standing {
        const char* name;
        double x, feet;  // fractions of the width and the height
        double leaves;   // s
        bool rightwards;
        cv::Vec3f shirt;
    };
    // In drawing order: the farther (feet higher in the image) first.
    const Standing people[] = {
        {"p4", 0.72, 0.78, 5.0, true, {40, 160, 200}},
        {"p2", 0.33, 0.80, 2.0, false, {70, 140, 60}},
        {"p3", 0.50, 0.84, 3.0, true, {170, 90, 50}},
        {"p1", 0.12, 0.86, 1.0, false, {60, 55, 180}},
    };
    std::vector<Part> parts;
    std::uint64_t i = 0;
    for (const Standing& q : people) {
        const double y = q.feet * wk.h;
        Timeline line(wk, wk.at(q.x * wk.w, y));
        line.wait_until(q.leaves).walk_to(wk.at(q.rightwards ? wk.right_out() : wk.left_out(), y),
                                          Leg::out);
        parts.push_back(line.part(q.name, person(p, ++i, q.shirt)));
    }
    Timeline walker(wk, wk.at(wk.left_out(), 0.82 * wk.h));
    walker.wait_until(11.0).walk_across();
    parts.insert(parts.begin() + 2, walker.part("walker", person(p, ++i, {140, 60, 140})));

    auto scene = build_story("crowd-start", p, std::move(parts), wk.pivot(), {}, errors);
    if (scene) {
        std::int64_t all_gone = 0;
        for (const std::size_t k : {0, 1, 3, 4}) {
            all_gone = std::max(all_gone, scene->actor(k).gone);
        }
        scene->add_milestone("all_gone", all_gone);
    }
    return scene;
}

// lights: three people walk through while the lights go on (a step) and
// then slowly dim (a ramp).
std::unique_ptr<SyntheticScene> build_lights(const SceneParams& p,
                                             std::vector<std::string>& errors) {
    const Walk wk(p);
    struct Walker {
        const char* name;
        double from;  // s
        bool from_left;
        double feet;
        cv::Vec3f shirt;
    };
    // In drawing order: the farther first.
    const Walker walkers[] = {
        {"walker3", 14.0, true, 0.80, {170, 90, 50}},
        {"walker1", 0.5, true, 0.82, {60, 55, 180}},
        {"walker2", 7.0, false, 0.86, {70, 140, 60}},
    };
    std::vector<Part> parts;
    std::uint64_t i = 0;
    for (const Walker& q : walkers) {
        Timeline line(wk, wk.at(q.from_left ? wk.left_out() : wk.right_out(), q.feet * wk.h));
        line.wait_until(q.from).walk_across();
        parts.push_back(line.part(q.name, person(p, ++i, q.shirt)));
    }
    Lighting light;
    light.step_frame = std::llround(8.0 * p.fps);
    light.step = 35.0;
    light.ramp_from = std::llround(12.0 * p.fps);
    light.ramp_to = std::llround(20.0 * p.fps);
    light.ramp = -40.0;
    auto scene = build_story("lights", p, std::move(parts), wk.pivot(), light, errors);
    if (scene) {
        scene->add_milestone("step", light.step_frame);
        scene->add_milestone("ramp_start", light.ramp_from);
        scene->add_milestone("ramp_end", light.ramp_to);
    }
    return scene;
}

// left-bag: walkers pass; one person brings a bag and leaves it; another
// carries off a suitcase that stood in the room from frame 0.
std::unique_ptr<SyntheticScene> build_left_bag(const SceneParams& p,
                                               std::vector<std::string>& errors) {
    const Walk wk(p);
    const double h = wk.h;
    const auto walker = [&](const char* name, std::uint64_t i, double from, bool from_left,
                            double feet, cv::Vec3f shirt) {
        Timeline line(wk, wk.at(from_left ? wk.left_out() : wk.right_out(), feet * h));
        line.wait_until(from).walk_across();
        return line.part(name, person(p, i, shirt));
    };

    // The carrier walks in from the left with the bag, stops, puts it down
    // (1 s) and walks on out to the right.
    const double yc = 0.86 * h;
    const double x_bag = 0.30 * wk.w;
    const cv::Point2d bag_down(x_bag + wk.f.carry_dx * h, yc);
    Timeline carrier(wk, wk.at(wk.left_out(), yc, wk.carried(wk.left_out(), yc)));
    carrier.wait_until(3.7)
        .walk_to(wk.at(x_bag, yc, wk.carried(x_bag, yc)), Leg::in)
        .wait_until(7.0)
        .go(wk.at(x_bag, yc, bag_down), 1.0)
        .wait_until(8.5)
        .walk_to(wk.at(wk.right_out(), yc, bag_down), Leg::out);

    // The taker walks in from the right to the suitcase, lifts it (1 s) and
    // carries it out to the left.
    const double yt = 0.82 * h;
    const double x_case = 0.70 * wk.w;
    const cv::Point2d case_place(x_case, yt);
    Timeline taker(wk, wk.at(wk.right_out(), yt, case_place));
    taker.wait_until(20.5)
        .walk_to(wk.at(x_case, yt, case_place), Leg::in)
        .wait_until(23.8)
        .go(wk.at(x_case, yt, wk.carried(x_case, yt)), 1.0)
        .walk_to(wk.at(wk.left_out(), yt, wk.carried(wk.left_out(), yt)), Leg::out);

    // In drawing order: the farther first.
    std::vector<Part> parts;
    parts.push_back(walker("walker1", 1, 1.0, true, 0.78, {40, 160, 200}));
    parts.push_back(taker.part("taker", person(p, 2, {170, 90, 50}),
                               make_box(h, kSuitcase, derive(p.seed, kSaltSuitcase)),
                               Prop::resident));
    parts.push_back(walker("walker3", 3, 14.0, false, 0.84, {140, 60, 140}));
    parts.push_back(carrier.part("carrier", person(p, 4, {150, 150, 60}),
                                 make_box(h, kBag, derive(p.seed, kSaltBag))));
    parts.push_back(walker("walker2", 5, 30.0, true, 0.90, {70, 140, 60}));

    auto scene = build_story("left-bag", p, std::move(parts), wk.pivot(), {}, errors);
    if (scene) {
        scene->add_milestone("bag_down", scene->actor(3).box_rests);
        scene->add_milestone("object_taken", scene->actor(1).box_leaves);
    }
    return scene;
}

double extra_or(const SceneParams& p, const char* key, double fallback) {
    const auto it = p.extra.find(key);
    return it == p.extra.end() ? fallback : it->second;
}

std::unique_ptr<SyntheticScene> build_translate(const SceneParams& p, std::vector<std::string>&) {
    return std::make_unique<TranslateScene>(p, extra_or(p, "vx", 0.5), extra_or(p, "vy", 0.25));
}

std::unique_ptr<SyntheticScene> build_rotate(const SceneParams& p,
                                             std::vector<std::string>& errors) {
    const double max_radius = 0.5 * std::min(p.width, p.height);
    const double radius = extra_or(p, "radius", 0.4 * std::min(p.width, p.height));
    if (!(radius >= 4.0 && radius <= max_radius)) {
        errors.push_back("radius=" + format_number(radius) + ": expected a number in [4, " +
                         format_number(max_radius) + "] (px, at most half the smaller side)");
        return nullptr;
    }
    // Default: the rim moves 1 px per frame (chord 2 r sin(ω/2) = 1).
    const double omega = extra_or(p, "omega", 2.0 * std::asin(0.5 / radius));
    return std::make_unique<RotateScene>(p, omega, radius);
}

}  // namespace

const std::vector<SceneKind>& scene_kinds() {
    static const std::vector<SceneKind> kinds = {
        {"left-box", 40.0, 0.0, {}, build_left_box},
        {"fall", 30.0, 0.0, {}, build_fall},
        {"translate",
         4.0,
         0.0,
         {{"vx", -32.0, 32.0, "px/frame"}, {"vy", -32.0, 32.0, "px/frame"}},
         build_translate},
        {"rotate",
         4.0,
         0.0,
         {{"omega", -0.5, 0.5, "rad/frame"}, {"radius", 4.0, 2048.0, "px"}},
         build_rotate},
        {"crowd-start", 20.0, 0.0, {}, build_crowd_start},
        {"lights", 24.0, 3.0, {}, build_lights},
        {"left-bag", 45.0, 0.0, {}, build_left_bag},
    };
    return kinds;
}

}  // namespace vvr::pipeline::detail
