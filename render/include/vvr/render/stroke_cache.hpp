#pragma once

// Hatching strokes of the video volume (SPEC §4), kept per brick as the ring
// moves (like the flow geometry, flow_geometry.hpp): a complete brick's field
// at half the frame size becomes a volume (x: columns, y: rows, z: its
// frames), is presmoothed, its curvature and pyramid computed, seeded at the
// iso-value and traced along the maximum-curvature direction, oriented about
// the time axis. Strokes stay in the brick's voxel coordinates; the shader
// maps them to C- and P-space with the window, so a brick's strokes are built
// once. A brick still growing gets none until it completes (a stream's last,
// partial brick does).
//
// No GL here.

#include <cstdint>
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
    // The strokes of the resident complete bricks, oldest first; builds
    // the new ones and drops the departed. Other parameters rebuild all.
    const std::vector<std::shared_ptr<const BrickStrokes>>& update(
        const std::vector<pipeline::BrickPtr>& resident, const StrokeParams& params);

    struct Stats {
        int built = 0;  // bricks built by the last update
        double build_ms = 0.0;
    };
    const Stats& last() const { return stats_; }

    static std::shared_ptr<const BrickStrokes> build(const pipeline::Brick& brick,
                                                     const StrokeParams& params);

  private:
    StrokeParams params_;
    bool have_params_ = false;
    std::map<std::int64_t, std::shared_ptr<const BrickStrokes>> by_first_frame_;
    std::vector<std::shared_ptr<const BrickStrokes>> current_;
    std::uint64_t next_version_ = 1;
    Stats stats_;
};

}  // namespace vvr::render
