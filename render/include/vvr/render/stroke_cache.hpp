#pragma once

// Hatching strokes of the video volume (SPEC §4), kept per brick as the ring
// moves (like the flow geometry, flow_geometry.hpp): a complete brick's field
// at half the frame size becomes a volume (x: columns, y: rows, z: its
// frames), is presmoothed, its curvature and pyramid computed, seeded at the
// iso-value and traced along the maximum-curvature direction, oriented about
// the time axis. Strokes stay in the brick's voxel coordinates; the shader
// maps them to C- and P-space with the window, so a brick's strokes are built
// once. A brick still growing gets none until it completes (a stream's last,
// partial brick does). Builds run on their own threads when the cache is
// asynchronous (the daemon: a render never waits for one; a brick's strokes
// show from the first render after its build), else within update().
//
// No GL here. Thread-compatible: one thread calls update().

#include <cstdint>
#include <future>
#include <map>
#include <memory>
#include <vector>

#include "vvr/config/settings.hpp"
#include "vvr/pipeline/brick.hpp"
#include "vvr/pipeline/hatching.hpp"

namespace vvr::render {

struct StrokeParams {
    config::RenderField field = config::RenderField::object;
    float flow_max = 4.0f;
    float iso = 0.5f;
    bool cross_hatches = true;

    bool operator==(const StrokeParams&) const = default;
    static StrokeParams from(const config::RenderSettings& s);
};

struct BrickStrokes {
    std::int64_t first_frame = 0;  // the brick's; voxel z = frame − first_frame
    int frames = 0;
    int downsample = 2;         // voxel x, y = pixel / downsample
    std::array<int, 3> dims{};  // of the brick's volume
    pipeline::PackedStrokes packed;
    std::vector<int> firsts;  // per stroke, for a multi-draw
    std::vector<int> counts;
    std::uint64_t version = 0;  // new on every build
};

class StrokeCache {
  public:
    explicit StrokeCache(bool asynchronous = false) : asynchronous_(asynchronous) {}
    ~StrokeCache();  // waits for builds in flight
    StrokeCache(const StrokeCache&) = delete;
    StrokeCache& operator=(const StrokeCache&) = delete;
    StrokeCache(StrokeCache&&) = default;
    StrokeCache& operator=(StrokeCache&&) = default;

    void set_asynchronous(bool asynchronous) { asynchronous_ = asynchronous; }
    // Builds not yet taken (asynchronous only): running, or finished and
    // waiting for the next update to take them.
    int pending() const;

    // Whether some brick's current strokes have this version (what a renderer
    // keeps uploaded, for every ring that shares the cache).
    bool holds(std::uint64_t version) const;

    // The strokes of the resident complete bricks, oldest first, for
    // `params`; builds what is missing. Entries are per brick object, so
    // several rings (sources) share one cache without evicting each other;
    // an entry goes when its brick is freed.
    const std::vector<std::shared_ptr<const BrickStrokes>>& update(
        const std::vector<pipeline::BrickPtr>& resident, const StrokeParams& params);

    struct Stats {
        int built = 0;  // builds the last update took (finished, or done in it)
        double build_ms = 0.0;
    };
    const Stats& last() const { return stats_; }

    static std::shared_ptr<const BrickStrokes> build(const pipeline::Brick& brick,
                                                     const StrokeParams& params);

  private:
    struct Entry {
        std::weak_ptr<const pipeline::Brick> brick;
        StrokeParams params;
        int frames = 0;
        std::shared_ptr<const BrickStrokes> strokes;  // for params, frames
        std::future<std::shared_ptr<const BrickStrokes>> building;
        StrokeParams building_params;
        int building_frames = 0;
    };

    bool asynchronous_ = false;
    std::map<const pipeline::Brick*, Entry> entries_;
    // Builds superseded (new parameters) while running: kept until done, so
    // that dropping them never blocks (a std::async future waits when destroyed).
    std::vector<std::future<std::shared_ptr<const BrickStrokes>>> retired_;
    std::vector<std::shared_ptr<const BrickStrokes>> current_;
    std::uint64_t next_version_ = 1;
    Stats stats_;
};

}  // namespace vvr::render
