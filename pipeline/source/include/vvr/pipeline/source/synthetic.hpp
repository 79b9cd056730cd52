#pragma once

// Deterministic synthetic scenes with exact ground truth (flow and stage per
// frame), for tests, benchmarks and the demo. A scene is a pure function of
// its parameters and the frame index: rendering frame t twice gives the same
// image, and frames may be rendered in any order, from any thread (all
// methods are const and share no mutable state).
//
// Scenes (spec "NAME?key=value&...", see parse_synthetic_scene):
//
//   translate  A band-limited texture (random sinusoids, wavelengths 6..96 px)
//              filling the frame, moving at (vx, vy) px/frame (defaults 0.5,
//              0.25; |v| <= 32). Sampled in continuous coordinates, so frame
//              t + k is exactly frame t shifted by k (vx, vy) (bit-exact when
//              that shift is whole pixels and noise = 0). Default 4 s.
//   rotate     A textured disc of `radius` px (default 0.4 * min(width,
//              height)) centred at ((width - 1) / 2, (height - 1) / 2), pixel
//              centres at integer coordinates, spinning at `omega` rad/frame
//              (default: the rim moves 1 px/frame; positive turns clockwise on
//              screen, y pointing down) over a static textured background.
//              Default 4 s.
//   left-box   A figure walks in from the left carrying a box, stops, lowers
//              the box to the floor, walks round behind it and leaves on the
//              right; the box stays. Default 40 s.
//   fall       A figure walks in from the left, falls (turns 90 degrees about
//              its front foot in 1 s, speeding up: the head reaches 11 px/frame
//              at 288 lines and 25 fps), lies still, gets up (2 s), walks out
//              to the right. Default 30 s.
//   crowd-start  Four people stand in view from frame 0, apart, one over the
//              middle of the frame; after 1 s they walk out one after another
//              (two to the left, two to the right); the room is empty from
//              about 7 s until a fifth person walks through from the left.
//              Default 20 s.
//   lights     Three people walk through at different times (one at a time
//              but for two short overlaps) while the light changes, by an
//              offset added to every channel (saturated to 0..255): +35 grey
//              levels from 8 s on (a step within one frame), then 40 levels
//              darker again, linearly from 12 s to 20 s: at frame f, with
//              a = round(8 fps), b = round(12 fps), c = round(20 fps): 0 for
//              f < a, 35 for a <= f <= b, 35 - 40 (f - b) / (c - b) up to c,
//              -5 from c on. Noise defaults to σ = 3 here (`noise` overrides
//              it). render_empty() is the room as lit at frame 0. Default 24 s.
//   left-bag   A suitcase stands in the room from frame 0. Three walkers cross
//              the room without stopping; a fourth person walks in from the left
//              carrying a bag, stops, puts it down (1 s), walks on out to the
//              right; the bag stays. Later a fifth walks in from the right to the
//              suitcase, stands 1 s, lifts it (1 s) and carries it out to the
//              left. render_empty() is the room alone: the suitcase moves later,
//              so it is not part of it (frame 0 shows it, and while it stands at
//              its place it is neither moving nor stationary in the truth).
//              Default 45 s.
//
// translate and rotate: stage(t) = moving for t < frame_count() - 1 (still when
// the velocity is zero). The others tell a story of fixed-speed motions
// (walking 0.2 * height px/s: 2.3 px/frame at 288 lines and 25 fps; sizes
// scale with the height) and pauses. In left-box and fall, `seconds` stretches
// or shrinks the pauses only; crowd-start, lights and left-bag keep their times
// (walks take longer in wider frames) and `seconds` sets where the last pause
// ends. A duration too short for the motions is an error. People farther away
// stand higher in the image and are drawn behind the nearer ones; a carried or
// put-down object is drawn in front of its carrier. Of several people, one
// coming into view makes the stage entering, else one leaving makes it exiting;
// a scene whose only objects left are at their frame-0 places is empty.
// Timelines at the defaults (384x288, 25 fps), [from, to) in seconds:
//   left-box (40 s): 0-4.20 empty, 4.20-4.76 entering, 4.76-7.16 moving,
//     7.16-10.28 still, 10.28-11.28 moving (box lowered), 11.28-14.40 still,
//     14.40-18.36 moving (round the box), 18.36-18.88 exiting,
//     18.88-40 object_left. Milestones: figure_in 4.24, box_down 11.28,
//     figure_gone 18.88.
//   fall (30 s): 0-2.08 empty, 2.08-2.64 entering, 2.64-4.36 moving,
//     4.36-5.92 still, 5.92-6.92 moving (fall), 6.92-15.24 still (lying),
//     15.24-17.24 moving (getting up), 17.24-18.80 still, 18.80-23.20 moving,
//     23.20-23.72 exiting, 23.72-30 empty. Milestones: figure_in 2.12,
//     fallen 6.92, up 17.24, figure_gone 23.72.
//   crowd-start (20 s): 0-1.00 still, 1.00-1.56 moving, 1.56-2.08 exiting,
//     2.08-3.96 moving, 3.96-4.48 exiting, 4.48-6.08 moving, 6.08-7.12 exiting,
//     7.12-11.00 empty, 11.00-11.56 entering, 11.56-17.68 moving,
//     17.68-18.20 exiting, 18.20-20 empty. People (x as a fraction of the
//     width, leaving at, to): p1 0.12, 1 s, left; p2 0.33, 2 s, left; p3 0.50,
//     3 s, right; p4 0.72, 5 s, right. Milestones: p1_gone 2.08, p2_gone 4.48,
//     p3_gone 6.60, p4_gone 7.12, all_gone 7.12, walker_in 11.04,
//     walker_gone 18.20.
//   lights (24 s): 0-0.52 empty, 0.52-1.08 entering, 1.08-7.00 moving,
//     7.00-7.56 entering, 7.56-7.72 exiting, 7.72-13.68 moving,
//     13.68-14.00 exiting, 14.00-14.56 entering, 14.56-20.68 moving,
//     20.68-21.20 exiting, 21.20-24 empty. Milestones: walker1_in 0.56 (from
//     the left), walker2_in 7.04 (from the right), walker1_gone 7.72, step 8,
//     ramp_start 12, walker3_in 14.04 (from the left), walker2_gone 14.20,
//     ramp_end 20, walker3_gone 21.20.
//   left-bag (45 s): 0-1.00 empty, 1.00-1.56 entering, 1.56-3.72 moving,
//     3.72-4.28 entering, 4.28-7.68 moving, 7.68-8.20 exiting, 8.20-8.56 still,
//     8.56-12.96 moving, 12.96-13.48 exiting, 13.48-14.00 object_left,
//     14.00-14.56 entering, 14.56-20.52 moving, 20.52-21.08 entering,
//     21.08-21.20 exiting, 21.20-22.80 moving, 22.80-23.84 still,
//     23.84-29.28 moving, 29.28-29.80 exiting, 29.80-30.00 object_left,
//     30.00-30.56 entering, 30.56-36.68 moving, 36.68-37.20 exiting,
//     37.20-45 object_left. Milestones: walker1_in 1.04, carrier_in 3.76,
//     bag_down 8.04 (the bag rests at 0.30 of the width), walker1_gone 8.20,
//     carrier_gone 13.48, walker3_in 14.04 (from the right), taker_in 20.56,
//     walker3_gone 21.20, object_taken 23.88 (the suitcase, from 0.70 of the
//     width), taker_gone 29.80, walker2_in 30.04 (in front of the bag at about
//     32 s), walker2_gone 37.20.
// "NAME_in" is the first frame showing that person, "NAME_gone" the first
// frame after it left the view.
// Stage rule, for every scene and frame: stage(t) is entering, moving or
// exiting exactly when frame t+1 differs from frame t (but for noise and the
// lights scene's lighting): then true_flow(t) is non-zero somewhere and
// something figure-sized moves by >= 1 px (at 25 fps; speeds are per second),
// except on the first entering frame, where nothing is in view yet
// (true_flow(t) is zero) and frame t+1 shows the first step of the figure at
// the border.

