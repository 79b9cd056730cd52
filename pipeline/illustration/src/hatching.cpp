#include "vvr/pipeline/illustration/hatching.hpp"

#include <algorithm>
#include <cmath>

#include <opencv2/core/utility.hpp>

namespace vvr::pipeline {
namespace {

int half_up(int n) { return (n + 1) / 2; }

// A uniform number in [0, 1) from the seed and a cell's index (splitmix64):
// the same cell draws the same number whatever order cells are visited in.
float uniform_of(std::uint32_t seed, std::uint64_t cell) {
    std::uint64_t z = cell * 0x9E3779B97F4A7C15ull + seed + 0x632BE59BD9B4E019ull;
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    z ^= z >> 31;
    return static_cast<float>(z >> 40) / static_cast<float>(1ull << 24);
}

cv::Vec3f normalised(const cv::Vec3f& v) {
    const double n = cv::norm(v);
    return n > 0.0 ? v / static_cast<float>(n) : cv::Vec3f(0, 0, 0);
}

}  // namespace

std::uint8_t Pyramid::quantise_down(float v) const {
    const float t = (v - value_lo) / std::max(value_hi - value_lo, 1e-30f) * 255.0f;
    return static_cast<std::uint8_t>(std::clamp(std::floor(t), 0.0f, 255.0f));
}

std::uint8_t Pyramid::quantise_up(float v) const {
    const float t = (v - value_lo) / std::max(value_hi - value_lo, 1e-30f) * 255.0f;
    return static_cast<std::uint8_t>(std::clamp(std::ceil(t), 0.0f, 255.0f));
}

Pyramid build_pyramid(const CurvatureField& field) { return build_pyramid(field.smoothed, &field); }

Pyramid build_pyramid(const Volume& f, const CurvatureField* field) {
    Pyramid p;
    const auto [lo, hi] = std::minmax_element(f.values.begin(), f.values.end());
    p.value_lo = *lo;
    p.value_hi = *hi;
    float gmax = 0.0f;
    std::vector<float> curvatures;
    for (std::size_t i = 0; field && i < f.voxels(); ++i) {
        gmax = std::max(gmax, static_cast<float>(cv::norm(field->gradient[i])));
        const float k = std::abs(field->mean_curvature(i));
        if (k > 0.0f && i % 7 == 0) curvatures.push_back(k);
    }
    p.gradient_scale = gmax > 0.0f ? gmax : 1.0f;
    if (!curvatures.empty()) {
        auto at = curvatures.begin() + static_cast<std::ptrdiff_t>(curvatures.size() * 99 / 100);
        std::nth_element(curvatures.begin(), at, curvatures.end());
        p.curvature_scale = *at > 0.0f ? *at : 1.0f;
    }
    const auto up = [](float v, float scale) {
        return static_cast<std::uint8_t>(std::clamp(std::ceil(v / scale * 255.0f), 0.0f, 255.0f));
    };

    // Level 2 over the cells (voxels 2i .. 2i+2 on each axis).
    const auto& d = f.dims;
    PyramidLevel l2;
    for (int a = 0; a < 3; ++a) l2.dims[a] = half_up(std::max(d[a] - 1, 1));
    const std::size_t n2 = static_cast<std::size_t>(l2.dims[0]) * l2.dims[1] * l2.dims[2];
    l2.min.resize(n2);
    l2.max.resize(n2);
    l2.max_gradient.resize(n2);
    l2.max_curvature.resize(n2);
    cv::parallel_for_(cv::Range(0, l2.dims[2]), [&](const cv::Range& zs) {
        for (int z = zs.start; z < zs.end; ++z)
            for (int y = 0; y < l2.dims[1]; ++y)
                for (int x = 0; x < l2.dims[0]; ++x) {
                    float vmin = INFINITY, vmax = -INFINITY, g = 0.0f, k = 0.0f;
                    for (int vz = 2 * z; vz <= std::min(2 * z + 2, d[2] - 1); ++vz)
                        for (int vy = 2 * y; vy <= std::min(2 * y + 2, d[1] - 1); ++vy)
                            for (int vx = 2 * x; vx <= std::min(2 * x + 2, d[0] - 1); ++vx) {
                                const std::size_t i = f.index(vx, vy, vz);
                                vmin = std::min(vmin, f.values[i]);
                                vmax = std::max(vmax, f.values[i]);
                                if (!field) continue;
                                g = std::max(g, static_cast<float>(cv::norm(field->gradient[i])));
                                k = std::max(k, std::abs(field->mean_curvature(i)));
                            }
                    const std::size_t e = l2.index(x, y, z);
                    l2.min[e] = p.quantise_down(vmin);
                    l2.max[e] = p.quantise_up(vmax);
                    l2.max_gradient[e] = up(g, p.gradient_scale);
                    l2.max_curvature[e] = up(k, p.curvature_scale);
                }
    });
    p.levels.push_back(std::move(l2));

    while (p.levels.back().dims != std::array<int, 3>{1, 1, 1}) {
        const PyramidLevel& below = p.levels.back();
        PyramidLevel next;
        for (int a = 0; a < 3; ++a) next.dims[a] = half_up(below.dims[a]);
        const std::size_t n = static_cast<std::size_t>(next.dims[0]) * next.dims[1] * next.dims[2];
        next.min.assign(n, 255);
        next.max.assign(n, 0);
        next.max_curvature.assign(n, 0);
        for (int z = 0; z < below.dims[2]; ++z)
            for (int y = 0; y < below.dims[1]; ++y)
                for (int x = 0; x < below.dims[0]; ++x) {
                    const std::size_t c = below.index(x, y, z);
                    const std::size_t e = next.index(x / 2, y / 2, z / 2);
                    next.min[e] = std::min(next.min[e], below.min[c]);
                    next.max[e] = std::max(next.max[e], below.max[c]);
                    next.max_curvature[e] = std::max(next.max_curvature[e], below.max_curvature[c]);
                }
        p.levels.push_back(std::move(next));
    }
    return p;
}

float seed_probability(float gradient, float curvature, float c0, float c1) {
    if (gradient < c0 || curvature < c1) return 0.0f;
    return 0.5f * (gradient + curvature);
}

std::vector<cv::Vec3f> place_seeds(const CurvatureField& field, const Pyramid& pyramid,
                                   const SeedingSettings& s, SeedingStats* stats) {
    SeedingStats local;
    // Depth-first to the level-2 regions that may hold seeds.
    std::vector<std::array<int, 3>> regions;
    const auto visit = [&](auto& self, std::size_t level, int x, int y, int z) -> void {
        const PyramidLevel& l = pyramid.levels[level];
        if (x >= l.dims[0] || y >= l.dims[1] || z >= l.dims[2]) return;
        ++local.regions_visited;
        const std::size_t e = l.index(x, y, z);
        if (pyramid.value_of(l.min[e]) > s.iso || pyramid.value_of(l.max[e]) < s.iso) return;
        if (l.max_curvature[e] / 255.0f < s.min_curvature) return;
        if (level == 0) {
            regions.push_back({x, y, z});
            return;
        }
        for (int c = 0; c < 8; ++c) {
            self(self, level - 1, 2 * x + (c & 1), 2 * y + ((c >> 1) & 1), 2 * z + ((c >> 2) & 1));
        }
    };
    visit(visit, pyramid.levels.size() - 1, 0, 0, 0);

    // The cells of those regions, in parallel; each region's seeds in order.
    const Volume& f = field.smoothed;
    const auto& d = field.dims;
    const PyramidLevel& l2 = pyramid.levels.front();
    std::vector<std::vector<cv::Vec3f>> found(regions.size());
    std::vector<std::array<std::uint64_t, 2>> counts(regions.size(), {0, 0});  // tried, not placed
    cv::parallel_for_(cv::Range(0, static_cast<int>(regions.size())), [&](const cv::Range& r) {
        for (int ri = r.start; ri < r.end; ++ri) {
            const auto [rx, ry, rz] = regions[static_cast<std::size_t>(ri)];
            const std::size_t e = l2.index(rx, ry, rz);
            const float p = std::min(
                1.0f, s.density * seed_probability(l2.max_gradient[e] / 255.0f,
                                                   l2.max_curvature[e] / 255.0f, s.c0, s.c1));
            for (int c = 0; c < 8; ++c) {
                const int cx = 2 * rx + (c & 1), cy = 2 * ry + ((c >> 1) & 1),
                          cz = 2 * rz + ((c >> 2) & 1);
                if (cx >= d[0] - 1 || cy >= d[1] - 1 || cz >= d[2] - 1) continue;
                float vmin = INFINITY, vmax = -INFINITY;
                for (int k = 0; k < 8; ++k) {
                    const float v = f.at(cx + (k & 1), cy + ((k >> 1) & 1), cz + ((k >> 2) & 1));
                    vmin = std::min(vmin, v);
                    vmax = std::max(vmax, v);
                }
                if (vmin > s.iso || vmax < s.iso) continue;  // the cell is empty
                ++counts[static_cast<std::size_t>(ri)][0];
                const std::uint64_t cell = f.index(cx, cy, cz);
                if (p <= 0.0f || uniform_of(s.random_seed, cell) >= p) continue;
                // From the cell's centre along the gradient to just below the iso-value.
                cv::Vec3f q(cx + 0.5f, cy + 0.5f, cz + 0.5f);
                bool placed = false;
                for (int it = 0; it < 16 && !placed; ++it) {
                    const float v = f.sample(q);
                    const cv::Vec3f g = field.gradient_at(q);
                    const float g2 = g.dot(g);
                    if (g2 <= 0.0f) break;
                    const float offset = s.offset * std::sqrt(g2);
                    if (v < s.iso && v >= s.iso - 2.0f * offset) {
                        placed = true;
                        break;
                    }
                    // Newton's step to iso − 1.5·offset along the gradient, at most a voxel.
                    cv::Vec3f step = (s.iso - 1.5f * offset - v) / g2 * g;
                    const float length = static_cast<float>(cv::norm(step));
                    if (length > 1.0f) step /= length;
                    q += step;
                    if (!f.contains(q)) break;
                }
                if (placed) {
                    found[static_cast<std::size_t>(ri)].push_back(q);
                } else {
                    ++counts[static_cast<std::size_t>(ri)][1];
                }
            }
        }
    });
    std::vector<cv::Vec3f> seeds;
    for (std::size_t i = 0; i < regions.size(); ++i) {
        seeds.insert(seeds.end(), found[i].begin(), found[i].end());
        local.cells_tried += counts[i][0];
        local.not_placed += counts[i][1];
    }
    local.seeds = seeds.size();
    if (stats) *stats = local;
    return seeds;
}

std::vector<StrokePoint> trace_stroke(const CurvatureField& field, const cv::Vec3f& seed,
                                      const StrokeSettings& s, bool minimum, StrokeStats* stats) {
    const Volume& f = field.smoothed;
    std::vector<StrokePoint> points;
    cv::Vec3f along = s.reference.at(seed);
    if (along == cv::Vec3f(0, 0, 0)) along = {1, 0, 0};
    const cv::Vec3f initial = field.direction_at(seed, along, minimum);
    if (initial == cv::Vec3f(0, 0, 0)) {
        if (stats) ++stats->too_short;
        return points;
    }
    const float limit = minimum ? s.cross_length * s.max_length : s.max_length;
    const float min_cos = std::cos(s.max_angle_deg * static_cast<float>(CV_PI) / 180.0f);
    const float seed_value = f.sample(seed);
    cv::Vec3f y = seed;
    cv::Vec3f heading = initial;  // the direction now: stages turn theirs to agree with it
    float length = 0.0f;
    float h = s.initial_step;
    points.push_back({seed, field.gradient_at(seed), 0.0f});
    bool undefined = false;
    const auto D = [&](const cv::Vec3f& p) {
        const cv::Vec3f v = field.direction_at(p, heading, minimum);
        if (v == cv::Vec3f(0, 0, 0)) undefined = true;
        return v;
    };
    // Arc length adds up in floats: the last step's remainder is not a step.
    while (limit - length > 0.5f * s.min_step && static_cast<int>(points.size()) < s.max_points) {
        h = std::min(h, limit - length);
        undefined = false;
        const cv::Vec3f k1 = D(y);
        cv::Vec3f next;
        float err = 0.0f;
        if (s.adaptive) {
            // Zonneveld's embedded RK4(3): five stages, the third-order
            // solution estimates the fourth-order one's local error.
            const cv::Vec3f k2 = D(y + 0.5f * h * k1);
            const cv::Vec3f k3 = D(y + 0.5f * h * k2);
            const cv::Vec3f k4 = D(y + h * k3);
            const cv::Vec3f k5 =
                D(y + h * (5.0f / 32 * k1 + 7.0f / 32 * k2 + 13.0f / 32 * k3 - 1.0f / 32 * k4));
            next = y + h * (k1 / 6 + k2 / 3 + k3 / 3 + k4 / 6);
            const cv::Vec3f third = y + h * (-0.5f * k1 + 7.0f / 3 * k2 + 7.0f / 3 * k3 +
                                             13.0f / 6 * k4 - 16.0f / 3 * k5);
            err = static_cast<float>(cv::norm(next - third));
        } else {
            const cv::Vec3f k2 = D(y + 0.5f * h * k1);
            const cv::Vec3f k3 = D(y + 0.5f * h * k2);
            const cv::Vec3f k4 = D(y + h * k3);
            next = y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4);
        }
        if (undefined) break;
        if (s.adaptive && err > s.tolerance && h > s.min_step) {
            h = std::max(s.min_step, h * std::max(0.2f, 0.9f * std::pow(s.tolerance / err, 0.25f)));
            if (stats) ++stats->rejected;
            continue;
        }
        if (!f.contains(next)) break;
        // A stroke stays in front of the surface it hatches.
        if (f.sample(next) >= std::max(seed_value, s.iso)) break;
        const cv::Vec3f direction = field.direction_at(next, heading, minimum);
        if (direction == cv::Vec3f(0, 0, 0) || direction.dot(initial) < min_cos) break;
        length += static_cast<float>(cv::norm(next - y));
        y = next;
        heading = direction;
        points.push_back({y, field.gradient_at(y), length});
        if (stats) ++stats->steps;
        if (s.adaptive) {
            const float grow = err > 0.0f ? 0.9f * std::pow(s.tolerance / err, 0.25f) : 2.0f;
            h = std::min(s.max_step, h * std::clamp(grow, 1.0f, 2.0f));
        }
    }
    if (points.size() < 2 || length <= 0.0f) {
        if (stats) ++stats->too_short;
        return {};
    }
    for (StrokePoint& p : points) p.texcoord /= length;
    return points;
}

