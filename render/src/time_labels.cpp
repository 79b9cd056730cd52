#include "vvr/render/time_labels.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>

namespace vvr::render {
namespace {

constexpr float kPi = 3.14159265358979f;

std::tm local_time(std::int64_t unix_ms) {
    // Floor, so a time before the epoch does not round up into the next second.
    const auto seconds =
        static_cast<std::time_t>(unix_ms >= 0 ? unix_ms / 1000 : -((-unix_ms + 999) / 1000));
    std::tm tm{};
    localtime_r(&seconds, &tm);
    return tm;
}

std::int64_t unix_ms_of(pipeline::Clock::time_point t) {
    // The steady clock's time point on the wall clock, as of now.
    const auto wall =
        std::chrono::system_clock::now() -
        std::chrono::duration_cast<std::chrono::system_clock::duration>(pipeline::Clock::now() - t);
    return std::chrono::duration_cast<std::chrono::milliseconds>(wall.time_since_epoch()).count();
}

const pipeline::Frame* resident_frame(const BrickRing& ring, std::int64_t frame) {
    for (const auto& brick : ring.resident()) {
        const std::int64_t i = frame - brick->first_frame;
        if (i >= 0 && i < brick->frame_count) {
            return brick->frames[static_cast<std::size_t>(i)]->frame.get();
        }
    }
    return nullptr;
}

}  // namespace

const char* label_side_name(LabelSide side) {
    switch (side) {
        case LabelSide::below:
            return "below";
        case LabelSide::above:
            return "above";
        case LabelSide::left:
            return "left";
        case LabelSide::right:
            return "right";
    }
    return "below";
}

LabelLayout LabelLayout::for_image(cv::Size image) {
    LabelLayout l;
    l.font_px = std::clamp(std::round(static_cast<float>(image.height) / 32.0f), 10.0f, 20.0f);
    l.char_px = 0.62f * l.font_px;
    l.gap_px = std::round(0.35f * l.font_px);
    return l;
}

cv::Rect2f LabelLayout::box(const TimeLabel& label) const {
    const float w = char_px * static_cast<float>(label.text.size());
    const float h = 1.25f * font_px;
    switch (label.side) {
        case LabelSide::below:
            return {label.x - 0.5f * w, label.y + gap_px, w, h};
        case LabelSide::above:
            return {label.x - 0.5f * w, label.y - gap_px - h, w, h};
        case LabelSide::left:
            return {label.x - gap_px - w, label.y - 0.5f * h, w, h};
        case LabelSide::right:
            return {label.x + gap_px, label.y - 0.5f * h, w, h};
    }
    return {label.x - 0.5f * w, label.y + gap_px, w, h};
}

std::string format_media_time(double seconds) {
    const auto tenths = static_cast<std::int64_t>(std::llround(std::max(0.0, seconds) * 10.0));
    const std::int64_t h = tenths / 36000;
    const std::int64_t min = tenths / 600 % 60;
    const std::int64_t s = tenths / 10 % 60;
    const std::int64_t d = tenths % 10;
    char out[48];
    if (h > 0) {
        std::snprintf(out, sizeof out, "%lld:%02lld:%02lld.%lld", static_cast<long long>(h),
                      static_cast<long long>(min), static_cast<long long>(s),
                      static_cast<long long>(d));
    } else {
        std::snprintf(out, sizeof out, "%02lld:%02lld.%lld", static_cast<long long>(min),
                      static_cast<long long>(s), static_cast<long long>(d));
    }
    return out;
}

std::string format_wall_clock(std::int64_t unix_ms, std::int64_t now_unix_ms) {
    const std::tm t = local_time(unix_ms);
    const std::tm now = local_time(now_unix_ms);
    const bool today = t.tm_year == now.tm_year && t.tm_yday == now.tm_yday;
    char out[64];
    std::strftime(out, sizeof out, today ? "%H:%M:%S" : "%Y-%m-%d %H:%M:%S", &t);
    return out;
}

std::vector<std::int64_t> label_frames(const FrameWindow& window, int frames_per_brick) {
    std::vector<std::int64_t> out;
    if (window.end <= window.first || frames_per_brick < 1) return out;
    out.push_back(window.end - 1);
    const std::int64_t m = frames_per_brick;
    for (std::int64_t f = (window.end - 1) / m * m; f >= window.first; f -= m) {
        if (f != window.end - 1) out.push_back(f);
    }
    return out;
}

glm::vec3 label_anchor_c(const FrameWindow& window, std::int64_t frame, bool top) {
    return {1.0f, top ? 1.0f : 0.0f, frame_t(window, static_cast<double>(frame))};
}

bool labels_on_top(const VolumeGeometry& g, const Camera& camera) {
    return camera.eye.y >= 0.5f * g.y_s;
}

std::optional<cv::Point2f> project_to_image(const Camera& camera, const glm::vec3& p,
                                            cv::Size image) {
    const glm::vec4 clip = camera.projection * camera.view * glm::vec4(p, 1.0f);
    if (clip.w <= 1e-6f) return std::nullopt;  // behind the eye
    return cv::Point2f((clip.x / clip.w * 0.5f + 0.5f) * static_cast<float>(image.width),
                       (0.5f - clip.y / clip.w * 0.5f) * static_cast<float>(image.height));
}

std::vector<EventMarker> place_markers(std::vector<EventMarker> markers, const FrameWindow& window,
                                       const VolumeGeometry& g, const Camera& camera,
                                       cv::Size image) {
    std::vector<EventMarker> out;
    for (EventMarker& m : markers) {
        if (m.frame < window.first || m.frame >= window.end) continue;
        const glm::vec3 c(std::clamp(m.centre.x, 0.0f, 1.0f),
                          1.0f - std::clamp(m.centre.y, 0.0f, 1.0f),
                          frame_t(window, static_cast<double>(m.frame)));
        const auto at = project_to_image(camera, c_to_p(g, c), image);
        if (!at || !(at->x >= 0.0f && at->y >= 0.0f && at->x < static_cast<float>(image.width) &&
                     at->y < static_cast<float>(image.height))) {
            continue;
        }
        m.x = at->x;
        m.y = at->y;
        out.push_back(std::move(m));
    }
    return out;
}

std::vector<TimeLabel> place_labels(std::vector<TimeLabel> labels, const FrameWindow& window,
                                    const VolumeGeometry& g, const Camera& camera, cv::Size image,
                                    const LabelLayout& layout) {
    const auto project = [&](const glm::vec3& p, cv::Point2f& px) {
        const auto at = project_to_image(camera, p, image);
        if (at) px = *at;
        return at.has_value();
    };
    const bool top = labels_on_top(g, camera);
    std::vector<TimeLabel> out;
    std::vector<cv::Rect2f> taken;
    for (TimeLabel& label : labels) {
        const glm::vec3 c = label_anchor_c(window, label.frame, top);
        const glm::vec3 p = c_to_p(g, c);
        // The faces that meet at the edge: the outer surface, and the top or bottom.
        const glm::vec3 outer = g.layout == config::Layout::box
                                    ? glm::vec3(-1.0f, 0.0f, 0.0f)
                                    : glm::vec3(-std::cos(kPi * c.z), 0.0f, std::sin(kPi * c.z));
        const glm::vec3 to_eye = camera.eye - p;
        const bool face_seen = top ? to_eye.y > 0.0f : to_eye.y < 0.0f;
        if (glm::dot(outer, to_eye) <= 0.0f && !face_seen) continue;  // hidden
        cv::Point2f at;
        cv::Point2f beyond;
        if (!project(p, at)) continue;
        label.x = at.x;
        label.y = at.y;
        // The text on the side the outer surface faces on the screen.
        label.side = LabelSide::below;
        if (project(p + 0.05f * g.r_max * outer, beyond)) {
            const cv::Point2f d = beyond - at;
            if (std::abs(d.x) > std::abs(d.y)) {
                label.side = d.x > 0.0f ? LabelSide::right : LabelSide::left;
            } else if (std::abs(d.y) > 1e-3f) {
                label.side = d.y > 0.0f ? LabelSide::below : LabelSide::above;
            }
        }
        if (!(label.x >= 0.0f && label.y >= 0.0f && label.x < static_cast<float>(image.width) &&
              label.y < static_cast<float>(image.height))) {
            continue;  // off the image
        }
        // Its side if the text fits the image there and no newer label is
        // there; else the opposite side, then below, then above.
        const LabelSide preferred = label.side;
        const LabelSide opposite = preferred == LabelSide::below   ? LabelSide::above
                                   : preferred == LabelSide::above ? LabelSide::below
                                   : preferred == LabelSide::left  ? LabelSide::right
                                                                   : LabelSide::left;
        bool placed = false;
        for (const LabelSide side : {preferred, opposite, LabelSide::below, LabelSide::above}) {
            label.side = side;
            const cv::Rect2f box = layout.box(label);
            if (box.x < 0.0f || box.y < 0.0f || box.br().x > static_cast<float>(image.width) ||
                box.br().y > static_cast<float>(image.height)) {
                continue;
            }
            if (std::any_of(taken.begin(), taken.end(),
                            [&](const cv::Rect2f& t) { return (t & box).area() > 0.0f; })) {
                continue;
            }
            taken.push_back(box);
            placed = true;
            break;
        }
        if (placed) out.push_back(std::move(label));
    }
    return out;
}

std::vector<TimeLabel> time_labels(const BrickRing& ring, const VolumeRenderer& renderer,
                                   cv::Size image, LabelClock clock) {
    const FrameWindow& window = renderer.window();
    const std::int64_t now = unix_ms_of(pipeline::Clock::now());
    std::vector<TimeLabel> labels;
    for (const std::int64_t f : label_frames(window, ring.settings().frames_per_brick)) {
        const pipeline::Frame* frame = resident_frame(ring, f);
        if (!frame) continue;
        // A frame stamped with a wall time (a camera's clock, a recording's)
        // is labelled with it, in either clock.
        std::string text;
        if (frame->camera_clock) {
            text = format_wall_clock(std::llround(frame->timestamp_s * 1000.0), now);
        } else if (clock == LabelClock::wall) {
            text = format_wall_clock(unix_ms_of(frame->ingest), now);
        } else {
            text = format_media_time(frame->timestamp_s);
        }
        labels.push_back({std::move(text), 0.0f, 0.0f, f});
    }
    return place_labels(std::move(labels), window, renderer.geometry(), renderer.camera(), image,
                        LabelLayout::for_image(image));
}

}  // namespace vvr::render
