#include "vvr/render/flow_geometry.hpp"

#include <algorithm>
#include <cmath>

namespace vvr::render {

FlowVolume::FlowVolume(std::vector<pipeline::FieldFramePtr> frames, std::int64_t first, float vt)
    : frames_(std::move(frames)), first_(first), vt_(vt) {
    if (!frames_.empty()) {
        width_ = frames_.front()->flow.cols;
        height_ = frames_.front()->flow.rows;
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
    const cv::Mat& flow = frames_[static_cast<std::size_t>(i)]->flow;
    x = std::clamp(x, 0.0f, static_cast<float>(width_ - 1));
    y = std::clamp(y, 0.0f, static_cast<float>(height_ - 1));
    const int x0 = std::min(static_cast<int>(x), width_ - 2 < 0 ? 0 : width_ - 2);
    const int y0 = std::min(static_cast<int>(y), height_ - 2 < 0 ? 0 : height_ - 2);
    const int x1 = std::min(x0 + 1, width_ - 1);
    const int y1 = std::min(y0 + 1, height_ - 1);
    const float fx = x - static_cast<float>(x0);
    const float fy = y - static_cast<float>(y0);
    const auto at = [&](int yy, int xx) {
        const cv::Vec2f v = flow.at<cv::Vec2f>(yy, xx);
        return glm::vec2(v[0], v[1]);
    };
    return glm::mix(glm::mix(at(y0, x0), at(y0, x1), fx), glm::mix(at(y1, x0), at(y1, x1), fx), fy);
}

std::optional<glm::vec3> FlowVolume::sample(const glm::vec3& c) const {
    if (frames_.empty()) return std::nullopt;
    for (int a = 0; a < 3; ++a) {
        if (!(c[a] >= 0.0f && c[a] <= 1.0f)) return std::nullopt;
    }
    const float x = c.x * static_cast<float>(width_) - 0.5f;
    const float y = (1.0f - c.y) * static_cast<float>(height_) - 0.5f;
    // Frame position φ (in frames from `first`): t_C = (n − (φ + 0.5)) / n.
    const auto n = static_cast<float>(frame_count());
    const float phi = std::clamp(n * (1.0f - c.z) - 0.5f, 0.0f, n - 1.0f);
    const int f0 = std::min(static_cast<int>(phi), frame_count() - 1);
    const int f1 = std::min(f0 + 1, frame_count() - 1);
    const glm::vec2 flow =
        glm::mix(flow_at(f0, x, y), flow_at(f1, x, y), phi - static_cast<float>(f0));
    return flow_to_c(flow, vt_, width_, height_, frame_count());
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
            g.angle = std::atan2(s.v, s.u);
            out.push_back(g);
        }
    }
    return out;
}

ArrowMesh make_arrow_mesh(int sides) {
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
    const float slope = kHeadRadius / (1.0f - kHeadStart);  // the cone's normal tilts by this
    for (int i = 0; i < sides; ++i) {
        const float a0 = kTwoPi * static_cast<float>(i) / static_cast<float>(sides);
        const float a1 = kTwoPi * static_cast<float>(i + 1) / static_cast<float>(sides);
        const glm::vec3 r0(std::cos(a0), std::sin(a0), 0.0f);
        const glm::vec3 r1(std::cos(a1), std::sin(a1), 0.0f);
        // Shaft side.
        const auto s0 = add(kShaftRadius * r0, r0);
        const auto s1 = add(kShaftRadius * r1, r1);
        const auto s2 = add(kShaftRadius * r1 + glm::vec3(0, 0, kHeadStart), r1);
        const auto s3 = add(kShaftRadius * r0 + glm::vec3(0, 0, kHeadStart), r0);
        mesh.indices.insert(mesh.indices.end(), {s0, s1, s2, s0, s2, s3});
        // Tail cap and the underside of the head.
        const auto t0 = add({0, 0, 0}, {0, 0, -1});
        const auto t1 = add(kShaftRadius * r1, {0, 0, -1});
        const auto t2 = add(kShaftRadius * r0, {0, 0, -1});
        mesh.indices.insert(mesh.indices.end(), {t0, t1, t2});
        const auto h0 = add(glm::vec3(0, 0, kHeadStart), {0, 0, -1});
        const auto h1 = add(kHeadRadius * r1 + glm::vec3(0, 0, kHeadStart), {0, 0, -1});
        const auto h2 = add(kHeadRadius * r0 + glm::vec3(0, 0, kHeadStart), {0, 0, -1});
        mesh.indices.insert(mesh.indices.end(), {h0, h1, h2});
        // Cone.
        const auto c0 =
            add(kHeadRadius * r0 + glm::vec3(0, 0, kHeadStart), r0 + glm::vec3(0, 0, slope));
        const auto c1 =
            add(kHeadRadius * r1 + glm::vec3(0, 0, kHeadStart), r1 + glm::vec3(0, 0, slope));
        const auto c2 = add({0, 0, 1}, 0.5f * (r0 + r1) + glm::vec3(0, 0, slope));
        mesh.indices.insert(mesh.indices.end(), {c0, c1, c2});
    }
    return mesh;
}

