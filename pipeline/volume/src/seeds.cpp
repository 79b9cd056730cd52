#include "vvr/pipeline/volume/seeds.hpp"

#include <algorithm>
#include <cmath>

#include "vvr/config/result.hpp"

namespace vvr::pipeline {
namespace {

// splitmix64: a small, fully specified generator, so a random selection is the
// same on every platform and library (std distributions are not).
std::uint64_t splitmix64(std::uint64_t& state) {
    std::uint64_t z = (state += 0x9e3779b97f4a7c15ULL);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
}

// Uniform in [0, bound) without modulo bias: reject the low values that would
// make some residues more likely.
std::uint64_t uniform_below(std::uint64_t& state, std::uint64_t bound) {
    const std::uint64_t threshold = (0 - bound) % bound;
    for (;;) {
        const std::uint64_t r = splitmix64(state);
        if (r >= threshold) return r % bound;
    }
}

}  // namespace

std::vector<Seed> generate_seeds(const cv::Mat& flow, const config::SeedSettings& settings,
                                 const cv::Mat& ignore, std::int64_t frame_seq) {
    VVR_CHECK(flow.type() == CV_32FC2, "flow must be CV_32FC2");
    VVR_CHECK(ignore.empty() || (ignore.type() == CV_8UC1 && ignore.size() == flow.size()),
              "ignore mask must be CV_8UC1 of the flow's size");
    VVR_CHECK(settings.grid >= 1);

    // Phase 1: eligible grid points. The grid starts half an interval in, so
    // it is centred in the frame rather than glued to the top-left border.
    std::vector<Seed> seeds;
    const int g = settings.grid;
    const float tau = settings.min_flow;
    for (int y = g / 2; y < flow.rows; y += g) {
        const auto* row = flow.ptr<cv::Vec2f>(y);
        const auto* mask = ignore.empty() ? nullptr : ignore.ptr<std::uint8_t>(y);
        for (int x = g / 2; x < flow.cols; x += g) {
            if (mask && mask[x]) continue;
            const float u = row[x][0];
            const float v = row[x][1];
            const float magnitude = std::sqrt(u * u + v * v);
            if (!(magnitude >= tau)) continue;  // also rejects NaN
            seeds.push_back(
                {static_cast<std::uint16_t>(x), static_cast<std::uint16_t>(y), u, v, magnitude});
        }
    }

    // Phase 2: by importance; ties keep raster order, so the result is unique.
    std::stable_sort(seeds.begin(), seeds.end(),
                     [](const Seed& a, const Seed& b) { return a.magnitude > b.magnitude; });

    // Phase 3: selection.
    select_seeds(seeds, settings.select, settings.count, settings.random_seed, frame_seq);
    return seeds;
}

void select_seeds(std::vector<Seed>& seeds, config::SeedSelection select, int count,
                  std::uint64_t random_seed, std::int64_t frame_seq) {
    const auto n = static_cast<std::size_t>(std::max(count, 0));
    if (select == config::SeedSelection::all || seeds.size() <= n) return;
    if (select == config::SeedSelection::first) {
        seeds.resize(n);
        return;
    }
    // Partial Fisher–Yates over indices, then restore importance order.
    std::uint64_t state =
        random_seed ^ (static_cast<std::uint64_t>(frame_seq) * 0xd1b54a32d192ed03ULL);
    std::vector<std::size_t> index(seeds.size());
    for (std::size_t i = 0; i < index.size(); ++i) index[i] = i;
    for (std::size_t i = 0; i < n; ++i) {
        const std::size_t j = i + uniform_below(state, index.size() - i);
        std::swap(index[i], index[j]);
    }
    index.resize(n);
    std::sort(index.begin(), index.end());
    std::vector<Seed> chosen;
    chosen.reserve(n);
    for (std::size_t i : index) chosen.push_back(seeds[i]);
    seeds = std::move(chosen);
}

}  // namespace vvr::pipeline
