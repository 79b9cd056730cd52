#include "vvr/render/macro_cells.hpp"

#include <algorithm>
#include <array>

#include "vvr/config/result.hpp"

namespace vvr::render {
namespace {

// One pass of the separable Chebyshev distance transform along an axis:
// out[i] = min over |j − i| <= cap of max(|j − i|, in[j]). `cyclic` wraps.
void chebyshev_pass(std::vector<std::uint8_t>& d, int n, std::size_t stride, std::size_t lines,
                    std::size_t line_stride_inner, std::size_t inner_count, int cap, bool cyclic) {
    std::vector<std::uint8_t> line(static_cast<std::size_t>(n));
    std::vector<std::uint8_t> out(static_cast<std::size_t>(n));
    for (std::size_t outer = 0; outer < lines; ++outer) {
        for (std::size_t inner = 0; inner < inner_count; ++inner) {
            const std::size_t base =
                outer * (stride * static_cast<std::size_t>(n)) + inner * line_stride_inner;
            for (int i = 0; i < n; ++i) line[static_cast<std::size_t>(i)] = d[base + stride * i];
            for (int i = 0; i < n; ++i) {
                int best = line[static_cast<std::size_t>(i)];
                for (int k = 1; k <= cap && k < best; ++k) {
                    for (int j : {i - k, i + k}) {
                        if (cyclic) {
                            j = ((j % n) + n) % n;
                        } else if (j < 0 || j >= n) {
                            continue;
                        }
                        best = std::min(best, std::max(k, int{line[static_cast<std::size_t>(j)]}));
                    }
                }
                out[static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(best);
            }
            for (int i = 0; i < n; ++i) d[base + stride * i] = out[static_cast<std::size_t>(i)];
        }
    }
}

}  // namespace

int cell_t_for(int frames_per_brick) {
    for (int c = 8; c > 1; --c) {
        if (frames_per_brick % c == 0) return c;
    }
    return 1;
}

MacroCells::MacroCells(int width, int height, int frames, int cell_t)
    : width_(width),
      height_(height),
      cell_t_(cell_t),
      nx_((width + kCellXY - 1) / kCellXY),
      ny_((height + kCellXY - 1) / kCellXY),
      nt_(frames / cell_t) {
    VVR_CHECK(cell_t >= 1 && frames % cell_t == 0, "cell_t must divide the ring's frames");
    const std::size_t n = static_cast<std::size_t>(nx_) * static_cast<std::size_t>(ny_) *
                          static_cast<std::size_t>(nt_);
    min_.assign(n, 0);
    max_.assign(n, 0);
}

void MacroCells::update(int z, const std::vector<cv::Mat>& slices) {
    const int count = static_cast<int>(slices.size());
    VVR_CHECK(z % cell_t_ == 0 && count % cell_t_ == 0 && z + count <= nt_ * cell_t_,
              "macro-cell updates cover whole cells");
    std::vector<std::uint8_t> lo(static_cast<std::size_t>(nx_));
    std::vector<std::uint8_t> hi(static_cast<std::size_t>(nx_));
    for (int ct = z / cell_t_; ct < (z + count) / cell_t_; ++ct) {
        for (int cy = 0; cy < ny_; ++cy) {
            std::fill(lo.begin(), lo.end(), 255);
            std::fill(hi.begin(), hi.end(), 0);
            for (int s = 0; s < cell_t_; ++s) {
                const cv::Mat& slice = slices[static_cast<std::size_t>(ct * cell_t_ + s - z)];
                VVR_CHECK((slice.type() == CV_8UC1 || slice.type() == CV_8UC2) &&
                          slice.cols == width_ && slice.rows == height_);
                const int channels = slice.channels();
                const int y1 = std::min(height_, (cy + 1) * kCellXY);
                for (int y = cy * kCellXY; y < y1; ++y) {
                    const std::uint8_t* row = slice.ptr<std::uint8_t>(y);
                    for (int x = 0; x < width_ * channels; ++x) {
                        const auto cx = static_cast<std::size_t>(x / (kCellXY * channels));
                        lo[cx] = std::min(lo[cx], row[x]);
                        hi[cx] = std::max(hi[cx], row[x]);
                    }
                }
            }
            for (int cx = 0; cx < nx_; ++cx) {
                min_[index(cx, cy, ct)] = lo[static_cast<std::size_t>(cx)];
                max_[index(cx, cy, ct)] = hi[static_cast<std::size_t>(cx)];
            }
        }
    }
}

MacroCells::Distances MacroCells::distances(const TransferFunction& tf, int cap) const {
    cap = std::clamp(cap, 1, 255);
    // A cell [lo, hi] is visible if the first visible value at or above lo
    // is at most hi: one table makes each cell O(1).
    std::array<int, TransferFunction::kSize + 1> next_visible{};
    next_visible[TransferFunction::kSize] = TransferFunction::kSize;
    for (int v = TransferFunction::kSize - 1; v >= 0; --v) {
        next_visible[static_cast<std::size_t>(v)] =
            tf.rgba[static_cast<std::size_t>(v)][3] > 0.0f
                ? v
                : next_visible[static_cast<std::size_t>(v) + 1];
    }
    Distances out;
    out.cells.resize(min_.size());
    std::size_t empty = 0;
    for (std::size_t i = 0; i < min_.size(); ++i) {
        const bool visible = next_visible[min_[i]] <= max_[i];
        out.cells[i] = visible ? 0 : static_cast<std::uint8_t>(cap);
        empty += !visible;
    }
    out.empty_fraction = min_.empty() ? 0.0 : static_cast<double>(empty) / min_.size();
    const auto nx = static_cast<std::size_t>(nx_);
    const auto ny = static_cast<std::size_t>(ny_);
    const auto nt = static_cast<std::size_t>(nt_);
    chebyshev_pass(out.cells, nx_, 1, ny * nt, 0, 1, cap, false);       // along x
    chebyshev_pass(out.cells, ny_, nx, nt, 1, nx, cap, false);          // along y
    chebyshev_pass(out.cells, nt_, nx * ny, 1, 1, nx * ny, cap, true);  // along t, cyclic
    return out;
}

}  // namespace vvr::render
