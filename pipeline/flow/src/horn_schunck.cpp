// Horn–Schunck optical flow (SPEC §2): the fast implementation.
//
// Why it looks the way it does (384×288, 60 iterations, 2 cores):
// - The update is rewritten with per-pixel coefficients e = I_x/√d, f = I_y/√d,
//   g = I_t/√d, d = α² + I_x² + I_y²:  t = e ū + f v̄ + g,  u = ū − e t,  v = v̄ − f t.
//   That is the SPEC §2 formula exactly, with three coefficient planes and four
//   multiply-adds per pixel; u and v are updated in one loop.
// - hs takes I_x, I_y, I_t from Horn and Schunck's 2×2×2 cube of the two frames
//   (the header says where that puts the flow); they enter only the
//   coefficients, computed once per estimate, so the iteration is the same for
//   every derivative estimate. hs-pyramid's warped variant keeps central
//   differences at the pixel: it warps `next` by the flow at p to p + w(p), so
//   its flow must sit on the pixels.
// - ū = (sep121(u) − 4u)/12: the Horn–Schunck weights (1/6 edges, 1/12
//   diagonals) are the separable [1 2 1]⊗[1 2 1] kernel minus its centre.
// - Temporal blocking: one pass over the rows advances several iterations,
//   a wavefront of rows held in a small ring per iteration level, so the
//   planes stream through the caches once per pass instead of once per iteration.
// - Threads split the rows into bands; each band recomputes a halo of rows that
//   shrinks by one per level (a trapezoid), so threads only meet once per pass.
//   Waking a thread costs tens of microseconds, so workers spin briefly before
//   they block.
// - The row kernels are compiled for AVX-512, AVX2+FMA and the baseline and the
//   best one is picked at run time (no -march=native in the shipped build).
// - hs-pyramid's variant (horn_schunck_warped with edge weights) has a second
//   row kernel: a weighted mean of the four edge neighbours, with the fixed
//   planes (coefficients, weights) in half precision where the CPU converts
//   it, as that loop is bound by its loads.

#include "vvr/pipeline/flow/horn_schunck.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <new>
#include <thread>
#include <type_traits>
#include <utility>
#include <vector>

#include <opencv2/core.hpp>

#include "vvr/config/result.hpp"

