// Coarse-to-fine Horn–Schunck with warping (hs-pyramid), on top of the SPEC §2
// iteration in horn_schunck.cpp, and its building blocks: bilinear warping,
// the median filter on the flow and flow upsampling. The blocks work on
// FlowPlanes, row bands in parallel on the workspace's threads, with kernels
// compiled per instruction set as in horn_schunck.cpp.

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <utility>
#include <vector>

#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>
#endif

#include <opencv2/core.hpp>

#include "vvr/config/result.hpp"
#include "vvr/pipeline/flow/horn_schunck.hpp"

namespace vvr::pipeline {
namespace {

// GCC vector extensions, as in horn_schunck.cpp: one source per width, the
// enclosing function's target attribute picks the instructions.
template <int N>
struct Vec {
    typedef float F __attribute__((vector_size(4 * N), aligned(4), may_alias));
};

#define VVR_LD(p) (*reinterpret_cast<const F*>(p))
#define VVR_ST(p, v) (*reinterpret_cast<F*>(p) = (v))

// Helpers take vectors by reference (see horn_schunck.cpp: -Wpsabi).
template <int N>
[[gnu::always_inline]] inline void vmin(typename Vec<N>::F& r, const typename Vec<N>::F& a,
                                        const typename Vec<N>::F& b) {
    r = a < b ? a : b;
}
template <int N>
[[gnu::always_inline]] inline void vmax(typename Vec<N>::F& r, const typename Vec<N>::F& a,
                                        const typename Vec<N>::F& b) {
    r = a < b ? b : a;
}
template <int N>
[[gnu::always_inline]] inline void load_as_float(typename Vec<N>::F& v, const float* p) {
    v = *reinterpret_cast<const typename Vec<N>::F*>(p);
}
template <int N>
[[gnu::always_inline]] inline void load_as_float(typename Vec<N>::F& v, const std::uint8_t* p) {
    typedef std::uint8_t U8 __attribute__((vector_size(N), aligned(1), may_alias));
    v = __builtin_convertvector(*reinterpret_cast<const U8*>(p), typename Vec<N>::F);
}

// Sorts (a, b, c) lane-wise.
template <int N>
[[gnu::always_inline]] inline void sort3(typename Vec<N>::F& a, typename Vec<N>::F& b,
                                         typename Vec<N>::F& c) {
    typename Vec<N>::F t;
    vmin<N>(t, a, b);
    vmax<N>(b, a, b);
    a = t;
    vmin<N>(t, b, c);
    vmax<N>(c, b, c);
    b = t;
    vmin<N>(t, a, b);
    vmax<N>(b, a, b);
    a = t;
}
// Median of (a, b, c) lane-wise: max(min(a, b), min(max(a, b), c)).
template <int N>
[[gnu::always_inline]] inline void median3(typename Vec<N>::F& r, const typename Vec<N>::F& a,
                                           const typename Vec<N>::F& b,
                                           const typename Vec<N>::F& c) {
    typename Vec<N>::F lo, hi;
    vmin<N>(lo, a, b);
    vmax<N>(hi, a, b);
    vmin<N>(hi, hi, c);
    vmax<N>(r, lo, hi);
}

// Median of the 3×3 samples at offsets {−d, 0, d}² of one row. `up`, `mid`,
// `down` are rows y − d, y, y + d (clamped by the caller), padded to whole
// vectors; `tmp` holds 3·(w + 64) floats. Sorting each column of three once
// and then taking med3(max of the lows, med3 of the middles, min of the highs)
// gives the exact median of nine.
template <int N>
[[gnu::always_inline]] inline void median_row_body(const float* __restrict up,
                                                   const float* __restrict mid,
                                                   const float* __restrict down,
                                                   float* __restrict out, float* __restrict tmp,
                                                   int w, int d) {
    using F = typename Vec<N>::F;
    const int stride = w + 64;
    float* __restrict lo = tmp + 16;
    float* __restrict me = lo + stride;
    float* __restrict hi = me + stride;
    for (int x = 0; x < w; x += N) {
        F a = VVR_LD(up + x);
        F b = VVR_LD(mid + x);
        F c = VVR_LD(down + x);
        sort3<N>(a, b, c);
        VVR_ST(lo + x, a);
        VVR_ST(me + x, b);
        VVR_ST(hi + x, c);
    }
    // Replicated columns.
    for (float* r : {lo, me, hi}) {
        for (int k = 1; k <= d; ++k) {
            r[-k] = r[0];
            r[w - 1 + k] = r[w - 1];
        }
    }
    for (int x = 0; x < w; x += N) {
        F l, h, m, t;
        vmax<N>(l, VVR_LD(lo + x - d), VVR_LD(lo + x));
        vmax<N>(l, l, VVR_LD(lo + x + d));
        vmin<N>(h, VVR_LD(hi + x - d), VVR_LD(hi + x));
        vmin<N>(h, h, VVR_LD(hi + x + d));
        median3<N>(m, VVR_LD(me + x - d), VVR_LD(me + x), VVR_LD(me + x + d));
        median3<N>(t, l, m, h);
        VVR_ST(out + x, t);
    }
}

// Upsampling of one row by two in the pyrDown geometry (coarse pixel i sits at
// fine pixel 2i), flow scaled by two: fine 2i = 2 c(i), fine 2i + 1 =
// c(i) + c(i + 1). `a`, `b` are the coarse rows above and below (the same for
// even fine rows), `tmp` holds cw + 64 floats, `out` gets 2·⌈cw/N⌉·N floats.
template <int N, std::size_t... I>
[[gnu::always_inline]] inline void upsample_row_body(const float* __restrict a,
                                                     const float* __restrict b, bool average,
                                                     float* __restrict out, float* __restrict tmp,
                                                     int cw, std::index_sequence<I...>) {
    using F = typename Vec<N>::F;
    float* __restrict c = tmp + 16;
    for (int x = 0; x < cw; x += N) {
        const F va = VVR_LD(a + x);
        VVR_ST(c + x, average ? 0.5f * (va + VVR_LD(b + x)) : va);
    }
    c[cw] = c[cw - 1];  // replicated column
    for (int x = 0; x < cw; x += N) {
        const F even = 2.0f * VVR_LD(c + x);
        const F odd = VVR_LD(c + x) + VVR_LD(c + x + 1);
        VVR_ST(out + 2 * x,
               __builtin_shufflevector(
                   even, odd, (static_cast<int>(I) / 2 + (static_cast<int>(I) % 2) * N)...));
        VVR_ST(out + 2 * x + N, __builtin_shufflevector(even, odd,
                                                        (N / 2 + static_cast<int>(I) / 2 +
                                                         (static_cast<int>(I) % 2) * N)...));
    }
}

// One row of a Gaussian pyramid level down (the 5-tap [1 4 6 4 1]/16 kernel of
// cv::pyrDown, both ways, keeping every other pixel; replicated border): the
// five source rows are summed vertically into `tmp`, split into even and odd
// columns, and combined. `tmp` holds 3·(w + 64) floats.
template <int N, typename T, std::size_t... I>
[[gnu::always_inline]] inline void pyr_down_row_body(const T* __restrict r0, const T* __restrict r1,
                                                     const T* __restrict r2, const T* __restrict r3,
                                                     const T* __restrict r4, float* __restrict out,
                                                     float* __restrict tmp, int w, int ow,
                                                     std::index_sequence<I...>) {
    using F = typename Vec<N>::F;
    const int stride = w + 64;
    float* __restrict col = tmp + 16;
    float* __restrict even = col + stride;
    float* __restrict odd = even + stride / 2 + 16;
    int x = 0;
    for (; x + N <= w; x += N) {
        F a, b, c, d, e;
        load_as_float<N>(a, r0 + x);
        load_as_float<N>(b, r1 + x);
        load_as_float<N>(c, r2 + x);
        load_as_float<N>(d, r3 + x);
        load_as_float<N>(e, r4 + x);
        VVR_ST(col + x, (a + e) + 4.0f * (b + d) + 6.0f * c);
    }
    for (; x < w; ++x) {
        col[x] = (static_cast<float>(r0[x]) + static_cast<float>(r4[x])) +
                 4.0f * (static_cast<float>(r1[x]) + static_cast<float>(r3[x])) +
                 6.0f * static_cast<float>(r2[x]);
    }
    // Replicated columns: two on the left, up to three on the right (odd w).
    col[-2] = col[-1] = col[0];
    col[w] = col[w + 1] = col[w + 2] = col[w - 1];
    // even[i] = col[2i], odd[i] = col[2i + 1], for i in [−1, ow].
    for (x = -1; x + N <= ow + 1; x += N) {
        const F a = VVR_LD(col + 2 * x);
        const F b = VVR_LD(col + 2 * x + N);
        VVR_ST(even + x, __builtin_shufflevector(a, b, (2 * static_cast<int>(I))...));
        VVR_ST(odd + x, __builtin_shufflevector(a, b, (2 * static_cast<int>(I) + 1)...));
    }
    for (; x <= ow; ++x) {
        even[x] = col[2 * x];
        odd[x] = col[2 * x + 1];
    }
    constexpr float k = 1.0f / 256.0f;
    for (x = 0; x + N <= ow; x += N) {
        const F s = (VVR_LD(even + x - 1) + VVR_LD(even + x + 1)) +
                    4.0f * (VVR_LD(odd + x - 1) + VVR_LD(odd + x)) + 6.0f * VVR_LD(even + x);
        VVR_ST(out + x, s * k);
    }
    for (; x < ow; ++x) {
        out[x] = ((even[x - 1] + even[x + 1]) + 4.0f * (odd[x - 1] + odd[x]) + 6.0f * even[x]) * k;
    }
}

// One row of the high-pass of an image (structure–texture split): the row
// minus its Gaussian blur, a separable kernel k[0..r] (k[0] the centre) of
// radius r ≤ kMaxRadius. `rows` are the source rows y − r .. y + r (clamped by
// the caller), rows[r] the row itself; `tmp` holds w + 2·kMaxRadius + 2N + 32
// floats.
constexpr int kMaxRadius = 8;
constexpr float kMaxHighpassSigma = 3.0f;  // radius ⌈2.5σ⌉ <= kMaxRadius
constexpr int kMaxMedian = 15;             // median apertures: tmp rows pad 16 columns

template <int N, int R>
[[gnu::always_inline]] inline void highpass_row_body(const float* const* rows, const float* k,
                                                     float* __restrict out, float* __restrict tmp,
                                                     int w) {
    using F = typename Vec<N>::F;
    float* __restrict c = tmp + kMaxRadius + 16;
    const float* mid = rows[R];
    int x = 0;
    for (; x + N <= w; x += N) {
        F s = k[0] * VVR_LD(mid + x);
        for (int i = 1; i <= R; ++i)
            s += k[i] * (VVR_LD(rows[R - i] + x) + VVR_LD(rows[R + i] + x));
        VVR_ST(c + x, s);
    }
    for (; x < w; ++x) {
        float s = k[0] * mid[x];
        for (int i = 1; i <= R; ++i) s += k[i] * (rows[R - i][x] + rows[R + i][x]);
        c[x] = s;
    }
    for (int i = 1; i <= R; ++i) {  // replicated columns
        c[-i] = c[0];
        c[w - 1 + i] = c[w - 1];
    }
    for (x = 0; x + N <= w; x += N) {
        F s = k[0] * VVR_LD(c + x);
        for (int i = 1; i <= R; ++i) s += k[i] * (VVR_LD(c + x - i) + VVR_LD(c + x + i));
        VVR_ST(out + x, VVR_LD(mid + x) - s);
    }
    for (; x < w; ++x) {
        float s = k[0] * c[x];
        for (int i = 1; i <= R; ++i) s += k[i] * (c[x - i] + c[x + i]);
        out[x] = mid[x] - s;
    }
}

// The radius as a compile-time constant, so the taps stay in registers.
template <int N, int R = 1>
[[gnu::always_inline]] inline void highpass_row_dispatch(const float* const* rows, const float* k,
                                                         int r, float* out, float* tmp, int w) {
    if constexpr (R < kMaxRadius) {
        if (r != R) return highpass_row_dispatch<N, R + 1>(rows, k, r, out, tmp, w);
    }
    highpass_row_body<N, R>(rows, k, out, tmp, w);
}

// 1/√d for d > 0 (bit-trick estimate and two Newton steps, ~5e-6 relative):
// enough for weights.
template <int N>
[[gnu::always_inline]] inline void rsqrt_approx(typename Vec<N>::F& y,
                                                const typename Vec<N>::F& d) {
    using F = typename Vec<N>::F;
    typedef std::int32_t I __attribute__((vector_size(4 * N), aligned(4), may_alias));
    y = (F)(0x5f375a86 - ((I)d >> 1));
    const F half = d * 0.5f;
    y = y * (1.5f - half * y * y);
    y = y * (1.5f - half * y * y);
}

// Edge weights of one row (see smoothness_weights): `i0`, `i1` the image rows
// y and y + 1, `u0`, `v0`, `u1`, `v1` the flow rows; `right` gets w values
// (the last 0), `down` w values (all 0 when `last_row`).
template <int N>
[[gnu::always_inline]] inline void weights_row_body(
    const float* __restrict i0, const float* __restrict i1, const float* __restrict u0,
    const float* __restrict v0, const float* __restrict u1, const float* __restrict v1, float ik2,
    float eps, bool last_row, float* __restrict right, float* __restrict down, int w) {
    using F = typename Vec<N>::F;
    const float e2 = eps * eps;
    auto weight = [&](F& out, const F& di, const F& du, const F& dv) {
        out = 1.0f / (1.0f + ik2 * (di * di));
        if (eps > 0.0f) {
            F r;
            rsqrt_approx<N>(r, du * du + dv * dv + e2);
            out = out * (eps * r);
        }
    };
    auto weight1 = [&](float di, float du, float dv) {
        float out = 1.0f / (1.0f + ik2 * di * di);
        if (eps > 0.0f) out *= eps / std::sqrt(du * du + dv * dv + e2);
        return out;
    };
    int x = 0;
    for (; x + N < w; x += N) {
        F r;
        weight(r, VVR_LD(i0 + x + 1) - VVR_LD(i0 + x), VVR_LD(u0 + x + 1) - VVR_LD(u0 + x),
               VVR_LD(v0 + x + 1) - VVR_LD(v0 + x));
        VVR_ST(right + x, r);
    }
    for (; x + 1 < w; ++x)
        right[x] = weight1(i0[x + 1] - i0[x], u0[x + 1] - u0[x], v0[x + 1] - v0[x]);
    right[w - 1] = 0.0f;
    if (last_row) {
        for (x = 0; x < w; ++x) down[x] = 0.0f;
        return;
    }
    for (x = 0; x + N <= w; x += N) {
        F d;
        weight(d, VVR_LD(i1 + x) - VVR_LD(i0 + x), VVR_LD(u1 + x) - VVR_LD(u0 + x),
               VVR_LD(v1 + x) - VVR_LD(v0 + x));
        VVR_ST(down + x, d);
    }
    for (; x < w; ++x) down[x] = weight1(i1[x] - i0[x], u1[x] - u0[x], v1[x] - v0[x]);
}

#undef VVR_LD
#undef VVR_ST

// Bilinear sample of `img` (rows of `step` floats, w × h) at p + (u, v) for one
// row, coordinates clamped to the image. Scalar: the gathers dominate.
void warp_row_scalar(const float* img, std::size_t step, int w, int h, int y, const float* u,
                     const float* v, float* out, int n, int x_offset = 0) {
    const float xmax = static_cast<float>(w - 1);
    const float ymax = static_cast<float>(h - 1);
    const float fy0 = static_cast<float>(y);
    for (int x = 0; x < n; ++x) {
        const float sx = std::clamp(static_cast<float>(x + x_offset) + u[x], 0.0f, xmax);
        const float sy = std::clamp(fy0 + v[x], 0.0f, ymax);
        // x0 ≤ w − 2 so that x0 + 1 stays inside; at sx = w − 1 the weight is 1.
        const int x0 = std::min(static_cast<int>(sx), std::max(w - 2, 0));
        const int y0 = std::min(static_cast<int>(sy), std::max(h - 2, 0));
        const int x1 = std::min(x0 + 1, w - 1);
        const int y1 = std::min(y0 + 1, h - 1);
        const float fx = sx - static_cast<float>(x0);
        const float fy = sy - static_cast<float>(y0);
        const float* r0 = img + static_cast<std::size_t>(y0) * step;
        const float* r1 = img + static_cast<std::size_t>(y1) * step;
        const float top = r0[x0] + fx * (r0[x1] - r0[x0]);
        const float bottom = r1[x0] + fx * (r1[x1] - r1[x0]);
        out[x] = top + fy * (bottom - top);
    }
}

using WarpRowFn = void (*)(const float*, std::size_t, int, int, int, const float*, const float*,
                           float*, int);

#if defined(__x86_64__) || defined(__i386__)
// GCC 12 flags the _mm512_undefined_ps() inside its own intrinsics as maybe
// uninitialized (a known false positive).
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
// The same with gathers: 16 or 8 pixels at a time, the scalar loop for the tail.
__attribute__((target("arch=x86-64-v4"))) void warp_row_avx512(const float* img, std::size_t step,
                                                               int w, int h, int y, const float* u,
                                                               const float* v, float* out, int n) {
    if (w < 2 || h < 2) return warp_row_scalar(img, step, w, h, y, u, v, out, n);
    const __m512 zero = _mm512_setzero_ps();
    const __m512 xmax = _mm512_set1_ps(static_cast<float>(w - 1));
    const __m512 ymax = _mm512_set1_ps(static_cast<float>(h - 1));
    const __m512i x0max = _mm512_set1_epi32(w - 2);
    const __m512i y0max = _mm512_set1_epi32(h - 2);
    const __m512i vstep = _mm512_set1_epi32(static_cast<int>(step));
    const __m512 lanes = _mm512_setr_ps(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
    const __m512 fy0 = _mm512_set1_ps(static_cast<float>(y));
    int x = 0;
    for (; x + 16 <= n; x += 16) {
        const __m512 xs = _mm512_add_ps(lanes, _mm512_set1_ps(static_cast<float>(x)));
        const __m512 sx =
            _mm512_min_ps(_mm512_max_ps(_mm512_add_ps(xs, _mm512_loadu_ps(u + x)), zero), xmax);
        const __m512 sy =
            _mm512_min_ps(_mm512_max_ps(_mm512_add_ps(fy0, _mm512_loadu_ps(v + x)), zero), ymax);
        const __m512i x0 = _mm512_min_epi32(_mm512_cvttps_epi32(sx), x0max);
        const __m512i y0 = _mm512_min_epi32(_mm512_cvttps_epi32(sy), y0max);
        const __m512 fx = _mm512_sub_ps(sx, _mm512_cvtepi32_ps(x0));
        const __m512 fy = _mm512_sub_ps(sy, _mm512_cvtepi32_ps(y0));
        const __m512i one = _mm512_set1_epi32(1);
        __m512 p00, p01, p10, p11;
        // Smooth flow: the 16 samples usually come from one pair of rows and
        // a 32-pixel window of them, where two-register permutes replace the
        // (slow) gathers.
        const int row = _mm_cvtsi128_si32(_mm512_castsi512_si128(y0));
        const int base =
            std::clamp(_mm_cvtsi128_si32(_mm512_castsi512_si128(x0)) - 8, 0, std::max(w - 32, 0));
        const __m512i idx = _mm512_sub_epi32(x0, _mm512_set1_epi32(base));
        const __mmask16 same_row = _mm512_cmpeq_epi32_mask(y0, _mm512_set1_epi32(row));
        const __mmask16 in_window = _mm512_cmple_epu32_mask(idx, _mm512_set1_epi32(30));
        if (w >= 32 && (same_row & in_window) == 0xFFFF) {
            const float* r0 = img + static_cast<std::size_t>(row) * step + base;
            const float* r1 = r0 + step;
            const __m512 a0 = _mm512_loadu_ps(r0), a1 = _mm512_loadu_ps(r0 + 16);
            const __m512 b0 = _mm512_loadu_ps(r1), b1 = _mm512_loadu_ps(r1 + 16);
            const __m512i idx1 = _mm512_add_epi32(idx, one);
            p00 = _mm512_permutex2var_ps(a0, idx, a1);
            p01 = _mm512_permutex2var_ps(a0, idx1, a1);
            p10 = _mm512_permutex2var_ps(b0, idx, b1);
            p11 = _mm512_permutex2var_ps(b0, idx1, b1);
        } else {
            const __m512i i00 = _mm512_add_epi32(_mm512_mullo_epi32(y0, vstep), x0);
            const __m512i i10 = _mm512_add_epi32(i00, vstep);
            p00 = _mm512_i32gather_ps(i00, img, 4);
            p01 = _mm512_i32gather_ps(_mm512_add_epi32(i00, one), img, 4);
            p10 = _mm512_i32gather_ps(i10, img, 4);
            p11 = _mm512_i32gather_ps(_mm512_add_epi32(i10, one), img, 4);
        }
        const __m512 top = _mm512_fmadd_ps(fx, _mm512_sub_ps(p01, p00), p00);
        const __m512 bottom = _mm512_fmadd_ps(fx, _mm512_sub_ps(p11, p10), p10);
        _mm512_storeu_ps(out + x, _mm512_fmadd_ps(fy, _mm512_sub_ps(bottom, top), top));
    }
    warp_row_scalar(img, step, w, h, y, u + x, v + x, out + x, n - x, x);
}

__attribute__((target("arch=x86-64-v3"))) void warp_row_avx2(const float* img, std::size_t step,
                                                             int w, int h, int y, const float* u,
                                                             const float* v, float* out, int n) {
    if (w < 2 || h < 2) return warp_row_scalar(img, step, w, h, y, u, v, out, n);
    const __m256 zero = _mm256_setzero_ps();
    const __m256 xmax = _mm256_set1_ps(static_cast<float>(w - 1));
    const __m256 ymax = _mm256_set1_ps(static_cast<float>(h - 1));
    const __m256i x0max = _mm256_set1_epi32(w - 2);
    const __m256i y0max = _mm256_set1_epi32(h - 2);
    const __m256i vstep = _mm256_set1_epi32(static_cast<int>(step));
    const __m256 lanes = _mm256_setr_ps(0, 1, 2, 3, 4, 5, 6, 7);
    const __m256 fy0 = _mm256_set1_ps(static_cast<float>(y));
    int x = 0;
    for (; x + 8 <= n; x += 8) {
        const __m256 xs = _mm256_add_ps(lanes, _mm256_set1_ps(static_cast<float>(x)));
        const __m256 sx =
            _mm256_min_ps(_mm256_max_ps(_mm256_add_ps(xs, _mm256_loadu_ps(u + x)), zero), xmax);
        const __m256 sy =
            _mm256_min_ps(_mm256_max_ps(_mm256_add_ps(fy0, _mm256_loadu_ps(v + x)), zero), ymax);
        const __m256i x0 = _mm256_min_epi32(_mm256_cvttps_epi32(sx), x0max);
        const __m256i y0 = _mm256_min_epi32(_mm256_cvttps_epi32(sy), y0max);
        const __m256 fx = _mm256_sub_ps(sx, _mm256_cvtepi32_ps(x0));
        const __m256 fy = _mm256_sub_ps(sy, _mm256_cvtepi32_ps(y0));
        const __m256i i00 = _mm256_add_epi32(_mm256_mullo_epi32(y0, vstep), x0);
        const __m256i i10 = _mm256_add_epi32(i00, vstep);
        const __m256i one = _mm256_set1_epi32(1);
        const __m256 p00 = _mm256_i32gather_ps(img, i00, 4);
        const __m256 p01 = _mm256_i32gather_ps(img, _mm256_add_epi32(i00, one), 4);
        const __m256 p10 = _mm256_i32gather_ps(img, i10, 4);
        const __m256 p11 = _mm256_i32gather_ps(img, _mm256_add_epi32(i10, one), 4);
        const __m256 top = _mm256_fmadd_ps(fx, _mm256_sub_ps(p01, p00), p00);
        const __m256 bottom = _mm256_fmadd_ps(fx, _mm256_sub_ps(p11, p10), p10);
        _mm256_storeu_ps(out + x, _mm256_fmadd_ps(fy, _mm256_sub_ps(bottom, top), top));
    }
    warp_row_scalar(img, step, w, h, y, u + x, v + x, out + x, n - x, x);
}
#pragma GCC diagnostic pop
#endif

template <typename T>
using PyrDownRowFn = void (*)(const T*, const T*, const T*, const T*, const T*, float*, float*, int,
                              int);
using MedianRowFn = void (*)(const float*, const float*, const float*, float*, float*, int, int);
using UpsampleRowFn = void (*)(const float*, const float*, bool, float*, float*, int);
using HighpassRowFn = void (*)(const float* const*, const float*, int, float*, float*, int);
using WeightsRowFn = void (*)(const float*, const float*, const float*, const float*, const float*,
                              const float*, float, float, bool, float*, float*, int);

#define VVR_PYR_DEFINE_KERNELS(SUFFIX, ATTR, N)                                                  \
    ATTR void median_row_##SUFFIX(const float* up, const float* mid, const float* down,          \
                                  float* out, float* tmp, int w, int d) {                        \
        median_row_body<N>(up, mid, down, out, tmp, w, d);                                       \
    }                                                                                            \
    template <typename T>                                                                        \
    ATTR void pyr_down_row_##SUFFIX(const T* r0, const T* r1, const T* r2, const T* r3,          \
                                    const T* r4, float* out, float* tmp, int w, int ow) {        \
        pyr_down_row_body<N, T>(r0, r1, r2, r3, r4, out, tmp, w, ow,                             \
                                std::make_index_sequence<N>{});                                  \
    }                                                                                            \
    ATTR void upsample_row_##SUFFIX(const float* a, const float* b, bool average, float* out,    \
                                    float* tmp, int cw) {                                        \
        upsample_row_body<N>(a, b, average, out, tmp, cw, std::make_index_sequence<N>{});        \
    }                                                                                            \
    ATTR void highpass_row_##SUFFIX(const float* const* rows, const float* k, int r, float* out, \
                                    float* tmp, int w) {                                         \
        highpass_row_dispatch<N>(rows, k, r, out, tmp, w);                                       \
    }                                                                                            \
    ATTR void weights_row_##SUFFIX(const float* i0, const float* i1, const float* u0,            \
                                   const float* v0, const float* u1, const float* v1, float ik2, \
                                   float eps, bool last_row, float* right, float* down, int w) { \
        weights_row_body<N>(i0, i1, u0, v0, u1, v1, ik2, eps, last_row, right, down, w);         \
    }

