#pragma once

// The subcommands of `vvr`. Each returns the process exit code:
// 0 success, 1 input or runtime error, 2 usage or config error.

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "vvr/config/result.hpp"
#include "vvr/config/settings.hpp"

namespace vvr::app {

int exit_code(const Error& error);

// Reads --config FILE, or the built-in defaults (the same as config/vvr.json).
Result<config::VvrConfig> load_config(const std::string& path);

struct ProcessArgs {
    std::string input;
    std::string config_path;
    std::string out_dir;
    std::optional<double> brick_seconds;
    std::optional<std::int64_t> max_frames;
    std::optional<std::string> flow;
    std::optional<std::string> pace;
    bool loop = false;
    bool json = false;
    bool progress = true;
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
};
int run_render(const RenderArgs& args);

struct DevicesArgs {
    std::vector<std::string> devices;  // empty: /dev/video0..63
    bool json = false;
};
int run_devices(const DevicesArgs& args);

}  // namespace vvr::app
