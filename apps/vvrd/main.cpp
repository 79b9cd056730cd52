// vvrd: the daemon. Runs each source's pipeline and the renderer continuously
// and serves the live horseshoe to browsers (README "vvrd").

#include <signal.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>

#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>

#include "../common/logging.hpp"

#include "vvr/config/daemon.hpp"
#include "vvr/pipeline/source/source.hpp"
#include "vvr/render/gl/egl_context.hpp"
#include "vvr/server/daemon.hpp"
#include "vvr/version.hpp"

namespace {

// "[ID=]INPUT": an id is taken only where the text before '=' is one (so
// "synthetic:scene?speed=2" stays a whole input).
vvr::config::SourceSettings parse_source_flag(const std::string& flag, std::size_t n,
                                              const vvr::config::InputSettings& input) {
    vvr::config::SourceSettings s;
    s.input_settings = input;
    const auto eq = flag.find('=');
    if (eq != std::string::npos && vvr::config::valid_source_id(flag.substr(0, eq))) {
        s.id = flag.substr(0, eq);
        s.input = flag.substr(eq + 1);
        return s;
    }
    s.input = flag;
    std::string id = vvr::pipeline::input_id(flag);
    if (!vvr::config::valid_source_id(id)) id = "source" + std::to_string(n + 1);
    s.id = id;
    return s;
}

}  // namespace

int main(int argc, char** argv) {
    CLI::App app{"vvrd: live space-time horseshoes of video sources, served to a web viewer",
                 "vvrd"};
    app.set_version_flag("--version", std::string("vvrd ") + vvr::kVersion);
    std::string config_path;
    std::optional<std::string> listen;
    std::optional<int> port;
    std::vector<std::string> sources;
    std::string egl = "auto";
    std::string log_level = "info";
    app.add_option("--config", config_path, "JSON config (see config/vvrd.json)");
    app.add_option("--listen", listen, "Address to listen on (/server/listen)");
    app.add_option("--port", port, "Port (/server/port; 0: any free port)")
        ->check(CLI::Range(0, 65535));
    app.add_option("--source", sources,
                   "[ID=]INPUT: a source instead of the configured ones (repeatable); INPUT as "
                   "for vvr (a file, synthetic:NAME, v4l2:/dev/videoN)");
    std::optional<std::string> web_dir;
    app.add_option("--web-dir", web_dir,
                   "Serve the viewer from this folder instead of the built-in copy "
                   "(/server/web_dir)");
    app.add_option("--egl", egl, "EGL platform")
        ->check(CLI::IsMember({"auto", "device", "surfaceless"}))
        ->capture_default_str();
    app.add_option("--log-level", log_level, "Log level")
        ->check(CLI::IsMember({"trace", "debug", "info", "warn", "error", "off"}))
        ->capture_default_str();
    app.footer(
        "The access token can also come from the environment: VVR_TOKEN.\n"
        "Once listening, vvrd prints the viewer's URL on stdout.");
    try {
        app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
        const int rc = app.exit(e);
        return rc == 0 ? 0 : 2;
    }
    vvr::app::setup_logging("vvrd", log_level);

    vvr::config::DaemonConfig config;
    if (!config_path.empty()) {
        auto loaded = vvr::config::load_daemon_config_file(config_path);
        if (!loaded) {
            spdlog::error("{}", loaded.error().message);
            return loaded.error().kind == vvr::ErrorKind::usage ? 2 : 1;
        }
        config = std::move(loaded).value();
    }
    if (listen) config.server.listen = *listen;
    if (port) config.server.port = *port;
    if (web_dir) config.server.web_dir = *web_dir;
    if (!sources.empty()) {
        config.sources.clear();
        for (const auto& flag : sources) {
            auto s = parse_source_flag(flag, config.sources.size(), config.input);
            for (const auto& other : config.sources) {
                if (other.id == s.id) {
                    spdlog::error("--source {}: id \"{}\" is taken; name it ID=INPUT", flag, s.id);
                    return 2;
                }
            }
            config.sources.push_back(std::move(s));
        }
    }
    if (const char* token = std::getenv("VVR_TOKEN"); token && *token) config.server.token = token;
    if (auto loaded = vvr::config::load_token_files(config); !loaded) {
        spdlog::error("{}", loaded.error().message);
        return 2;
    }

    // Signals go to sigwait() below, not to whichever thread is running.
    sigset_t signals;
    sigemptyset(&signals);
    sigaddset(&signals, SIGINT);
    sigaddset(&signals, SIGTERM);
    pthread_sigmask(SIG_BLOCK, &signals, nullptr);
    signal(SIGPIPE, SIG_IGN);

    auto egl_platform = vvr::render::parse_egl_platform(egl);
    if (!egl_platform) {
        spdlog::error("{}", egl_platform.error().message);
        return 2;
    }
    vvr::render::EglOptions egl_options;
    egl_options.platform = *egl_platform;
    auto daemon = vvr::server::Daemon::start(config, egl_options);
    if (!daemon) {
        spdlog::error("{}", daemon.error().message);
        return daemon.error().kind == vvr::ErrorKind::usage ? 2 : 1;
    }
    const std::string url = (*daemon)->url();
    spdlog::info("vvrd {}: {} source{}, viewer at {}", vvr::kVersion, config.sources.size(),
                 config.sources.size() == 1 ? "" : "s", url);
    std::printf("%s\n", url.c_str());
    std::fflush(stdout);

    int sig = 0;
    sigwait(&signals, &sig);
    spdlog::info("{}: shutting down", sig == SIGINT ? "SIGINT" : "SIGTERM");
    const auto t0 = std::chrono::steady_clock::now();
    (*daemon)->stop();
    daemon->reset();
    spdlog::info(
        "stopped in {:.0f} ms",
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
    return 0;
}