namespace vvr::pipeline {
namespace {

// ---------------------------------------------------------------------------
// Row kernels. Written once as always_inline bodies and instantiated inside
// functions with different target attributes: the body is inlined and
// vectorised for each instruction set. The bodies use nothing but plain loops
// and builtins, so no shared inline function gets compiled for a wider ISA.

using Clock = std::chrono::steady_clock;

// GCC vector extensions: one source for every width, and the target attribute
// of the enclosing function decides the instructions (4 lanes: SSE2, 8: AVX2,
// 16: AVX-512). Unaligned, aliasing-safe loads and stores, like __m256_u.
template <int N>
struct Vec {
    typedef float F __attribute__((vector_size(4 * N), aligned(4), may_alias));
    typedef std::int32_t I __attribute__((vector_size(4 * N), aligned(4), may_alias));
    typedef std::uint8_t U8 __attribute__((vector_size(N), aligned(1), may_alias));
    typedef std::uint16_t H __attribute__((vector_size(2 * N), aligned(2), may_alias));
};

// Storage of the planes that stay fixed during the weighted iteration
// (coefficients and edge weights): half precision where the instruction set
// converts it (F16C with AVX2, AVX-512), which halves the loads that bound
// that loop; float otherwise. Half keeps ~5e-4 relative precision, far below
// what matters for flow. The conversions are inline assembly, as GCC
// scalarises vector conversions of _Float16 and its intrinsics cannot be
// inlined into these target-neutral bodies.
#if defined(__x86_64__) || defined(__i386__)
template <int N>
using Store = std::conditional_t<(N >= 8), std::uint16_t, float>;
#else
template <int N>
using Store = float;
#endif

template <int N>
[[gnu::always_inline]] inline void load_stored(typename Vec<N>::F& v, const Store<N>* p) {
    if constexpr (std::is_same_v<Store<N>, float>) {
        v = *reinterpret_cast<const typename Vec<N>::F*>(p);
    } else if constexpr (N == 16) {
        asm("vcvtph2ps %1, %g0" : "=v"(v) : "m"(*reinterpret_cast<const typename Vec<N>::H*>(p)));
    } else {
        static_assert(N == 8);
        asm("vcvtph2ps %1, %t0" : "=v"(v) : "m"(*reinterpret_cast<const typename Vec<N>::H*>(p)));
    }
}
template <int N>
[[gnu::always_inline]] inline void store_stored(Store<N>* p, const typename Vec<N>::F& v) {
    if constexpr (std::is_same_v<Store<N>, float>) {
        *reinterpret_cast<typename Vec<N>::F*>(p) = v;
    } else if constexpr (N == 16) {
        asm("vcvtps2ph $0, %g1, %0" : "=m"(*reinterpret_cast<typename Vec<N>::H*>(p)) : "v"(v));
    } else {
        static_assert(N == 8);
        asm("vcvtps2ph $0, %t1, %0" : "=m"(*reinterpret_cast<typename Vec<N>::H*>(p)) : "v"(v));
    }
}

// Helpers take vectors by reference: a vector passed by value to a function
// without the wide target would change the ABI (GCC's -Wpsabi), even though
// everything here is inlined into a function of the right target.
template <int N>
[[gnu::always_inline]] inline void load(typename Vec<N>::F& v, const float* p) {
    v = *reinterpret_cast<const typename Vec<N>::F*>(p);
}
template <int N>
[[gnu::always_inline]] inline void load(typename Vec<N>::F& v, const std::uint8_t* p) {
    v = __builtin_convertvector(*reinterpret_cast<const typename Vec<N>::U8*>(p),
                                typename Vec<N>::F);
}

// 1/√d for d > 0: bit-trick estimate and three Newton steps, which reach float
// precision (vector extensions have no sqrt, and this needs no intrinsics).
template <int N>
[[gnu::always_inline]] inline void rsqrt(typename Vec<N>::F& y, const typename Vec<N>::F& d) {
    using F = typename Vec<N>::F;
    using I = typename Vec<N>::I;
    y = (F)(0x5f375a86 - ((I)d >> 1));
    const F half = d * 0.5f;
    y = y * (1.5f - half * y * y);
    y = y * (1.5f - half * y * y);
    y = y * (1.5f - half * y * y);
}

// Unaligned vector access inside the kernel bodies, where F is the vector type.
#define VVR_LD(p) (*reinterpret_cast<const F*>(p))
#define VVR_ST(p, v) (*reinterpret_cast<F*>(p) = (v))

// Neighbour vectors from registers: left(i) = [prev, cur][N − 1 + i],
// right(i) = [cur, next][i + 1]. Cheaper than unaligned reloads, which split
// cache lines at every 64-byte vector.
template <int N, std::size_t... I>
[[gnu::always_inline]] inline void shift_left_neighbours(typename Vec<N>::F& out,
                                                         const typename Vec<N>::F& prev,
                                                         const typename Vec<N>::F& cur,
                                                         std::index_sequence<I...>) {
    out = __builtin_shufflevector(prev, cur, (N - 1 + static_cast<int>(I))...);
}
template <int N, std::size_t... I>
[[gnu::always_inline]] inline void shift_right_neighbours(typename Vec<N>::F& out,
                                                          const typename Vec<N>::F& cur,
                                                          const typename Vec<N>::F& next,
                                                          std::index_sequence<I...>) {
    out = __builtin_shufflevector(cur, next, (1 + static_cast<int>(I))...);
}

// Vertical [1 2 1] of three rows at x.
template <int N>
[[gnu::always_inline]] inline void vertical_121(typename Vec<N>::F& out, const float* a,
                                                const float* b, const float* c) {
    using F = typename Vec<N>::F;
    out = VVR_LD(a) + VVR_LD(c) + 2.0f * VVR_LD(b);
}

// The SPEC §2 update of one vector at x, given the vertical sums left of,
// at and right of x: ū = (sep121(u) − 4u)/12 gives the Horn–Schunck weights
// (1/6 edge neighbours, 1/12 diagonals); then t = e ū + f v̄ + g,
// u = ū − e t, v = v̄ − f t.
template <int N>
[[gnu::always_inline]] inline void hs_update(
    const typename Vec<N>::F& lu, const typename Vec<N>::F& cu, const typename Vec<N>::F& ru,
    const typename Vec<N>::F& lv, const typename Vec<N>::F& cv, const typename Vec<N>::F& rv,
    const float* um, const float* vm, const float* e, const float* f, const float* g, float* uo,
    float* vo) {
    using F = typename Vec<N>::F;
    constexpr float k12 = 1.0f / 12.0f;
    constexpr float k3 = 1.0f / 3.0f;
    const F ub = ((lu + ru) + (cu + cu)) * k12 - VVR_LD(um) * k3;
    const F vb = ((lv + rv) + (cv + cv)) * k12 - VVR_LD(vm) * k3;
    const F ev = VVR_LD(e);
    const F fv = VVR_LD(f);
    const F t = ev * ub + (fv * vb + VVR_LD(g));
    VVR_ST(uo, ub - ev * t);
    VVR_ST(vo, vb - fv * t);
}

// One Horn–Schunck iteration of one row (SPEC §2): reads rows y−1, y, y+1 of u
// and v (already clamped by the caller) and the coefficients of row y, writes
// the row of the next iteration for columns [0, ⌈w/N⌉·N); the columns past w
// carry finite junk that never reaches a column < w. Borders are replicated.
template <int N>
[[gnu::always_inline]] inline void hs_row_body(
    const float* __restrict uu, const float* __restrict um, const float* __restrict ud,
    const float* __restrict vu, const float* __restrict vm, const float* __restrict vd,
    const float* __restrict e, const float* __restrict f, const float* __restrict g,
    float* __restrict uo, float* __restrict vo, int w) {
    using F = typename Vec<N>::F;
    using Lanes = std::make_index_sequence<N>;
    const int last = (w - 1) / N * N;  // start of the vector holding column w − 1
    F cu, cv, nu, nv, pu, pv, lu, lv, ru, rv;
    vertical_121<N>(cu, uu, um, ud);
    vertical_121<N>(cv, vu, vm, vd);
    pu = F{} + cu[0];  // replicated column −1
    pv = F{} + cv[0];
    int x = 0;
    for (; x < last; x += N) {
        vertical_121<N>(nu, uu + x + N, um + x + N, ud + x + N);
        vertical_121<N>(nv, vu + x + N, vm + x + N, vd + x + N);
        shift_left_neighbours<N>(lu, pu, cu, Lanes{});
        shift_left_neighbours<N>(lv, pv, cv, Lanes{});
        shift_right_neighbours<N>(ru, cu, nu, Lanes{});
        shift_right_neighbours<N>(rv, cv, nv, Lanes{});
        hs_update<N>(lu, cu, ru, lv, cv, rv, um + x, vm + x, e + x, f + x, g + x, uo + x, vo + x);
        pu = cu;
        pv = cv;
        cu = nu;
        cv = nv;
    }
    // Last vector: column w − 1's right neighbour is itself (replicated border).
    shift_left_neighbours<N>(lu, pu, cu, Lanes{});
    shift_left_neighbours<N>(lv, pv, cv, Lanes{});
    shift_right_neighbours<N>(ru, cu, cu, Lanes{});
    shift_right_neighbours<N>(rv, cv, cv, Lanes{});
    const int edge = w - 1 - x;
    ru[edge] = cu[edge];
    rv[edge] = cv[edge];
    hs_update<N>(lu, cu, ru, lv, cv, rv, um + x, vm + x, e + x, f + x, g + x, uo + x, vo + x);
}

// One iteration of one row with weighted smoothness (hs-pyramid): the mean
// of the four edge neighbours weighted by the edge weights, ū = iw·Σ w_j u_j
// with iw = 1/Σ w_j, then the update of hs_update. `wr` holds the weights of
// the edges to the right neighbours of row y (column w − 1 and the padding
// zero), `wdu` and `wd` those of the edges down from rows y − 1 and y (zero
// where there is no such row). Columns past w get finite junk, as above.
template <int N>
[[gnu::always_inline]] inline void hs_weighted_row_body(
    const float* __restrict uu, const float* __restrict um, const float* __restrict ud,
    const float* __restrict vu, const float* __restrict vm, const float* __restrict vd,
    const void* wr_, const void* wdu_, const void* wd_, const void* iw_, const void* e_,
    const void* f_, const void* g_, float* __restrict uo, float* __restrict vo, int w) {
    using F = typename Vec<N>::F;
    using S = Store<N>;
    using Lanes = std::make_index_sequence<N>;
    const S* __restrict wr = static_cast<const S*>(wr_);
    const S* __restrict wdu = static_cast<const S*>(wdu_);
    const S* __restrict wd = static_cast<const S*>(wd_);
    const S* __restrict iw = static_cast<const S*>(iw_);
    const S* __restrict e = static_cast<const S*>(e_);
    const S* __restrict f = static_cast<const S*>(f_);
    const S* __restrict g = static_cast<const S*>(g_);
    F pu = F{}, pv = F{}, pw = F{};  // the vectors left of x (column −1: weight 0)
    F cu = VVR_LD(um), cv = VVR_LD(vm), cw;
    load_stored<N>(cw, wr);
    for (int x = 0; x < w; x += N) {
        // Right of the last vector: anything finite, as column w − 1 has no
        // right edge (weight zero).
        const bool more = x + N < w;
        const F nu = more ? VVR_LD(um + x + N) : cu;
        const F nv = more ? VVR_LD(vm + x + N) : cv;
        F nw{};
        if (more) load_stored<N>(nw, wr + x + N);
        F lu, lv, lw, ru, rv;
        shift_left_neighbours<N>(lu, pu, cu, Lanes{});
        shift_left_neighbours<N>(lv, pv, cv, Lanes{});
        shift_left_neighbours<N>(lw, pw, cw, Lanes{});
        shift_right_neighbours<N>(ru, cu, nu, Lanes{});
        shift_right_neighbours<N>(rv, cv, nv, Lanes{});
        F up, down, inv, ev, fv, gv;
        load_stored<N>(up, wdu + x);
        load_stored<N>(down, wd + x);
        load_stored<N>(inv, iw + x);
        load_stored<N>(ev, e + x);
        load_stored<N>(fv, f + x);
        load_stored<N>(gv, g + x);
        // Keep these in registers: GCC would fold each use into a memory
        // operand, loading them twice (loads bound this loop).
        asm("" : "+v"(up), "+v"(down), "+v"(inv), "+v"(ev), "+v"(fv));
        const F ub = ((cw * ru + lw * lu) + (up * VVR_LD(uu + x) + down * VVR_LD(ud + x))) * inv;
        const F vb = ((cw * rv + lw * lv) + (up * VVR_LD(vu + x) + down * VVR_LD(vd + x))) * inv;
        const F t = ev * ub + (fv * vb + gv);
        VVR_ST(uo + x, ub - ev * t);
        VVR_ST(vo + x, vb - fv * t);
        pu = cu;
        pv = cv;
        pw = cw;
        cu = nu;
        cv = nv;
        cw = nw;
    }
}

// Coefficients of one row from the frames' rows y−1, y, y+1 (clamped by the
// caller): e = I_x s, f = I_y s, g = I_t s, s = 1/√(α² + I_x² + I_y²).
// Plain variant (hs): Horn and Schunck's own estimate, the mean of the four
// first differences along each axis over the 2×2×2 cube of columns x, x+1,
// rows y, y+1 and both frames (rows y−1 are not read); column w and row h
// replicate the last ones, so the cube of the last column (row) has I_x = 0
// (I_y = 0). Warped variant: central differences of the frames' mean and
// I_t = next − prev at the pixel; with u0/v0 the data term is linearised
// around the initial flow, I_t' = I_t − I_x u0 − I_y v0, and pixels warped
// from outside the image get s = 0 (no data term). Padding columns [w, stride) become 0. `tmp`
// holds 3·(stride + 32) floats. Warped only: eps > 0 scales α² by the Charbonnier factor √(r² +
// ε²)/ε of the residual r = I_t (robust data term); with edge weights (`wr`: right edges of row y,
// `wd`: down edges of row y, `wu`: down edges of row y − 1, zeros for row 0) α² is scaled by the
// pixel's mean edge weight, and e, f, g, 1/Σw and copies of the right and down weights go to the
// six Store rows `stored` instead of e, f, g.
template <int N, typename T, bool kWarped>
[[gnu::always_inline]] inline void coeff_row_body(
    const T* __restrict pu, const T* __restrict pm, const T* __restrict pd, const T* __restrict nu,
    const T* __restrict nm, const T* __restrict nd, const float* __restrict u0,
    const float* __restrict v0, float y, float xmax, float ymax, float alpha2, float eps,
    const float* __restrict wr, const float* __restrict wd, const float* __restrict wu,
    void* const* stored, float* __restrict e, float* __restrict f, float* __restrict g,
    float* __restrict tmp, int w, int stride) {
    using F = typename Vec<N>::F;
    using S = Store<N>;
    // Per column, padded on both sides, with M = prev + next and D = next − prev.
    // Warped: ms = M(y), dy = M(y+1) − M(y−1), it = D(y). Plain (the cube of
    // rows y, y+1): ms = M(y) + M(y+1), dy = M(y+1) − M(y), it = D(y) + D(y+1).
    float* __restrict ms = tmp + 16;
    float* __restrict dy = tmp + stride + 48;
    float* __restrict it = tmp + 2 * stride + 80;
    int x = 0;
    if constexpr (kWarped) {
        for (; x + N <= w; x += N) {
            F p, n, a, b, c, d;
            load<N>(p, pm + x);
            load<N>(n, nm + x);
            load<N>(a, pd + x);
            load<N>(b, nd + x);
            load<N>(c, pu + x);
            load<N>(d, nu + x);
            VVR_ST(ms + x, p + n);
            VVR_ST(it + x, n - p);
            VVR_ST(dy + x, (a + b) - (c + d));
        }
        for (; x < w; ++x) {
            const float p = static_cast<float>(pm[x]);
            const float n = static_cast<float>(nm[x]);
            ms[x] = p + n;
            it[x] = n - p;
            dy[x] = (static_cast<float>(pd[x]) + static_cast<float>(nd[x])) -
                    (static_cast<float>(pu[x]) + static_cast<float>(nu[x]));
        }
        ms[-1] = ms[0];
        ms[w] = ms[w - 1];
    } else {
        (void)pu;
        (void)nu;
        for (; x + N <= w; x += N) {
            F p0, p1, n0, n1;
            load<N>(p0, pm + x);
            load<N>(p1, pd + x);
            load<N>(n0, nm + x);
            load<N>(n1, nd + x);
            VVR_ST(ms + x, (p0 + p1) + (n0 + n1));
            VVR_ST(dy + x, (p1 + n1) - (p0 + n0));
            VVR_ST(it + x, (n0 + n1) - (p0 + p1));
        }
        for (; x < w; ++x) {
            const float p0 = static_cast<float>(pm[x]);
            const float p1 = static_cast<float>(pd[x]);
            const float n0 = static_cast<float>(nm[x]);
            const float n1 = static_cast<float>(nd[x]);
            ms[x] = (p0 + p1) + (n0 + n1);
            dy[x] = (p1 + n1) - (p0 + n0);
            it[x] = (n0 + n1) - (p0 + p1);
        }
        ms[w] = ms[w - 1];
        dy[w] = dy[w - 1];
        it[w] = it[w - 1];
    }
    F lane{};
    for (int i = 0; i < N; ++i) lane[i] = static_cast<float>(i);
    F pw{};  // right weights of the previous vector (column −1: none)
    for (x = 0; x < w; x += N) {
        F ix, iy, itv;
        if constexpr (kWarped) {
            // I_x = (M(x+1) − M(x−1))/2 with M = (prev + next)/2, hence the 1/4.
            ix = 0.25f * (VVR_LD(ms + x + 1) - VVR_LD(ms + x - 1));
            iy = 0.25f * VVR_LD(dy + x);
            itv = VVR_LD(it + x);
        } else {
            // The cube's four differences along each axis, averaged.
            ix = 0.25f * (VVR_LD(ms + x + 1) - VVR_LD(ms + x));
            iy = 0.25f * (VVR_LD(dy + x) + VVR_LD(dy + x + 1));
            itv = 0.25f * (VVR_LD(it + x) + VVR_LD(it + x + 1));
        }
        F s;
        F a2 = F{} + alpha2;
        if constexpr (kWarped) {
            // Weighted smoothness: the pixel's smoothness weight is its edges'
            // mean, and the row kernel needs the inverse of their sum.
            if (wr) {
                const F cw = VVR_LD(wr + x);
                F lw;
                shift_left_neighbours<N>(lw, pw, cw, std::make_index_sequence<N>{});
                pw = cw;
                const F dw = VVR_LD(wd + x);
                const F sum = (cw + lw) + (dw + VVR_LD(wu + x));
                a2 = a2 * (0.25f * sum);
                store_stored<N>(static_cast<S*>(stored[3]) + x, 1.0f / (sum + 1e-30f));
                store_stored<N>(static_cast<S*>(stored[4]) + x, cw);
                store_stored<N>(static_cast<S*>(stored[5]) + x, dw);
            }
            // Robust data term: the residual r at the linearisation point
            // weighs the data term by ε/√(r² + ε²) (Charbonnier, lagged), the
            // same as α² multiplied by √(r² + ε²)/ε.
            if (eps > 0.0f) {
                const F r2 = itv * itv + eps * eps;
                F rs;
                rsqrt<N>(rs, r2);
                rsqrt<N>(s, ix * ix + iy * iy + a2 * (r2 * rs) * (1.0f / eps));
            } else {
                rsqrt<N>(s, ix * ix + iy * iy + a2);
            }
        } else {
            (void)eps;
            (void)wr;
            (void)wd;
            (void)wu;
            (void)stored;
            (void)pw;
            (void)a2;
            rsqrt<N>(s, ix * ix + iy * iy + alpha2);
        }
        if constexpr (kWarped) {
            const F uv = VVR_LD(u0 + x);
            const F vv = VVR_LD(v0 + x);
            itv = itv - ix * uv - iy * vv;
            const F wx = lane + static_cast<float>(x) + uv;
            const F wy = vv + y;
            // Outside when a sign bit is set; vector comparisons would be
            // scalarised here (GCC lowers them before this body is inlined).
            using I = typename Vec<N>::I;
            const I outside = ((I)wx | (I)(xmax - wx) | (I)wy | (I)(ymax - wy)) >> 31;
            s = (F)((I)s & ~outside);
        } else {
            (void)u0;
            (void)v0;
            (void)y;
            (void)xmax;
            (void)ymax;
            (void)lane;
        }
        if (kWarped && wr) {
            store_stored<N>(static_cast<S*>(stored[0]) + x, ix * s);
            store_stored<N>(static_cast<S*>(stored[1]) + x, iy * s);
            store_stored<N>(static_cast<S*>(stored[2]) + x, itv * s);
        } else {
            VVR_ST(e + x, ix * s);
            VVR_ST(f + x, iy * s);
            VVR_ST(g + x, itv * s);
        }
    }
    if (kWarped && wr) {
        for (int k = 0; k < 6; ++k) {
            S* row = static_cast<S*>(stored[k]);
            for (x = w; x < stride; ++x) row[x] = S{};
        }
    } else {
        for (x = w; x < stride; ++x) e[x] = f[x] = g[x] = 0.0f;
    }
}
// Interleaved (u, v) pairs to planes and back, for the CV_32FC2 flow at the
// interface; whole vectors, then a scalar tail.
template <int N, std::size_t... I>
[[gnu::always_inline]] inline void split_row_body(const float* __restrict src, float* __restrict u,
                                                  float* __restrict v, int w,
                                                  std::index_sequence<I...>) {
    using F = typename Vec<N>::F;
    int x = 0;
    for (; x + N <= w; x += N) {
        const F a = VVR_LD(src + 2 * x);
        const F b = VVR_LD(src + 2 * x + N);
        VVR_ST(u + x, __builtin_shufflevector(a, b, (2 * static_cast<int>(I))...));
        VVR_ST(v + x, __builtin_shufflevector(a, b, (2 * static_cast<int>(I) + 1)...));
    }
    for (; x < w; ++x) {
        u[x] = src[2 * x];
        v[x] = src[2 * x + 1];
    }
}
template <int N, std::size_t... I>
[[gnu::always_inline]] inline void merge_row_body(const float* __restrict u,
                                                  const float* __restrict v, float* __restrict dst,
                                                  int w, std::index_sequence<I...>) {
    using F = typename Vec<N>::F;
    // Lane i of the low half takes u[i/2] or v[i/2]; the high half continues at N/2.
    int x = 0;
    for (; x + N <= w; x += N) {
        const F a = VVR_LD(u + x);
        const F b = VVR_LD(v + x);
        VVR_ST(dst + 2 * x,
               __builtin_shufflevector(
                   a, b, (static_cast<int>(I) / 2 + (static_cast<int>(I) % 2) * N)...));
        VVR_ST(dst + 2 * x + N,
               __builtin_shufflevector(
                   a, b, (N / 2 + static_cast<int>(I) / 2 + (static_cast<int>(I) % 2) * N)...));
    }
    for (; x < w; ++x) {
        dst[2 * x] = u[x];
        dst[2 * x + 1] = v[x];
    }
}

#undef VVR_LD
#undef VVR_ST

using HsRowFn = void (*)(const float*, const float*, const float*, const float*, const float*,
                         const float*, const float*, const float*, const float*, float*, float*,
                         int);

using HsWeightedRowFn = void (*)(const float*, const float*, const float*, const float*,
                                 const float*, const float*, const void*, const void*, const void*,
                                 const void*, const void*, const void*, const void*, float*, float*,
                                 int);

using SplitRowFn = void (*)(const float*, float*, float*, int);
using MergeRowFn = void (*)(const float*, const float*, float*, int);

template <typename T>
using CoeffRowFn = void (*)(const T*, const T*, const T*, const T*, const T*, const T*,
                            const float*, const float*, float, float, float, float, float,
                            const float*, const float*, const float*, void* const*, float*, float*,
                            float*, float*, int, int);

// One copy of every kernel per instruction set; ATTR is its target attribute.
#define VVR_HS_DEFINE_KERNELS(SUFFIX, ATTR, N)                                                     \
    ATTR void hs_row_##SUFFIX(const float* uu, const float* um, const float* ud, const float* vu,  \
                              const float* vm, const float* vd, const float* e, const float* f,    \
                              const float* g, float* uo, float* vo, int w) {                       \
        hs_row_body<N>(uu, um, ud, vu, vm, vd, e, f, g, uo, vo, w);                                \
    }                                                                                              \
    ATTR void hs_weighted_row_##SUFFIX(                                                            \
        const float* uu, const float* um, const float* ud, const float* vu, const float* vm,       \
        const float* vd, const void* wr, const void* wdu, const void* wd, const void* iw,          \
        const void* e, const void* f, const void* g, float* uo, float* vo, int w) {                \
        hs_weighted_row_body<N>(uu, um, ud, vu, vm, vd, wr, wdu, wd, iw, e, f, g, uo, vo, w);      \
    }                                                                                              \
    ATTR void split_row_##SUFFIX(const float* src, float* u, float* v, int w) {                    \
        split_row_body<N>(src, u, v, w, std::make_index_sequence<N>{});                            \
    }                                                                                              \
    ATTR void merge_row_##SUFFIX(const float* u, const float* v, float* dst, int w) {              \
        merge_row_body<N>(u, v, dst, w, std::make_index_sequence<N>{});                            \
    }                                                                                              \
    template <typename T, bool kWarped>                                                            \
    ATTR void coeff_row_##SUFFIX(const T* pu, const T* pm, const T* pd, const T* nu, const T* nm,  \
                                 const T* nd, const float* u0, const float* v0, float y,           \
                                 float xmax, float ymax, float alpha2, float eps, const float* wr, \
                                 const float* wd, const float* wu, void* const* stored, float* e,  \
                                 float* f, float* g, float* tmp, int w, int stride) {              \
        coeff_row_body<N, T, kWarped>(pu, pm, pd, nu, nm, nd, u0, v0, y, xmax, ymax, alpha2, eps,  \
                                      wr, wd, wu, stored, e, f, g, tmp, w, stride);                \
    }

