#pragma once

// The daemon's status documents: /api/status and the WebSocket status
// message (JSON), and /metrics in the Prometheus text format, built from one
// snapshot of every source's counters.

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "vvr/server/http_server.hpp"
#include "vvr/server/render_service.hpp"
#include "vvr/server/source_runner.hpp"

namespace vvr::server {

// A recorded source's recording (/sources/N/record).
struct RecordingStatus {
    std::string state;           // recording, waiting (no stream to record), stopped (see reason)
    std::string reason;          // why it stopped
    std::uint64_t segments = 0;  // on disk, the one being written included
    std::uint64_t disk_bytes = 0;
    std::optional<std::int64_t> from_unix_ms;  // the oldest recorded time
    std::optional<std::int64_t> to_unix_ms;    // the newest
    std::uint64_t bytes_written = 0;           // since the daemon started
    std::uint64_t segments_deleted = 0;        // by retention, since the daemon started
    std::uint64_t packets_dropped = 0;         // not recorded because recording had stopped
};

struct SourceSnapshot {
    SourceStatus source;
    RenderStats render;
    std::optional<RecordingStatus> recording;  // for sources that record
};

struct DaemonSnapshot {
    std::string version;
    double uptime_s = 0.0;
    std::string renderer;
    std::vector<SourceSnapshot> sources;
    ServerCounters server;
    std::uint64_t recordings_budget_bytes = 0;  // /recordings/budget_gb
};

nlohmann::json source_json(const SourceSnapshot& s);
nlohmann::json recording_json(const RecordingStatus& r);
nlohmann::json status_json(const DaemonSnapshot& d);
std::string prometheus_text(const DaemonSnapshot& d);

}  // namespace vvr::server