Strokes trace_strokes(const CurvatureField& field, const std::vector<cv::Vec3f>& seeds,
                      const StrokeSettings& settings, StrokeStats* stats) {
    // In parallel chunks, joined in seed order, so the result is the same
    // however the work was split.
    const int chunks = std::max(1, std::min(64, static_cast<int>(seeds.size() / 256)));
    std::vector<Strokes> parts(static_cast<std::size_t>(chunks));
    std::vector<StrokeStats> part_stats(static_cast<std::size_t>(chunks));
    cv::parallel_for_(cv::Range(0, chunks), [&](const cv::Range& r) {
        for (int c = r.start; c < r.end; ++c) {
            Strokes& out = parts[static_cast<std::size_t>(c)];
            StrokeStats& st = part_stats[static_cast<std::size_t>(c)];
            const std::size_t begin = seeds.size() * static_cast<std::size_t>(c) / chunks;
            const std::size_t end = seeds.size() * static_cast<std::size_t>(c + 1) / chunks;
            for (std::size_t i = begin; i < end; ++i) {
                if (settings.cancel && settings.cancel->load(std::memory_order_relaxed)) break;
                for (int pass = 0; pass < (settings.cross_hatches ? 2 : 1); ++pass) {
                    auto points = trace_stroke(field, seeds[i], settings, pass == 1, &st);
                    if (points.empty()) continue;
                    Stroke stroke;
                    stroke.first = static_cast<std::uint32_t>(out.points.size());
                    stroke.count = static_cast<std::uint32_t>(points.size());
                    stroke.cross = pass == 1;
                    cv::Vec3f sum(0, 0, 0);
                    for (const StrokePoint& p : points) sum -= normalised(p.gradient);
                    stroke.cone_axis = normalised(sum);
                    stroke.cone_cos = 1.0f;
                    for (const StrokePoint& p : points) {
                        stroke.cone_cos = std::min(stroke.cone_cos,
                                                   -normalised(p.gradient).dot(stroke.cone_axis));
                    }
                    out.points.insert(out.points.end(), points.begin(), points.end());
                    out.strokes.push_back(stroke);
                }
            }
        }
    });
    Strokes all;
    StrokeStats total;
    for (std::size_t c = 0; c < parts.size(); ++c) {
        const auto offset = static_cast<std::uint32_t>(all.points.size());
        for (Stroke st : parts[c].strokes) {
            st.first += offset;
            all.strokes.push_back(st);
        }
        all.points.insert(all.points.end(), parts[c].points.begin(), parts[c].points.end());
        total.steps += part_stats[c].steps;
        total.rejected += part_stats[c].rejected;
        total.too_short += part_stats[c].too_short;
    }
    if (stats) *stats = total;
    return all;
}