glm::vec3 glyph_colour(const Glyph& glyph, config::GlyphColour mode, float flow_max) {
    if (mode == config::GlyphColour::magnitude) {
        const float m = std::clamp(glyph.magnitude / std::max(flow_max, 1e-6f), 0.0f, 1.0f);
        return glm::mix(glm::vec3(0.2f, 0.45f, 1.0f), glm::vec3(1.0f, 0.25f, 0.1f), m);
    }
    // Hue from the direction: a colour wheel, as flow images are usually shown.
    const float h = (glyph.angle + 3.14159265f) / 6.28318531f * 6.0f;
    const float x = 1.0f - std::abs(std::fmod(h, 2.0f) - 1.0f);
    const int sector = std::clamp(static_cast<int>(h), 0, 5);
    // Per sector: the channel at 1 and the one at x (HSV at full saturation).
    static constexpr int kOrder[6][2] = {{0, 1}, {1, 0}, {1, 2}, {2, 1}, {2, 0}, {0, 2}};
    float rgb[3] = {0.0f, 0.0f, 0.0f};
    rgb[kOrder[sector][0]] = 1.0f;
    rgb[kOrder[sector][1]] = x;
    return glm::vec3(rgb[0], rgb[1], rgb[2]) * 0.85f + 0.15f;
}

float glyph_length(const VolumeGeometry& geometry, int frame_width, int grid, float magnitude,
                   float scale) {
    return scale * magnitude * static_cast<float>(grid) * geometry.width /
           static_cast<float>(std::max(frame_width, 1));
}

Streamline trace_streamline(const FlowVolume& volume, const VolumeGeometry& geometry,
                            const glm::vec3& seed_c, const StreamlineParams& params) {
    Streamline line;
    glm::vec3 c = seed_c;
    line.points.push_back(c_to_p(geometry, c));
    const auto w = static_cast<float>(volume.width());
    const auto h = static_cast<float>(volume.height());
    for (int i = 0; i < params.steps; ++i) {
        const auto v = volume.sample(c);
        // The image-plane flow back in px/frame decides whether it has vanished.
        if (!v || glm::length(glm::vec2(v->x * w, v->y * h)) < params.min_flow) break;
        const glm::vec3 next = c + params.dt * *v;
        if (!volume.sample(next)) break;
        c = next;
        line.points.push_back(c_to_p(geometry, c));
    }
    const std::size_t n = line.points.size();
    for (std::size_t i = 0; i < n; ++i) {
        line.texcoord.push_back(n > 1 ? static_cast<float>(i) / static_cast<float>(n - 1) : 0.0f);
    }
    return line;
}

std::vector<Streamline> build_streamlines(const FlowVolume& volume, const VolumeGeometry& geometry,
                                          const StreamlineParams& params) {
    std::vector<Streamline> out;
    for (const auto& frame : volume.frames()) {
        for (const pipeline::Seed& s : frame->seeds) {
            out.push_back(
                trace_streamline(volume, geometry, volume.c_of(s.x, s.y, frame->index), params));
        }
    }
    return out;
}

}  // namespace vvr::render
