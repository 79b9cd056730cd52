// Parsing and validation of synthetic scene specs; the scenes themselves are
// in synthetic_scenes.cpp.

#include "vvr/pipeline/source/synthetic.hpp"

#include <charconv>
#include <cmath>
#include <limits>
#include <map>
#include <optional>
#include <system_error>

#include "synthetic_scenes.hpp"

namespace vvr::pipeline {

const char* to_string(Stage stage) {
    switch (stage) {
        case Stage::empty:
            return "empty";
        case Stage::entering:
            return "entering";
        case Stage::moving:
            return "moving";
        case Stage::still:
            return "still";
        case Stage::object_left:
            return "object_left";
        case Stage::exiting:
            return "exiting";
    }
    return "?";
}

namespace detail {

std::string format_number(double value) {
    char buf[64];
    const auto r = std::to_chars(buf, buf + sizeof buf, value);
    return std::string(buf, r.ptr);
}

}  // namespace detail

namespace {

using detail::format_number;
using detail::SceneKind;

constexpr int kMinSize = 16;
constexpr int kMaxSize = 4096;
constexpr double kMaxFps = 240.0;
constexpr double kMaxSeconds = 36000.0;
constexpr double kMaxNoise = 100.0;
constexpr double kSceneNoise = -1.0;  // SceneParams::noise: the scene's own default

// What each common key expects, in the words of the error messages.
constexpr std::string_view kExpectSize = "an integer in [16, 4096]";
constexpr std::string_view kExpectFps = "a number in (0, 240] (frames per second)";
constexpr std::string_view kExpectSeconds = "a number in (0, 36000]";
constexpr std::string_view kExpectNoise = "a number in [0, 100] (grey levels)";
constexpr std::string_view kExpectSeed = "an integer in [0, 2^64)";

constexpr std::string_view kCommonKeys[] = {"width", "height", "fps", "seconds", "noise", "seed"};

std::string join(const std::vector<std::string>& parts, std::string_view sep) {
    std::string out;
    for (const auto& p : parts) {
        if (!out.empty()) out += sep;
        out += p;
    }
    return out;
}

std::string bad_value(std::string_view key, std::string_view value, std::string_view expected) {
    return std::string(key) + "=" + std::string(value) + ": expected " + std::string(expected);
}

std::string extra_expectation(const detail::ExtraKey& k) {
    return "a number in [" + format_number(k.min) + ", " + format_number(k.max) + "] (" +
           std::string(k.unit) + ")";
}

const SceneKind* find_kind(std::string_view name) {
    for (const auto& kind : detail::scene_kinds()) {
        if (kind.name == name) return &kind;
    }
    return nullptr;
}

std::string unknown_scene(std::string_view name) {
    std::vector<std::string> names;
    for (const auto& kind : detail::scene_kinds()) names.emplace_back(kind.name);
    return "unknown scene '" + std::string(name) + "' (known scenes: " + join(names, ", ") + ")";
}

std::string unknown_key(const SceneKind& kind, std::string_view key) {
    std::vector<std::string> keys(std::begin(kCommonKeys), std::end(kCommonKeys));
    for (const auto& k : kind.extra) keys.emplace_back(k.name);
    return "unknown parameter '" + std::string(key) + "' (known keys for " +
           std::string(kind.name) + ": " + join(keys, ", ") + ")";
}

const detail::ExtraKey* find_extra(const SceneKind& kind, std::string_view key) {
    for (const auto& k : kind.extra) {
        if (k.name == key) return &k;
    }
    return nullptr;
}

// The value as the user wrote it in a spec, else as a number.
using GivenText = std::map<std::string, std::string, std::less<>>;

// Range checks shared by the parser and the factory; `params.seconds` may be 0.
void check_params(const SceneKind& kind, const SceneParams& params, const GivenText& given,
                  std::vector<std::string>& errors) {
    const auto check = [&](std::string_view key, bool ok, double value, std::string_view expected) {
        if (ok) return;
        const auto it = given.find(key);
        errors.push_back(
            bad_value(key, it != given.end() ? it->second : format_number(value), expected));
    };
    const auto size_ok = [](int v) { return v >= kMinSize && v <= kMaxSize; };
    check("width", size_ok(params.width), params.width, kExpectSize);
    check("height", size_ok(params.height), params.height, kExpectSize);
    check("fps", params.fps > 0.0 && params.fps <= kMaxFps, params.fps, kExpectFps);
    check("seconds", params.seconds >= 0.0 && params.seconds <= kMaxSeconds, params.seconds,
          kExpectSeconds);
    check("noise",
          params.noise == kSceneNoise || (params.noise >= 0.0 && params.noise <= kMaxNoise),
          params.noise, kExpectNoise);
    for (const auto& [key, value] : params.extra) {
        const detail::ExtraKey* k = find_extra(kind, key);
        if (k == nullptr) {
            errors.push_back(unknown_key(kind, key));
        } else {
            check(key, value >= k->min && value <= k->max, value, extra_expectation(*k));
        }
    }
}

Result<std::unique_ptr<SyntheticScene>> build(const SceneKind& kind, SceneParams params,
                                              const GivenText& given,
                                              std::vector<std::string> errors,
                                              const std::string& prefix) {
    check_params(kind, params, given, errors);
    if (errors.empty()) {
        if (params.seconds == 0.0) params.seconds = kind.default_seconds;
        if (params.noise == kSceneNoise) params.noise = kind.default_noise;
        if (std::llround(params.seconds * params.fps) < 1) {
            errors.push_back(bad_value("seconds", format_number(params.seconds),
                                       "at least one frame at fps=" + format_number(params.fps)));
        }
    }
    std::unique_ptr<SyntheticScene> scene;
    if (errors.empty()) scene = kind.build(params, errors);
    if (!errors.empty() || scene == nullptr) return usage_error(prefix + join(errors, "; "));
    return scene;
}

template <typename T>
std::optional<T> parse_exact(std::string_view text) {
    T value{};
    const auto [ptr, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
    if (ec != std::errc() || ptr != text.data() + text.size()) return std::nullopt;
    return value;
}

std::optional<double> parse_finite(std::string_view text) {
    const auto v = parse_exact<double>(text);
    if (!v || !std::isfinite(*v)) return std::nullopt;
    return v;
}

}  // namespace

bool SyntheticScene::truth_masks(std::int64_t, cv::Mat&, cv::Mat&) const { return false; }

std::vector<std::pair<std::string, double>> SyntheticScene::milestones() const { return {}; }

std::vector<TrueEvent> SyntheticScene::true_events(const TrueEventRules&) const { return {}; }

Result<std::unique_ptr<SyntheticScene>> make_synthetic_scene(std::string_view name,
                                                             const SceneParams& params) {
    const std::string prefix = "synthetic:" + std::string(name) + ": ";
    const SceneKind* kind = find_kind(name);
    if (kind == nullptr) return usage_error(prefix + unknown_scene(name));
    return build(*kind, params, {}, {}, prefix);
}

Result<std::unique_ptr<SyntheticScene>> parse_synthetic_scene(std::string_view spec) {
    const std::string prefix = "synthetic:" + std::string(spec) + ": ";
    const std::size_t q = spec.find('?');
    const std::string_view name = spec.substr(0, q);
    const SceneKind* kind = find_kind(name);
    if (kind == nullptr) return usage_error(prefix + unknown_scene(name));

    SceneParams params;
    std::vector<std::string> errors;
    GivenText given;
    std::string_view rest = q == std::string_view::npos ? std::string_view() : spec.substr(q + 1);
    while (!rest.empty()) {
        const std::size_t amp = rest.find('&');
        const std::string_view item = rest.substr(0, amp);
        rest = amp == std::string_view::npos ? std::string_view() : rest.substr(amp + 1);

        const std::size_t eq = item.find('=');
        if (eq == std::string_view::npos || eq == 0) {
            // append, not "'" + std::string(...): GCC 12 -O3 misreports that as -Wrestrict.
            errors.push_back(std::string("'").append(item).append("' is not key=value"));
            continue;
        }
        const std::string_view key = item.substr(0, eq);
        const std::string_view value = item.substr(eq + 1);
        if (!given.emplace(key, value).second) {
            errors.push_back("parameter '" + std::string(key) + "' given twice");
            continue;
        }
        // Parse failures are reported here with the text as given; range
        // failures by check_params, from the parsed value.
        if (key == "width" || key == "height") {
            const auto v = parse_exact<int>(value);
            if (!v) {
                errors.push_back(bad_value(key, value, kExpectSize));
            } else {
                (key == "width" ? params.width : params.height) = *v;
            }
        } else if (key == "fps" || key == "seconds" || key == "noise") {
            const auto v = parse_finite(value);
            const std::string_view expected = key == "fps"       ? kExpectFps
                                              : key == "seconds" ? kExpectSeconds
                                                                 : kExpectNoise;
            if (!v) {
                errors.push_back(bad_value(key, value, expected));
            } else if ((key == "seconds" && *v == 0.0) || (key == "noise" && *v < 0.0)) {
                // seconds = 0 and noise = -1 mean "default" in SceneParams only;
                // in a spec they are mistakes.
                errors.push_back(bad_value(key, value, expected));
            } else {
                (key == "fps" ? params.fps : key == "seconds" ? params.seconds : params.noise) = *v;
            }
        } else if (key == "seed") {
            const auto v = parse_exact<std::uint64_t>(value);
            if (!v) {
                errors.push_back(bad_value(key, value, kExpectSeed));
            } else {
                params.seed = *v;
            }
        } else if (const detail::ExtraKey* k = find_extra(*kind, key)) {
            const auto v = parse_finite(value);
            if (!v) {
                errors.push_back(bad_value(key, value, extra_expectation(*k)));
            } else {
                params.extra[std::string(key)] = *v;
            }
        } else {
            errors.push_back(unknown_key(*kind, key));
        }
    }
    return build(*kind, std::move(params), given, std::move(errors), prefix);
}

}  // namespace vvr::pipeline