namespace {

std::uint32_t unorm16(float v) {
    return static_cast<std::uint32_t>(std::lround(std::clamp(v, 0.0f, 1.0f) * 65535.0f));
}
std::uint32_t snorm16(float v) {
    return static_cast<std::uint32_t>(
               static_cast<std::int32_t>(std::lround(std::clamp(v, -1.0f, 1.0f) * 32767.0f))) &
           0xFFFFu;
}
std::uint32_t snorm8(float v) {
    return static_cast<std::uint32_t>(
               static_cast<std::int32_t>(std::lround(std::clamp(v, -1.0f, 1.0f) * 127.0f))) &
           0xFFu;
}
float from_unorm16(std::uint32_t q) { return static_cast<float>(q & 0xFFFFu) / 65535.0f; }
float from_snorm16(std::uint32_t q) {
    return std::max(static_cast<float>(static_cast<std::int16_t>(q & 0xFFFFu)) / 32767.0f, -1.0f);
}
float from_snorm8(std::uint32_t q) {
    return std::max(static_cast<float>(static_cast<std::int8_t>(q & 0xFFu)) / 127.0f, -1.0f);
}

// Octahedral mapping of a unit vector to [-1, 1]² (and back).
cv::Vec2f octahedral(const cv::Vec3f& n) {
    const float l1 = std::abs(n[0]) + std::abs(n[1]) + std::abs(n[2]);
    if (l1 <= 0.0f) return {0.0f, 0.0f};
    cv::Vec2f p(n[0] / l1, n[1] / l1);
    if (n[2] < 0.0f) {
        p = {(1.0f - std::abs(p[1])) * (p[0] >= 0.0f ? 1.0f : -1.0f),
             (1.0f - std::abs(p[0])) * (p[1] >= 0.0f ? 1.0f : -1.0f)};
    }
    return p;
}
cv::Vec3f from_octahedral(const cv::Vec2f& e) {
    cv::Vec3f n(e[0], e[1], 1.0f - std::abs(e[0]) - std::abs(e[1]));
    if (n[2] < 0.0f) {
        n[0] = (1.0f - std::abs(e[1])) * (e[0] >= 0.0f ? 1.0f : -1.0f);
        n[1] = (1.0f - std::abs(e[0])) * (e[1] >= 0.0f ? 1.0f : -1.0f);
    }
    return normalised(n);
}

}  // namespace

