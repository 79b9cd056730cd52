#pragma once

// Draws the ring's video volume as the horseshoe or the box (SPEC §3): the
// video span first as opaque slices with depth, then one ray per pixel
// through the shell, front to back with early termination and empty-space
// skipping, stopping at the span. Renders into its own framebuffers; the
// image is read back.
//
// Thread: the render thread (the EglContext's).

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "vvr/config/result.hpp"
#include "vvr/config/settings.hpp"
#include "vvr/render/brick_ring.hpp"
#include "vvr/render/flow_geometry.hpp"
#include "vvr/render/geometry.hpp"
#include "vvr/render/gl/gl.hpp"
#include "vvr/render/stroke_cache.hpp"
#include "vvr/render/transfer_function.hpp"

namespace vvr::render {

// Frames [first, end) of the ring to show, newest at t_C = 0.
struct FrameWindow {
    std::int64_t first = 0;
    std::int64_t end = 0;
    std::int64_t frames() const { return end - first; }
};

// What is drawn unless asked otherwise: the k·m frames ending at the newest
// (fewer at the stream's start), so the time axis keeps its scale and a frame
// moves along it only as newer frames arrive. Empty before the first brick.
FrameWindow default_window(const BrickRing& ring);

// t_C of frame φ's centre in `window`: (end − φ − 0.5) / n. The ray caster,
// the span, the flow geometry and the strokes all place frames by it (the
// shaders' frame_to_c, flow/flow_space.glsl).
float frame_t(const FrameWindow& window, double frame);

// A span slice: t_C and the colour layer it shows.
struct SpanSlice {
    float t = 0.0f;
    int layer = 0;
};

// The slices of the video span (SPEC §3) for a window: `fixed`, each
// brick's first frame in the window and the newest frame (at t_C = 0);
// `dynamic`, every stride-th frame the ring keeps (they travel with their
// frames as the window moves) and the newest. At most kMaxSpans, newest first.
std::vector<SpanSlice> span_slices(const BrickRing& ring, const FrameWindow& window,
                                   config::SpanMode mode);
inline constexpr int kMaxSpans = 64;

// What the renderer derives from one ring and keeps between its images: the
// flow geometry (built per brick) and its buffers, the empty-space distances
// under the last transfer function, the uploaded hatching strokes. One per
// ring, so one source's image is never drawn with another's geometry or
// empty-space map; it belongs to whoever owns the ring (a source) and goes
// with it. Used with another ring, it starts afresh.
//
// Thread: the render thread.
class RingRenderState {
  public:
    RingRenderState() = default;
    RingRenderState(RingRenderState&&) = default;
    RingRenderState& operator=(RingRenderState&&) = default;

    std::uint64_t ring_id() const { return ring_id_; }  // 0: none yet
    const FlowGeometryCache& geometry_cache() const { return geometry_cache_; }
    // Hatching strokes uploaded for this ring's bricks.
    std::size_t uploaded_strokes() const { return uploaded_strokes_.size(); }

  private:
    friend class VolumeRenderer;
    // For `ring`: everything kept for another ring is dropped.
    void bind(const BrickRing& ring);

    std::uint64_t ring_id_ = 0;
    FlowGeometryCache geometry_cache_;
    std::uint64_t uploaded_version_ = ~0ull;
    Buffer glyph_records_;
    Buffer seed_points_;
    Buffer trace_vertices_;
    struct UploadedStrokes {
        Buffer points;
        Buffer strokes;
    };
    std::map<std::uint64_t, UploadedStrokes> uploaded_strokes_;  // by BrickStrokes::version
    Texture skip_texture_;
    std::uint64_t skip_version_ = ~0ull;
    std::vector<std::uint8_t> skip_tf_;  // the transfer function the distances were made for
    MacroCells::Distances distances_;
};

class VolumeRenderer {
  public:
    static Result<VolumeRenderer> create();