#if defined(__x86_64__) || defined(__i386__)
#define VVR_PYR_X86 1
VVR_PYR_DEFINE_KERNELS(avx512, __attribute__((target("arch=x86-64-v4,prefer-vector-width=512"))),
                       16)
VVR_PYR_DEFINE_KERNELS(avx2, __attribute__((target("arch=x86-64-v3"))), 8)
#else
#define VVR_PYR_X86 0
#endif
VVR_PYR_DEFINE_KERNELS(generic, , 4)
#undef VVR_PYR_DEFINE_KERNELS

void warp_row_generic(const float* img, std::size_t step, int w, int h, int y, const float* u,
                      const float* v, float* out, int n) {
    warp_row_scalar(img, step, w, h, y, u, v, out, n);
}

struct PyrKernels {
    MedianRowFn median;
    UpsampleRowFn upsample;
    WarpRowFn warp;
    PyrDownRowFn<float> pyr_down_f32;
    PyrDownRowFn<std::uint8_t> pyr_down_u8;
    HighpassRowFn highpass;
    WeightsRowFn weights;
};

PyrKernels pyr_kernels(HsIsa isa) {
    if (isa == HsIsa::automatic) isa = hs_best_isa();
    VVR_CHECK(hs_isa_supported(isa), "the CPU cannot run the requested kernels");
    switch (isa) {
#if VVR_PYR_X86
        case HsIsa::avx512:
            return {median_row_avx512,
                    upsample_row_avx512,
                    warp_row_avx512,
                    pyr_down_row_avx512<float>,
                    pyr_down_row_avx512<std::uint8_t>,
                    highpass_row_avx512,
                    weights_row_avx512};
        case HsIsa::avx2:
            return {median_row_avx2,
                    upsample_row_avx2,
                    warp_row_avx2,
                    pyr_down_row_avx2<float>,
                    pyr_down_row_avx2<std::uint8_t>,
                    highpass_row_avx2,
                    weights_row_avx2};
#endif
        default:
            return {median_row_generic,
                    upsample_row_generic,
                    warp_row_generic,
                    pyr_down_row_generic<float>,
                    pyr_down_row_generic<std::uint8_t>,
                    highpass_row_generic,
                    weights_row_generic};
    }
}