PackedStrokes pack_strokes(const Strokes& strokes, std::array<int, 3> dims) {
    PackedStrokes out;
    out.points.reserve(strokes.points.size() * 4);
    out.strokes.reserve(strokes.strokes.size() * 3);
    const cv::Vec3f span(std::max(dims[0] - 1, 1), std::max(dims[1] - 1, 1),
                         std::max(dims[2] - 1, 1));
    for (std::size_t s = 0; s < strokes.strokes.size(); ++s) {
        const Stroke& st = strokes.strokes[s];
        for (std::uint32_t i = st.first; i < st.first + st.count; ++i) {
            const StrokePoint& p = strokes.points[i];
            const cv::Vec2f n = octahedral(-normalised(p.gradient));
            out.points.push_back(unorm16(p.position[0] / span[0]) | unorm16(p.position[1] / span[1])
                                                                        << 16);
            out.points.push_back(unorm16(p.position[2] / span[2]) | unorm16(p.texcoord) << 16);
            out.points.push_back(snorm16(n[0]) | snorm16(n[1]) << 16);
            out.points.push_back(static_cast<std::uint32_t>(s));
        }
        // The axis in 8 bits moves it a little: the cone widens by as much, so
        // that culling by it stays conservative.
        const cv::Vec2f axis = octahedral(st.cone_axis);
        const std::uint32_t axis_bits = snorm8(axis[0]) | snorm8(axis[1]) << 8;
        const cv::Vec3f decoded =
            from_octahedral({from_snorm8(axis_bits), from_snorm8(axis_bits >> 8)});
        const float moved = std::acos(std::clamp(decoded.dot(st.cone_axis), -1.0f, 1.0f));
        const float half = std::acos(std::clamp(st.cone_cos, -1.0f, 1.0f));
        const float widened = std::cos(std::min(half + moved + 1e-3f, static_cast<float>(CV_PI)));
        out.strokes.push_back(st.first);
        out.strokes.push_back(st.count | (st.cross ? 1u << 31 : 0u));
        out.strokes.push_back(axis_bits | snorm16(widened - 1.0f / 32767.0f) << 16);
    }
    return out;
}