#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "vvr/config/result.hpp"

namespace vvr::pipeline {

// What happens in the scene at a frame, for scoring event detection.
enum class Stage {
    empty,        // nothing in view but the static background
    entering,     // a figure is coming into view
    moving,       // a figure moves in view
    still,        // a figure is in view and does not move
    object_left,  // the figure has gone and left an object behind
    exiting,      // a figure is leaving the view
};

const char* to_string(Stage stage);

// True for entering, moving and exiting: something moves between t and t+1.
inline bool is_motion(Stage stage) {
    return stage == Stage::entering || stage == Stage::moving || stage == Stage::exiting;
}

struct SceneParams {
    int width = 384;       // [16, 4096]
    int height = 288;      // [16, 4096]
    double fps = 25.0;     // (0, 240]
    double seconds = 0.0;  // (0, 36000]; 0: the scene's own default duration
    // [0, 100]: σ of additive Gaussian noise, grey levels; -1: the scene's own
    // default (3 for lights, else 0).
    double noise = -1.0;
    std::uint64_t seed = 1;  // textures and noise
    // Scene-specific parameters ("vx", "vy" for translate; "omega", "radius"
    // for rotate), validated by the scene's factory; absent means default.
    std::map<std::string, double> extra;
};

// An event of a scene's story as an operator would tell it (README "Events"):
// its type (the names of analysis/event.hpp: "entered", "left_scene", "stopped",
// "fell", "left_behind", "abandoned", "removed", "scene_empty"), when it starts
// (a frame's time, frame / fps) and the box of who or what it is about in frame
// pixels, clipped to the frame (scene_empty: the whole frame).
struct TrueEvent {
    std::string type;
    double t = 0.0;
    cv::Rect box;
};

// The rules' times (config /events, at their defaults here) that decide when a
// story's moments are events.
struct TrueEventRules {
    double min_track_s = 0.6;
    double stopped_after_s = 3.0;
    double abandoned_after_s = 30.0;
    double attended_radius = 0.15;  // fraction of the width
    double empty_after_s = 5.0;
};

class SyntheticScene {
  public:
    virtual ~SyntheticScene() = default;

