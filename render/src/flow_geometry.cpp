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

std::vector<Glyph> build_glyphs(const FlowVolume& volume, const VolumeGeometry& geometry) {
    std::vector<Glyph> out;
    for (const auto& frame : volume.frames()) {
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
