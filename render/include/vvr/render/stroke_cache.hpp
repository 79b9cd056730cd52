#pragma once

// Hatching strokes of the video volume (SPEC §4), kept per brick as the ring
// moves (like the flow geometry, flow_geometry.hpp): a complete brick's field
// at half the frame size becomes a volume (x: columns, y: rows, z: its
// frames), is presmoothed, its curvature and pyramid computed, seeded at the
// iso-value and traced along the maximum-curvature direction, oriented about
// the time axis. Strokes stay in the brick's voxel coordinates; the shader
// maps them to C- and P-space with the window, so a brick's strokes are built
// once. A brick still growing gets none until it completes (a stream's last,
// partial brick does). Builds run on a few threads of the cache's own when
// it is asynchronous (the daemon: a render never waits for one; a brick's
// strokes show from the first render after its build), else within update().
// However often the parameters change, at most `max_builds` builds run at
// once: a new build for a brick supersedes the one it has waiting or running
// (which stops at its next stage), and adds no thread.
//
// No GL here. Thread-compatible: one thread calls update().

#include <atomic>
#include <cstdint>
#include <map>
#include <memory>
#include <vector>

#include "vvr/config/settings.hpp"
#include "vvr/pipeline/illustration/hatching.hpp"
#include "vvr/pipeline/volume/brick.hpp"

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
    explicit StrokeCache(bool asynchronous = false, int max_builds = 2);
    ~StrokeCache();  // cancels waiting builds, stops running ones at their next stage
    StrokeCache(const StrokeCache&) = delete;
    StrokeCache& operator=(const StrokeCache&) = delete;
    StrokeCache(StrokeCache&&) noexcept;
    StrokeCache& operator=(StrokeCache&&) noexcept;

    // Before the first update.
    void set_asynchronous(bool asynchronous, int max_builds = 2);
    // Builds not yet taken (asynchronous only): waiting, running, or
    // finished and waiting for the next update to take them.
    int pending() const;
    // Builds running now, and the most that ever ran at once.
    int running() const;
    int peak_running() const;
    int builds_started() const;  // by the threads (superseded ones that waited never start)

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

    // The build; it returns nullptr early when *cancel becomes true.
    static std::shared_ptr<const BrickStrokes> build(const pipeline::Brick& brick,
                                                     const StrokeParams& params,
                                                     const std::atomic<bool>* cancel = nullptr);

    struct Build;  // one build, waiting, running or done
    class Pool;    // the threads that run them

  private:
    struct Entry {
        std::weak_ptr<const pipeline::Brick> brick;
        StrokeParams params;
        int frames = 0;
        std::shared_ptr<const BrickStrokes> strokes;  // for params, frames
        std::shared_ptr<Build> building;
    };

    bool asynchronous_ = false;
    int max_builds_ = 2;
    std::unique_ptr<Pool> pool_;  // started with the first asynchronous build
    std::map<const pipeline::Brick*, Entry> entries_;
    std::vector<std::shared_ptr<const BrickStrokes>> current_;
    std::uint64_t next_version_ = 1;
    Stats stats_;
};

}  // namespace vvr::render