    virtual std::string_view name() const = 0;
    // Validated parameters: seconds is the actual duration, never 0; noise is
    // the actual σ, never -1.
    const SceneParams& params() const { return params_; }
    // round(seconds * fps)
    std::int64_t frame_count() const { return frame_count_; }

    // Frame t (0 <= t < frame_count()) as BGR CV_8UC3, noise included. The
    // noise is one Gaussian value per pixel added to all three channels, so
    // the grey image carries noise of σ = params().noise; it is a function of
    // (seed, t, pixel) only.
    virtual void render(std::int64_t t, cv::Mat& bgr) const = 0;

    // The scene without anything that ever moves and without noise: the
    // empty-scene reference frame R of SPEC §2 (translate, where everything
    // moves: frame 0 without noise). BGR CV_8UC3.
    virtual void render_empty(cv::Mat& bgr) const = 0;

    // True flow from frame t to frame t+1, anchored at frame t's pixels:
    // the point p of frame t is at p + flow(p) in frame t+1. CV_32FC2, pixels
    // per frame, zero where nothing moves and for the last frame. A pixel
    // touched by a moving shape (anti-aliased edge included) carries that
    // shape's motion; pixels of t that are hidden in t+1 carry the motion of
    // the surface they show.
    virtual void true_flow(std::int64_t t, cv::Mat& flow) const = 0;

    // Pixels where true_flow is meaningful for scoring (CV_8UC1, 255 = valid):
    // excludes a band of 2 px + the largest displacement in the frame around
    // shape outlines (occlusions, mixed pixels) and a border of 4 px (translate:
    // 4 px + the speed).
    virtual void valid_mask(std::int64_t t, cv::Mat& mask) const = 0;

    virtual Stage stage(std::int64_t t) const = 0;

    // Ground truth for background subtraction at frame t, CV_8UC1 of the frame size, 255 inside:
    // `moving` — pixels covered by a person or by what a person carries;
    // `stationary` — pixels of an object at rest that is not part of the empty scene of frame 0's
    // background (a bag put down, from the frame it rests on the floor), and the pixels where an
    // object that was in the scene from the first frame used to be, once it has been carried off
    // (from the frame it leaves its place). Where a person covers a stationary pixel, the pixel
    // is moving only. A pixel is inside a shape where the shape covers at least half of it (as
    // rendered, anti-aliased) and takes the class of the topmost shape covering it: where a put-
    // down bag hides a person's legs, it is stationary; where an object still at its frame-0
    // place hides a person, it is neither. Lighting changes and noise are no part of it.
    // Returns false (masks untouched) for scenes without this truth (translate, rotate).
    virtual bool truth_masks(std::int64_t t, cv::Mat& moving, cv::Mat& stationary) const;
    // Named times of the scene's story in seconds ("bag_down", "object_taken", ...), for
    // tests, in time order; each is the time of a frame, frame / fps. Empty for translate
    // and rotate.
    virtual std::vector<std::pair<std::string, double>> milestones() const;
    // The story's events in time order (translate, rotate: none). A figure
    // entered when it comes into view (not one in view from frame 0; its box
    // min_track_s later), left_scene when it is out of view (its box half a
    // second before); stopped when it holds still for stopped_after_s after it
    // walked (not lying; setting a box down is holding still); fell where it starts to fall
    // (its box lying); a box it brought is left_behind when its figure first
    // clears the box's place after setting it down, abandoned abandoned_after_s
    // after the figure is farther than attended_radius from it; a box at its
    // place from frame 0 is removed when it leaves that place (the box of the
    // place); scene_empty when no figure has been in view for empty_after_s
    // (the time the last one went).
    virtual std::vector<TrueEvent> true_events(const TrueEventRules& rules = {}) const;