    // Renders `window` (default: default_window(ring)) at settings.width ×
    // settings.height; `scale` < 1 casts rays at that fraction of the size
    // and scales the image up (the preview while the view changes). Returns
    // BGR CV_8UC3, top row first.
    // Flow geometry (settings.glyphs, settings.streamlines) is kept per brick
    // from the ring's seeds, or is `geometry` when given; it is opaque, drawn
    // with depth before the rays, which stop at it (SPEC §3 "Compositing").
    // What is kept of the ring between images is in `state` (one per ring).
    Result<cv::Mat> render(const BrickRing& ring, RingRenderState& state,
                           const config::RenderSettings& settings,
                           std::optional<FrameWindow> window = std::nullopt, float scale = 1.0f,
                           const FlowGeometry* geometry = nullptr);
    // The same with the renderer's own state, which follows the last ring
    // rendered: for one ring at a time (another ring starts it afresh).
    Result<cv::Mat> render(const BrickRing& ring, const config::RenderSettings& settings,
                           std::optional<FrameWindow> window = std::nullopt, float scale = 1.0f,
                           const FlowGeometry* geometry = nullptr) {
        return render(ring, own_state_, settings, window, scale, geometry);
    }

    struct Stats {
        bool skipped_empty_space = false;
        double empty_fraction = 0.0;  // of the macro-cells, under the transfer function
        int spans = 0;
        int glyphs = 0;  // glyph instances drawn (in the window or not: the shader culls)
        int lines = 0;   // streamlines drawn ...
        int line_vertices = 0;
        double geometry_ms = 0.0;  // bringing the flow geometry up to date (build and upload)
        int strokes = 0;           // hatching strokes drawn (settings.illustration)
        double strokes_ms = 0.0;   // bringing them up to date (build and upload)
        double render_ms = 0.0;    // from the first GL call to the image in memory
        double readback_ms = 0.0;  // of which reading back
    };
    const Stats& last() const { return stats_; }

    // The camera and the window of the last render (for tests and picking).
    const Camera& camera() const { return camera_; }
    const FrameWindow& window() const { return window_; }
    const VolumeGeometry& geometry() const { return geometry_; }
    const FlowGeometryCache& geometry_cache() const { return own_state_.geometry_cache(); }
    const StrokeCache& stroke_cache() const { return stroke_cache_; }
    // Hatching strokes built on their own threads: a render draws the bricks
    // whose strokes are ready (the daemon); else it builds them first.
    // At most `max_builds` run at once, for every ring together.
    void set_asynchronous_strokes(bool asynchronous, int max_builds = 2) {
        stroke_cache_.set_asynchronous(asynchronous, max_builds);
    }
    int strokes_pending() const { return stroke_cache_.pending(); }

  private:
    VolumeRenderer() = default;
    const Program& program(const std::string& name) const;
    Status ensure_targets(cv::Size render_size, cv::Size output_size);
    Status update_skip(const BrickRing& ring, RingRenderState& state, const TransferFunction& tf);
    Status upload_geometry(RingRenderState& state, const FlowGeometry& geometry);
    Status draw_geometry(const RingRenderState& state, const FlowGeometry& geometry,
                         const config::RenderSettings& s, const FrameWindow& window, cv::Size frame,
                         const glm::mat4& view_proj);
    // Hatching strokes of the resident bricks (SPEC §4), opaque, with depth.
    Status draw_strokes(const BrickRing& ring, RingRenderState& state,
                        const config::RenderSettings& s, const FrameWindow& window,
                        const glm::mat4& view_proj);

    std::map<std::string, Program> programs_;
    VertexArray vao_;
    // The arrow glyph: mesh and indices once.
    Buffer arrow_vertices_;
    Buffer arrow_indices_;
    GLsizei arrow_index_count_ = 0;
    VertexArray glyph_vao_;  // holds the index buffer
    // Hatching strokes: built per brick object by the cache (shared by every
    // ring: its entries are per brick, and its builds share one bound);
    // uploaded per ring, in the ring's state.
    StrokeCache stroke_cache_;
    RingRenderState own_state_;  // for render() without a state
    Texture zebra_;
    float max_line_width_ = 1.0f;
    Texture tf_texture_;
    Texture tf_stationary_texture_;  // the object field's second channel

    cv::Size render_size_;
    cv::Size output_size_;
    ColourDepthTarget geom_;  // the opaque pass, sampled by the ray caster
    Texture ray_colour_;
    Texture out_colour_;
    Framebuffer ray_fb_;
    Framebuffer out_fb_;

    Camera camera_;
    FrameWindow window_;
    VolumeGeometry geometry_;
    Stats stats_;
};

}  // namespace vvr::render
