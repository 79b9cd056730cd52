#pragma once

// The visible bricks on the GPU (SPEC §3 "Bricking"). The window drawn is the
// k·m frames ending at the newest, which straddles k + 1 bricks while the
// newest grows, so the ring has k + 1 slots of m frames. One 3D texture holds
// the scalar field of (k+1)·m frames with frame f at slice f mod (k+1)·m, so
// brick j fills slot j mod (k+1) and the whole time axis stays in one texture
// (the ring is a z offset; PLATFORM.md). A 2D array texture holds the colour
// frames the video span needs: every span_stride-th frame, and the newest. A
// new brick overwrites the oldest slot with one sub-image upload; nothing else
// is re-uploaded. Memory is bounded by (k+1)·m frames whatever the video's length.
//
// Thread: the render thread (the EglContext's).

#include <cstdint>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "vvr/config/result.hpp"
#include "vvr/config/settings.hpp"
#include "vvr/pipeline/volume/brick.hpp"
#include "vvr/render/gl/gl.hpp"
#include "vvr/render/macro_cells.hpp"

namespace vvr::render {

struct RingSettings {
    int bricks = 5;             // k
    int frames_per_brick = 75;  // m
    int span_stride = 25;       // colour frames kept: every span_stride-th (divides m)
    config::RenderField field = config::RenderField::object;
    float flow_max = 4.0f;  // px/frame at the top of the flow field's 8-bit range

    // k complete bricks and the growing one: a window of k·m frames ending
    // at the newest frame is always resident.
    int slots() const { return bricks + 1; }
    int frames() const { return slots() * frames_per_brick; }  // (k+1)·m slices of the 3D texture
    int window_frames() const { return bricks * frames_per_brick; }   // k·m: what is drawn
    int colour_layers() const { return frames() / span_stride + 1; }  // the span's, and the newest
    // GPU memory of a ring of frames of `size`: the volume (R8, or RG8 for
    // the object field's two channels) and the RGBA8 layers.
    std::uint64_t gpu_bytes(cv::Size size) const;
};

using pipeline::span_stride_for;  // the bricks keep the colour of the same frames

// The ring the render settings ask for, for a stream of m frames per brick at `fps`.
RingSettings ring_settings_for(const config::RenderSettings& render, int frames_per_brick,
                               double fps);

// Channels of the ring's volume for `field`: 2 for the object field (moving
// in red, stationary in green), else 1.
int field_channels(config::RenderField field);

// The 8-bit scalar slice of a frame for `field` (the object field: the
// larger of moving and stationary), CV_8UC1.
cv::Mat scalar_slice(const pipeline::FieldFrame& frame, config::RenderField field, float flow_max);

// The ring's slice of a frame: CV_8UC2 (moving, stationary) for the object
// field, else scalar_slice.
cv::Mat volume_slice(const pipeline::FieldFrame& frame, config::RenderField field, float flow_max);

class BrickRing {
  public:
    static Result<BrickRing> create(cv::Size frame_size, const RingSettings& settings);

    // Bricks come in stream order; a gap in brick numbers starts the ring
    // afresh. A brick with the newest brick's number replaces it in place:
    // the growing brick of the live edge, of which only the frames it gained
    // are uploaded. A brick of another frame size is an error.
    Status push(const pipeline::BrickPtr& brick);

    // Shows another field: the resident bricks are uploaded again.
    Status set_field(config::RenderField field, float flow_max);

    const RingSettings& settings() const { return settings_; }
    cv::Size frame_size() const { return size_; }
    int ring_frames() const { return settings_.frames(); }

    // Frames [first_frame, end_frame) are resident (empty before the first push).
    std::int64_t first_frame() const;
    std::int64_t end_frame() const;
    // Oldest first: up to k + 1 bricks, the oldest partly outside the window.
    const std::vector<pipeline::BrickPtr>& resident() const { return resident_; }

    const Texture& volume() const { return volume_; }    // GL_R8, ring along z
    const Texture& colours() const { return colours_; }  // GL_RGBA8 2D array
    // The colour layer of a resident frame, or -1 if it keeps no colour.
    int colour_layer(std::int64_t frame) const;
    int newest_layer() const { return colour_layers_ - 1; }
    std::int64_t newest_frame() const { return end_frame() - 1; }

    const MacroCells& cells() const { return cells_; }
    std::uint64_t version() const { return version_; }  // changes with every upload
    // Unique among the rings of the process (kept by a move): what the
    // renderer's per-ring state is keyed by.
    std::uint64_t id() const { return id_; }

    struct Stats {
        std::uint64_t bricks_pushed = 0;
        std::uint64_t slot_uploads = 0;     // uploads of a new brick into its slot
        std::uint64_t bricks_grown = 0;     // pushes that grew the newest brick in place
        std::uint64_t frames_uploaded = 0;  // scalar slices
        std::uint64_t bytes_uploaded = 0;   // scalar and colour
    };
    const Stats& stats() const { return stats_; }
    // What the ring holds: on the GPU (settings().gpu_bytes of its frame
    // size) and, in its resident bricks' frames, on the CPU.
    std::uint64_t gpu_bytes() const { return settings_.gpu_bytes(size_); }
    std::uint64_t frame_bytes() const;

  private:
    BrickRing(cv::Size size, const RingSettings& settings, Texture volume, Texture colours);
    // Uploads the brick's frames [from, frame_count) and its macro-cells.
    void upload(const pipeline::Brick& brick, int from);

    RingSettings settings_;
    cv::Size size_;
    int colour_layers_;  // ring frames / span_stride, plus the newest
    Texture volume_;
    Texture colours_;
    MacroCells cells_;
    std::vector<pipeline::BrickPtr> resident_;
    std::vector<std::uint8_t> staging_;
    std::uint64_t version_ = 0;
    std::uint64_t id_ = 0;
    Stats stats_;
};

}  // namespace vvr::render
