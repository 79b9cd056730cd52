// vvr: the offline tool. Renders and analyses recorded video without the daemon.

#include <unistd.h>

#include <cstdio>

#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>

#include "../common/logging.hpp"

#include "commands.hpp"
#include "vvr/version.hpp"

int main(int argc, char** argv) {
    using namespace vvr::app;
    CLI::App app{"vvr: space-time volume visualization of surveillance video (offline tool)",
                 "vvr"};
    app.set_version_flag("--version", std::string("vvr ") + vvr::kVersion);
    app.require_subcommand(1);
    std::string log_level = "info";
    app.add_option("--log-level", log_level, "Log level")
        ->check(CLI::IsMember({"trace", "debug", "info", "warn", "error", "off"}))
        ->capture_default_str();

    ProcessArgs process;
    auto* process_cmd = app.add_subcommand(
        "process", "Run the pipeline (flow, seeds, bricks) over an input and summarise the bricks");
    process_cmd
        ->add_option("input", process.input,
                     "Video file, image sequence (dir/frame_%04d.png), synthetic:NAME[?k=v&...], "
                     "v4l2:/dev/videoN or a network camera (rtsp://..., http://...)")
        ->required();
    process_cmd->add_option("--config", process.config_path, "JSON config (see config/vvr.json)");
    process_cmd->add_option("--out", process.out_dir,
                            "Write DIR/summary.json and a flow image per brick");
    process_cmd->add_option("--masks", process.masks_dir,
                            "Write each frame's object-field masks to DIR/moving/NNNNNN.png and "
                            "DIR/stationary/NNNNNN.png (0/255 at the working size)");
    process_cmd->add_option("--brick-seconds", process.brick_seconds, "Seconds per brick")
        ->check(CLI::Range(0.01, 3600.0));
    process_cmd->add_option("--max-frames", process.max_frames, "Stop after N frames")
        ->check(CLI::Range(std::int64_t{1}, std::int64_t{1} << 40));
    process_cmd->add_option("--flow", process.flow, "Optical flow method")
        ->check(CLI::IsMember({"hs", "hs-pyramid", "dis", "farneback"}));
    process_cmd
        ->add_option("--pace", process.pace,
                     "fast: as fast as possible, never drop; realtime: at the source's "
                     "frame rate, dropping the oldest frames when behind")
        ->check(CLI::IsMember({"fast", "realtime"}));
    process_cmd->add_flag("--loop", process.loop, "Restart the input at its end");
    process_cmd->add_flag("--json", process.json, "Print the summary as JSON on stdout");
    bool no_progress = false;
    process_cmd->add_flag("--no-progress", no_progress, "No progress bar on the terminal");

    ProcessArgs events;
    events.events_table = true;
    auto* events_cmd = app.add_subcommand(
        "events",
        "Detect the events of an input (who entered, stopped, left something) and "
        "print them as a table");
    events_cmd->add_option("input", events.input, "As for process")->required();
    events_cmd->add_option("--config", events.config_path, "JSON config (see config/vvr.json)");
    events_cmd->add_option("--out", events.out_dir, "Write DIR/events.json and DIR/events/ID.jpg");
    events_cmd->add_option("--max-frames", events.max_frames, "Stop after N frames")
        ->check(CLI::Range(std::int64_t{1}, std::int64_t{1} << 40));
    events_cmd->add_flag("--json", events.json, "Print the summary with the events as JSON");

    FlowArgs flow;
    auto* flow_cmd =
        app.add_subcommand("flow", "Optical flow between two images, as a Middlebury .flo file");
    flow_cmd->add_option("frame_a", flow.frame_a, "First image")->required();
    flow_cmd->add_option("frame_b", flow.frame_b, "Second image")->required();
    flow_cmd->add_option("--out", flow.out, "Output .flo file")->required();
    flow_cmd->add_option("--config", flow.config_path, "JSON config (see config/vvr.json)");
    flow_cmd->add_option("--method", flow.method, "Optical flow method")
        ->check(CLI::IsMember({"hs", "hs-pyramid", "dis", "farneback"}));
    flow_cmd
        ->add_option("--alpha2", flow.alpha2,
                     "Smoothness weight α²: hs's /pipeline/flow/alpha2; with hs-pyramid its "
                     "coarse levels' /pipeline/flow/pyramid/alpha2 (finest_alpha2 stays)")
        ->check(CLI::PositiveNumber);
    flow_cmd
        ->add_option("--iterations", flow.iterations,
                     "Iterations: hs's /pipeline/flow/iterations; with hs-pyramid per warp on "
                     "its coarse levels, /pipeline/flow/pyramid/iterations (finest_iterations "
                     "stays)")
        ->check(CLI::Range(1, 10000));
    flow_cmd->add_option("--presmooth", flow.presmooth, "Gaussian presmoothing σ, pixels (0: off)")
        ->check(CLI::Range(0.0, 20.0));

    RenderArgs render;
    auto* render_cmd = app.add_subcommand(
        "render", "Render the horseshoe (or box) of an input's frames into an image");
    render_cmd->add_option("input", render.input, "Input, as for process");
    render_cmd->add_option("--out", render.out, "Output image (.png, .jpg)");
    render_cmd->add_flag("--info", render.info,
                         "Print the EGL and OpenGL implementation in use, and exit");
    render_cmd->add_option("--config", render.config_path, "JSON config (see config/vvr.json)");
    render_cmd->add_option("--from", render.from, "First frame shown")
        ->check(CLI::NonNegativeNumber);
    render_cmd->add_option("--to", render.to, "End of the frames shown (exclusive)")
        ->check(CLI::PositiveNumber);
    render_cmd->add_option("--size", render.size, "Image size WxH (default 800x600)");
    render_cmd->add_option("--layout", render.layout, "Volume layout")
        ->check(CLI::IsMember({"horseshoe", "box"}));
    render_cmd
        ->add_option("--field", render.field,
                     "Scalar field shown (object: moving and stationary, each in its colour)")
        ->check(CLI::IsMember({"intensity", "object", "moving", "stationary", "flow"}));
    render_cmd->add_option("--tf", render.tf, "Transfer function preset")
        ->check(CLI::IsMember({"grey", "objects", "heat"}));
    render_cmd->add_option("--span", render.span, "Video span")
        ->check(CLI::IsMember({"none", "static", "dynamic"}));
    render_cmd->add_option("--azimuth", render.azimuth, "Camera azimuth, degrees")
        ->check(CLI::Range(-360.0f, 360.0f));
    render_cmd->add_option("--elevation", render.elevation, "Camera elevation, degrees")
        ->check(CLI::Range(-90.0f, 90.0f));
    render_cmd->add_option("--distance", render.distance, "Camera distance (0: fit)")
        ->check(CLI::Range(0.0f, 10000.0f));
    render_cmd->add_option("--bricks", render.bricks, "Visible bricks k")->check(CLI::Range(1, 64));
    render_cmd
        ->add_option("--mode", render.mode,
                     "Render mode: span and flow geometry together (the options below refine "
                     "it), or the field's iso-surface toon shaded and outlined")
        ->check(CLI::IsMember({"volume", "volume+span", "volume+span+geometry", "all", "toon",
                               "silhouette", "toon+silhouette", "hatching", "hatching+surface"}));
    render_cmd->add_option("--iso", render.iso, "Iso-value of the illustration modes (0..1)")
        ->check(CLI::Range(0.0f, 1.0f));
    render_cmd->add_flag("--glyphs", render.glyphs, "Arrow glyphs at the seeds, along the flow");
    render_cmd->add_option("--glyph-scale", render.glyph_scale, "Glyph length scale")
        ->check(CLI::Range(0.01f, 100.0f));
    render_cmd
        ->add_option("--streamlines", render.streamlines,
                     "Streamlines from the seeds, of N Euler steps (0: none)")
        ->check(CLI::Range(0, 10000));
    render_cmd->add_option("--dt", render.dt, "Streamline step Δt, frames")
        ->check(CLI::Range(0.001f, 100.0f));
    render_cmd->add_flag("--trace-texture", render.trace_texture,
                         "Zebra texture along the streamlines, showing the flow's direction");
    render_cmd->add_option("--phase", render.phase,
                           "Offset of the trace texture, periods (animates the stripes)");
    render_cmd->add_option("--vt", render.vt, "v_t of space-time flow, frames per frame")
        ->check(CLI::Range(-100.0f, 100.0f));
    render_cmd->add_option("--seeds", render.seeds,
                           "Seeds drawn per frame: all, first:N, random:N");
    render_cmd->add_option("--grid", render.grid, "Seed grid interval, pixels")
        ->check(CLI::Range(1, 1024));
    render_cmd->add_option("--min-flow", render.min_flow, "Seed flow threshold τ, pixels per frame")
        ->check(CLI::Range(0.0f, 1000.0f));
    render_cmd->add_option("--flow", render.flow, "Optical flow method (for --field flow)")
        ->check(CLI::IsMember({"hs", "hs-pyramid", "dis", "farneback"}));
    render_cmd->add_flag("--no-labels", render.no_labels,
                         "No time labels (brick boundaries and the newest frame) in the image");
    render_cmd->add_flag("--no-markers", render.no_markers,
                         "No event markers (each event's place at its start) in the image");
    render_cmd->add_option("--egl", render.egl, "EGL platform")
        ->check(CLI::IsMember({"auto", "device", "surfaceless"}))
        ->capture_default_str();

    DevicesArgs devices;
    auto* devices_cmd = app.add_subcommand(
        "devices", "List V4L2 capture devices with their formats, sizes and rates");
    devices_cmd->add_option("device", devices.devices,
                            "Devices to describe (default: every /dev/videoN that captures)");
    devices_cmd->add_flag("--json", devices.json, "Print the list as JSON on stdout");

    ProbeArgs probe;
    auto* probe_cmd = app.add_subcommand(
        "probe", "Say what a network camera's stream offers (codec, size, rate) and exit");
    probe_cmd->add_option("url", probe.url, "rtsp://, rtsps://, http:// or https:// URL")
        ->required();
    probe_cmd->add_option("--config", probe.config_path,
                          "JSON config (its /input/network settings)");
    probe_cmd->add_option("--transport", probe.transport, "RTSP transport")
        ->check(CLI::IsMember({"tcp", "udp"}));
    probe_cmd->add_option("--timeout", probe.timeout_s, "Open timeout, seconds")
        ->check(CLI::Range(0.1, 600.0));
    probe_cmd->add_flag("--json", probe.json, "Print what the stream offers as JSON");

    IllustrateArgs illustrate;
    auto* illustrate_cmd = app.add_subcommand(
        "illustrate",
        "Illustrate a volume's iso-surface: toon shading, silhouettes, curvature hatching");
    illustrate_cmd
        ->add_option("--volume", illustrate.volume,
                     "synthetic:sphere|cylinder|torus|molecule, or a raw file (with --dims)")
        ->required();
    illustrate_cmd->add_option("--out", illustrate.out, "Output image (.png, .jpg)")->required();
    illustrate_cmd->add_option("--dims", illustrate.dims, "A raw file's size XxYxZ, x fastest");
    illustrate_cmd->add_option("--type", illustrate.type, "A raw file's voxels")
        ->check(CLI::IsMember({"u8", "u16"}))
        ->capture_default_str();
    illustrate_cmd
        ->add_option("--synthetic-size", illustrate.synthetic_size,
                     "Voxels per side of a synthetic volume")
        ->check(CLI::Range(8, 1024))
        ->capture_default_str();
    illustrate_cmd->add_option("--iso", illustrate.iso, "The iso-value (values scaled to 0..1)")
        ->check(CLI::Range(0.0f, 1.0f))
        ->capture_default_str();
    illustrate_cmd->add_option("--mode", illustrate.mode, "What is drawn")
        ->check(CLI::IsMember(
            {"toon", "silhouette", "toon+silhouette", "hatching", "hatching+surface"}))
        ->capture_default_str();
    illustrate_cmd->add_option("--size", illustrate.size, "Image size WxH")->capture_default_str();
    illustrate_cmd->add_option("--azimuth", illustrate.azimuth, "Camera azimuth, degrees")
        ->check(CLI::Range(-360.0f, 360.0f));
    illustrate_cmd->add_option("--elevation", illustrate.elevation, "Camera elevation, degrees")
        ->check(CLI::Range(-90.0f, 90.0f));
    illustrate_cmd->add_option("--distance", illustrate.distance, "Camera distance (0: fit)")
        ->check(CLI::Range(0.0f, 10000.0f));
    illustrate_cmd
        ->add_option("--smooth", illustrate.smooth, "Presmoothing σ before curvature, voxels")
        ->check(CLI::Range(0.0f, 8.0f))
        ->capture_default_str();
    illustrate_cmd->add_option("--density", illustrate.density, "Seed probability factor")
        ->check(CLI::Range(0.0f, 100.0f))
        ->capture_default_str();
    illustrate_cmd
        ->add_option("--stroke-length", illustrate.stroke_length, "Longest stroke, voxels")
        ->check(CLI::Range(0.5f, 1000.0f))
        ->capture_default_str();
    illustrate_cmd
        ->add_option("--stroke-angle", illustrate.stroke_angle,
                     "A stroke ends where its direction turns this far from the start, degrees")
        ->check(CLI::Range(1.0f, 180.0f))
        ->capture_default_str();
    illustrate_cmd
        ->add_option("--reference", illustrate.reference,
                     "Reference field orienting strokes: cylindrical[:x|y|z] or linear:x|y|z")
        ->capture_default_str();
    illustrate_cmd->add_flag(
        "--cross-hatch", illustrate.cross_hatch,
        "Cross-hatches along the minimum curvature where the surface is in shadow");
    illustrate_cmd
        ->add_option("--cross-angle", illustrate.cross_angle,
                     "Cross-hatch where the angle between normal and light exceeds this, degrees")
        ->check(CLI::Range(0.0f, 180.0f))
        ->capture_default_str();
    illustrate_cmd->add_option("--seed", illustrate.seed, "Random seed of the seed placement")
        ->capture_default_str();
    illustrate_cmd->add_option("--stroke-width", illustrate.stroke_width, "Stroke width, pixels")
        ->check(CLI::Range(1.0f, 16.0f))
        ->capture_default_str();
    illustrate_cmd
        ->add_option("--toon-offset", illustrate.toon_offset, "Offset of the toon threshold 0.5")
        ->check(CLI::Range(-1.5f, 0.5f))
        ->capture_default_str();
    illustrate_cmd
        ->add_option("--silhouette", illustrate.silhouette, "(N·V)² below this is outline")
        ->check(CLI::Range(0.0f, 1.0f))
        ->capture_default_str();
    illustrate_cmd->add_flag("--json", illustrate.json, "Print counts and timings as JSON");
    illustrate_cmd->add_option("--egl", illustrate.egl, "EGL platform")
        ->check(CLI::IsMember({"auto", "device", "surfaceless"}))
        ->capture_default_str();

    try {
        app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
        const int rc = app.exit(e);
        return rc == 0 ? 0 : 2;
    }
    vvr::app::setup_logging("vvr", log_level);
    if (process_cmd->parsed()) {
        process.progress = !no_progress && isatty(STDERR_FILENO);
        return run_process(process);
    }
    if (events_cmd->parsed()) {
        events.progress = isatty(STDERR_FILENO);
        return run_process(events);
    }
    if (flow_cmd->parsed()) return run_flow(flow);
    if (render_cmd->parsed()) {
        if (!render.info && (render.input.empty() || render.out.empty())) {
            std::fprintf(stderr, "render: INPUT and --out FILE are required (or --info)\n");
            return 2;
        }
        return run_render(render);
    }
    if (devices_cmd->parsed()) return run_devices(devices);
    if (probe_cmd->parsed()) return run_probe(probe);
    if (illustrate_cmd->parsed()) return run_illustrate(illustrate);
    return 2;
}
