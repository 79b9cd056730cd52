#include "vvr/render/flow_geometry.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <tuple>

#include "vvr/pipeline/volume/seeds.hpp"

namespace vvr::render {

FlowVolume::FlowVolume(std::vector<pipeline::FieldFramePtr> frames, std::int64_t first, float vt)
    : frames_(std::move(frames)), first_(first), vt_(vt) {
    if (!frames_.empty()) {
        width_ = frames_.front()->flow.size().width;
        height_ = frames_.front()->flow.size().height;
    }
}

FlowVolume FlowVolume::from_bricks(const std::vector<pipeline::BrickPtr>& resident,
                                   std::int64_t first, std::int64_t end, float vt) {
    std::vector<pipeline::FieldFramePtr> frames;
    std::int64_t start = end;
    for (const auto& brick : resident) {
        for (const auto& f : brick->frames) {
            if (f->index < first || f->index >= end) continue;
            if (frames.empty()) start = f->index;
            frames.push_back(f);
        }
    }
    return FlowVolume(std::move(frames), start, vt);
}

glm::vec3 FlowVolume::c_of(float x, float y, std::int64_t frame) const {
    const auto n = static_cast<float>(frame_count());
    return {(x + 0.5f) / static_cast<float>(width_),
            1.0f - (y + 0.5f) / static_cast<float>(height_),
            (static_cast<float>(end() - frame) - 0.5f) / n};
}

glm::vec2 FlowVolume::flow_at(int i, float x, float y) const {
    const cv::Vec2f v = frames_[static_cast<std::size_t>(i)]->flow.at(x, y);
    return {v[0], v[1]};
}

std::optional<glm::vec3> FlowVolume::sample_frames(const glm::vec3& f) const {
    if (frames_.empty()) return std::nullopt;
    const auto w = static_cast<float>(width_);
    const auto h = static_cast<float>(height_);
    const auto n = static_cast<float>(frame_count());
    // The volume's faces lie half a pixel (frame) outside the outermost centres.
    if (!(f.x >= -0.5f && f.x <= w - 0.5f && f.y >= -0.5f && f.y <= h - 0.5f && f.z >= -0.5f &&
          f.z <= n - 0.5f)) {
        return std::nullopt;
    }
    const float phi = std::clamp(f.z, 0.0f, n - 1.0f);
    const int f0 = std::min(static_cast<int>(phi), frame_count() - 1);
    const int f1 = std::min(f0 + 1, frame_count() - 1);
    const glm::vec2 flow =
        glm::mix(flow_at(f0, f.x, f.y), flow_at(f1, f.x, f.y), phi - static_cast<float>(f0));
    return glm::vec3(flow, vt_);
}

std::optional<glm::vec3> FlowVolume::sample(const glm::vec3& c) const {
    const auto n = static_cast<float>(frame_count());
    const auto v =
        sample_frames({c.x * static_cast<float>(width_) - 0.5f,
                       (1.0f - c.y) * static_cast<float>(height_) - 0.5f, n * (1.0f - c.z) - 0.5f});
    if (!v) return std::nullopt;
    return flow_to_c({v->x, v->y}, v->z, width_, height_, frame_count());
}

std::vector<Glyph> build_glyphs(const FlowVolume& volume, const VolumeGeometry& geometry,
                                int every) {
    std::vector<Glyph> out;
    for (const auto& frame : volume.frames()) {
        if (frame->index % std::max(every, 1) != 0) continue;
        for (const pipeline::Seed& s : frame->seeds) {
            Glyph g;
            const glm::vec3 c = volume.c_of(s.x, s.y, frame->index);
            const glm::vec3 v_c =
                flow_to_c({s.u, s.v}, 0.0f, volume.width(), volume.height(), volume.frame_count());
            const glm::vec3 v_p = vector_to_p(geometry, c, v_c);
            const float len = glm::length(v_p);
            if (!(len > 0.0f)) continue;
            g.position = c_to_p(geometry, c);
            g.direction = v_p / len;
            g.magnitude = s.magnitude;
            out.push_back(g);
        }
    }
    return out;
}

ArrowMesh make_arrow_mesh(int shaft_sides, int head_sides) {
    // Few triangles, vertices shared where position and normal agree: on a
    // CPU rasteriser every small triangle costs whole pixel blocks, and
    // thousands of arrows are drawn. No caps: the ends are rarely seen.
    ArrowMesh mesh;
    constexpr float kShaftRadius = 0.05f;
    constexpr float kHeadRadius = 0.14f;
    constexpr float kHeadStart = 0.65f;
    constexpr float kTwoPi = 6.28318530718f;
    const auto add = [&](glm::vec3 p, glm::vec3 n) {
        mesh.vertices.emplace_back(p, 1.0f);
        mesh.vertices.emplace_back(glm::normalize(n), 0.0f);
        return static_cast<std::uint32_t>(mesh.vertices.size() / 2 - 1);
    };
    const auto radial = [&](int i, int sides) {
        const float a = kTwoPi * static_cast<float>(i % sides) / static_cast<float>(sides);
        return glm::vec3(std::cos(a), std::sin(a), 0.0f);
    };
    const glm::vec3 head(0.0f, 0.0f, kHeadStart);
    const float slope = kHeadRadius / (1.0f - kHeadStart);  // the cone's normal tilts by this
    const auto u = [](int i) { return static_cast<std::uint32_t>(i); };
    // The shaft: a prism of shaft_sides faces.
    const auto shaft = u(static_cast<int>(mesh.vertices.size() / 2));
    for (int i = 0; i < shaft_sides; ++i) {
        add(kShaftRadius * radial(i, shaft_sides), radial(i, shaft_sides));
        add(kShaftRadius * radial(i, shaft_sides) + head, radial(i, shaft_sides));
    }
    for (int i = 0; i < shaft_sides; ++i) {
        const std::uint32_t a = shaft + 2 * u(i);
        const std::uint32_t b = shaft + 2 * u((i + 1) % shaft_sides);
        mesh.indices.insert(mesh.indices.end(), {a, b, b + 1, a, b + 1, a + 1});
    }
    // The head: a cone of head_sides faces, its apex once per face so that
    // the apex's normal bisects the face.
    const auto cone = u(static_cast<int>(mesh.vertices.size() / 2));
    for (int i = 0; i < head_sides; ++i) {
        add(head + kHeadRadius * radial(i, head_sides),
            radial(i, head_sides) + glm::vec3(0, 0, slope));
    }
    for (int i = 0; i < head_sides; ++i) {
        const std::uint32_t apex =
            add({0, 0, 1}, 0.5f * (radial(i, head_sides) + radial(i + 1, head_sides)) +
                               glm::vec3(0, 0, slope));
        mesh.indices.insert(mesh.indices.end(),
                            {cone + u(i), cone + u((i + 1) % head_sides), apex});
    }
    return mesh;
}

std::vector<glm::vec3> trace_frames(const FlowVolume& volume, const glm::vec3& seed,
                                    const StreamlineParams& params) {
    std::vector<glm::vec3> points{seed};
    glm::vec3 p = seed;
    for (int i = 0; i < params.steps; ++i) {
        const auto v = volume.sample_frames(p);
        if (!v || glm::length(glm::vec2(*v)) < params.min_flow) break;
        const glm::vec3 next = p + params.dt * *v;
        if (!volume.sample_frames(next)) break;
        points.push_back(p = next);
    }
    return points;
}

Streamline trace_streamline(const FlowVolume& volume, const VolumeGeometry& geometry,
                            const glm::vec3& seed_c, const StreamlineParams& params) {
    const auto w = static_cast<float>(volume.width());
    const auto h = static_cast<float>(volume.height());
    const auto n = static_cast<float>(volume.frame_count());
    const glm::vec3 seed(seed_c.x * w - 0.5f, (1.0f - seed_c.y) * h - 0.5f,
                         n * (1.0f - seed_c.z) - 0.5f);
    Streamline line;
    const std::vector<glm::vec3> points = trace_frames(volume, seed, params);
    const std::size_t count = points.size();
    for (std::size_t i = 0; i < count; ++i) {
        const glm::vec3& f = points[i];
        const glm::vec3 c((f.x + 0.5f) / w, 1.0f - (f.y + 0.5f) / h, (n - f.z - 0.5f) / n);
        line.points.push_back(c_to_p(geometry, c));
        line.texcoord.push_back(count > 1 ? static_cast<float>(i) / static_cast<float>(count - 1)
                                          : 0.0f);
    }
    return line;
}

std::uint32_t SeedTable::use(std::uint16_t x, std::uint16_t y, int slot) {
    const std::uint32_t key = (std::uint32_t{x} << 16) | y;
    auto [it, added] = index_.try_emplace(key, 0);
    if (added) {
        if (free_.empty()) {
            it->second = static_cast<std::uint32_t>(points_.size());
            points_.emplace_back(x, y);
            flags_.push_back(0);
        } else {
            it->second = free_.back();
            free_.pop_back();
            points_[it->second] = glm::u16vec2(x, y);
        }
    }
    flags_[it->second] |= std::uint64_t{1} << slot;
    return it->second;
}

void SeedTable::release(int slot) {
    const std::uint64_t bit = std::uint64_t{1} << slot;
    for (std::uint32_t i = 0; i < flags_.size(); ++i) {
        if (!(flags_[i] & bit)) continue;
        flags_[i] &= ~bit;
        if (flags_[i] == 0) {
            const glm::u16vec2 p = points_[i];
            index_.erase((std::uint32_t{p.x} << 16) | p.y);
            free_.push_back(i);
        }
    }
}

bool SeedTable::used_by(std::uint32_t index, int slot) const {
    return index < flags_.size() && (flags_[index] >> slot & 1u) != 0;
}

FlowGeometryParams FlowGeometryParams::from(const config::RenderSettings& s) {
    FlowGeometryParams p;
    p.glyphs = s.glyphs.enabled;
    p.glyph_every = std::max(s.glyphs.every, 1);
    p.lines = {s.streamlines.steps, s.streamlines.dt, s.streamlines.min_flow};
    p.line_every = std::max(s.streamlines.every, 1);
    p.vt = s.vt;
    p.seeds = s.seeds;
    p.max_glyphs = std::max(1, s.glyphs.max_per_brick);
    p.max_line_vertices = std::max(2, s.streamlines.max_vertices);
    return p;
}

FlowGeometryCache::Entry FlowGeometryCache::build(const std::vector<pipeline::BrickPtr>& resident,
                                                  std::size_t which) {
    const pipeline::Brick& brick = *resident[which];
    Entry e;
    e.brick = brick.index;
    e.first_frame = brick.first_frame;
    e.frame_count = brick.frame_count;
    e.growing = brick.growing;
    e.slot = static_cast<int>(brick.index % SeedTable::kSlots);
    // The brick's frames and its complete neighbours', so that traces with
    // v_t ≠ 0 can cross into them.
    std::vector<pipeline::FieldFramePtr> frames;
    std::tie(e.reach_first, e.reach_end) = reach(resident, which);
    for (const pipeline::BrickPtr& b : resident) {
        for (const pipeline::FieldFramePtr& f : b->frames) {
            if (f->index >= e.reach_first && f->index < e.reach_end) frames.push_back(f);
        }
    }
    if (frames.empty()) return e;
    const std::int64_t first = frames.front()->index;
    const FlowVolume volume(std::move(frames), first, params_.vt);
    const float w = static_cast<float>(volume.width());
    const float h = static_cast<float>(volume.height());
    const float shift = static_cast<float>(first - brick.first_frame);  // volume φ → brick φ

    // The frames' selected seeds, and how many of them the bounds let through:
    // every k-th glyph and line seed, so that a brick's glyphs and trace
    // vertices (steps + 1 a line at most) stay within them.
    std::vector<std::vector<pipeline::Seed>> selected(brick.frames.size());
    std::size_t glyph_seeds = 0;
    std::size_t line_seeds = 0;
    for (std::size_t i = 0; i < brick.frames.size(); ++i) {
        const pipeline::FieldFrame& frame = *brick.frames[i];
        const bool glyphs = params_.glyphs && frame.index % params_.glyph_every == 0;
        const bool lines = params_.lines.steps > 0 && frame.index % params_.line_every == 0;
        if (!glyphs && !lines) continue;
        selected[i] = frame.seeds;
        pipeline::select_seeds(selected[i], params_.seeds.select, params_.seeds.count,
                               params_.seeds.random_seed, frame.index);
        if (glyphs) glyph_seeds += selected[i].size();
        if (lines) line_seeds += selected[i].size();
    }
    const auto every = [](std::size_t wanted, std::size_t bound) {
        return std::max<std::size_t>(1, (wanted + bound - 1) / std::max<std::size_t>(1, bound));
    };
    const std::size_t glyph_stride =
        every(glyph_seeds, static_cast<std::size_t>(params_.max_glyphs));
    const std::size_t line_stride =
        every(line_seeds, static_cast<std::size_t>(params_.max_line_vertices) /
                              static_cast<std::size_t>(params_.lines.steps + 1));
    if (glyph_stride > 1 || line_stride > 1) ++stats_.bricks_thinned;
    std::size_t glyph_n = 0;
    std::size_t line_n = 0;
    for (std::size_t fi = 0; fi < brick.frames.size(); ++fi) {
        const pipeline::FieldFramePtr& frame = brick.frames[fi];
        const bool glyphs_here = params_.glyphs && frame->index % params_.glyph_every == 0;
        const bool lines_here = params_.lines.steps > 0 && frame->index % params_.line_every == 0;
        const auto phi = static_cast<float>(frame->index - brick.first_frame);
        for (const pipeline::Seed& s : selected[fi]) {
            const bool glyphs = glyphs_here && glyph_n++ % glyph_stride == 0;
            const bool lines = lines_here && line_n++ % line_stride == 0;
            if (!glyphs && !lines) continue;
            const std::uint32_t index = seeds_.use(s.x, s.y, e.slot);
            ++e.seed_uses;
            if (glyphs) e.glyphs.push_back({index, phi, s.u, s.v});
            if (!lines) continue;
            const glm::vec3 seed(s.x, s.y, static_cast<float>(frame->index - first));
            const std::vector<glm::vec3> points = trace_frames(volume, seed, params_.lines);
            if (points.size() < 2) continue;
            const std::size_t n = points.size();
            for (std::size_t i = 0; i < n; ++i) {
                const glm::vec3& p = points[i];
                const glm::vec3 v = volume.sample_frames(p).value_or(glm::vec3(0.0f));
                e.vertices.push_back({{(p.x + 0.5f) / w, 1.0f - (p.y + 0.5f) / h, p.z + shift,
                                       static_cast<float>(i) / static_cast<float>(n - 1)},
                                      {v.x, v.y, 0.0f, 0.0f}});
            }
            e.line_count.push_back(static_cast<std::int32_t>(n));
        }
    }
    return e;
}

std::pair<std::int64_t, std::int64_t> FlowGeometryCache::reach(
    const std::vector<pipeline::BrickPtr>& resident, std::size_t which) {
    const pipeline::Brick& brick = *resident[which];
    std::int64_t first = brick.first_frame;
    std::int64_t end = brick.first_frame + brick.frame_count;
    const auto adjacent = [&](std::size_t i) {
        const pipeline::Brick& b = *resident[i];
        return !b.growing && (b.first_frame + b.frame_count == first || b.first_frame == end);
    };
    if (which > 0 && adjacent(which - 1)) first = resident[which - 1]->first_frame;
    if (which + 1 < resident.size() && adjacent(which + 1)) {
        end = resident[which + 1]->first_frame + resident[which + 1]->frame_count;
    }
    return {first, end};
}

void FlowGeometryCache::merge() {
    merged_.base = entries_.empty() ? 0 : entries_.front().first_frame;
    merged_.seed_points.resize(seeds_.size());
    for (std::uint32_t i = 0; i < seeds_.size(); ++i) {
        const glm::u16vec2 p = seeds_.point(i);
        merged_.seed_points[i] = {
            (static_cast<float>(p.x) + 0.5f) / static_cast<float>(width_),
            1.0f - (static_cast<float>(p.y) + 0.5f) / static_cast<float>(height_)};
    }
    merged_.glyphs.clear();
    merged_.vertices.clear();
    merged_.line_first.clear();
    merged_.line_count.clear();
    stats_.seed_uses = 0;
    for (const Entry& e : entries_) {
        const auto shift = static_cast<float>(e.first_frame - merged_.base);
        for (GlyphRecord g : e.glyphs) {
            g.phi += shift;
            merged_.glyphs.push_back(g);
        }
        auto first = static_cast<std::int32_t>(merged_.vertices.size());
        for (TraceVertex v : e.vertices) {
            v.point.z += shift;
            merged_.vertices.push_back(v);
        }
        for (const std::int32_t count : e.line_count) {
            merged_.line_first.push_back(first);
            merged_.line_count.push_back(count);
            first += count;
        }
        stats_.seed_uses += e.seed_uses;
    }
    ++merged_.version;
}

const FlowGeometry& FlowGeometryCache::update(const std::vector<pipeline::BrickPtr>& resident,
                                              const FlowGeometryParams& params) {
    int width = 0;
    int height = 0;
    if (!resident.empty() && !resident.front()->frames.empty()) {
        width = resident.front()->frames.front()->flow.size().width;
        height = resident.front()->frames.front()->flow.size().height;
    }
    bool changed = false;
    if (!(params == params_) || width != width_ || height != height_) {
        stats_.bricks_dropped += entries_.size();
        entries_.clear();
        seeds_ = SeedTable();
        params_ = params;
        width_ = width;
        height_ = height;
        changed = true;
    }
    // Drop what left the ring, the bricks that changed (the growing one), and
    // with v_t ≠ 0 those whose traces could now run on into a new neighbour.
    const bool across = params_.lines.steps > 0 && params_.vt != 0.0f;
    const auto current = [&](const Entry& e) {
        for (std::size_t i = 0; i < resident.size(); ++i) {
            const pipeline::Brick& b = *resident[i];
            if (b.index != e.brick || b.first_frame != e.first_frame ||
                b.frame_count != e.frame_count || b.growing != e.growing) {
                continue;
            }
            if (!across) return true;
            const auto [first, end] = reach(resident, i);
            return first >= e.reach_first && end <= e.reach_end;
        }
        return false;
    };
    for (auto it = entries_.begin(); it != entries_.end();) {
        if (current(*it)) {
            ++it;
            continue;
        }
        seeds_.release(it->slot);
        it = entries_.erase(it);
        ++stats_.bricks_dropped;
        changed = true;
    }
    if (params_.any()) {
        std::vector<Entry> next;
        for (std::size_t i = 0; i < resident.size(); ++i) {
            const auto held = std::find_if(entries_.begin(), entries_.end(), [&](const Entry& e) {
                return e.brick == resident[i]->index;
            });
            if (held != entries_.end()) {
                next.push_back(std::move(*held));
                continue;
            }
            const auto t0 = std::chrono::steady_clock::now();
            next.push_back(build(resident, i));
            stats_.last_build_ms =
                std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0)
                    .count();
            ++stats_.bricks_built;
            changed = true;
        }
        entries_ = std::move(next);
    }
    if (changed) merge();
    return merged_;
}

}  // namespace vvr::render
