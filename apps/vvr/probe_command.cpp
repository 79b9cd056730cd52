// vvr probe URL: what a network camera's stream offers (codec, size, rate).

#include <cstdio>

#include <spdlog/spdlog.h>
#include <nlohmann/json.hpp>

#include "command_support.hpp"
#include "commands.hpp"
#include "vvr/pipeline/source/network.hpp"

namespace vvr::app {

int run_probe(const ProbeArgs& args) {
    auto config = load_config(args.config_path);
    if (!config) {
        spdlog::error("{}", config.error().message);
        return exit_code(config.error());
    }
    config::NetworkSettings settings = config->input.network;
    if (args.transport) {
        settings.transport = *args.transport == "udp" ? config::NetworkTransport::udp
                                                      : config::NetworkTransport::tcp;
    }
    if (args.timeout_s) settings.open_timeout_s = *args.timeout_s;
    if (!pipeline::is_network_input(args.url)) {
        spdlog::error("{}: expected rtsp://, rtsps://, http:// or https://",
                      pipeline::mask_url(args.url));
        return 2;
    }
    auto probe = pipeline::probe_stream(args.url, settings);
    if (!probe) {
        spdlog::error("{}", probe.error().message);
        return exit_code(probe.error());
    }
    if (args.json) {
        const nlohmann::json out = {{"url", probe->url},
                                    {"format", probe->format},
                                    {"codec", probe->codec},
                                    {"profile", probe->profile},
                                    {"width", probe->width},
                                    {"height", probe->height},
                                    {"fps", probe->fps},
                                    {"decoder", probe->decoder},
                                    {"wall_clock", probe->wall_clock}};
        std::printf("%s\n", out.dump(2).c_str());
        return 0;
    }
    std::printf("%s\n", probe->url.c_str());
    std::printf("  format   %s\n", probe->format.c_str());
    std::printf("  codec    %s%s%s\n", probe->codec.c_str(), probe->profile.empty() ? "" : " ",
                probe->profile.c_str());
    std::printf("  size     %dx%d\n", probe->width, probe->height);
    if (probe->fps > 0.0) {
        std::printf("  rate     %.2f fps\n", probe->fps);
    } else {
        std::printf("  rate     not said by the stream\n");
    }
    std::printf("  decoder  %s\n", probe->decoder.c_str());
    std::printf("  clock    %s\n", probe->wall_clock ? "the camera's (RTCP sender reports)"
                                                     : "arrival (the stream sends none yet)");
    return 0;
}

}  // namespace vvr::app