cv::Size half(cv::Size s) { return {(s.width + 1) / 2, (s.height + 1) / 2}; }

// Row scratch of the calling thread (the workspace's threads persist, so this
// is allocated once per thread, not per call).
float* thread_scratch(std::size_t n) {
    thread_local std::vector<float> buffer;
    if (buffer.size() < n) buffer.resize(n);
    return buffer.data();
}

}  // namespace

namespace {

// The operations on the two frames come in pairs, done in one parallel run
// (each run wakes the workspace's threads).
struct FramePair {
    const cv::Mat* src[2];
    cv::Mat* dst[2];
};

// One pyramid level down, rows in parallel: cv::pyrDown's kernel (our border
// is replicated; the reflected one of OpenCV makes no difference to flow).
void pyr_down(const FramePair& frames, HornSchunckWorkspace& ws, HsIsa isa) {
    const PyrKernels k = pyr_kernels(isa);
    const cv::Mat& first = *frames.src[0];
    VVR_CHECK(first.type() == CV_8UC1 || first.type() == CV_32FC1);
    const int w = first.cols;
    const int h = first.rows;
    const cv::Size ds = half(first.size());
    for (cv::Mat* dst : frames.dst) dst->create(ds, CV_32FC1);
    ws.parallel_rows(ds.height, ds.width, [&](int r0, int r1) {
        float* tmp = thread_scratch(3 * (static_cast<std::size_t>(w) + 64));
        for (int f = 0; f < 2; ++f) {
            const cv::Mat& src = *frames.src[f];
            cv::Mat& dst = *frames.dst[f];
            for (int j = r0; j < r1; ++j) {
                int r[5];
                for (int i = 0; i < 5; ++i) r[i] = std::clamp(2 * j + i - 2, 0, h - 1);
                if (src.type() == CV_8UC1) {
                    k.pyr_down_u8(src.ptr<std::uint8_t>(r[0]), src.ptr<std::uint8_t>(r[1]),
                                  src.ptr<std::uint8_t>(r[2]), src.ptr<std::uint8_t>(r[3]),
                                  src.ptr<std::uint8_t>(r[4]), dst.ptr<float>(j), tmp, w, ds.width);
                } else {
                    k.pyr_down_f32(src.ptr<float>(r[0]), src.ptr<float>(r[1]), src.ptr<float>(r[2]),
                                   src.ptr<float>(r[3]), src.ptr<float>(r[4]), dst.ptr<float>(j),
                                   tmp, w, ds.width);
                }
            }
        }
    });
}

// dst = src − (src blurred by a Gaussian of σ), replicated border.
void highpass(const FramePair& frames, float sigma, HornSchunckWorkspace& ws, HsIsa isa) {
    const HighpassRowFn fn = pyr_kernels(isa).highpass;
    const int r = std::clamp(static_cast<int>(std::ceil(2.5f * sigma)), 1, kMaxRadius);
    float k[kMaxRadius + 1];
    float sum = 0.0f;
    for (int i = 0; i <= r; ++i) {
        k[i] = std::exp(-0.5f * static_cast<float>(i * i) / (sigma * sigma));
        sum += i == 0 ? k[i] : 2.0f * k[i];
    }
    for (int i = 0; i <= r; ++i) k[i] /= sum;
    const int w = frames.src[0]->cols;
    const int h = frames.src[0]->rows;
    for (int f = 0; f < 2; ++f) frames.dst[f]->create(frames.src[f]->size(), CV_32FC1);
    ws.parallel_rows(h, w, [&](int r0, int r1) {
        float* tmp = thread_scratch(static_cast<std::size_t>(w) + 2 * kMaxRadius + 96);
        const float* rows[2 * kMaxRadius + 1];
        for (int f = 0; f < 2; ++f) {
            const cv::Mat& src = *frames.src[f];
            for (int y = r0; y < r1; ++y) {
                for (int i = -r; i <= r; ++i) {
                    rows[i + r] = src.ptr<float>(std::clamp(y + i, 0, h - 1));
                }
                fn(rows, k, r, frames.dst[f]->ptr<float>(y), tmp, w);
            }
        }
    });
}

void to_float(const FramePair& frames, HornSchunckWorkspace& ws) {
    for (int f = 0; f < 2; ++f) frames.dst[f]->create(frames.src[f]->size(), CV_32FC1);
    const cv::Mat& first = *frames.src[0];
    ws.parallel_rows(first.rows, first.cols, [&](int r0, int r1) {
        for (int f = 0; f < 2; ++f) {
            frames.src[f]->rowRange(r0, r1).convertTo(frames.dst[f]->rowRange(r0, r1), CV_32F);
        }
    });
}

// Edge weights of the weighted smoothness term (horn_schunck_warped): the
// image-driven factor 1/(1 + (ΔI/κ)²) of `image` (κ > 0) times the
// Charbonnier factor ε/√(|Δw|² + ε²) of `flow` (ε > 0).
void smoothness_weights(const cv::Mat& image, float kappa, const FlowPlanes& flow, float eps,
                        FlowPlanes& out, HornSchunckWorkspace& ws, HsIsa isa) {
    const WeightsRowFn fn = pyr_kernels(isa).weights;
    const int w = flow.size().width;
    const int h = flow.size().height;
    out.create(flow.size());
    const float ik2 = kappa > 0.0f ? 1.0f / (kappa * kappa) : 0.0f;
    ws.parallel_rows(h, w, [&](int r0, int r1) {
        for (int y = r0; y < r1; ++y) {
            const int yd = std::min(y + 1, h - 1);
            fn(image.ptr<float>(y), image.ptr<float>(yd), flow.u().ptr<float>(y),
               flow.v().ptr<float>(y), flow.u().ptr<float>(yd), flow.v().ptr<float>(yd), ik2, eps,
               y + 1 == h, out.u().ptr<float>(y), out.v().ptr<float>(y), w);
        }
    });
}

}  // namespace