  protected:
    SceneParams params_;
    std::int64_t frame_count_ = 0;
};

// Scene names: "left-box", "fall", "translate", "rotate", "crowd-start",
// "lights", "left-bag". Errors are usage_error, "synthetic:NAME: ..." naming
// each bad parameter, its value and the expected range.
Result<std::unique_ptr<SyntheticScene>> make_synthetic_scene(std::string_view name,
                                                             const SceneParams& params);

// Parses "NAME?key=value&..." (the part after "synthetic:"), e.g.
// "left-box?width=384&height=288&fps=25&seconds=40&noise=2&seed=7". Common
// keys: width, height, fps, seconds, noise, seed; scene keys as above.
// Errors are usage_error, "synthetic:SPEC: ...", listing every problem.
Result<std::unique_ptr<SyntheticScene>> parse_synthetic_scene(std::string_view spec);

// Two grey frames with the exact flow between them, for scoring flow.
struct FlowPair {
    cv::Mat prev;   // CV_8UC1
    cv::Mat next;   // CV_8UC1
    cv::Mat truth;  // CV_32FC2, from prev to next, anchored at prev
    cv::Mat valid;  // CV_8UC1, 255 where truth is meaningful
};

// Frames t and t+1 of a scene, in grey.
FlowPair scene_flow_pair(const SyntheticScene& scene, std::int64_t t);

// A natural-looking texture T (1/f-like blurred noise plus soft-edged patches)
// with prev(p) = T(p + w(p)) and next = T: the flow from prev to next is
// exactly the smooth field w, of up to about `amplitude` px/frame. The texture's
// scales grow with the width (reference 384). Deterministic for a `seed`.
FlowPair warped_texture_pair(cv::Size size, double amplitude, std::uint64_t seed = 7);

// The natural-looking texture of warped_texture_pair (CV_32FC1, mean about 128,
// grey levels may leave 0..255), its scales growing with the width (reference 384).
cv::Mat natural_texture(cv::Size size, std::uint64_t seed);

// What real frame pairs have and the smooth proxies lack: moving objects in
// front of a moving background, hence motion discontinuities and occlusions.
struct LayeredPairParams {
    // Background: the smooth field of warped_texture_pair, up to `amplitude` px/frame.
    double amplitude = 3.0;
    // Objects in front, both textured with `foreground`'s pixels at their frame-t
    // place: a large ellipse (centre and radii as fractions of the size) that
    // moves by `shift` px/frame and turns by `rotation` rad/frame about its
    // centre, and a small fast square (side a fraction of the width).
    cv::Point2d ellipse_centre{0.62, 0.55};
    cv::Point2d ellipse_radii{0.2, 0.27};
    cv::Point2d shift{-4.0, 2.5};
    double rotation = 0.03;
    cv::Point2d square_centre{0.25, 0.3};
    double square_side = 0.07;
    cv::Point2d square_shift{7.0, 3.0};  // 0 side: no square
};

// Frames of `background` and `foreground` (CV_32FC1 or CV_8UC1 of the same
// size, grey levels) layered as above. The truth at a pixel of prev is the
// motion of the topmost layer that covers it (alpha >= 1/2); valid excludes
// a border of 4 px + the largest displacement, the anti-aliased object edges
// (and 1 px around them), and the pixels of prev that are hidden in next
// (occluded by an object above them) or move out of the frame.
FlowPair layered_pair(const cv::Mat& background, const cv::Mat& foreground,
                      const LayeredPairParams& params);

// layered_pair of two natural textures (seeds `seed`, `seed` + 1), a quarter
// of the background (a top band) almost flat, as sky or walls are.
FlowPair layered_texture_pair(cv::Size size, const LayeredPairParams& params = {},
                              std::uint64_t seed = 11);

// The pair with sensor-like changes: next = gain · next + bias (a global
// brightness and contrast change), then independent Gaussian noise of σ =
// `noise` grey levels in both frames, rounded to 8 bits. Deterministic for a seed.
FlowPair degraded(FlowPair pair, double noise, double gain = 1.0, double bias = 0.0,
                  std::uint64_t seed = 3);

}  // namespace vvr::pipeline