#if defined(__x86_64__) || defined(__i386__)
#define VVR_HS_X86 1
VVR_HS_DEFINE_KERNELS(avx512, __attribute__((target("arch=x86-64-v4,prefer-vector-width=512"))), 16)
VVR_HS_DEFINE_KERNELS(avx2, __attribute__((target("arch=x86-64-v3"))), 8)
#else
#define VVR_HS_X86 0
#endif
VVR_HS_DEFINE_KERNELS(generic, , 4)
#undef VVR_HS_DEFINE_KERNELS

HsIsa resolve_isa(HsIsa isa) {
    if (isa == HsIsa::automatic) return hs_best_isa();
    VVR_CHECK(hs_isa_supported(isa), "the CPU cannot run the requested Horn–Schunck kernel");
    return isa;
}

struct Kernels {
    HsRowFn row;
    HsWeightedRowFn weighted_row;
    std::size_t stored_bytes;  // element size of the weighted iteration's fixed planes
    CoeffRowFn<std::uint8_t> coeff_u8;
    CoeffRowFn<float> coeff_f32;
    CoeffRowFn<std::uint8_t> coeff_u8_warped;
    CoeffRowFn<float> coeff_f32_warped;
    SplitRowFn split;
    MergeRowFn merge;
};

#define VVR_HS_KERNELS(SUFFIX, N)                                                      \
    Kernels {                                                                          \
        hs_row_##SUFFIX, hs_weighted_row_##SUFFIX, sizeof(Store<N>),                   \
            coeff_row_##SUFFIX<std::uint8_t, false>, coeff_row_##SUFFIX<float, false>, \
            coeff_row_##SUFFIX<std::uint8_t, true>, coeff_row_##SUFFIX<float, true>,   \
            split_row_##SUFFIX, merge_row_##SUFFIX                                     \
    }