void warp_bilinear(const cv::Mat& image, const FlowPlanes& flow, cv::Mat& warped,
                   HornSchunckWorkspace& ws, HsIsa isa) {
    VVR_CHECK(image.type() == CV_32FC1 && image.size() == flow.size(),
              "warp_bilinear needs a CV_32FC1 image of the flow's size");
    const WarpRowFn warp_row = pyr_kernels(isa).warp;
    warped.create(flow.size(), CV_32FC1);
    const int w = image.cols;
    const int h = image.rows;
    const auto* img = image.ptr<float>();
    const std::size_t step = image.step1();
    ws.parallel_rows(h, w, [&](int r0, int r1) {
        for (int y = r0; y < r1; ++y) {
            warp_row(img, step, w, h, y, flow.u().ptr<float>(y), flow.v().ptr<float>(y),
                     warped.ptr<float>(y), w);
        }
    });
}

void median_filter(const FlowPlanes& in, FlowPlanes& out, int aperture, HornSchunckWorkspace& ws,
                   HsIsa isa) {
    VVR_CHECK(aperture >= 3 && aperture % 2 == 1 && aperture <= kMaxMedian,
              "median aperture must be odd, 3..15");
    VVR_CHECK(&in != &out && !in.empty());
    const PyrKernels k = pyr_kernels(isa);
    const int d = aperture / 2;
    const int w = in.size().width;
    const int h = in.size().height;
    out.create(in.size());
    ws.parallel_rows(h, w, [&](int r0, int r1) {
        // Three rows of column-sorted values, padded on both sides.
        float* t = thread_scratch(3 * (static_cast<std::size_t>(w) + 64) + 32);
        for (int y = r0; y < r1; ++y) {
            const int yu = std::max(y - d, 0);
            const int yd = std::min(y + d, h - 1);
            for (int p = 0; p < 2; ++p) {
                const cv::Mat& src = p == 0 ? in.u() : in.v();
                cv::Mat& dst = p == 0 ? out.u() : out.v();
                k.median(src.ptr<float>(yu), src.ptr<float>(y), src.ptr<float>(yd),
                         dst.ptr<float>(y), t, w, d);
            }
        }
    });
}

