#pragma once

// Flow geometry (SPEC §3 "Flow in space-time", "Glyphs", "Streamlines"):
// glyphs at the seeds of the frames shown, oriented along the space-time flow
// moved to P-space, and streamlines traced through the flow field by Euler
// steps with trilinear interpolation (bilinear in each frame, linear between
// frames).
//
// The GPU geometry is kept in frame space: (x_C, y_C) on the frame and φ, the
// frame number. It does not change when the horseshoe advances (t_C does),
// so each brick's geometry is built once and the shaders map it to C- and
// P-space with the window (shaders/flow/flow_space.glsl). FlowGeometryCache keeps
// it per brick, following the ring.
//
// Thread-compatible; reads the frames' flow, which is immutable.

#include <cstdint>
#include <optional>
#include <unordered_map>
#include <vector>

#include <glm/glm.hpp>
#include <glm/gtc/type_precision.hpp>

#include "vvr/config/settings.hpp"
#include "vvr/pipeline/volume/brick.hpp"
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
    float vt() const { return vt_; }
    const std::vector<pipeline::FieldFramePtr>& frames() const { return frames_; }

    // C-space position of a pixel centre (x, y) of frame f.
    glm::vec3 c_of(float x, float y, std::int64_t frame) const;

    // The space-time flow at c in C-space units per frame (geometry.hpp's
    // flow_to_c), trilinear; std::nullopt outside the volume.
    std::optional<glm::vec3> sample(const glm::vec3& c) const;

    // The same in frame space: at pixel (x, y) of frame position φ (frames
    // from first(); frame f's centre is f − first()), (u, v) in px/frame and
    // v_t; std::nullopt outside the volume.
    std::optional<glm::vec3> sample_frames(const glm::vec3& f) const;

  private:
    glm::vec2 flow_at(int frame_index, float x, float y) const;  // bilinear, px/frame (PackedFlow)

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
};

// One glyph per seed of every `every`-th frame (by frame number), in P-space:
// what the glyph shader computes from the frame-space records, on the CPU.
std::vector<Glyph> build_glyphs(const FlowVolume& volume, const VolumeGeometry& geometry,
                                int every = 1);

// The reference arrow along +z from 0 to 1 (a prism shaft and a cone),
// indexed triangles; vertices interleave position and normal.
struct ArrowMesh {
    std::vector<glm::vec4> vertices;  // position (w 1), normal (w 0), position, ...
    std::vector<std::uint32_t> indices;
};
ArrowMesh make_arrow_mesh(int shaft_sides = 3, int head_sides = 6);

// Seeds sit on an 8-px grid by default: a glyph of scale 1 is one grid
// interval long per px/frame.
inline constexpr int kGlyphGridPx = 8;

struct Streamline {
    std::vector<glm::vec3> points;  // P-space, the seed first
    std::vector<float> texcoord;    // 0 at the seed .. 1 at the last point
};

struct StreamlineParams {
    int steps = 30;          // Euler steps (at most; fewer where the trace leaves or stalls)
    float dt = 1.0f;         // step, frames
    float min_flow = 1e-3f;  // |(u, v)| in px/frame below which a trace stops

    bool operator==(const StreamlineParams&) const = default;
};

// Traces in frame space from (x, y, φ) (FlowVolume::sample_frames):
// p_{i+1} = p_i + Δt · v(p_i) (SPEC §3), stopping outside the volume or where
// the flow vanishes. The seed is the first point.
std::vector<glm::vec3> trace_frames(const FlowVolume& volume, const glm::vec3& seed,
                                    const StreamlineParams& params);

// The same from a C-space point, with the points in P-space and the texture
// coordinate along the line.
Streamline trace_streamline(const FlowVolume& volume, const VolumeGeometry& geometry,
                            const glm::vec3& seed_c, const StreamlineParams& params);

// One list of seed points shared by the bricks of the ring, with a flag per
// point for each brick that uses it (SPEC §2): the same grid points recur in
// every frame, so the list holds each point once however many frames and
// bricks use it. A brick is a slot in [0, 64).
class SeedTable {
  public:
    static constexpr int kSlots = 64;

    // The index of point (x, y) for the brick in `slot`, added if new.
    std::uint32_t use(std::uint16_t x, std::uint16_t y, int slot);
    // Clears the slot's flags; points no brick uses any more are reused later.
    void release(int slot);