Kernels kernels_for(HsIsa isa) {
    switch (resolve_isa(isa)) {
#if VVR_HS_X86
        case HsIsa::avx512:
            return VVR_HS_KERNELS(avx512, 16);
        case HsIsa::avx2:
            return VVR_HS_KERNELS(avx2, 8);
#endif
        default:
            return VVR_HS_KERNELS(generic, 4);
    }
}
#undef VVR_HS_KERNELS

// ---------------------------------------------------------------------------
// A small team of persistent threads with a spin-then-block barrier.

inline void cpu_relax() {
#if VVR_HS_X86
    __builtin_ia32_pause();
#else
    std::this_thread::yield();
#endif
}

// Waits until `a` differs from `old`: spins for up to `spin`, then blocks.
// Returns whether the wait ended while spinning.
bool wait_while_equal(const std::atomic<std::uint32_t>& a, std::uint32_t old,
                      std::chrono::microseconds spin) {
    const auto start = Clock::now();
    for (unsigned i = 1;; ++i) {
        if (a.load(std::memory_order_acquire) != old) return true;
        cpu_relax();
        if (i % 64 == 0 && Clock::now() - start > spin) break;
    }
    while (a.load(std::memory_order_acquire) == old) a.wait(old, std::memory_order_acquire);
    return false;
}