void upsample_flow(const FlowPlanes& coarse, cv::Size size, FlowPlanes& fine,
                   HornSchunckWorkspace& ws) {
    const cv::Size cs = coarse.size();
    VVR_CHECK(!coarse.empty() && half(size) == cs,
              "upsample_flow goes from a pyrDown level to the next finer one");
    VVR_CHECK(&coarse != &fine);
    const PyrKernels k = pyr_kernels(HsIsa::automatic);
    fine.create(size);
    const int cw = cs.width;
    ws.parallel_rows(size.height, size.width, [&](int r0, int r1) {
        // The kernel writes 2·⌈cw/N⌉·N floats, which may pass the fine row's
        // padding; it writes to `row` and the row is copied.
        const std::size_t n = 2 * (static_cast<std::size_t>(cw) + 16);
        float* row = thread_scratch(n + static_cast<std::size_t>(cw) + 96);
        float* tmp = row + n;
        for (int y = r0; y < r1; ++y) {
            const int j = y / 2;
            const int j1 = std::min(j + 1, cs.height - 1);
            for (int p = 0; p < 2; ++p) {
                const cv::Mat& src = p == 0 ? coarse.u() : coarse.v();
                cv::Mat& dst = p == 0 ? fine.u() : fine.v();
                k.upsample(src.ptr<float>(j), src.ptr<float>(j1), y % 2 == 1, row, tmp, cw);
                std::copy_n(row, size.width, dst.ptr<float>(y));
            }
        }
    });
}

