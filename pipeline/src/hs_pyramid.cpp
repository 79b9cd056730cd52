// Coarse-to-fine Horn–Schunck with warping (hs-pyramid), on top of the SPEC §2
// iteration in horn_schunck.cpp, and its building blocks: bilinear warping,
// the median filter on the flow and flow upsampling. The blocks work on
// FlowPlanes, row bands in parallel on the workspace's threads, with kernels
// compiled per instruction set as in horn_schunck.cpp.

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <utility>
#include <vector>

#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>
#endif

#include <opencv2/core.hpp>

#include "vvr/config/result.hpp"
#include "vvr/pipeline/horn_schunck.hpp"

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

#define VVR_PYR_DEFINE_KERNELS(SUFFIX, ATTR, N)                                               \
    ATTR void median_row_##SUFFIX(const float* up, const float* mid, const float* down,       \
                                  float* out, float* tmp, int w, int d) {                     \
        median_row_body<N>(up, mid, down, out, tmp, w, d);                                    \
    }                                                                                         \
    template <typename T>                                                                     \
    ATTR void pyr_down_row_##SUFFIX(const T* r0, const T* r1, const T* r2, const T* r3,       \
                                    const T* r4, float* out, float* tmp, int w, int ow) {     \
        pyr_down_row_body<N, T>(r0, r1, r2, r3, r4, out, tmp, w, ow,                          \
                                std::make_index_sequence<N>{});                               \
    }                                                                                         \
    ATTR void upsample_row_##SUFFIX(const float* a, const float* b, bool average, float* out, \
                                    float* tmp, int cw) {                                     \
        upsample_row_body<N>(a, b, average, out, tmp, cw, std::make_index_sequence<N>{});     \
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
};

PyrKernels pyr_kernels(HsIsa isa) {
    if (isa == HsIsa::automatic) isa = hs_best_isa();
    VVR_CHECK(hs_isa_supported(isa), "the CPU cannot run the requested kernels");
    switch (isa) {
#if VVR_PYR_X86
        case HsIsa::avx512:
            return {median_row_avx512, upsample_row_avx512, warp_row_avx512,
                    pyr_down_row_avx512<float>, pyr_down_row_avx512<std::uint8_t>};
        case HsIsa::avx2:
            return {median_row_avx2, upsample_row_avx2, warp_row_avx2, pyr_down_row_avx2<float>,
                    pyr_down_row_avx2<std::uint8_t>};
#endif
        default:
            return {median_row_generic, upsample_row_generic, warp_row_generic,
                    pyr_down_row_generic<float>, pyr_down_row_generic<std::uint8_t>};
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

// One pyramid level down, rows in parallel: cv::pyrDown's kernel (our border
// is replicated; the reflected one of OpenCV makes no difference to flow).
void pyr_down(const cv::Mat& src, cv::Mat& dst, HornSchunckWorkspace& ws, HsIsa isa) {
    VVR_CHECK(src.type() == CV_8UC1 || src.type() == CV_32FC1);
    const PyrKernels k = pyr_kernels(isa);
    const int w = src.cols;
    const int h = src.rows;
    const cv::Size ds = half(src.size());
    dst.create(ds, CV_32FC1);
    ws.parallel_rows(ds.height, ds.width, [&](int r0, int r1) {
        float* tmp = thread_scratch(3 * (static_cast<std::size_t>(w) + 64));
        for (int j = r0; j < r1; ++j) {
            int r[5];
            for (int i = 0; i < 5; ++i) r[i] = std::clamp(2 * j + i - 2, 0, h - 1);
            if (src.type() == CV_8UC1) {
                k.pyr_down_u8(src.ptr<std::uint8_t>(r[0]), src.ptr<std::uint8_t>(r[1]),
                              src.ptr<std::uint8_t>(r[2]), src.ptr<std::uint8_t>(r[3]),
                              src.ptr<std::uint8_t>(r[4]), dst.ptr<float>(j), tmp, w, ds.width);
            } else {
                k.pyr_down_f32(src.ptr<float>(r[0]), src.ptr<float>(r[1]), src.ptr<float>(r[2]),
                               src.ptr<float>(r[3]), src.ptr<float>(r[4]), dst.ptr<float>(j), tmp,
                               w, ds.width);
            }
        }
    });
}

void to_float(const cv::Mat& src, cv::Mat& dst, HornSchunckWorkspace& ws) {
    dst.create(src.size(), CV_32FC1);
    ws.parallel_rows(src.rows, src.cols, [&](int r0, int r1) {
        src.rowRange(r0, r1).convertTo(dst.rowRange(r0, r1), CV_32F);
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
    VVR_CHECK(aperture == 3 || aperture == 5, "median aperture must be 3 or 5");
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
    VVR_CHECK(settings.levels >= 0 && settings.min_size >= 1 && settings.warps >= 1 &&
              settings.iterations >= 0 && settings.finest_iterations >= 0 &&
              settings.alpha2 > 0.0f && settings.finest_alpha2 > 0.0f);
    VVR_CHECK(settings.median == 0 || settings.median == 3 || settings.median == 5,
              "median aperture must be 0, 3 or 5");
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
    prev_.resize(n);
    next_.resize(n);
    flow_.resize(n);
    to_float(prev, prev_[0], hs_);
    to_float(next, next_[0], hs_);
    for (std::size_t l = 1; l < n; ++l) {
        pyr_down(prev_[l - 1], prev_[l], hs_, isa_);
        pyr_down(next_[l - 1], next_[l], hs_, isa_);
    }

    HornSchunckParams params;
    params.isa = isa_;
    for (int l = levels - 1; l >= 0; --l) {
        const auto li = static_cast<std::size_t>(l);
        FlowPlanes& f = flow_[li];
        if (l == levels - 1) {
            f.create(prev_[li].size());
            f.set_zero();
        } else {
            upsample_flow(flow_[li + 1], prev_[li].size(), f, hs_);
        }
        // Coarse levels find the large motions with little smoothing; the
        // finest level smooths more, which averages out the noise of the
        // (8-bit) data term there.
        params.iterations = l == 0 ? settings_.finest_iterations : settings_.iterations;
        params.alpha2 = l == 0 ? settings_.finest_alpha2 : settings_.alpha2;
        if (params.iterations == 0) continue;
        for (int k = 0; k < settings_.warps; ++k) {
            warp_bilinear(next_[li], f, warped_, hs_, isa_);
            horn_schunck_warped(prev_[li], warped_, f, params, hs_);
            // At the finest level one median after the last warp is as
            // accurate as one per warp (flow tests), and cheaper.
            if (settings_.median == 0 || (l == 0 && k + 1 < settings_.warps)) continue;
            median_filter(f, smooth_, settings_.median, hs_, isa_);
            swap(f, smooth_);
        }
    }
    flow_[0].to_interleaved(flow);
}

}  // namespace vvr::pipeline