    bool used_by(std::uint32_t index, int slot) const;
    std::size_t points_in_use() const { return index_.size(); }
    std::size_t size() const { return points_.size(); }  // freed points included
    glm::u16vec2 point(std::uint32_t index) const { return points_[index]; }

  private:
    std::vector<glm::u16vec2> points_;
    std::vector<std::uint64_t> flags_;                        // bit s: used by the brick in slot s
    std::unordered_map<std::uint32_t, std::uint32_t> index_;  // (x << 16 | y) → index
    std::vector<std::uint32_t> free_;
};

// The GPU records (std430, see shaders/flow/flow_space.glsl). φ is relative to
// FlowGeometry::base.
struct GlyphRecord {
    std::uint32_t seed = 0;  // in FlowGeometry::seed_points
    float phi = 0.0f;        // frame
    float u = 0.0f;          // flow at the seed, px/frame
    float v = 0.0f;
};
struct TraceVertex {
    glm::vec4 point;  // x_C, y_C, φ, texture coordinate along the line (0..1)
    glm::vec4 flow;   // (u, v) there, px/frame; 0; 0
};

// The flow geometry of the bricks on screen, in frame space, ready to upload.
struct FlowGeometry {
    std::int64_t base = 0;                 // the frame φ = 0 stands for
    std::vector<glm::vec2> seed_points;    // (x_C, y_C) of the shared seeds
    std::vector<GlyphRecord> glyphs;       // instances of the arrow
    std::vector<TraceVertex> vertices;     // all streamlines, one after the other
    std::vector<std::int32_t> line_first;  // each line's first vertex ...
    std::vector<std::int32_t> line_count;  // ... and its number of vertices
    std::uint64_t version = 0;             // changes whenever the contents do
};

// What the geometry is built from (the rest of the render settings only
// changes how it is drawn).
struct FlowGeometryParams {
    bool glyphs = false;
    int glyph_every = 5;
    StreamlineParams lines{0, 1.0f, 0.1f};  // steps 0: none
    int line_every = 5;
    float vt = 0.0f;
    config::SeedSelectionSettings seeds;
    // Bounds per brick, whatever the seeds and steps a client asks for:
    // beyond them glyphs and lines come from every k-th seed.
    int max_glyphs = 20000;
    int max_line_vertices = 400000;

    static FlowGeometryParams from(const config::RenderSettings& settings);
    bool any() const { return glyphs || lines.steps > 0; }
    bool operator==(const FlowGeometryParams&) const = default;
};

// Flow geometry per brick, following the ring: when a brick arrives (or the
// growing brick gains frames) its geometry is built; when one leaves, its
// geometry goes; the others' are kept. Streamlines of a brick trace through
// its frames and those of its complete neighbours (v_t ≠ 0 carries them
// across brick boundaries); with v_t ≠ 0 a brick is built again when a
// neighbour completes, so its lines run on into it.
class FlowGeometryCache {
  public:
    const FlowGeometry& update(const std::vector<pipeline::BrickPtr>& resident,
                               const FlowGeometryParams& params);

    struct Stats {
        std::uint64_t bricks_built = 0;
        std::uint64_t bricks_dropped = 0;
        double last_build_ms = 0.0;        // of the last brick built
        std::size_t seed_uses = 0;         // glyph and line seeds of the bricks held
        std::uint64_t bricks_thinned = 0;  // built with every k-th seed to stay within the bounds
    };
    const Stats& stats() const { return stats_; }
    const SeedTable& seeds() const { return seeds_; }

  private:
    struct Entry {
        std::int64_t brick = 0;
        std::int64_t first_frame = 0;
        int frame_count = 0;
        bool growing = false;
        int slot = 0;
        std::vector<GlyphRecord> glyphs;    // φ relative to first_frame
        std::vector<TraceVertex> vertices;  // φ relative to first_frame
        std::vector<std::int32_t> line_count;
        std::size_t seed_uses = 0;
        std::int64_t reach_first = 0;  // the frames its traces could use
        std::int64_t reach_end = 0;
    };
    Entry build(const std::vector<pipeline::BrickPtr>& resident, std::size_t which);
    // The frames brick `which` traces through: its own and its complete neighbours'.
    static std::pair<std::int64_t, std::int64_t> reach(
        const std::vector<pipeline::BrickPtr>& resident, std::size_t which);
    void merge();

    std::vector<Entry> entries_;  // oldest first
    SeedTable seeds_;
    FlowGeometryParams params_;
    FlowGeometry merged_;
    int width_ = 0;
    int height_ = 0;
    Stats stats_;
};

}  // namespace vvr::render