HsPyramid::HsPyramid(const config::HsPyramidSettings& settings, int threads, HsIsa isa)
    : settings_(settings), isa_(isa), hs_(threads) {
    VVR_CHECK(settings.levels >= 0 && settings.min_size >= 1 && settings.max_size >= 0 &&
              settings.warps >= 1 && settings.finest_warps >= 1 && settings.iterations >= 0 &&
              settings.finest_iterations >= 0 && settings.alpha2 > 0.0f &&
              settings.finest_alpha2 > 0.0f && settings.highpass_sigma >= 0.0f &&
              settings.highpass_sigma <= kMaxHighpassSigma && settings.data_eps >= 0.0f &&
              settings.edge_kappa >= 0.0f && settings.flow_eps >= 0.0f);
    VVR_CHECK(settings.median == 0 || settings.median == 3 || settings.median == 5,
              "median aperture must be 0, 3 or 5");
    VVR_CHECK(
        settings.wide_median == 0 || (settings.wide_median % 2 == 1 && settings.wide_median >= 3 &&
                                      settings.wide_median <= kMaxMedian),
        "wide median aperture must be 0 or odd, 3..15");
}

int HsPyramid::levels_for(cv::Size size) const {
    int n = 1;
    for (cv::Size s = half(size); std::min(s.width, s.height) >= settings_.min_size; s = half(s)) {
        if (settings_.levels > 0 && n >= settings_.levels) break;
        ++n;
    }
    return n;
}