// How long to spin before blocking. Waits are short when the other threads
// run (balanced bands), but when the cores are busy with other processes a
// partner may be descheduled, and spinning then only takes the core from it:
// a wait that had to block halves the budget, one that ended spinning lets it
// grow back. Updated by all threads of a team; relaxed, as it is a hint.
class SpinBudget {
  public:
    explicit SpinBudget(int max_us) : max_us_(max_us), us_(max_us) {}
    std::chrono::microseconds get() const {
        return std::chrono::microseconds(us_.load(std::memory_order_relaxed));
    }
    void update(bool spun) {
        const int us = us_.load(std::memory_order_relaxed);
        us_.store(spun ? std::min(max_us_, us + max_us_ / 16 + 1) : std::max(2, us / 2),
                  std::memory_order_relaxed);
    }

  private:
    const int max_us_;
    std::atomic<int> us_;
};

// Barrier waits adapt (above). Idle waits between calls spin a fixed while:
// long enough to catch the next call of a coarse-to-fine sequence (1 ms
// covers hs-pyramid's coarsest levels, which run on one thread; a blocked
// worker takes tens of microseconds to wake), short enough not to hold a core
// between frames (2.5% of a 25 fps frame interval); that a frame's wait ends
// blocked says nothing about contention, so it does not adapt.
constexpr int kBarrierSpinUs = 300;
constexpr std::chrono::microseconds kIdleSpin{1000};

// A non-owning reference to a callable taking the participant index: the job
// lives on the caller's stack for the duration of run(), so nothing is allocated.
class JobRef {
  public:
    template <typename F>
    explicit JobRef(F& f) : obj_(&f), call_([](void* obj, int i) { (*static_cast<F*>(obj))(i); }) {}
    void operator()(int i) const { call_(obj_, i); }

  private:
    void* obj_;
    void (*call_)(void*, int);
};

class ThreadTeam {
  public:
    explicit ThreadTeam(int size) : size_(std::max(1, size)) {
        workers_.reserve(static_cast<std::size_t>(size_ - 1));
        for (int i = 1; i < size_; ++i) workers_.emplace_back([this, i] { worker_main(i); });
    }

    ~ThreadTeam() {
        if (workers_.empty()) return;
        stop_ = true;
        job_gen_.fetch_add(1, std::memory_order_release);
        job_gen_.notify_all();
        for (auto& t : workers_) t.join();
    }

    ThreadTeam(const ThreadTeam&) = delete;
    ThreadTeam& operator=(const ThreadTeam&) = delete;

    int size() const { return size_; }

    // Runs job(index) on participants 0..active−1 (0 is the caller) and returns
    // when all have finished. Called from one thread at a time.
    void run(int active, JobRef job) {
        active = std::clamp(active, 1, size_);
        active_ = active;
        barrier_count_.store(0, std::memory_order_relaxed);
        if (active == 1) {
            job(0);
            return;
        }
        job_ = &job;
        done_.store(0, std::memory_order_relaxed);
        job_gen_.fetch_add(1, std::memory_order_release);
        job_gen_.notify_all();
        job(0);
        const auto target = static_cast<std::uint32_t>(size_ - 1);
        for (;;) {
            const std::uint32_t d = done_.load(std::memory_order_acquire);
            if (d == target) break;
            barrier_spin_.update(wait_while_equal(done_, d, barrier_spin_.get()));
        }
        job_ = nullptr;
    }

