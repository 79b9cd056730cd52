#pragma once

// Time labels beside the horseshoe (and event markers on it, at the end): the time of each brick
// boundary in the window and of the newest frame, anchored on the volume's outer edge at the
// frame's slice, in output-image pixels: the top outer edge (C-space
// (1, 1, t_C)) when the eye is above the volume's middle, else the bottom one
// (1, 0, t_C). (Seen from the default view, in front of the open end and
// above it, the outer surface faces away; the top outer edge is the
// horseshoe's rim.) The text goes on the side of the anchor the outer surface
// faces on the screen, so it stands beside the volume, not over it.
//
// A label is left out when its anchor is off the image or hidden. Hidden is a
// front-facing test, not a depth test: the anchor lies on the edge of the
// outer surface (the horseshoe's r_max cylinder, the box's x_C = 1 face) and
// the top (or bottom) face, and the volume lies on the inner side of both, so
// the edge is in sight exactly when one of the two faces the eye. It needs no
// read-back and does not depend on the transfer function (a transparent
// volume hides nothing, but its outline still shows where the frame is).
//
// Overlaps are removed newest first: the newest frame's label stays (if in
// sight and its text fits the image), then each older one only where its text
// box is free. A text that does not fit on its side (off the image, or over a
// newer label) tries the opposite side, then below and above the anchor.
//
// Thread: any (no GL); time_labels() reads the renderer's last camera.

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <glm/glm.hpp>
#include <opencv2/core/types.hpp>

#include "vvr/render/brick_ring.hpp"
#include "vvr/render/geometry.hpp"
#include "vvr/render/volume_renderer.hpp"

namespace vvr::render {

// Media time (files, scenes: the frame's timestamp_s) or wall-clock time (live
// sources: when the frame entered the pipeline; a camera's own timestamps run
// on the driver's monotonic clock, not the wall clock). Either way a frame
// whose timestamp_s is a wall time (camera_clock: a network camera's clock, a
// recording) is labelled with that time.
enum class LabelClock { media, wall };

// Where a label's text is drawn from its anchor.
enum class LabelSide { below, above, left, right };
const char* label_side_name(LabelSide side);

struct TimeLabel {
    std::string text;
    float x = 0.0f;  // the anchor in output-image pixels, top row 0
    float y = 0.0f;
    std::int64_t frame = 0;
    LabelSide side = LabelSide::below;
};

// How big a label's text is drawn, in output-image pixels, and where: gap_px
// from its anchor on its side, centred on the anchor across that side (below:
// the text's top centre gap_px under the anchor). Whoever draws the labels
// draws them so.
struct LabelLayout {
    float font_px = 12.0f;  // text height
    float char_px = 7.5f;   // advance of a digit
    float gap_px = 4.0f;

    static LabelLayout for_image(cv::Size image);
    cv::Rect2f box(const TimeLabel& label) const;
};

// 01:12.4 (mm:ss.s), 1:02:03.4 past an hour; negative times count as 0.
std::string format_media_time(double seconds);
// 14:03:27 in local time, with the date (2026-12-15 14:03:27) when that is
// not the local day of `now_unix_ms`.
std::string format_wall_clock(std::int64_t unix_ms, std::int64_t now_unix_ms);

// The frames labelled in `window`: the newest, then each brick's first frame
// in it, newest first.
std::vector<std::int64_t> label_frames(const FrameWindow& window, int frames_per_brick);

// A frame's anchor in C-space: the outer top (or bottom) edge at its slice.
glm::vec3 label_anchor_c(const FrameWindow& window, std::int64_t frame, bool top);
// Whether the anchors are on the top outer edge for this camera.
bool labels_on_top(const VolumeGeometry& geometry, const Camera& camera);

// Places `labels` (text and frame set, newest first) for the view: each at its
// frame's anchor projected by `camera` into `image`; those off the image or
// hidden left out, then those overlapping a newer one.
std::vector<TimeLabel> place_labels(std::vector<TimeLabel> labels, const FrameWindow& window,
                                    const VolumeGeometry& geometry, const Camera& camera,
                                    cv::Size image, const LabelLayout& layout);

// A point of P-space in output-image pixels (top row 0), or none behind the eye.
std::optional<cv::Point2f> project_to_image(const Camera& camera, const glm::vec3& p,
                                            cv::Size image);

// An event's marker on the volume: the centre of its box at its start frame
// (C-space (centre.x, 1 − centre.y, t_C of the frame)), drawn by whoever shows
// the image. Not a visibility test: the place is inside the volume, seen
// through it.
struct EventMarker {
    std::string id;
    std::string type;
    std::int64_t frame = 0;
    cv::Point2f centre;  // in the frame, as fractions of its width and height
    float x = 0.0f;      // output-image pixels, set by place_markers
    float y = 0.0f;
};

// The markers whose frame is in `window` and whose place projects into the
// image, with their pixels; the order kept.
std::vector<EventMarker> place_markers(std::vector<EventMarker> markers, const FrameWindow& window,
                                       const VolumeGeometry& geometry, const Camera& camera,
                                       cv::Size image);

// The labels of the renderer's last image (of `ring`, at `image` pixels):
// label_frames() with their times from the resident frames, placed.
std::vector<TimeLabel> time_labels(const BrickRing& ring, const VolumeRenderer& renderer,
                                   cv::Size image, LabelClock clock);

}  // namespace vvr::render
