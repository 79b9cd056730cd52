#pragma once

// The subcommands of `vvr`, which main() wires to the command line. Each
// returns the process exit code: 0 success, 1 input or runtime error, 2 usage
// or config error. What the commands share is in command_support.hpp.

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace vvr::app {

struct ProcessArgs {
    std::string input;
    std::string config_path;
    std::string out_dir;
    std::string masks_dir;  // each frame's moving and stationary masks as PNG
    std::optional<double> brick_seconds;
    std::optional<std::int64_t> max_frames;
    std::optional<std::string> flow;
    std::optional<std::string> pace;
    bool loop = false;
    bool json = false;
    bool progress = true;
    bool events_table = false;  // vvr events: the events as a table instead of the bricks
};
int run_process(const ProcessArgs& args);

struct FlowArgs {
    std::string frame_a;
    std::string frame_b;
    std::string out;
    std::string config_path;
    std::optional<std::string> method;
    std::optional<double> alpha2;
    std::optional<int> iterations;
    std::optional<double> presmooth;
};
int run_flow(const FlowArgs& args);

struct RenderArgs {
    std::string input;
    std::string out;
    std::string config_path;
    bool info = false;
    std::optional<std::int64_t> from;
    std::optional<std::int64_t> to;
    std::optional<std::string> size;  // WxH
    std::optional<std::string> layout;
    std::optional<std::string> field;
    std::optional<std::string> tf;
    std::optional<std::string> span;
    std::optional<float> azimuth;
    std::optional<float> elevation;
    std::optional<float> distance;
    std::optional<int> bricks;
    std::optional<std::string> mode;
    std::optional<float> iso;
    bool glyphs = false;
    std::optional<float> glyph_scale;
    std::optional<int> streamlines;  // steps
    std::optional<float> dt;
    bool trace_texture = false;
    std::optional<float> phase;
    std::optional<float> vt;
    std::optional<std::string> seeds;  // all, first:N, random:N
    std::optional<int> grid;
    std::optional<float> min_flow;
    std::optional<std::string> flow;
    std::string egl = "auto";
    bool no_labels = false;   // no time labels in the image
    bool no_markers = false;  // no event markers (nor the event detection) in the image
};
int run_render(const RenderArgs& args);

struct DevicesArgs {
    std::vector<std::string> devices;  // empty: /dev/video0..63
    bool json = false;
};
int run_devices(const DevicesArgs& args);

struct ProbeArgs {
    std::string url;
    std::string config_path;
    std::optional<std::string> transport;  // tcp, udp (default: the config's)
    std::optional<double> timeout_s;       // open timeout (default: the config's)
    bool json = false;
};
int run_probe(const ProbeArgs& args);

struct IllustrateArgs {
    std::string volume;  // synthetic:NAME or a raw file
    std::string out;
    std::optional<std::string> dims;  // XxYxZ, for a raw file
    std::string type = "u8";
    int synthetic_size = 96;
    float iso = 0.5f;
    std::string mode = "toon+silhouette";
    std::string size = "600x600";
    std::optional<float> azimuth;
    std::optional<float> elevation;
    std::optional<float> distance;
    float smooth = 1.0f;  // presmoothing σ, voxels
    float density = 1.0f;
    float stroke_length = 12.0f;
    float stroke_angle = 40.0f;
    std::string reference = "cylindrical:z";
    bool cross_hatch = false;
    float cross_angle = 65.0f;
    std::uint32_t seed = 1;
    float stroke_width = 1.0f;
    float toon_offset = 0.0f;
    float silhouette = 0.12f;
    bool json = false;
    std::string egl = "auto";
};
int run_illustrate(const IllustrateArgs& args);

}  // namespace vvr::app
