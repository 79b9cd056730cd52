#include "vvr/pipeline/analysis/gaussian_mixture.hpp"

#include <algorithm>
#include <cstdint>
#include <cstring>

#include "vvr/config/result.hpp"

namespace vvr::pipeline {
namespace {

// Eight lanes as GCC vector types: in the AVX2 clone one register, in the
// baseline clone two SSE registers. The kernels are whole functions (no
// vector helpers): GCC lowers a helper's vector operations for the baseline
// before it is inlined into a clone.
constexpr int kLanes = 8;
// Unaligned and aliasing-safe, like __m256_u.
typedef float F __attribute__((vector_size(kLanes * sizeof(float)), aligned(4), may_alias));
typedef std::int32_t I
    __attribute__((vector_size(kLanes * sizeof(std::int32_t)), aligned(4), may_alias));
typedef std::uint64_t U64 __attribute__((vector_size(kLanes * sizeof(std::int32_t))));

#if defined(__x86_64__) && !defined(__clang__)
#define VVR_MIXTURE_CLONES __attribute__((target_clones("arch=x86-64-v3", "default")))
#else
#define VVR_MIXTURE_CLONES
#endif

#define VVR_LD(p) (*reinterpret_cast<const F*>(p))
#define VVR_ST(p, v) (*reinterpret_cast<F*>(p) = (v))

constexpr int kModes = GaussianMixture::kModes;

struct State {
    float* w[kModes];
    float* v[kModes];
    float* m[kModes][3];
    const float* x[3];
    std::uint8_t* mask;
};

struct Constants {
    float alpha;
    MixtureParams p;
};

// Modes i and j of each lane swap where j is the heavier: the modes stay
// sorted by weight, heaviest first.
#define VVR_SORT_PAIR(i, j)                      \
    do {                                         \
        const I s_ = w[j] > w[i];                \
        F t_ = w[i];                             \
        w[i] = s_ ? w[j] : w[i];                 \
        w[j] = s_ ? t_ : w[j];                   \
        t_ = v[i];                               \
        v[i] = s_ ? v[j] : v[i];                 \
        v[j] = s_ ? t_ : v[j];                   \
        for (int c_ = 0; c_ < 3; ++c_) {         \
            t_ = m[i][c_];                       \
            m[i][c_] = s_ ? m[j][c_] : m[i][c_]; \
            m[j][c_] = s_ ? t_ : m[j][c_];       \
        }                                        \
    } while (0)

// Every lane of a mask set (all bits).
#define VVR_ALL(mask)                                                       \
    ((__builtin_bit_cast(U64, mask)[0] & __builtin_bit_cast(U64, mask)[1] & \
      __builtin_bit_cast(U64, mask)[2] & __builtin_bit_cast(U64, mask)[3]) == ~std::uint64_t{0})

// Classifies and learns pixels [0, count) (count a multiple of kLanes).
VVR_MIXTURE_CLONES void update_pixels(const State& s, std::size_t count, const Constants& k) {
    const MixtureParams& p = k.p;
    const F alpha = F{} + k.alpha;
    const F keep = F{} + (1.0f - k.alpha);
    const F decay = F{} + k.alpha * p.complexity_reduction;  // Zivkovic's prune term
    const F zero = F{};
    const F one = F{} + 1.0f;
    // A colour that fits a mode (var_threshold_gen) is then within the
    // background test's distance too, unless the thresholds are the other way round.
    const bool fit_is_background = p.var_threshold_gen <= p.var_threshold;
    // Local copies: the stores through F* may alias the State's pointers.
    float* const w_at[kModes] = {s.w[0], s.w[1], s.w[2]};
    float* const v_at[kModes] = {s.v[0], s.v[1], s.v[2]};
    float* const m_at[kModes][3] = {{s.m[0][0], s.m[0][1], s.m[0][2]},
                                    {s.m[1][0], s.m[1][1], s.m[1][2]},
                                    {s.m[2][0], s.m[2][1], s.m[2][2]}};
    const float* const x_at[3] = {s.x[0], s.x[1], s.x[2]};
    std::uint8_t* const mask_at = s.mask;
    for (std::size_t i = 0; i < count; i += kLanes) {
        const F x[3] = {VVR_LD(x_at[0] + i), VVR_LD(x_at[1] + i), VVR_LD(x_at[2] + i)};
        F w[kModes];
        F v[kModes];
        F m[kModes][3];
        for (int j = 0; j < kModes; ++j) w[j] = VVR_LD(w_at[j] + i);
        v[0] = VVR_LD(v_at[0] + i);
        for (int c = 0; c < 3; ++c) m[0][c] = VVR_LD(m_at[0][c] + i);

        // The common case first: every lane fits its heaviest mode. Only that
        // mode learns, the others' weights decay in order (no sorting, no new
        // mode), and every lane is background.
        {
            const F d0 = x[0] - m[0][0];
            const F d1 = x[1] - m[0][1];
            const F d2 = x[2] - m[0][2];
            const F dist2 = d0 * d0 + d1 * d1 + d2 * d2;
            const I match = (w[0] > zero) & (dist2 < p.var_threshold_gen * v[0]);
            if (fit_is_background && VVR_ALL(match)) {
                F weight = keep * w[0] - decay + alpha;
                const F q = alpha / weight;
                m[0][0] += q * d0;
                m[0][1] += q * d1;
                m[0][2] += q * d2;
                F var = v[0] + q * (dist2 - v[0]);
                var = var < p.var_min ? F{} + p.var_min : var;
                var = var > p.var_max ? F{} + p.var_max : var;
                w[0] = weight;
                F total = weight;
                for (int j = 1; j < kModes; ++j) {
                    const F decayed = keep * w[j] - decay;
                    w[j] = ((w[j] > zero) & (decayed >= decay)) ? decayed : zero;
                    total += w[j];
                }
                const F norm = one / total;
                for (int j = 0; j < kModes; ++j) {
                    w[j] *= norm;
                    VVR_ST(w_at[j] + i, w[j]);
                }
                VVR_ST(v_at[0] + i, var);
                for (int c = 0; c < 3; ++c) VVR_ST(m_at[0][c] + i, m[0][c]);
                std::memset(mask_at + i, 0, kLanes);
                continue;
            }
        }

        for (int j = 1; j < kModes; ++j) {
            v[j] = VVR_LD(v_at[j] + i);
            for (int c = 0; c < 3; ++c) m[j][c] = VVR_LD(m_at[j][c] + i);
        }
        I fits = I{};
        I background = I{};
        F total = zero;
        for (int j = 0; j < kModes; ++j) {
            const I active = w[j] > zero;
            F weight = keep * w[j] - decay;
            const F d0 = x[0] - m[j][0];
            const F d1 = x[1] - m[j][1];
            const F d2 = x[2] - m[j][2];
            const F dist2 = d0 * d0 + d1 * d1 + d2 * d2;
            const I open = active & ~fits;
            background |= open & (total < p.background_ratio) & (dist2 < p.var_threshold * v[j]);
            const I match = open & (dist2 < p.var_threshold_gen * v[j]);
            weight = match ? weight + alpha : weight;
            const F q = alpha / (match ? weight : one);
            m[j][0] = match ? m[j][0] + q * d0 : m[j][0];
            m[j][1] = match ? m[j][1] + q * d1 : m[j][1];
            m[j][2] = match ? m[j][2] + q * d2 : m[j][2];
            F var = v[j] + q * (dist2 - v[j]);
            var = var < p.var_min ? F{} + p.var_min : var;
            var = var > p.var_max ? F{} + p.var_max : var;
            v[j] = match ? var : v[j];
            fits |= match;
            // A mode whose weight falls under the prune term is dropped.
            w[j] = (active & (weight >= decay)) ? weight : zero;
            total += w[j];
        }
        const F norm = one / (total > zero ? total : one);
        for (int j = 0; j < kModes; ++j) w[j] *= norm;
        VVR_SORT_PAIR(0, 1);
        VVR_SORT_PAIR(1, 2);
        VVR_SORT_PAIR(0, 1);

        // A colour no mode fits replaces the lightest mode (or fills an empty one).
        const I fresh = ~fits;
        const I alone = (w[0] <= zero) & (w[1] <= zero);
        w[0] = fresh ? w[0] * keep : w[0];
        w[1] = fresh ? w[1] * keep : w[1];
        w[2] = fresh ? (alone ? one : alpha) : w[2];
        v[2] = fresh ? F{} + p.var_init : v[2];
        for (int c = 0; c < 3; ++c) m[2][c] = fresh ? x[c] : m[2][c];
        VVR_SORT_PAIR(1, 2);
        VVR_SORT_PAIR(0, 1);

        // Shadows (Prati et al.): the colour is a background mode's darkened
        // by a factor in [tau, 1], within the background test's distance.
        I shadow = I{};
        if (p.detect_shadows && !VVR_ALL(background)) {
            I done = background;
            F weights = zero;
            for (int j = 0; j < kModes; ++j) {
                const F num = m[j][0] * x[0] + m[j][1] * x[1] + m[j][2] * x[2];
                const F den = m[j][0] * m[j][0] + m[j][1] * m[j][1] + m[j][2] * m[j][2];
                const I open = ~done & (w[j] > zero) & (den > zero);
                const I in_range = (num <= den) & (num >= p.shadow_tau * den);
                const F a = num / (den > zero ? den : one);
                const F e0 = a * m[j][0] - x[0];
                const F e1 = a * m[j][1] - x[1];
                const F e2 = a * m[j][2] - x[2];
                const F dist2 = e0 * e0 + e1 * e1 + e2 * e2;
                shadow |= open & in_range & (dist2 < p.var_threshold * v[j] * a * a);
                weights += w[j];
                done |= shadow | (weights > p.background_ratio) | (den <= zero);
            }
        }
        const I label = background ? I{} : (shadow ? I{} + 127 : I{} + 255);
        for (int l = 0; l < kLanes; ++l) mask_at[i + l] = static_cast<std::uint8_t>(label[l]);

        for (int j = 0; j < kModes; ++j) {
            VVR_ST(w_at[j] + i, w[j]);
            VVR_ST(v_at[j] + i, v[j]);
            for (int c = 0; c < 3; ++c) VVR_ST(m_at[j][c] + i, m[j][c]);
        }
    }
}

#undef VVR_ALL
#undef VVR_SORT_PAIR
#undef VVR_LD
#undef VVR_ST

// BGR rows to three planes of floats.
VVR_MIXTURE_CLONES void split_channels(const cv::Mat& bgr, float* b, float* g, float* r) {
    for (int y = 0; y < bgr.rows; ++y) {
        const std::uint8_t* row = bgr.ptr<std::uint8_t>(y);
        const std::size_t at = static_cast<std::size_t>(y) * static_cast<std::size_t>(bgr.cols);
        for (int x = 0; x < bgr.cols; ++x) {
            b[at + x] = row[3 * x];
            g[at + x] = row[3 * x + 1];
            r[at + x] = row[3 * x + 2];
        }
    }
}

}  // namespace

GaussianMixture::GaussianMixture(MixtureParams params) : params_(params) {}

bool GaussianMixture::vectorised() {
#if defined(__x86_64__) && !defined(__clang__)
    return __builtin_cpu_supports("x86-64-v3");
#else
    return false;
#endif
}

void GaussianMixture::apply(cv::InputArray image, cv::OutputArray fgmask, double learningRate) {
    const cv::Mat frame = image.getMat();
    VVR_CHECK(frame.type() == CV_8UC3, "Gaussian mixture: frames must be BGR CV_8UC3");
    if (frame.size() != size_) {
        size_ = frame.size();
        frames_ = 0;
        count_ = static_cast<std::size_t>(size_.area());
        padded_ = (count_ + kLanes - 1) / kLanes * kLanes;
        for (int j = 0; j < kModes; ++j) {
            weight_[j].assign(padded_, 0.0f);
            var_[j].assign(padded_, params_.var_init);
            for (auto& plane : mean_[j]) plane.assign(padded_, 0.0f);
        }
        for (auto& plane : input_) plane.assign(padded_, 0.0f);
        mask_.assign(padded_, 0);
    }
    ++frames_;
    double rate = learningRate;
    if (rate < 0.0 || frames_ == 1) rate = 1.0 / static_cast<double>(std::min(2 * frames_, 500LL));
    rate = std::min(rate, 1.0);

    split_channels(frame, input_[0].data(), input_[1].data(), input_[2].data());
    State s{};
    for (int j = 0; j < kModes; ++j) {
        s.w[j] = weight_[j].data();
        s.v[j] = var_[j].data();
        for (int c = 0; c < 3; ++c) s.m[j][c] = mean_[j][c].data();
    }
    for (int c = 0; c < 3; ++c) s.x[c] = input_[c].data();
    s.mask = mask_.data();
    update_pixels(s, padded_, Constants{static_cast<float>(rate), params_});

    fgmask.create(size_, CV_8UC1);
    cv::Mat out = fgmask.getMat();
    for (int y = 0; y < size_.height; ++y) {
        std::memcpy(out.ptr(y), mask_.data() + static_cast<std::size_t>(y) * size_.width,
                    static_cast<std::size_t>(size_.width));
    }
}

void GaussianMixture::getBackgroundImage(cv::OutputArray backgroundImage) const {
    backgroundImage.create(size_, CV_8UC3);
    cv::Mat out = backgroundImage.getMat();
    for (int y = 0; y < size_.height; ++y) {
        auto* row = out.ptr<std::uint8_t>(y);
        for (int x = 0; x < size_.width; ++x) {
            const std::size_t i = static_cast<std::size_t>(y) * size_.width + x;
            float sum[3] = {0.0f, 0.0f, 0.0f};
            float total = 0.0f;
            for (int j = 0; j < kModes && weight_[j][i] > 0.0f; ++j) {
                for (int c = 0; c < 3; ++c) sum[c] += weight_[j][i] * mean_[j][c][i];
                total += weight_[j][i];
                if (total > params_.background_ratio) break;
            }
            for (int c = 0; c < 3; ++c) {
                row[3 * x + c] =
                    cv::saturate_cast<std::uint8_t>(total > 0.0f ? sum[c] / total : 0.0f);
            }
        }
    }
}

}  // namespace vvr::pipeline