Strokes unpack_strokes(const PackedStrokes& packed, std::array<int, 3> dims) {
    Strokes out;
    const cv::Vec3f span(std::max(dims[0] - 1, 1), std::max(dims[1] - 1, 1),
                         std::max(dims[2] - 1, 1));
    for (std::size_t i = 0; i < packed.point_count(); ++i) {
        const std::uint32_t* w = &packed.points[4 * i];
        StrokePoint p;
        p.position = {from_unorm16(w[0]) * span[0], from_unorm16(w[0] >> 16) * span[1],
                      from_unorm16(w[1]) * span[2]};
        p.texcoord = from_unorm16(w[1] >> 16);
        p.gradient = -from_octahedral({from_snorm16(w[2]), from_snorm16(w[2] >> 16)});
        out.points.push_back(p);
    }
    for (std::size_t s = 0; s < packed.stroke_count(); ++s) {
        const std::uint32_t* w = &packed.strokes[3 * s];
        Stroke st;
        st.first = w[0];
        st.count = w[1] & 0x7FFFFFFFu;
        st.cross = (w[1] >> 31) != 0;
        st.cone_axis = from_octahedral({from_snorm8(w[2]), from_snorm8(w[2] >> 8)});
        st.cone_cos = from_snorm16(w[2] >> 16);
        out.strokes.push_back(st);
    }
    return out;
}

}  // namespace vvr::pipeline