    // Inside a job: waits for all active participants.
    void barrier() {
        if (active_ == 1) return;
        const std::uint32_t gen = barrier_gen_.load(std::memory_order_acquire);
        if (barrier_count_.fetch_add(1, std::memory_order_acq_rel) + 1 ==
            static_cast<std::uint32_t>(active_)) {
            barrier_count_.store(0, std::memory_order_relaxed);
            barrier_gen_.fetch_add(1, std::memory_order_release);
            barrier_gen_.notify_all();
        } else {
            barrier_spin_.update(wait_while_equal(barrier_gen_, gen, barrier_spin_.get()));
        }
    }

  private:
    void worker_main(int index) {
        std::uint32_t seen = 0;
        for (;;) {
            wait_while_equal(job_gen_, seen, kIdleSpin);
            seen = job_gen_.load(std::memory_order_acquire);
            if (stop_) return;
            if (index < active_) (*job_)(index);
            done_.fetch_add(1, std::memory_order_release);
            done_.notify_all();
        }
    }

    int size_;
    std::vector<std::thread> workers_;
    // Written by the caller before job_gen_ is bumped (release), read by the
    // workers after they see the bump (acquire).
    const JobRef* job_ = nullptr;
    int active_ = 1;
    bool stop_ = false;
    std::atomic<std::uint32_t> job_gen_{0};
    std::atomic<std::uint32_t> done_{0};
    std::atomic<std::uint32_t> barrier_count_{0};
    std::atomic<std::uint32_t> barrier_gen_{0};
    SpinBudget barrier_spin_{kBarrierSpinUs};
};

// ---------------------------------------------------------------------------

// Iterations advanced per pass over the rows (temporal blocking depth). Two
// keep a pass's rows in L1 at 384 px; deeper wavefronts spill it and lose.
constexpr int kLevelsPerPass = 2;
// Bands below this are not worth a thread.
constexpr int kMinRowsPerThread = 8;
constexpr int kMinPixelsPerThread = 2048;

constexpr std::size_t kAlign = 64;

std::size_t padded_stride(int w) { return (static_cast<std::size_t>(w) + 15) / 16 * 16; }

// Floats per plane: a little more than a multiple of 4 KiB, so that the same
// pixel of different planes falls in different L1 sets and loads do not
// 4K-alias stores.
std::size_t plane_floats(std::size_t stride, int h) {
    return (stride * static_cast<std::size_t>(h) + 1023) / 1024 * 1024 + 80;
}

float* aligned_floats(std::size_t n) {
    return static_cast<float*>(::operator new (n * sizeof(float), std::align_val_t{kAlign}));
}

// 64-byte aligned float storage that only grows.
class FloatBuffer {
  public:
    FloatBuffer() = default;
    FloatBuffer(const FloatBuffer&) = delete;
    FloatBuffer& operator=(const FloatBuffer&) = delete;
    ~FloatBuffer() { release(); }

    float* reserve(std::size_t n) {
        if (n > size_) {
            release();
            data_ = aligned_floats(n);
            size_ = n;
        }
        return data_;
    }
    float* data() const { return data_; }

  private:
    void release() {
        if (data_) ::operator delete (data_, std::align_val_t{kAlign});
        data_ = nullptr;
        size_ = 0;
    }
    float* data_ = nullptr;
    std::size_t size_ = 0;
};

int resolve_threads(int threads) {
    if (threads > 0) return threads;
    return std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
}

int active_threads(int team, int rows, int cols) {
    const int by_rows = std::max(1, rows / kMinRowsPerThread);
    const int by_area = std::max(1, rows * cols / kMinPixelsPerThread);
    return std::min({team, by_rows, by_area});
}

}  // namespace

struct HornSchunckWorkspace::Impl {
    explicit Impl(int threads) : team(threads) {}

    ThreadTeam team;
    FloatBuffer planes;                // e, f, g, two (u, v) pairs for the passes, weighted planes
    FloatBuffer zero_row;              // the down weights above the first row
    std::vector<FloatBuffer> scratch;  // per thread: ring rows and tmp rows
    FlowPlanes staging;                // planes of the CV_32FC2 entry points
};

HornSchunckWorkspace::Impl& workspace_impl(HornSchunckWorkspace& ws) { return *ws.impl_; }

// ---------------------------------------------------------------------------
// FlowPlanes

void FlowPlanes::Free::operator()(float* p) const {
    ::operator delete (p, std::align_val_t{kAlign});
}

void FlowPlanes::create(cv::Size size) {
    VVR_CHECK(size.width > 0 && size.height > 0, "flow planes need a non-empty size");
    const std::size_t stride = padded_stride(size.width);
    const std::size_t plane = plane_floats(stride, size.height);
    if (2 * plane > capacity_) {
        data_.reset(aligned_floats(2 * plane));
        capacity_ = 2 * plane;
    }
    const std::size_t step = stride * sizeof(float);
    u_ = cv::Mat(size, CV_32FC1, data_.get(), step);
    v_ = cv::Mat(size, CV_32FC1, data_.get() + plane, step);
    for (cv::Mat* m : {&u_, &v_}) {
        for (int y = 0; y < size.height; ++y) {
            float* row = m->ptr<float>(y);
            std::fill(row + size.width, row + stride, 0.0f);
        }
    }
}

void FlowPlanes::set_zero() {
    u_.setTo(0.0f);
    v_.setTo(0.0f);
}

void FlowPlanes::from_interleaved(const cv::Mat& flow) {
    VVR_CHECK(flow.type() == CV_32FC2 && !flow.empty(), "flow must be non-empty CV_32FC2");
    create(flow.size());
    const Kernels k = kernels_for(HsIsa::automatic);
    for (int y = 0; y < flow.rows; ++y) {
        k.split(flow.ptr<float>(y), u_.ptr<float>(y), v_.ptr<float>(y), flow.cols);
    }
}

void FlowPlanes::to_interleaved(cv::Mat& flow) const {
    VVR_CHECK(!empty());
    flow.create(size(), CV_32FC2);
    const Kernels k = kernels_for(HsIsa::automatic);
    for (int y = 0; y < flow.rows; ++y) {
        k.merge(u_.ptr<float>(y), v_.ptr<float>(y), flow.ptr<float>(y), flow.cols);
    }
}