void HsPyramid::compute(const cv::Mat& prev, const cv::Mat& next, cv::Mat& flow) {
    VVR_CHECK(!prev.empty() && prev.size() == next.size() && prev.type() == next.type() &&
                  (prev.type() == CV_8UC1 || prev.type() == CV_32FC1),
              "frames must be non-empty, of one size, both CV_8UC1 or both CV_32FC1");
    const int levels = levels_for(prev.size());
    const auto n = static_cast<std::size_t>(levels);
    // Buffers per level, so that each keeps its size from frame to frame.
    for (auto* v : {&prev_, &next_, &hp_prev_, &hp_next_, &warped_}) v->resize(n);
    flow_.resize(n);
    smooth_.resize(n);
    to_float({{&prev, &next}, {&prev_[0], &next_[0]}}, hs_);
    for (std::size_t l = 1; l < n; ++l) {
        pyr_down({{&prev_[l - 1], &next_[l - 1]}, {&prev_[l], &next_[l]}}, hs_, isa_);
    }
    // Levels larger than max_size are only upsampled to (like DIS's finest
    // scale): at 768×576 the flow is solved at 384×288.
    std::size_t solved = 0;  // finest level that is solved
    while (settings_.max_size > 0 && solved + 1 < n &&
           std::max(prev_[solved].cols, prev_[solved].rows) > settings_.max_size) {
        ++solved;
    }
    // Structure–texture split: the flow is estimated on the frames minus their
    // blur (per level, so every level keeps its band), where a change of
    // brightness or contrast between the frames, shading and slow gradients
    // no longer violate the brightness constancy of the data term.
    const bool highpassed = settings_.highpass_sigma > 0.0f;
    if (highpassed) {
        for (std::size_t l = solved; l < n; ++l) {
            highpass({{&prev_[l], &next_[l]}, {&hp_prev_[l], &hp_next_[l]}},
                     settings_.highpass_sigma, hs_, isa_);
        }
    }
    const std::vector<cv::Mat>& prev_in = highpassed ? hp_prev_ : prev_;
    const std::vector<cv::Mat>& next_in = highpassed ? hp_next_ : next_;
    const bool weighted = settings_.edge_kappa > 0.0f || settings_.flow_eps > 0.0f;

    HornSchunckParams params;
    params.isa = isa_;
    params.robust_eps = settings_.data_eps;
    for (int l = levels - 1; l >= 0; --l) {
        const auto li = static_cast<std::size_t>(l);
        FlowPlanes& f = flow_[li];
        if (l == levels - 1) {
            f.create(prev_[li].size());
            f.set_zero();
        } else {
            upsample_flow(flow_[li + 1], prev_[li].size(), f, hs_);
        }
        if (li < solved) continue;
        // Coarse levels find the large motions with little smoothing; the
        // finest level smooths more, which averages out the noise of the
        // (8-bit) data term there.
        const bool finest = l == 0;
        params.iterations = finest ? settings_.finest_iterations : settings_.iterations;
        params.alpha2 = finest ? settings_.finest_alpha2 : settings_.alpha2;
        if (params.iterations == 0) continue;
        const int warps = finest ? settings_.finest_warps : settings_.warps;
        for (int k = 0; k < warps; ++k) {
            cv::Mat& warped = warped_[li];
            warp_bilinear(next_in[li], f, warped, hs_, isa_);
            // Edge weights from the current flow (lagged robust smoothness)
            // and the reference frame's edges.
            if (weighted) {
                smoothness_weights(prev_in[li], settings_.edge_kappa, f, settings_.flow_eps,
                                   weights_, hs_, isa_);
            }
            horn_schunck_warped(prev_in[li], warped, f, params, hs_,
                                weighted ? &weights_ : nullptr);
            // The median between warps removes what linearisation leaves (on
            // coarse levels, where the motion boundaries form, after every
            // warp; at the finest level after the last one only).
            if (finest && k + 1 < warps) continue;
            for (const int aperture : {settings_.wide_median, settings_.median}) {
                if (aperture == 0) continue;
                median_filter(f, smooth_[li], aperture, hs_, isa_);
                swap(f, smooth_[li]);
            }
        }
    }
    flow_[0].to_interleaved(flow);
}

}  // namespace vvr::pipeline
