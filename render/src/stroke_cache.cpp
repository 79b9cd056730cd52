#include "vvr/render/stroke_cache.hpp"

#include <chrono>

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

const std::vector<std::shared_ptr<const BrickStrokes>>& StrokeCache::update(
    const std::vector<pipeline::BrickPtr>& resident, const StrokeParams& params) {
    const auto t0 = std::chrono::steady_clock::now();
    stats_ = {};
    if (!have_params_ || params != params_) {
        by_first_frame_.clear();
        params_ = params;
        have_params_ = true;
    }
    std::map<std::int64_t, std::shared_ptr<const BrickStrokes>> kept;
    current_.clear();
    for (const pipeline::BrickPtr& brick : resident) {
        if (brick->growing) continue;  // built once it completes
        auto it = by_first_frame_.find(brick->first_frame);
        std::shared_ptr<const BrickStrokes> s;
        if (it != by_first_frame_.end() && it->second->frames == brick->frame_count) {
            s = it->second;
        } else {
            auto built = build(*brick, params);
            auto versioned = std::make_shared<BrickStrokes>(*built);
            versioned->version = next_version_++;
            s = versioned;
            ++stats_.built;
        }
        kept.emplace(brick->first_frame, s);
        current_.push_back(s);
    }
    by_first_frame_ = std::move(kept);
    stats_.build_ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    return current_;
}

}  // namespace vvr::render