namespace {

struct Geometry {
    int w = 0, h = 0;
    std::size_t stride = 0;  // floats per row
    std::size_t plane = 0;   // floats per plane
};

template <typename T>
CoeffRowFn<T> coeff_kernel(const Kernels& k, bool warped) {
    if constexpr (std::is_same_v<T, float>) {
        return warped ? k.coeff_f32_warped : k.coeff_f32;
    } else {
        return warped ? k.coeff_u8_warped : k.coeff_u8;
    }
}

// Coefficients of rows [r0, r1) and, unless `start` is null, the passes'
// start planes: a copy of the initial flow (warped variant) or zero.
template <typename T>
void prepare_band(const Kernels& k, const cv::Mat& prev, const cv::Mat& next,
                  const FlowPlanes* initial, const FlowPlanes* weights, float alpha2, float eps,
                  const Geometry& geo, float* e, float* f, float* g, std::byte* stored,
                  const float* zero_row, float* start, float* tmp, int r0, int r1) {
    const CoeffRowFn<T> fn = coeff_kernel<T>(k, initial != nullptr);
    const int h = geo.h;
    const int w = geo.w;
    for (int y = r0; y < r1; ++y) {
        const int yu = std::max(y - 1, 0);
        const int yd = std::min(y + 1, h - 1);
        const std::size_t o = static_cast<std::size_t>(y) * geo.stride;
        const float* ur = initial ? initial->u().ptr<float>(y) : nullptr;
        const float* vr = initial ? initial->v().ptr<float>(y) : nullptr;
        if (start) {
            float* su = start + o;
            float* sv = start + geo.plane + o;
            if (initial) {
                std::copy_n(ur, geo.stride, su);
                std::copy_n(vr, geo.stride, sv);
            } else {
                std::fill_n(su, geo.stride, 0.0f);
                std::fill_n(sv, geo.stride, 0.0f);
            }
        }
        const float* wr = weights ? weights->u().ptr<float>(y) : nullptr;
        const float* wd = weights ? weights->v().ptr<float>(y) : nullptr;
        const float* wu = weights && y > 0 ? weights->v().ptr<float>(y - 1) : zero_row;
        // Weighted: e, f, g, 1/Σw and the right and down weights, stored.
        void* rows[6];
        if (weights) {
            for (std::size_t p = 0; p < 6; ++p)
                rows[p] = stored + (p * geo.plane + o) * k.stored_bytes;
        }
        fn(prev.ptr<T>(yu), prev.ptr<T>(y), prev.ptr<T>(yd), next.ptr<T>(yu), next.ptr<T>(y),
           next.ptr<T>(yd), ur, vr, static_cast<float>(y), static_cast<float>(w - 1),
           static_cast<float>(h - 1), alpha2, eps, wr, wd, wu, rows, e + o, f + o, g + o, tmp, w,
           static_cast<int>(geo.stride));
    }
}

// The SPEC §2 iteration from `initial` (nullptr: zero, plain derivatives) into
// `result` (may be `initial`); with `interleaved` the result is also written
// there as CV_32FC2.
void run_horn_schunck(const cv::Mat& prev, const cv::Mat& next, const FlowPlanes* initial,
                      const FlowPlanes* weights, FlowPlanes& result, cv::Mat* interleaved,
                      const HornSchunckParams& params, HornSchunckWorkspace::Impl& ws) {
    VVR_CHECK(!prev.empty() && prev.size() == next.size(), "frames must be non-empty and equal");
    VVR_CHECK(prev.type() == next.type() && (prev.type() == CV_8UC1 || prev.type() == CV_32FC1),
              "frames must both be CV_8UC1 or both CV_32FC1");
    VVR_CHECK(params.iterations >= 0 && params.alpha2 > 0.0f && params.robust_eps >= 0.0f);
    VVR_CHECK(!initial || initial->size() == prev.size(),
              "initial flow must have the frames' size");

    VVR_CHECK(!weights || (initial && weights->size() == prev.size()),
              "smoothness weights are for the warped variant, of the frames' size");

    const Kernels k = kernels_for(params.isa);
    Geometry geo;
    geo.w = prev.cols;
    geo.h = prev.rows;
    geo.stride = padded_stride(geo.w);
    geo.plane = plane_floats(geo.stride, geo.h);
    if (!initial || &result != initial) result.create(prev.size());
    VVR_CHECK(result.u().step == geo.stride * sizeof(float));
    if (interleaved) interleaved->create(prev.size(), CV_32FC2);

    // e, f, g, then (u, v) twice: the passes ping-pong between them and the
    // last one writes `result`; then, for weighted smoothness, the six
    // planes of Store type that replace e, f, g (see prepare_band).
    float* const e = ws.planes.reserve((weights ? 13 : 7) * geo.plane);
    float* const f = e + geo.plane;
    float* const g = e + 2 * geo.plane;
    float* const pass_planes[2] = {e + 3 * geo.plane, e + 5 * geo.plane};
    std::byte* const stored = reinterpret_cast<std::byte*>(e + 7 * geo.plane);
    const std::size_t sb = k.stored_bytes;
    const float* const zero_row = ws.zero_row.reserve(geo.stride);
    std::fill_n(ws.zero_row.data(), geo.stride, 0.0f);
    float* const result_planes[2] = {result.u().ptr<float>(), result.v().ptr<float>()};

    const int active = active_threads(ws.team.size(), geo.h, geo.w);
    const int levels = kLevelsPerPass;
    if (ws.scratch.size() < static_cast<std::size_t>(ws.team.size()))
        ws.scratch = std::vector<FloatBuffer>(static_cast<std::size_t>(ws.team.size()));
    // Ring: (levels − 1) levels × 3 rows × (u, v); then the coefficient kernel's tmp rows.
    const std::size_t ring_floats = static_cast<std::size_t>(levels - 1) * 6 * geo.stride;
    const std::size_t tmp_floats = 3 * (geo.stride + 32);
    for (int t = 0; t < active; ++t)
        ws.scratch[static_cast<std::size_t>(t)].reserve(ring_floats + tmp_floats);

    const int iterations = params.iterations;
    const float alpha2 = params.alpha2;
    const float eps = initial ? params.robust_eps : 0.0f;
    // With two passes or more the first can read the initial flow in place
    // (the last one, which writes `result`, comes after a barrier); with one
    // pass it is copied first, as the pass may write the same planes.
    const int passes = (iterations + levels - 1) / levels;
    const bool read_initial = initial != nullptr && passes >= 2;
    const float* const initial_planes[2] = {initial ? initial->u().ptr<float>() : nullptr,
                                            initial ? initial->v().ptr<float>() : nullptr};
    ThreadTeam& team = ws.team;

    auto job = [&](int t) {
        const int h = geo.h;
        const int w = geo.w;
        const std::size_t stride = geo.stride;
        const int b0 = static_cast<int>(static_cast<long>(h) * t / active);
        const int b1 = static_cast<int>(static_cast<long>(h) * (t + 1) / active);
        float* ring = ws.scratch[static_cast<std::size_t>(t)].data();
        float* tmp = ring + ring_floats;
        float* start = read_initial ? nullptr : pass_planes[0];
        if (prev.type() == CV_8UC1) {
            prepare_band<std::uint8_t>(k, prev, next, initial, weights, alpha2, eps, geo, e, f, g,
                                       stored, zero_row, start, tmp, b0, b1);
        } else {
            prepare_band<float>(k, prev, next, initial, weights, alpha2, eps, geo, e, f, g, stored,
                                zero_row, start, tmp, b0, b1);
        }
        // Everything reads `initial` before this barrier or in the first pass,
        // and writes `result` only in the last pass after another barrier, so
        // the two may be the same planes.
        team.barrier();

        const float* last_u = read_initial ? initial_planes[0] : pass_planes[0];
        const float* last_v = read_initial ? initial_planes[1] : pass_planes[0] + geo.plane;
        int src = 0;
        for (int done = 0; done < iterations;) {
            const int n = std::min(levels, iterations - done);
            const bool final_pass = done + n == iterations;
            const float* in_u = done == 0 && read_initial ? initial_planes[0] : pass_planes[src];
            const float* in_v =
                done == 0 && read_initial ? initial_planes[1] : pass_planes[src] + geo.plane;
            float* out_u = final_pass ? result_planes[0] : pass_planes[1 - src];
            float* out_v = final_pass ? result_planes[1] : pass_planes[1 - src] + geo.plane;
            // Row pointers of level j (0 = input, n = output) for row r.
            auto urow = [&](int j, int r) -> const float* {
                const std::size_t o = static_cast<std::size_t>(r) * stride;
                if (j == 0) return in_u + o;
                if (j == n) return out_u + o;
                return ring +
                       (static_cast<std::size_t>(j - 1) * 6 + static_cast<std::size_t>(r % 3)) *
                           stride;
            };
            auto vrow = [&](int j, int r) -> const float* {
                const std::size_t o = static_cast<std::size_t>(r) * stride;
                if (j == 0) return in_v + o;
                if (j == n) return out_v + o;
                return ring +
                       (static_cast<std::size_t>(j - 1) * 6 + 3 + static_cast<std::size_t>(r % 3)) *
                           stride;
            };
            // Level j covers rows [lo, hi): the band plus a halo of n − j rows,
            // which the neighbouring band's thread also computes.
            const int s_begin = std::max(0, b0 - (n - 1)) + 1;
            const int s_end = b1 + n;  // level n's last row is b1 − 1
            for (int s = s_begin; s < s_end; ++s) {
                for (int j = 1; j <= n; ++j) {
                    const int r = s - j;
                    const int lo = std::max(0, b0 - (n - j));
                    const int hi = std::min(h, b1 + (n - j));
                    if (r < lo || r >= hi) continue;
                    const int ru = std::max(r - 1, 0);
                    const int rd = std::min(r + 1, h - 1);
                    const std::size_t o = static_cast<std::size_t>(r) * stride;
                    if (weights) {
                        auto plane = [&](std::size_t p, std::size_t off) -> const void* {
                            return stored + (p * geo.plane + off) * sb;
                        };
                        // Down weights of the row above; above row 0, zeros
                        // (zero bits are 0 in float and half alike).
                        const void* up = r > 0 ? plane(5, o - stride) : zero_row;
                        k.weighted_row(urow(j - 1, ru), urow(j - 1, r), urow(j - 1, rd),
                                       vrow(j - 1, ru), vrow(j - 1, r), vrow(j - 1, rd),
                                       plane(4, o), up, plane(5, o), plane(3, o), plane(0, o),
                                       plane(1, o), plane(2, o), const_cast<float*>(urow(j, r)),
                                       const_cast<float*>(vrow(j, r)), w);
                        continue;
                    }
                    k.row(urow(j - 1, ru), urow(j - 1, r), urow(j - 1, rd), vrow(j - 1, ru),
                          vrow(j - 1, r), vrow(j - 1, rd), e + o, f + o, g + o,
                          const_cast<float*>(urow(j, r)), const_cast<float*>(vrow(j, r)), w);
                }
            }
            done += n;
            src = 1 - src;
            last_u = out_u;
            last_v = out_v;
            if (done < iterations) team.barrier();
        }
        for (int y = b0; y < b1; ++y) {
            const std::size_t o = static_cast<std::size_t>(y) * stride;
            // No iterations: the result is the start (initial flow or zero).
            if (iterations == 0) {
                std::copy_n(last_u + o, stride, result_planes[0] + o);
                std::copy_n(last_v + o, stride, result_planes[1] + o);
            }
            // Each thread wrote its own band last, so it merges it without a barrier.
            if (interleaved) {
                k.merge(result_planes[0] + o, result_planes[1] + o, interleaved->ptr<float>(y), w);
            }
        }
    };
    team.run(active, JobRef(job));
}

}  // namespace

