#pragma once

// Private to synthetic*.cpp: the table of scene kinds that the parser and the
// factory validate against, and the scenes' builders.

#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "vvr/pipeline/source/synthetic.hpp"

namespace vvr::pipeline::detail {

// A scene-specific numeric key with a fixed range (ranges that depend on the
// frame size are checked by the builder).
struct ExtraKey {
    std::string_view name;
    double min;
    double max;
    std::string_view unit;
};

struct SceneKind {
    std::string_view name;
    double default_seconds;
    double default_noise;  // σ when the spec does not give `noise`
    std::vector<ExtraKey> extra;
    // Builds the scene from parameters whose common keys and fixed ranges are
    // valid and whose seconds is set. Returns null after appending messages
    // (without the "synthetic:..." prefix) to `errors`.
    std::unique_ptr<SyntheticScene> (*build)(const SceneParams& params,
                                             std::vector<std::string>& errors);
};

const std::vector<SceneKind>& scene_kinds();

// Shortest text that reads back as `value` ("0.5", "384", "1e-07").
std::string format_number(double value);

}  // namespace vvr::pipeline::detail
