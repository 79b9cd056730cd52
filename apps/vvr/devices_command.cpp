// vvr devices: the V4L2 capture devices, their pixel formats, frame sizes and rates.

#include <cstdio>

#include <spdlog/spdlog.h>
#include <nlohmann/json.hpp>

#include "command_support.hpp"
#include "commands.hpp"
#include "vvr/pipeline/source/v4l2.hpp"

namespace vvr::app {
namespace {

std::string rates(const std::vector<double>& fps) {
    std::string out;
    for (const double f : fps) {
        char text[32];
        std::snprintf(text, sizeof text, "%g", f);
        out += (out.empty() ? "" : ", ") + std::string(text);
    }
    return out.empty() ? "?" : out;
}

}  // namespace

int run_devices(const DevicesArgs& args) {
    const bool scan = args.devices.empty();
    const std::vector<std::string> paths =
        scan ? pipeline::capture_device_candidates() : args.devices;
    nlohmann::json list = nlohmann::json::array();
    int failed = 0;
    for (const std::string& path : paths) {
        auto device = pipeline::V4l2Device::open(path);
        if (!device) {
            // Scanning: absent numbers and devices that do not capture (metadata nodes) are
            // skipped.
            if (!scan) {
                spdlog::error("{}", device.error().message);
                ++failed;
            }
            continue;
        }
        auto info = device->describe();
        if (!info) {
            spdlog::error("{}", info.error().message);
            ++failed;
            continue;
        }
        nlohmann::json formats = nlohmann::json::array();
        if (!args.json) {
            std::printf("%s: %s (%s, %s)\n", info->path.c_str(), info->card.c_str(),
                        info->driver.c_str(), info->bus.c_str());
        }
        for (const auto& f : info->formats) {
            nlohmann::json sizes = nlohmann::json::array();
            if (!args.json) {
                std::printf("  %s  %s\n", pipeline::fourcc_name(f.fourcc).c_str(),
                            f.description.c_str());
            }
            for (const auto& s : f.sizes) {
                sizes.push_back({{"width", s.width}, {"height", s.height}, {"fps", s.fps}});
                if (!args.json)
                    std::printf("    %dx%d  %s fps\n", s.width, s.height, rates(s.fps).c_str());
            }
            formats.push_back({{"fourcc", pipeline::fourcc_name(f.fourcc)},
                               {"description", f.description},
                               {"sizes", sizes}});
        }
        list.push_back({{"path", info->path},
                        {"card", info->card},
                        {"driver", info->driver},
                        {"bus", info->bus},
                        {"formats", formats}});
    }
    if (args.json) std::printf("%s\n", list.dump(2).c_str());
    if (scan && list.empty()) spdlog::info("no V4L2 capture devices among /dev/video0..63");
    return failed > 0 ? 1 : 0;
}

}  // namespace vvr::app
