#include <gtest/gtest.h>

#include "vvr/render/macro_cells.hpp"

namespace vvr::render {
namespace {

TEST(MacroCells, CellTDividesTheBrick) {
    EXPECT_EQ(cell_t_for(75), 5);
    EXPECT_EQ(cell_t_for(90), 6);
    EXPECT_EQ(cell_t_for(64), 8);
    EXPECT_EQ(cell_t_for(73), 1);
}

TEST(MacroCells, MinAndMaxPerCell) {
    MacroCells cells(20, 12, 8, 4);  // 3 × 2 × 2 cells, the last column and row partial
    EXPECT_EQ(cells.cells_x(), 3);
    EXPECT_EQ(cells.cells_y(), 2);
    EXPECT_EQ(cells.cells_t(), 2);
    std::vector<cv::Mat> slices;
    for (int i = 0; i < 4; ++i) slices.emplace_back(12, 20, CV_8UC1, cv::Scalar(10 + i));
    slices[2].at<std::uint8_t>(9, 17) = 200;  // cell (2, 1) of the first cell layer
    cells.update(4, slices);                  // the second cell layer: t cells 1
    EXPECT_EQ(cells.min(0, 0, 1), 10);
    EXPECT_EQ(cells.max(0, 0, 1), 13);
    EXPECT_EQ(cells.max(2, 1, 1), 200);
    EXPECT_EQ(cells.min(2, 1, 1), 10);
    EXPECT_EQ(cells.max(0, 0, 0), 0);  // untouched
}

TEST(MacroCells, DistancesAreChebyshevCappedAndCyclicInTime) {
    MacroCells cells(8 * 10, 8 * 6, 2 * 8, 2);  // 10 × 6 × 8 cells
    std::vector<cv::Mat> slices;
    for (int i = 0; i < 16; ++i) slices.emplace_back(48, 80, CV_8UC1, cv::Scalar(0));
    slices[1](cv::Rect(8 * 2, 8 * 3, 8, 8)).setTo(255);  // cell (2, 3, 0) visible
    cells.update(0, slices);
    const auto tf =
        from_points({{0.0f, 0, 0, 0, 0.0f}, {0.5f, 0, 0, 0, 0.0f}, {1.0f, 1, 1, 1, 1.0f}});
    const auto d = cells.distances(tf, 4);
    auto at = [&](int x, int y, int t) {
        return d.cells[(static_cast<std::size_t>(t) * 6 + y) * 10 + x];
    };
    EXPECT_EQ(at(2, 3, 0), 0);
    EXPECT_EQ(at(3, 3, 0), 1);
    EXPECT_EQ(at(4, 5, 0), 2);  // max(|2|, |2|)
    EXPECT_EQ(at(5, 3, 1), 3);
    EXPECT_EQ(at(2, 3, 7), 1);  // t wraps: cell layer 7 is next to 0
    EXPECT_EQ(at(2, 3, 5), 3);
    EXPECT_EQ(at(9, 0, 4), 4);  // capped
    EXPECT_NEAR(d.empty_fraction, 1.0 - 1.0 / (10 * 6 * 8), 1e-12);
    // Under a function that shows everything nothing is empty.
    const auto all = cells.distances(from_points({{0.0f, 1, 1, 1, 0.1f}, {1.0f, 1, 1, 1, 0.1f}}));
    EXPECT_EQ(all.empty_fraction, 0.0);
}

}  // namespace
}  // namespace vvr::render