const char* to_string(HsIsa isa) {
    switch (isa) {
        case HsIsa::automatic:
            return "automatic";
        case HsIsa::generic:
            return "generic";
        case HsIsa::avx2:
            return "avx2";
        case HsIsa::avx512:
            return "avx512";
    }
    return "?";
}

bool hs_isa_supported(HsIsa isa) {
    switch (isa) {
        case HsIsa::automatic:
        case HsIsa::generic:
            return true;
#if VVR_HS_X86
        case HsIsa::avx2:
            return __builtin_cpu_supports("x86-64-v3");
        case HsIsa::avx512:
            return __builtin_cpu_supports("x86-64-v4");
#else
        default:
            return false;
#endif
    }
    return false;
}

HsIsa hs_best_isa() {
    static const HsIsa best = [] {
        if (hs_isa_supported(HsIsa::avx512)) return HsIsa::avx512;
        if (hs_isa_supported(HsIsa::avx2)) return HsIsa::avx2;
        return HsIsa::generic;
    }();
    return best;
}

HornSchunckWorkspace::HornSchunckWorkspace(int threads)
    : impl_(std::make_unique<Impl>(resolve_threads(threads))) {}

HornSchunckWorkspace::~HornSchunckWorkspace() = default;

int HornSchunckWorkspace::threads() const { return impl_->team.size(); }

void HornSchunckWorkspace::run_rows(int rows, int cols, void (*call)(void*, int, int), void* fn) {
    if (rows <= 0) return;
    const int active = active_threads(impl_->team.size(), rows, cols);
    auto job = [&](int t) {
        const int r0 = static_cast<int>(static_cast<long>(rows) * t / active);
        const int r1 = static_cast<int>(static_cast<long>(rows) * (t + 1) / active);
        if (r0 < r1) call(fn, r0, r1);
    };
    impl_->team.run(active, JobRef(job));
}

void horn_schunck(const cv::Mat& prev, const cv::Mat& next, cv::Mat& flow,
                  const HornSchunckParams& params, HornSchunckWorkspace& ws) {
    HornSchunckWorkspace::Impl& impl = workspace_impl(ws);
    run_horn_schunck(prev, next, nullptr, nullptr, impl.staging, &flow, params, impl);
}

void horn_schunck_warped(const cv::Mat& prev, const cv::Mat& next_warped, cv::Mat& flow,
                         const HornSchunckParams& params, HornSchunckWorkspace& ws) {
    VVR_CHECK(flow.type() == CV_32FC2 && flow.size() == prev.size(),
              "initial flow must be CV_32FC2 of the frames' size");
    HornSchunckWorkspace::Impl& impl = workspace_impl(ws);
    impl.staging.from_interleaved(flow);
    run_horn_schunck(prev, next_warped, &impl.staging, nullptr, impl.staging, &flow, params, impl);
}

void horn_schunck_warped(const cv::Mat& prev, const cv::Mat& next_warped, FlowPlanes& flow,
                         const HornSchunckParams& params, HornSchunckWorkspace& ws,
                         const FlowPlanes* weights) {
    run_horn_schunck(prev, next_warped, &flow, weights, flow, nullptr, params, workspace_impl(ws));
}

}  // namespace vvr::pipeline
