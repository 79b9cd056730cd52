#pragma once

// Validated settings: plain structs, filled from JSON by load_config() and
// overridden by command-line flags. Defaults here are the documented defaults
// of config/vvr.json. Runtime state never lives here.

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace vvr::config {

enum class FlowMethod {
    hs,          // Horn–Schunck as in the paper (SPEC §2), single scale
    hs_pyramid,  // coarse-to-fine Horn–Schunck with warping
    dis,         // OpenCV DIS (reference)
    farneback,   // OpenCV Farnebäck (reference)
};

// Which image the flow is computed on.
enum class FlowInput { intensity, object };

struct HsPyramidSettings {
    int levels = 0;              // 0: as many as keep the coarsest level's short side >= min_size
    int min_size = 16;           // smallest short side of the coarsest level, pixels
    int max_size = 0;            // levels with a longer side are upsampled to, not solved (0: none)
    int warps = 2;               // warps per level on coarse levels
    int finest_warps = 1;        // ... and on the finest level
    int iterations = 20;         // iterations per warp on coarse levels
    int finest_iterations = 10;  // ... and on the finest level (0: upsample the next level only)
    float alpha2 = 4.0f;         // smoothness weight α² on coarse levels (grey levels²)
    float finest_alpha2 = 40.0f;  // ... and on the finest level
    // Median filters of the flow after every warp (at the finest level after
    // the last one only), each the median of the 9 samples at offsets
    // {-d, 0, d}², d = aperture / 2: first a wide one (0 = off, odd 3..15)
    // against the errors linearisation leaves near motion boundaries, then
    // `median` (0 = off, 3 or 5) for the outliers left after it.
    int wide_median = 11;
    int median = 5;
    // Structure–texture split: the frames minus their Gaussian blur of this σ
    // (px, on every level); 0 = off.
    float highpass_sigma = 2.0f;
    // Robust data term: Charbonnier ε of the residual, grey levels; 0 = quadratic.
    float data_eps = 6.0f;
    // Image-driven smoothness: the edge between two pixels whose (high-passed)
    // grey levels differ by c weighs 1/(1 + (c/κ)²); 0 = off.
    float edge_kappa = 3.0f;
    // Robust smoothness: Charbonnier ε of the flow differences, px/frame; 0 = quadratic.
    float flow_eps = 0.05f;

    bool operator==(const HsPyramidSettings&) const = default;
};

struct FlowSettings {
    FlowMethod method = FlowMethod::hs_pyramid;
    FlowInput input = FlowInput::intensity;
    float alpha2 = 100.0f;  // SPEC §2 default
    int iterations = 60;    // SPEC §2 default
    int threads = 1;        // threads inside one estimate; 0 = one per core
    HsPyramidSettings pyramid;

    bool operator==(const FlowSettings&) const = default;
};

enum class SeedSelection { all, first, random };

// SPEC §2 "Seeds — three phases".
struct SeedSettings {
    int grid = 8;           // grid interval g, pixels
    float min_flow = 0.5f;  // magnitude threshold τ, pixels/frame
    SeedSelection select = SeedSelection::all;
    int count = 256;                // N for first/random
    std::uint64_t random_seed = 1;  // reproducible random-N

    bool operator==(const SeedSettings&) const = default;
};

enum class ReferenceMode {
    background,       // an adaptive background model: moving and stationary fields
    first_frame,      // R = the first frame of the stream
    image,            // R = a given empty-scene image
    running_average,  // R adapts slowly: R += rate·(I − R)
};

// The per-pixel models: MOG2's Gaussian mixture (ours, vectorised), the same
// with OpenCV's implementation (the reference, same masks), OpenCV's KNN.
enum class BackgroundKind { mog2, opencv_mog2, knn };

enum class ShadowMode {
    ignore,      // detected shadows are background
    foreground,  // detected shadows count as foreground
    off,         // no shadow detection (cheaper)
};

// The object field (SPEC §2) of real footage: two background models that
// learn at two rates (analysis/background_model.hpp).
struct ObjectFieldSettings {
    ReferenceMode reference = ReferenceMode::background;
    std::string reference_image;  // for ReferenceMode::image
    float adapt_rate = 0.02f;     // for ReferenceMode::running_average, per frame
    std::string ignore_mask;      // image; non-zero pixels are ignored (trees, clocks)

    // ReferenceMode::background
    BackgroundKind model = BackgroundKind::mog2;
    double short_history_s = 3.0;     // a thing that stays still is in the short model after this
    double long_history_s = 600.0;    // ... and in the long model after this
    double stationary_after_s = 5.0;  // still this long: stationary (>= short_history_s)
    int min_blob_area = 40;           // smaller foreground blobs are noise, pixels at working size
    double model_scale = 0.5;         // the models run at this fraction of the working size
    ShadowMode shadows = ShadowMode::ignore;
    bool normalise_lighting = true;  // undo global brightness changes before the models

    bool operator==(const ObjectFieldSettings&) const = default;
};

struct PipelineSettings {
    int max_width = 384;           // working resolution: frames are scaled down to fit
    int max_height = 288;          // within max_width × max_height (0: no limit)
    float presmooth_sigma = 1.0f;  // Gaussian presmoothing before flow, pixels (0: off)
    double brick_seconds = 3.0;    // m = round(brick_seconds · fps)
    int workers = 2;               // flow worker threads
    int queue_capacity = 8;        // bound of each queue between stages
    ObjectFieldSettings object_field;
    FlowSettings flow;
    SeedSettings seeds;

    bool operator==(const PipelineSettings&) const = default;
};

// Events from the moving and stationary fields (analysis/events.hpp); the
// rules are in the README. Times in seconds of the source's media time.
struct EventRuleSettings {
    bool enabled = true;
    double min_track_s = 0.6;         // entered: a track that lasts this long
    double stopped_after_s = 3.0;     // stopped: a moving track still this long
    double abandoned_after_s = 30.0;  // abandoned: left behind, unattended this long
    double attended_radius = 0.15;    // ... nobody within this fraction of the frame's width
    double empty_after_s = 5.0;       // scene_empty: no moving track this long after some
    double fell_ratio = 0.6;          // fell: height/width falls to under this of its upright ...
    double fell_within_s = 2.0;       // ... within this long, then stays low and still
    double border = 0.04;             // left_scene: its box ends this close (fraction) to the edge
    int min_area = 60;                // smaller components are no objects, pixels at working size

    bool operator==(const EventRuleSettings&) const = default;
};

// Where the daemon keeps its events (SQLite) and for how long.
struct EventStoreSettings {
    std::string dir;            // empty: $XDG_STATE_HOME/vvr or ~/.local/state/vvr
    double retain_days = 30.0;  // older events are deleted
    double retain_mb = 1024.0;  // ... and the oldest while the store is larger
    int queue = 256;            // writes waiting; when full, thumbnails are dropped first

    bool operator==(const EventStoreSettings&) const = default;
};

// MQTT publishing of events (host empty: off).
struct MqttSettings {
    std::string host;
    int port = 1883;
    std::string topic_prefix = "vvr";
    std::string client_id;  // empty: vvr-<hostname>
    std::string username;
    std::string password_file;  // the password, read at start
    bool tls = false;
    std::string ca_file;  // for tls; empty: the system's certificates
    int queue = 1000;     // messages kept while the broker is away; the oldest dropped beyond

    bool operator==(const MqttSettings&) const = default;
};

struct EventSettings {
    EventRuleSettings rules;   // /events/... (vvr and vvrd)
    EventStoreSettings store;  // /events/store (vvrd)
    MqttSettings mqtt;         // /events/mqtt (vvrd)

    bool operator==(const EventSettings&) const = default;
};

enum class Pacing {
    fast,      // as fast as possible (review, offline); never drops
    realtime,  // at the source's frame rate (live-like replay); drops oldest when behind
};

// V4L2 cameras: what to ask the driver for (it may set something else).
struct CaptureSettings {
    int width = 640;
    int height = 480;
    double fps = 30.0;
    // Pixel formats in order of preference: MJPG, YUYV, NV12, GREY.
    std::vector<std::string> formats = {"MJPG", "YUYV", "NV12", "GREY"};
    int buffers = 4;           // mmap buffers
    double no_signal_s = 3.0;  // no frame for this long: the camera is reopened

    bool operator==(const CaptureSettings&) const = default;
};

enum class NetworkTransport { tcp, udp };

// Network cameras (rtsp://, rtsps://, http(s)://) read through FFmpeg.
struct NetworkSettings {
    NetworkTransport transport = NetworkTransport::tcp;  // RTSP's media transport
    double open_timeout_s = 5.0;                         // connect, handshake and stream headers
    double read_timeout_s = 5.0;  // no frame for this long: no signal, the stream is reopened
    // The password for the URL's user, read at each open (never logged); the
    // URL's own password when empty.
    std::string password_file;
    // FFmpeg hardware decoding: auto (the first device the decoder offers
    // that opens), none, or a device type (cuda, vaapi, ...); software when
    // none opens.
    std::string hwaccel = "auto";

    bool operator==(const NetworkSettings&) const = default;
};

struct InputSettings {
    bool loop = false;  // restart a file at its end
    Pacing pace = Pacing::fast;
    double fallback_fps = 25.0;  // when the container does not say
    CaptureSettings capture;
    NetworkSettings network;

    bool operator==(const InputSettings&) const = default;
};

// --- Rendering (SPEC §3) ---------------------------------------------------

enum class Layout {
    horseshoe,  // Eq. 1: time bends around a half circle
    box,        // the undistorted volume (identity mapping, scaled)
};

// The scalar field the volume shows.
enum class RenderField {
    intensity,   // grey frames
    object,      // the object field: moving and stationary, each in its colour
    moving,      // what moves (or |I − R| with a reference frame)
    stationary,  // what stopped, and where something that was there is gone
    flow,        // flow magnitude, 0..flow_max px/frame
};

enum class SpanMode {
    none,
    fixed,    // colour frames at each visible brick's first frame and at the newest frame
    dynamic,  // colour frames every span_interval_s, travelling with their frames
};

struct ControlPoint {
    float value = 0.0f;  // field value in [0, 1]
    float r = 0.0f;      // colour in [0, 1]
    float g = 0.0f;
    float b = 0.0f;
    float a = 0.0f;  // opacity per voxel in [0, 1]

    bool operator==(const ControlPoint&) const = default;
};

struct TransferFunctionSettings {
    std::string preset = "objects";    // grey, objects, heat; ignored when points are given
    std::vector<ControlPoint> points;  // piecewise linear, values increasing
    // The stationary field's colours (fields object and stationary); empty:
    // the preset's (objects: blue where the moving field is orange).
    std::vector<ControlPoint> stationary_points;

    bool operator==(const TransferFunctionSettings&) const = default;
};

struct HorseshoeSettings {
    float r_min = 1.0f;  // inner radius (x_C = 0)
    float r_max = 2.0f;  // outer radius (x_C = 1)
    float y_s = 0.0f;    // height (y_C = 1); 0: (r_max − r_min) · frame height / width

    bool operator==(const HorseshoeSettings&) const = default;
};

struct CameraSettings {
    float azimuth_deg = 0.0f;     // about the vertical axis; 0: the layout's default view
    float elevation_deg = 30.0f;  // above the horizontal plane
    float distance = 0.0f;        // from the target; 0: fit the whole volume in view
    float fov_deg = 40.0f;        // vertical field of view
    // The point looked at and orbited: an offset from the volume's centre, in
    // its units (the horseshoe's r_max is 2).
    std::array<float, 3> target = {0.0f, 0.0f, 0.0f};

    bool operator==(const CameraSettings&) const = default;
};

enum class GlyphColour { direction, magnitude };

// Arrow glyphs at the seeds (SPEC §3 "Glyphs").
struct GlyphSettings {
    bool enabled = false;
    float scale = 1.0f;  // 1: an arrow of 1 px/frame is one seed grid interval (8 px) long
    GlyphColour colour = GlyphColour::direction;  // hue by direction, or a ramp by magnitude
    int every = 5;  // glyphs at the seeds of every n-th frame (they travel with their frames)
    int max_per_brick = 20000;  // at most this many a brick: beyond, every k-th seed

    bool operator==(const GlyphSettings&) const = default;
};

// Streamlines from the seeds (SPEC §3 "Streamlines", "Directional textured
// trace lines").
struct StreamlineSettings {
    int steps = 0;          // Euler steps per line (its length); 0: no streamlines
    float dt = 1.0f;        // step Δt, frames
    float min_flow = 0.1f;  // a line stops where |(u, v)| falls below this, px/frame
    int every = 5;          // lines from the seeds of every n-th frame
    float width = 2.0f;     // line width, pixels (as wide as the driver draws lines)
    GlyphColour colour = GlyphColour::direction;  // by the local flow's direction or magnitude
    bool texture = false;       // the zebra texture that shows the flow's direction
    float stripes = 4.0f;       // zebra periods along a line
    float phase = 0.0f;         // zebra offset in periods; growing moves stripes along the flow
    int max_vertices = 400000;  // per brick (seeds × steps): beyond, lines from every k-th seed

    bool operator==(const StreamlineSettings&) const = default;
};

// Which of a frame's seeds the flow geometry uses (SPEC §2, phase 3, over the
// seeds the pipeline placed).
struct SeedSelectionSettings {
    SeedSelection select = SeedSelection::all;
    int count = 256;  // N for first/random
    std::uint64_t random_seed = 1;

    bool operator==(const SeedSelectionSettings&) const = default;
};

// Illustration of an iso-surface (SPEC §4): two-tone (toon) shading,
// silhouettes, hatching strokes along the principal curvature directions,
// alone or over the surface; none: the transfer function's volume.
enum class IllustrationMode { none, toon, silhouette, toon_silhouette, hatching, hatching_surface };

struct IllustrationSettings {
    IllustrationMode mode = IllustrationMode::none;
    float iso = 0.5f;  // the surface: where the field reaches this value
    // Toon: L·N above 0.5 + offset takes the light tone, else the dark one.
    std::array<float, 3> tone_light = {0.96f, 0.86f, 0.62f};
    std::array<float, 3> tone_dark = {0.62f, 0.42f, 0.30f};
    float toon_offset = 0.0f;
    float silhouette = 0.12f;  // (N·V)² below this is outline (black)
    // Strokes: ink for the parts facing the eye and facing away, blended by N·V.
    std::array<float, 3> ink_front = {0.08f, 0.08f, 0.12f};
    std::array<float, 3> ink_back = {0.55f, 0.55f, 0.62f};
    std::array<float, 3> paper = {1.0f, 1.0f, 1.0f};  // the background and the plain surface
    float cross_hatch_deg = 65.0f;  // a cross-hatch shows where angle(N, L) exceeds this
    float stroke_width = 1.0f;      // pixels

    bool operator==(const IllustrationSettings&) const = default;
};

// The paper's render modes (Table 1): a shorthand for span and flow geometry.
enum class RenderMode { volume, volume_span, volume_span_geometry, all };

struct RenderSettings {
    int width = 800;  // image size, pixels
    int height = 600;
    int bricks = 5;  // k visible bricks (m frames each, from the pipeline)
    Layout layout = Layout::horseshoe;
    RenderField field = RenderField::object;
    float flow_max = 4.0f;  // px/frame shown as the top of the flow field's range
    TransferFunctionSettings transfer_function;
    SpanMode span = SpanMode::fixed;
    double span_interval_s = 1.0;  // dynamic span spacing
    HorseshoeSettings horseshoe;
    CameraSettings camera;
    std::array<float, 3> background = {0.08f, 0.08f, 0.1f};  // RGB in [0, 1]
    float samples_per_voxel = 1.0f;                          // ray sampling density
    float early_termination = 0.98f;                         // stop a ray at this opacity
    bool empty_space_skipping = true;  // used where the transfer function leaves space empty
    GlyphSettings glyphs;
    StreamlineSettings streamlines;
    SeedSelectionSettings seeds;
    float vt = 0.0f;  // v_t of space-time flow, frames per frame (SPEC §3)
    // The field's iso-surface toon shaded and outlined instead of the
    // transfer function's volume (toon, silhouette, toon+silhouette).
    IllustrationSettings illustration;

    bool operator==(const RenderSettings&) const = default;
};

struct VvrConfig {
    InputSettings input;
    PipelineSettings pipeline;
    RenderSettings render;
    EventRuleSettings events;

    bool operator==(const VvrConfig&) const = default;
};

}  // namespace vvr::config
