#pragma once

// Flow geometry on the CPU (SPEC §3 "Flow in space-time", "Glyphs",
// "Streamlines"): glyph instances at the seeds of the frames shown, oriented
// along the space-time flow moved to P-space, and streamlines traced through
// the flow field by Euler steps with trilinear interpolation (bilinear in
// each frame, linear between frames). The GPU side draws what these return.
//
// Thread-compatible; reads the frames' flow, which is immutable.

#include <cstdint>
#include <optional>
#include <vector>

#include <glm/glm.hpp>

#include "vvr/pipeline/brick.hpp"
#include "vvr/render/geometry.hpp"

namespace vvr::render {

// The frames [first, first + frames.size()) of a window, oldest first, with
// their flow; t_C of frame f is (end − (f + 0.5)) / n, as the ray caster has it.
class FlowVolume {
  public:
    FlowVolume(std::vector<pipeline::FieldFramePtr> frames, std::int64_t first, float vt);

    // The frames of `resident` bricks that lie in [first, end).
    static FlowVolume from_bricks(const std::vector<pipeline::BrickPtr>& resident,
                                  std::int64_t first, std::int64_t end, float vt);

    std::int64_t first() const { return first_; }
    std::int64_t end() const { return first_ + static_cast<std::int64_t>(frames_.size()); }
    int frame_count() const { return static_cast<int>(frames_.size()); }
    int width() const { return width_; }
    int height() const { return height_; }
    const std::vector<pipeline::FieldFramePtr>& frames() const { return frames_; }

    // C-space position of a pixel centre (x, y) of frame f.
    glm::vec3 c_of(float x, float y, std::int64_t frame) const;

    // The space-time flow at c in C-space units per frame (geometry.hpp's
    // flow_to_c), trilinear; std::nullopt outside the volume.
    std::optional<glm::vec3> sample(const glm::vec3& c) const;

  private:
    glm::vec2 flow_at(int frame_index, float x, float y) const;  // bilinear, px/frame

    std::vector<pipeline::FieldFramePtr> frames_;
    std::int64_t first_;
    float vt_;
    int width_ = 0;
    int height_ = 0;
};

struct Glyph {
    glm::vec3 position;   // P-space
    glm::vec3 direction;  // P-space, unit length
    float magnitude = 0;  // |(u, v)|, pixels per frame
    float angle = 0;      // image-plane direction of (u, v), radians (for colour by direction)
};

// One glyph per seed of every `every`-th frame (by frame number) in the volume.
std::vector<Glyph> build_glyphs(const FlowVolume& volume, const VolumeGeometry& geometry,
                                int every = 1);

// The reference arrow along +z from 0 to 1 (a shaft and a cone), indexed
// triangles; vertices interleave position and normal.
struct ArrowMesh {
    std::vector<glm::vec4> vertices;  // position (w 1), normal (w 0), position, ...
    std::vector<std::uint32_t> indices;
};
ArrowMesh make_arrow_mesh(int sides = 8);

// The glyph's colour: hue by its image-plane direction, or a blue→red ramp
// by magnitude up to flow_max px/frame.
glm::vec3 glyph_colour(const Glyph& glyph, config::GlyphColour mode, float flow_max);

// P-space length of a glyph of `magnitude` px/frame: `scale` 1 makes 1 px/frame
// one seed grid interval of the frame's width.
float glyph_length(const VolumeGeometry& geometry, int frame_width, int grid, float magnitude,
                   float scale);

struct Streamline {
    std::vector<glm::vec3> points;  // P-space, the seed first
    std::vector<float> texcoord;    // 0 at the seed .. 1 at the last point
};

struct StreamlineParams {
    int steps = 30;          // Euler steps (at most; fewer where the trace leaves or stalls)
    float dt = 1.0f;         // step, frames
    float min_flow = 1e-3f;  // |v| in px/frame below which a trace stops
};

// Traces from a C-space point: p_{i+1} = p_i + Δt · v(p_i) (SPEC §3).
Streamline trace_streamline(const FlowVolume& volume, const VolumeGeometry& geometry,
                            const glm::vec3& seed_c, const StreamlineParams& params);

// One streamline from each seed of every frame in the volume.
std::vector<Streamline> build_streamlines(const FlowVolume& volume, const VolumeGeometry& geometry,
                                          const StreamlineParams& params);

}  // namespace vvr::render
