#include "vvr/render/stroke_cache.hpp"

#include <chrono>

#include <spdlog/spdlog.h>
#include <opencv2/imgproc.hpp>

#include "vvr/pipeline/curvature.hpp"
#include "vvr/render/brick_ring.hpp"

namespace vvr::render {

StrokeParams StrokeParams::from(const config::RenderSettings& s) {
    StrokeParams p;
    p.field = s.field;
    p.flow_max = s.flow_max;
    p.iso = s.illustration.iso;
    return p;
}

std::shared_ptr<const BrickStrokes> StrokeCache::build(const pipeline::Brick& brick,
                                                       const StrokeParams& params) {
    auto out = std::make_shared<BrickStrokes>();
    out->first_frame = brick.first_frame;
    out->frames = static_cast<int>(brick.frames.size());
    if (brick.frames.empty()) return out;
    const cv::Size frame = brick.frames.front()->frame->grey.size();
    const cv::Size half(std::max(1, frame.width / out->downsample),
                        std::max(1, frame.height / out->downsample));
    pipeline::Volume volume({half.width, half.height, out->frames});
    for (int z = 0; z < out->frames; ++z) {
        cv::Mat slice;
        cv::resize(
            scalar_slice(*brick.frames[static_cast<std::size_t>(z)], params.field, params.flow_max),
            slice, half, 0, 0, cv::INTER_AREA);
        for (int y = 0; y < half.height; ++y) {
            const auto* row = slice.ptr<std::uint8_t>(y);
            for (int x = 0; x < half.width; ++x) volume.at(x, y, z) = row[x] / 255.0f;
        }
    }
    out->dims = volume.dims;
    const pipeline::CurvatureField field = pipeline::compute_curvature(volume);
    const pipeline::Pyramid pyramid = pipeline::build_pyramid(field);
    pipeline::SeedingSettings seeding;
    seeding.iso = params.iso;
    seeding.random_seed = static_cast<std::uint32_t>(brick.first_frame + 1);
    const auto seeds = pipeline::place_seeds(field, pyramid, seeding);
    pipeline::StrokeSettings strokes;
    strokes.iso = params.iso;
    strokes.max_length = 8.0f;
    strokes.cross_hatches = params.cross_hatches;
    // Around the time axis: a tube's strokes circle it the same way.
    strokes.reference = *pipeline::parse_reference_field("cylindrical:z", volume.dims);
    const pipeline::Strokes traced = pipeline::trace_strokes(field, seeds, strokes);
    out->packed = pipeline::pack_strokes(traced, volume.dims);
    for (const pipeline::Stroke& s : traced.strokes) {
        out->firsts.push_back(static_cast<int>(s.first));
        out->counts.push_back(static_cast<int>(s.count));
    }
    return out;
}

namespace {

// A build that fails (no memory, an OpenCV error) gives the brick no strokes
// and says why, rather than ending the render thread.
std::shared_ptr<const BrickStrokes> build_or_none(const pipeline::BrickPtr& brick,
                                                  const StrokeParams& params) {
    try {
        return StrokeCache::build(*brick, params);
    } catch (const std::exception& e) {
        spdlog::error("hatching strokes of frames [{}, {}): {}", brick->first_frame,
                      brick->first_frame + brick->frame_count, e.what());
        auto none = std::make_shared<BrickStrokes>();
        none->first_frame = brick->first_frame;
        none->frames = brick->frame_count;
        return none;
    }
}

}  // namespace

StrokeCache::~StrokeCache() {
    for (auto& [key, e] : entries_) {
        if (e.building.valid()) e.building.wait();
    }
    for (auto& f : retired_) f.wait();
}

bool StrokeCache::holds(std::uint64_t version) const {
    for (const auto& [key, e] : entries_) {
        if (e.strokes && e.strokes->version == version) return true;
    }
    return false;
}

int StrokeCache::pending() const {
    int n = 0;
    for (const auto& [key, e] : entries_) n += e.building.valid();
    return n;
}

const std::vector<std::shared_ptr<const BrickStrokes>>& StrokeCache::update(
    const std::vector<pipeline::BrickPtr>& resident, const StrokeParams& params) {
    const auto t0 = std::chrono::steady_clock::now();
    stats_ = {};
    const auto stamp = [&](const std::shared_ptr<const BrickStrokes>& built) {
        auto versioned = std::make_shared<BrickStrokes>(*built);
        versioned->version = next_version_++;
        ++stats_.built;
        return std::shared_ptr<const BrickStrokes>(std::move(versioned));
    };
    // Finished builds are taken, whoever's brick they are.
    for (auto& [key, e] : entries_) {
        if (e.building.valid() &&
            e.building.wait_for(std::chrono::seconds(0)) == std::future_status::ready) {
            e.strokes = stamp(e.building.get());
            e.params = e.building_params;
            e.frames = e.building_frames;
        }
    }
    // Superseded builds are dropped once done (never waited for here).
    std::erase_if(retired_, [](const auto& f) {
        return f.wait_for(std::chrono::seconds(0)) == std::future_status::ready;
    });
    // Entries of freed bricks go (a build in flight keeps its brick alive).
    std::erase_if(entries_, [](const auto& kv) { return kv.second.brick.expired(); });

    current_.clear();
    for (const pipeline::BrickPtr& brick : resident) {
        if (brick->growing) continue;  // built once it completes
        auto it = entries_.find(brick.get());
        if (it != entries_.end() && it->second.brick.lock() != brick) {
            if (it->second.building.valid()) retired_.push_back(std::move(it->second.building));
            entries_.erase(it);  // another brick at a freed one's address
            it = entries_.end();
        }
        if (it == entries_.end()) {
            Entry fresh;
            fresh.brick = brick;
            it = entries_.emplace(brick.get(), std::move(fresh)).first;
        }
        Entry& e = it->second;
        const bool current = e.strokes && e.params == params && e.frames == brick->frame_count;
        if (!current) {
            if (!asynchronous_) {
                if (e.building.valid()) e.building.wait();
                e.building = {};
                e.strokes = stamp(build_or_none(brick, params));
                e.params = params;
                e.frames = brick->frame_count;
            } else if (!e.building.valid() || e.building_params != params ||
                       e.building_frames != brick->frame_count) {
                if (e.building.valid()) retired_.push_back(std::move(e.building));  // stale
                // The brick is shared and immutable: the build may read it on its own thread.
                e.building = std::async(std::launch::async,
                                        [brick, params] { return build_or_none(brick, params); });
                e.building_params = params;
                e.building_frames = brick->frame_count;
            }
        }
        // What the brick had before, until its new strokes are ready.
        if (e.strokes && e.params == params) current_.push_back(e.strokes);
    }
    stats_.build_ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    return current_;
}

}  // namespace vvr::render
