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

    // Writes the motion pose0 -> pose1 into `flow` (CV_32FC2) where the shape
    // touches a pixel at pose0: exact zeros when it does not move, the exact
    // translation when it does not turn.
    void write_flow(const Rigid& pose0, const Rigid& pose1, cv::Mat& flow) const {
        const PixelRect r = pixels(pose0, 1.0, flow.size());
        const bool translation = pose0.same_rotation(pose1);
        const cv::Vec2f shift(static_cast<float>(pose1.tx - pose0.tx),
                              static_cast<float>(pose1.ty - pose0.ty));
        for (int y = r.y0; y <= r.y1; ++y) {
            auto* f = flow.ptr<cv::Vec2f>(y);
            const auto [xa, xb] = row_span(pose0, r, y, 1.0);
            for (int x = xa; x <= xb; ++x) {
                const cv::Point2d p(x, y);
                const cv::Point2d q = pose0.inverse(p);
                if (distance(q.x, q.y) >= 0.5) continue;
                if (translation) {
                    f[x] = shift;
                } else {
                    const cv::Point2d d = pose1.apply(q) - p;
                    f[x] = cv::Vec2f(static_cast<float>(d.x), static_cast<float>(d.y));
                }
            }
        }
    }

    // Clears `mask` within `band` px of the outline.
    void clear_outline(const Rigid& pose, double band, cv::Mat& mask) const {
        const PixelRect r = pixels(pose, band + 1.0, mask.size());
        for (int y = r.y0; y <= r.y1; ++y) {
            std::uint8_t* m = mask.ptr<std::uint8_t>(y);
            const auto [xa, xb] = row_span(pose, r, y, band + 1.0);
            for (int x = xa; x <= xb; ++x) {
                const cv::Point2d q = pose.inverse({double(x), double(y)});
                if (std::abs(distance(q.x, q.y)) < band) m[x] = 0;
            }
        }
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
// Stories (left-box, fall): a figure and optionally a box, posed at key frames
// and interpolated between them.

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

Sprite make_box(double h, const Figure& f, std::uint64_t seed) {
    Sprite s;
    s.body = RoundRect{0.0, -0.5 * f.box_h * h, 0.5 * f.box_w * h, 0.5 * f.box_h * h, 0.01 * h};
    s.upper_colour = s.lower_colour = {70, 140, 195};  // cardboard
    s.stripe_colour = {150, 185, 210};                 // tape
    s.stripe_half = 0.12 * f.box_w * h;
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

class StoryScene final : public SyntheticScene {
  public:
    StoryScene(std::string_view name, const SceneParams& params, Sprite figure,
               std::optional<Sprite> box, cv::Point2d figure_pivot, std::vector<Key> keys)
        : name_(name),
          figure_(std::move(figure)),
          box_(std::move(box)),
          figure_pivot_(figure_pivot),
          keys_(std::move(keys)) {
        params_ = params;
        frame_count_ = std::llround(params.seconds * params.fps);
        background_ =
            room_background({params.width, params.height}, derive(params.seed, kSaltBackground));
        plan_stages();
    }

    std::string_view name() const override { return name_; }

    void render(std::int64_t t, cv::Mat& bgr) const override {
        check_frame(t, frame_count_);
        background_.copyTo(bgr);
        const State s = state_at(t);
        figure_.draw(figure_pose(s), bgr);
        if (box_) box_->draw(box_pose(s), bgr);  // in front of the figure
        add_noise(bgr, params_.noise, noise_key(params_.seed, t));
    }

    void render_empty(cv::Mat& bgr) const override { background_.copyTo(bgr); }

    void true_flow(std::int64_t t, cv::Mat& flow) const override {
        check_frame(t, frame_count_);
        flow.create(params_.height, params_.width, CV_32FC2);
        flow.setTo(cv::Scalar(0, 0));
        if (t + 1 >= frame_count_) return;
        const State a = state_at(t);
        const State b = state_at(t + 1);
        if (a == b) return;
        // In drawing order, so the box's (possibly zero) motion wins where it
        // hides the figure.
        figure_.write_flow(figure_pose(a), figure_pose(b), flow);
        if (box_) box_->write_flow(box_pose(a), box_pose(b), flow);
    }

    void valid_mask(std::int64_t t, cv::Mat& mask) const override {
        check_frame(t, frame_count_);
        border_mask(background_.size(), 4, mask);
        const State a = state_at(t);
        const State b = t + 1 < frame_count_ ? state_at(t + 1) : a;
        double reach = figure_.max_displacement(figure_pose(a), figure_pose(b));
        if (box_) reach = std::max(reach, box_->max_displacement(box_pose(a), box_pose(b)));
        figure_.clear_outline(figure_pose(a), 2.0 + reach, mask);
        if (box_) box_->clear_outline(box_pose(a), 2.0 + reach, mask);
    }

    Stage stage(std::int64_t t) const override {
        check_frame(t, frame_count_);
        const auto it = std::upper_bound(runs_.begin(), runs_.end(), t,
                                         [](std::int64_t f, const Run& r) { return f < r.first; });
        return std::prev(it)->stage;
    }

  private:
    Rigid figure_pose(const State& s) const {
        return Rigid::about(s.theta, figure_pivot_, s.pivot);
    }
    static Rigid box_pose(const State& s) { return Rigid::about(0.0, {0.0, 0.0}, s.box); }

    std::size_t segment(std::int64_t t) const {
        const auto it = std::upper_bound(keys_.begin(), keys_.end(), t,
                                         [](std::int64_t f, const Key& k) { return f < k.frame; });
        return static_cast<std::size_t>(it - keys_.begin()) - 1;
    }

    State state_at(std::int64_t t) const {
        const std::size_t i = segment(t);
        if (i + 1 >= keys_.size()) return keys_.back().state;
        const Key& k0 = keys_[i];
        const Key& k1 = keys_[i + 1];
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

    // From the same geometry as true_flow: motion stages exactly where a shape
    // touching the frame at t moves by t+1.
    Stage classify(std::int64_t t) const {
        const cv::Size size(params_.width, params_.height);
        const State a = state_at(t);
        const State b = t + 1 < frame_count_ ? state_at(t + 1) : a;
        const bool figure_moves = a.theta != b.theta || a.pivot != b.pivot;
        const bool box_moves = box_ && a.box != b.box;
        const bool figure_seen = figure_.visible(figure_pose(a), size);
        const bool box_seen = box_ && box_->visible(box_pose(a), size);
        if ((figure_moves && figure_seen) || (box_moves && box_seen)) {
            const bool cut = (figure_seen && figure_.cut_by_border(figure_pose(a), size)) ||
                             (box_seen && box_->cut_by_border(box_pose(a), size));
            const Leg leg = keys_[segment(t)].leg;
            if (cut && leg == Leg::in) return Stage::entering;
            if (cut && leg == Leg::out) return Stage::exiting;
            return Stage::moving;
        }
        // Something comes into view by t+1: nothing of frame t moves (its
        // true flow is zero), but the operator sees the figure appear.
        if (!figure_seen && figure_moves && figure_.visible(figure_pose(b), size)) {
            return Stage::entering;
        }
        if (figure_seen) return Stage::still;
        return box_seen ? Stage::object_left : Stage::empty;
    }

    void plan_stages() {
        const auto add = [this](std::int64_t t, Stage stage) {
            if (runs_.empty() || runs_.back().stage != stage) runs_.push_back({t, stage});
        };
        for (std::size_t i = 0; i + 1 < keys_.size(); ++i) {
            const std::int64_t f0 = keys_[i].frame;
            const std::int64_t f1 = std::min(keys_[i + 1].frame, frame_count_);
            if (keys_[i].state == keys_[i + 1].state) {
                // A pause: nothing moves up to and including frame f1, so one
                // stage holds for all its frames.
                if (f0 < f1) add(f0, classify(f0));
            } else {
                for (std::int64_t t = f0; t < f1; ++t) add(t, classify(t));
            }
        }
        VVR_CHECK(!runs_.empty() && runs_.front().first == 0);
    }

    std::string_view name_;
    Sprite figure_;
    std::optional<Sprite> box_;
    cv::Point2d figure_pivot_;  // local
    std::vector<Key> keys_;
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

std::unique_ptr<SyntheticScene> build_story(std::string_view name, const SceneParams& p,
                                            const std::vector<Beat>& beats, State start,
                                            Sprite figure, std::optional<Sprite> box,
                                            cv::Point2d pivot, std::vector<std::string>& errors) {
    std::vector<Key> keys;
    double min_seconds = 0.0;
    if (!plan_story(beats, start, p.fps, std::llround(p.seconds * p.fps), keys, min_seconds)) {
        errors.push_back(too_short(name, p, min_seconds));
        return nullptr;
    }
    return std::make_unique<StoryScene>(name, p, std::move(figure), std::move(box), pivot,
                                        std::move(keys));
}

// left-box: walk in with the box (left to right), stop, lower the box to the
// floor, walk round behind it (up a little, along, down), walk out; the box
// stays. Pauses (nominal s at the default 40 s): 4 empty, 3 still, 3 still,
// 20 object_left.
std::unique_ptr<SyntheticScene> build_left_box(const SceneParams& p,
                                               std::vector<std::string>& errors) {
    const double h = p.height;
    const double w = p.width;
    const Figure f;
    const double half = 0.5 * f.body_w * h;
    const double floor_y = f.floor_y * h;
    const double speed = f.speed * h;
    // Figure states by its feet; the pivot is the front foot.
    const auto at = [&](double x, double y, cv::Point2d box) {
        return State{0.0, {x + half, y}, box};
    };
    const auto carried = [&](double x, double y) {
        return cv::Point2d(x + f.carry_dx * h, y - f.carry_up * h);
    };
    const auto walk = [&](const State& from, const State& to) {
        return cv::norm(to.pivot - from.pivot) / speed;
    };

    const double x_start = -half - kOutOfView;
    const double x_stop = 0.40 * w;
    const State s0 = at(x_start, floor_y, carried(x_start, floor_y));
    const State s1 = at(x_stop, floor_y, carried(x_stop, floor_y));
    const cv::Point2d box_down(x_stop + f.carry_dx * h, floor_y);
    const State s2 = at(x_stop, floor_y, box_down);
    const double rise = 0.07 * h;  // "behind" the box: farther away, higher in the image
    const double step = 0.10 * h;
    const double x_clear = box_down.x + 0.5 * f.box_w * h + half + 0.02 * h;
    const State s3 = at(x_stop + step, floor_y - rise, box_down);
    const State s4 = at(x_clear, floor_y - rise, box_down);
    const State s5 = at(x_clear + step, floor_y, box_down);
    const State s6 = at(w - 1.0 + kOutOfView + half, floor_y, box_down);

    const std::vector<Beat> beats = {
        pause(4.0, 0.2),
        move(s1, walk(s0, s1), Ease::linear, Leg::in),
        pause(3.0, 0.2),
        move(s2, 1.0),  // lowering the box
        pause(3.0, 0.2),
        move(s3, walk(s2, s3)),
        move(s4, walk(s3, s4)),
        move(s5, walk(s4, s5)),
        move(s6, walk(s5, s6), Ease::linear, Leg::out),
        pause(20.0, 0.2),
    };
    return build_story("left-box", p, beats, s0,
                       make_figure(h, f, derive(p.seed, kSaltFigure), {60, 55, 180}),
                       make_box(h, f, derive(p.seed, kSaltBox)), {half, 0.0}, errors);
}

// fall: walk in, stand, fall forward about the front foot (1 s, speeding up),
// lie, get up (2 s), stand, walk out. Pauses (nominal s at the default 30 s):
// 2 empty, 1.5 still, 8 still (lying; at least 1 s), 1.5 still, 6 empty.
std::unique_ptr<SyntheticScene> build_fall(const SceneParams& p, std::vector<std::string>& errors) {
    const double h = p.height;
    const double w = p.width;
    const Figure f;
    const double half = 0.5 * f.body_w * h;
    const double floor_y = f.floor_y * h;
    const double speed = f.speed * h;
    const auto at = [&](double x) { return State{0.0, {x + half, floor_y}, {}}; };

    const State s0 = at(-half - kOutOfView);
    const State s1 = at(0.30 * w);
    const State lying{0.5 * kPi, s1.pivot, {}};
    const State s3 = at(w - 1.0 + kOutOfView + half);
    const std::vector<Beat> beats = {
        pause(2.0, 0.2), move(s1, cv::norm(s1.pivot - s0.pivot) / speed, Ease::linear, Leg::in),
        pause(1.5, 0.2), move(lying, 1.0, Ease::fall),
        pause(8.0, 1.0), move(s1, 2.0),  // getting up
        pause(1.5, 0.2), move(s3, cv::norm(s3.pivot - s1.pivot) / speed, Ease::linear, Leg::out),
        pause(6.0, 0.2),
    };
    return build_story("fall", p, beats, s0,
                       make_figure(h, f, derive(p.seed, kSaltFigure), {70, 140, 60}), std::nullopt,
                       {half, 0.0}, errors);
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
        {"left-box", 40.0, {}, build_left_box},
        {"fall", 30.0, {}, build_fall},
        {"translate",
         4.0,
         {{"vx", -32.0, 32.0, "px/frame"}, {"vy", -32.0, 32.0, "px/frame"}},
         build_translate},
        {"rotate",
         4.0,
         {{"omega", -0.5, 0.5, "rad/frame"}, {"radius", 4.0, 2048.0, "px"}},
         build_rotate},
    };
    return kinds;
}

}  // namespace vvr::pipeline::detail
