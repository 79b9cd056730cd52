#pragma once

// Horn–Schunck optical flow (SPEC §2), our own implementation.
//
//   u^{k+1} = ū^k − I_x (I_x ū^k + I_y v̄^k + I_t) / (α² + I_x² + I_y²), same for v,
//
// from u⁰ = v⁰ = 0; ū, v̄ with the Horn–Schunck weights (1/6 edge neighbours,
// 1/12 diagonals) and replicated borders. Presmoothing is the caller's job.
//
// horn_schunck() estimates the derivatives as Horn and Schunck do: I_x is the
// mean of the four differences I(x+1) − I(x) in the 2×2×2 cube of pixels
// (x, y), (x+1, y), (x, y+1), (x+1, y+1) of `prev` and `next`, and I_y, I_t
// likewise along y and between the frames. That estimate belongs to the
// cube's centre, so flow(y, x) is the motion at (x + ½, y + ½), half a pixel
// right of and below prev's pixel (x, y) and midway between the frames in
// time. Past the last column and row the frames are replicated, so there the
// cube is flat across the border (I_x = 0 on the last column, I_y = 0 on the
// last row) and the smoothness term carries the flow over.
//
// horn_schunck_warped() (hs-pyramid) keeps its own estimate at the pixel:
// central differences of the mean of both frames, I_t = next − prev.
//
// Thread-compatible: one workspace per calling thread. The workspace owns the
// buffers (reused across calls, no per-pixel allocation) and, for threads > 1,
// a small persistent team of worker threads that spin briefly between
// iterations and block when idle.

#include <cstddef>
#include <memory>
#include <utility>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "vvr/config/settings.hpp"

namespace vvr::pipeline {

// Instruction set of the hot kernels. `automatic` picks the best one the CPU
// supports at run time; the others exist so tests can check every copy.
enum class HsIsa { automatic, generic, avx2, avx512 };

const char* to_string(HsIsa isa);

// The copy `automatic` resolves to on this CPU.
HsIsa hs_best_isa();

// Whether this CPU can run `isa` (always true for automatic and generic).
bool hs_isa_supported(HsIsa isa);

struct HornSchunckParams {
    float alpha2 = 100.0f;  // α², intensities 0..255 (SPEC §2 default)
    int iterations = 60;    // SPEC §2 default
    HsIsa isa = HsIsa::automatic;
    // horn_schunck_warped() only: > 0 makes the data term robust (see there).
    float robust_eps = 0.0f;
};

// A flow field as two CV_32FC1 planes u and v whose rows are padded to a
// multiple of 16 floats and 64-byte aligned, the layout of the SIMD kernels.
// The views u() and v() show only the size() pixels; the padding stays finite.
class FlowPlanes {
  public:
    FlowPlanes() = default;
    FlowPlanes(FlowPlanes&&) noexcept = default;
    FlowPlanes& operator=(FlowPlanes&&) noexcept = default;

    // Contents undefined (padding zero); keeps the storage when it is large enough.
    void create(cv::Size size);
    void set_zero();

    cv::Size size() const { return u_.size(); }
    bool empty() const { return u_.empty(); }
    cv::Mat& u() { return u_; }
    cv::Mat& v() { return v_; }
    const cv::Mat& u() const { return u_; }
    const cv::Mat& v() const { return v_; }

    // From and to CV_32FC2 (u, v) pairs.
    void from_interleaved(const cv::Mat& flow);
    void to_interleaved(cv::Mat& flow) const;

    friend void swap(FlowPlanes& a, FlowPlanes& b) noexcept {
        std::swap(a.data_, b.data_);
        std::swap(a.capacity_, b.capacity_);
        std::swap(a.u_, b.u_);
        std::swap(a.v_, b.v_);
    }

  private:
    struct Free {
        void operator()(float* p) const;
    };
    std::unique_ptr<float[], Free> data_;
    std::size_t capacity_ = 0;  // floats
    cv::Mat u_, v_;             // views into data_
};

class HornSchunckWorkspace {
  public:
    // threads: participants in one estimate, the caller included; 0 = one per core.
    explicit HornSchunckWorkspace(int threads = 1);
    ~HornSchunckWorkspace();
    HornSchunckWorkspace(const HornSchunckWorkspace&) = delete;
    HornSchunckWorkspace& operator=(const HornSchunckWorkspace&) = delete;

    int threads() const;

    // Runs fn(row_begin, row_end) on disjoint bands covering [0, rows), one per
    // participating thread (fewer for small images of `cols` columns); returns
    // when all are done.
    template <typename F>
    void parallel_rows(int rows, int cols, F&& fn) {
        run_rows(
            rows, cols, [](void* f, int r0, int r1) { (*static_cast<F*>(f))(r0, r1); }, &fn);
    }

    struct Impl;

