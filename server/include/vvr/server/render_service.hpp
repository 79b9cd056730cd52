#pragma once

// The render thread (SPEC §1 data flow, STYLE.md): one EGL context renders
// every source's horseshoe in turn. Sources hand it bricks; it keeps each
// source's ring up to date whether or not anyone watches, and renders only
// for watched sources and only when something changed: a brick completed or
// grew (the live edge), the view or the render settings changed, or a
// snapshot was asked for, or animated trace lines are due their next image
// (/stream/animate_hz). While a client drags the view it casts rays at the
// preview scale and renders at full resolution once the view rests. Each
// image is JPEG-encoded once and left in the source's latest-image slot;
// on_image is called (on the render thread) after each one.
//
// Wall tiles (README "The wall"): while a wall watches, each source also gets
// a small image (/stream/tile_width × tile_height) of the same view, with its
// newest video frame, at most /stream/tile_hz times a second and only when
// its ring or view changed. Renders run one at a time, the next one chosen by
// a RenderScheduler: every source gets an equal share of the thread's time,
// under /stream/render_budget.
//
// Thread-safe, apart from construction and destruction.

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/core/types.hpp>

#include "vvr/config/daemon.hpp"
#include "vvr/config/result.hpp"
#include "vvr/pipeline/analysis/event.hpp"
#include "vvr/pipeline/volume/brick.hpp"
#include "vvr/render/gl/egl_context.hpp"
#include "vvr/server/control.hpp"
#include "vvr/server/rate_meter.hpp"
#include "vvr/server/stream_image.hpp"

namespace vvr::render {
class VolumeRenderer;
}

namespace vvr::server {

class JpegEncoder;

// What a source's ring is made for; a new one starts the ring afresh (a new
// pipeline after a seek, another frame size).
struct StreamShape {
    std::uint64_t epoch = 0;
    cv::Size frame_size;
    int frames_per_brick = 0;
    double fps = 0.0;
    bool live = false;  // a camera: frames are labelled by the wall clock
};

struct RenderStats {
    std::uint64_t images = 0;    // rendered and encoded
    std::uint64_t previews = 0;  // of which at the preview scale
    std::uint64_t bricks = 0;    // pushes into the ring (complete and growing)
    double fps = 0.0;            // images per second lately
    double render_ms = 0.0;      // last image
    double encode_ms = 0.0;
    std::size_t jpeg_bytes = 0;
    int watchers = 0;
    std::uint64_t gpu_bytes = 0;  // the ring's textures: the volume and the span's colour layers
    // The resident bricks' frames on the CPU (packed fields, colour).
    std::uint64_t frame_bytes = 0;
    std::uint64_t tile_images = 0;  // wall tiles rendered and encoded
    double tile_fps = 0.0;          // tiles per second lately
    double usage = 0.0;  // the render thread's time the source took lately, seconds per second
    std::string error;   // why the source cannot be shown now ("" when it can)
    std::uint64_t failures = 0;  // renders (or encodings) that failed, and GPU rings not made
};

// What a source's clients see of its view state.
struct ViewState {
    config::RenderSettings render;
    bool animate = false;  // trace lines move along the flow (SPEC §3), with the zebra texture
    float effective_distance = 0.0f;  // the camera's distance in the last image (0: none yet)
};

// As the protocol's "view" object: the camera, layout, field, transfer
// function, span and geometry parameters.
nlohmann::json view_json(const ViewState& view);

class RenderService {
  public:
    using ImageCallback = std::function<void(std::size_t source)>;

    // Starts the render thread and waits until its EGL context and renderer
    // exist; their error otherwise.
    static Result<std::unique_ptr<RenderService>> start(std::vector<std::string> source_ids,
                                                        const config::RenderSettings& render,
                                                        const config::StreamSettings& stream,
                                                        const render::EglOptions& egl,
                                                        ImageCallback on_image);
    ~RenderService();  // stops and joins

    RenderService(const RenderService&) = delete;
    RenderService& operator=(const RenderService&) = delete;

    std::string renderer() const { return renderer_; }          // GL renderer, platform
    const render::GlInfo& gl_info() const { return gl_info_; }  // the context's limits
    std::size_t source_count() const { return slots_.size(); }

    // From a source's thread.
    // A change of one of the source's events (bbox in `input_size` pixels):
    // its marker on the images, at its box's centre at its start frame, while
    // that frame is in the window shown (the newest kMaxMarkers events kept).
    void note_event(std::size_t source, const pipeline::Event& event, cv::Size input_size);
    static constexpr std::size_t kMaxMarkers = 128;
    void begin_stream(std::size_t source, const StreamShape& shape);
    void submit(std::size_t source, std::uint64_t epoch, pipeline::BrickPtr brick,
                std::uint64_t dropped_frames);

    // From the server.
    void watch(std::size_t source, int delta);
    void change_view(std::size_t source, const ViewChange& change);
    void change_render(std::size_t source, const RenderChange& change);
    void request_image(std::size_t source);  // renders once even if nobody watches
    // A wall opened (+1) or closed (-1): every source's tile is watched.
    void watch_tiles(int delta);
    // A slot the wall never shows (a review): no tiles are rendered for it.
    void keep_off_wall(std::size_t source);
    StreamImagePtr latest(std::size_t source) const;
    // The newest wall tile (its horseshoe and newest frame), none before the first.
    StreamImagePtr latest_tile(std::size_t source) const;
    // The latest image shows the current ring and view at full resolution.
    bool image_current(std::size_t source) const;
    ViewState view(std::size_t source) const;
    RenderStats stats(std::size_t source) const;

    void stop();

  private:
    struct Slot;
    struct Local;
    struct Backoff;
    struct Job;

    RenderService(std::vector<std::string> ids, const config::RenderSettings& render,
                  const config::StreamSettings& stream, ImageCallback on_image);
    void run(const render::EglOptions& egl, std::function<void(Status)> started);
    bool uploads_pending_locked() const;
    bool render_due_locked(const Slot& s, std::chrono::steady_clock::time_point now) const;
    bool tile_due_locked(const Slot& s, std::chrono::steady_clock::time_point now) const;
    // The ring's part of a job: a new stream, its bricks, a field change.
    // True when the ring changed.
    bool upload(std::size_t source, Job& job, Local& local);
    // One image of the source's view, or its wall tile; false when none was made.
    bool render_view(std::size_t source, Job& job, Local& local, render::VolumeRenderer& renderer,
                     JpegEncoder& encoder);
    bool render_tile(std::size_t source, Job& job, Local& local, render::VolumeRenderer& renderer,
                     JpegEncoder& encoder);
    std::chrono::steady_clock::duration tile_period() const {
        return std::chrono::duration_cast<std::chrono::steady_clock::duration>(
            std::chrono::duration<double>(1.0 / stream_.tile_hz));
    }
    std::chrono::steady_clock::duration animate_period() const {
        return std::chrono::duration_cast<std::chrono::steady_clock::duration>(
            std::chrono::duration<double>(1.0 / stream_.animate_hz));
    }

    config::StreamSettings stream_;
    ImageCallback on_image_;
    std::string renderer_;
    render::GlInfo gl_info_;
    std::chrono::steady_clock::time_point started_at_ = std::chrono::steady_clock::now();

    mutable std::mutex mu_;
    std::condition_variable wake_;
    std::vector<std::unique_ptr<Slot>> slots_;  // each Slot's fields are guarded by mu_
    int tile_watchers_ = 0;                     // guarded by mu_
    bool stop_ = false;                         // guarded by mu_
    std::thread thread_;
};

}  // namespace vvr::server
