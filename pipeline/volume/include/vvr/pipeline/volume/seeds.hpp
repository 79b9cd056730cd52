#pragma once

// Seed points for glyphs and trace lines (SPEC §2 "Seeds — three phases"):
// 1. eligible: grid points (interval g) whose flow magnitude >= τ, outside the ignore mask;
// 2. sorted by importance, the flow magnitude, descending;
// 3. selected: all, the first N, or N at random (seeded, reproducible).

#include <cstdint>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "vvr/config/settings.hpp"

namespace vvr::pipeline {

struct Seed {
    std::uint16_t x = 0;  // pixel position on the working-resolution frame
    std::uint16_t y = 0;
    float u = 0.0f;  // flow at the seed, pixels per frame
    float v = 0.0f;
    float magnitude = 0.0f;
};

// `flow` is CV_32FC2; `ignore` is empty or CV_8UC1 of the same size, non-zero
// where seeds must not be placed. `frame_seq` varies the random selection per
// frame while keeping it reproducible for a given settings.random_seed.
std::vector<Seed> generate_seeds(const cv::Mat& flow, const config::SeedSettings& settings,
                                 const cv::Mat& ignore = {}, std::int64_t frame_seq = 0);

// Phase 3 alone, on seeds in importance order: keeps all, the first `count`,
// or `count` at random (reproducible for random_seed and frame_seq), still in
// importance order. The renderer uses it to thin the seeds it draws.
void select_seeds(std::vector<Seed>& seeds, config::SeedSelection select, int count,
                  std::uint64_t random_seed, std::int64_t frame_seq);

}  // namespace vvr::pipeline
