#pragma once

// The daemon's status documents: /api/status and the WebSocket status
// message (JSON), and /metrics in the Prometheus text format, built from one
// snapshot of every source's counters.

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "vvr/server/http_server.hpp"
#include "vvr/server/render_service.hpp"
#include "vvr/server/source_runner.hpp"

namespace vvr::server {

struct SourceSnapshot {
    SourceStatus source;
    RenderStats render;
};

struct DaemonSnapshot {
    std::string version;
    double uptime_s = 0.0;
    std::string renderer;
    std::vector<SourceSnapshot> sources;
    ServerCounters server;
};

nlohmann::json source_json(const SourceSnapshot& s);
nlohmann::json status_json(const DaemonSnapshot& d);
std::string prometheus_text(const DaemonSnapshot& d);

}  // namespace vvr::server