  private:
    void run_rows(int rows, int cols, void (*call)(void*, int, int), void* fn);
    std::unique_ptr<Impl> impl_;
    friend Impl& workspace_impl(HornSchunckWorkspace& ws);
};

// Flow from `prev` to `next` (same size, both CV_8UC1 or both CV_32FC1,
// intensities 0..255) with the cube derivatives above: `flow` becomes
// CV_32FC2 of the frames' size, pixels per frame, flow(y, x) placed at the
// centre (x + ½, y + ½) of its cube.
void horn_schunck(const cv::Mat& prev, const cv::Mat& next, cv::Mat& flow,
                  const HornSchunckParams& params, HornSchunckWorkspace& ws);

// One warping step of coarse-to-fine Horn–Schunck. `next_warped` is `next`
// sampled at p + w0(p), where w0 = `flow` on entry (CV_32FC2, prev's size).
// The data term is linearised around w0 and the smoothness term acts on the
// total flow, so the iteration is the one of SPEC §2 with
// I_t' = I_t − I_x u0 − I_y v0, started from w0. Pixels whose p + w0(p) lies
// outside the image get no data term (the warped sample is made up there).
// On return `flow` holds the total flow.
void horn_schunck_warped(const cv::Mat& prev, const cv::Mat& next_warped, cv::Mat& flow,
                         const HornSchunckParams& params, HornSchunckWorkspace& ws);

// The same on planes, as the coarse-to-fine loop keeps them. With `weights`
// the smoothness term is a weighted one over the four edge neighbours: the
// edge between p and q costs α² w_pq |w(p) − w(q)|² / 4, so weights of 1
// everywhere give the Horn–Schunck-like 4-neighbour scheme with the same α².
// weights->u()(y, x) is the weight of the edge from (x, y) to (x + 1, y),
// weights->v()(y, x) that of the edge to (x, y + 1); they must be zero where
// that neighbour does not exist (last column, last row) and non-negative.
void horn_schunck_warped(const cv::Mat& prev, const cv::Mat& next_warped, FlowPlanes& flow,
                         const HornSchunckParams& params, HornSchunckWorkspace& ws,
                         const FlowPlanes* weights = nullptr);

// Building blocks of hs-pyramid (in hs_pyramid.cpp), public so tests can
// check them against plain references.

// `image` (CV_32FC1) sampled bilinearly at p + flow(p); coordinates are clamped
// to the image (replicated border). `warped` becomes CV_32FC1 of flow's size.
void warp_bilinear(const cv::Mat& image, const FlowPlanes& flow, cv::Mat& warped,
                   HornSchunckWorkspace& ws, HsIsa isa = HsIsa::automatic);

// Median filter of each flow plane, replicated border. aperture 3: the 3×3
// median; odd apertures 5..15: the median of the 9 samples at offsets
// {−d, 0, d}², d = aperture / 2 (a dilated 3×3), which is as accurate as the
// full median of that support on our flow tests at a fraction of its cost.
// `out` must not be `in`.
void median_filter(const FlowPlanes& in, FlowPlanes& out, int aperture, HornSchunckWorkspace& ws,
                   HsIsa isa = HsIsa::automatic);

// Bilinear upsampling of a coarser flow to `size`, scaled to the finer pixels
// (the pixel-centre convention of cv::resize).
void upsample_flow(const FlowPlanes& coarse, cv::Size size, FlowPlanes& fine,
                   HornSchunckWorkspace& ws);

// Coarse-to-fine Horn–Schunck with warping ("hs-pyramid"): the single-scale
// scheme only holds for motions of about a pixel per frame, and real frame
// pairs break brightness constancy and smoothness. A Gaussian pyramid of both
// frames, each level high-passed (frame minus its blur: a structure–texture
// split that drops brightness and contrast changes); from the coarsest level
// down, `next` is warped by the current flow (bilinear), horn_schunck_warped()
// refines it with a robust (Charbonnier, lagged) data term and a weighted
// smoothness term whose edge weights fall across image edges and flow
// discontinuities (image-driven and Charbonnier, lagged), and median filters
// of the flow between warps remove what linearisation leaves near motion
// boundaries. The flow is upsampled (and scaled) from level to level; levels
// larger than max_size are only upsampled to. See config::HsPyramidSettings.
// Thread-compatible.
class HsPyramid {
  public:
    // threads: as for HornSchunckWorkspace.
    HsPyramid(const config::HsPyramidSettings& settings, int threads, HsIsa isa = HsIsa::automatic);

    // Same contract as horn_schunck(): CV_8UC1 or CV_32FC1 frames of one size,
    // `flow` becomes CV_32FC2 from prev to next.
    void compute(const cv::Mat& prev, const cv::Mat& next, cv::Mat& flow);

    // Pyramid levels used for frames of `size` (1 = finest only).
    int levels_for(cv::Size size) const;

  private:
    config::HsPyramidSettings settings_;
    HsIsa isa_;
    HornSchunckWorkspace hs_;
    // Per level (index 0 is the finest), so each buffer keeps its size.
    std::vector<cv::Mat> prev_, next_;        // the pyramids, as float
    std::vector<cv::Mat> hp_prev_, hp_next_;  // their high-passed levels
    std::vector<cv::Mat> warped_;             // next warped by the flow
    std::vector<FlowPlanes> flow_, smooth_;   // the flow, and the median's output
    FlowPlanes weights_;
};

}  // namespace vvr::pipeline
