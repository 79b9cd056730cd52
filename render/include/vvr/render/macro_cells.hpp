#pragma once

// Empty-space skipping for the ray caster (SPEC §3, PLATFORM.md): the ring's
// volume is cut into macro-cells of cell_x × cell_y × cell_t voxels that keep
// the minimum and maximum of their values; under a transfer function a cell
// is empty when no value in its range has opacity. The ray caster reads, per
// cell, the Chebyshev distance (in cells) to the nearest non-empty cell and
// skips that far. Surveillance video is mostly background, so most cells of
// the object field are empty.

#include <cstdint>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "vvr/render/transfer_function.hpp"

namespace vvr::render {

class MacroCells {
  public:
    // A ring of `frames` slices of width × height; cell_t must divide the
    // frames of one brick so that a brick's cells are its own.
    MacroCells(int width, int height, int frames, int cell_t);

    int cells_x() const { return nx_; }
    int cells_y() const { return ny_; }
    int cells_t() const { return nt_; }
    int cell_t() const { return cell_t_; }
    static constexpr int kCellXY = 8;

    // Recomputes the cells of ring slices [z, z + slices.size()); z and the
    // count are multiples of cell_t. Slices are CV_8UC1 of width × height,
    // or CV_8UC2 (two fields): a cell's range then covers both channels.
    void update(int z, const std::vector<cv::Mat>& slices);

    std::uint8_t min(int x, int y, int t) const { return min_[index(x, y, t)]; }
    std::uint8_t max(int x, int y, int t) const { return max_[index(x, y, t)]; }

    struct Distances {
        std::vector<std::uint8_t> cells;  // x fastest, then y, then t; capped at `cap`
        double empty_fraction = 0.0;      // of all cells
    };

    // Chebyshev distance from every cell to the nearest cell that is not
    // empty under `tf` (0 for non-empty cells), cyclic along t like the ring,
    // capped at `cap` (also where no cell is non-empty).
    Distances distances(const TransferFunction& tf, int cap = 16) const;

  private:
    std::size_t index(int x, int y, int t) const {
        return (static_cast<std::size_t>(t) * static_cast<std::size_t>(ny_) +
                static_cast<std::size_t>(y)) *
                   static_cast<std::size_t>(nx_) +
               static_cast<std::size_t>(x);
    }

    int width_;
    int height_;
    int cell_t_;
    int nx_;
    int ny_;
    int nt_;
    std::vector<std::uint8_t> min_;
    std::vector<std::uint8_t> max_;
};

// The largest divisor of m in [1, 8], for cell_t.
int cell_t_for(int frames_per_brick);

}  // namespace vvr::render
