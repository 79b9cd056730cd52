#pragma once

// The daemon's settings (vvrd; documented in config/vvrd.json): the server,
// the image stream, and one or more sources, each with its own pipeline and
// view; /input, /pipeline and /render are the same sections as in vvr.json
// and apply to every source.

#include <string>
#include <string_view>
#include <vector>

#include "vvr/config/result.hpp"
#include "vvr/config/settings.hpp"

namespace vvr::config {

enum class TokenRole { viewer, operator_ };

// One entry of /server/tokens: a named token (given, or read from a file at
// start) and what its holder may do.
struct TokenSettings {
    std::string name;
    std::string token;
    std::string token_file;  // read into `token` by load_token_files()
    TokenRole role = TokenRole::viewer;

    bool operator==(const TokenSettings&) const = default;
};

struct ServerSettings {
    std::string listen = "127.0.0.1";   // address to listen on
    int port = 8080;                    // 0: a free port the system picks
    int max_clients = 32;               // WebSocket and stream clients together
    int max_message_bytes = 65536;      // largest control message accepted
    std::string token;                  // non-empty: every request must carry it (an operator's)
    std::vector<TokenSettings> tokens;  // more tokens, each with a role
    std::vector<std::string> allowed_hosts;    // Host names answered besides the listen address,
                                               // localhost and IP addresses (".x.org": subdomains)
    std::vector<std::string> allowed_origins;  // WebSocket origins besides the daemon's own
    double control_rate_hz = 20.0;             // control messages per second and connection ...
    int control_burst = 40;                    // ... and how many may come at once
    double keepalive_s = 20.0;                 // a WebSocket silent this long (no pong) is closed
    double snapshot_timeout_s = 4.0;           // a snapshot not rendered by then gets 503
    int memory_budget_mb = 4096;               // GPU memory for every source's ring together
    std::string tls_cert;  // PEM certificate and key: HTTPS and WSS (both or neither)
    std::string tls_key;
    std::string web_dir;  // serve the viewer from this folder instead of the embedded copy

    bool operator==(const ServerSettings&) const = default;
};

struct StreamSettings {
    int jpeg_quality = 85;
    int stroke_builds = 2;       // hatching stroke builds running at once, for all sources
    double live_edge_hz = 3.0;   // how often the growing newest brick is shown; 0: bricks only
    float preview_scale = 0.5f;  // ray resolution while a client changes the view
    double animate_hz = 5.0;     // images per second of animated trace lines
    double animate_speed = 1.0;  // zebra periods per second they move along the flow
    // The share of the render thread's time spent rendering, (0, 1]; the
    // rest waits (README "The wall").
    double render_budget = 1.0;
    int tile_width = 400;  // wall tiles: size and most images per second
    int tile_height = 300;
    double tile_hz = 1.0;

    bool operator==(const StreamSettings&) const = default;
};

// A source's continuous recording (/sources/N/record; README "Recordings").
struct RecordSettings {
    bool enabled = false;
    double segment_s = 60.0;     // a new segment at the first keyframe after this long
    double retain_hours = 24.0;  // older segments are deleted
    double retain_gb = 0.0;      // ... and the oldest while larger; 0: /recordings/budget_gb only

    bool operator==(const RecordSettings&) const = default;
};

// Where recordings go, and how much all of them may take (/recordings).
struct RecordingsSettings {
    std::string dir;           // a folder per source; empty: $XDG_STATE_HOME/vvr/recordings
    double budget_gb = 100.0;  // all sources together: the oldest segment goes first when over
    int queue = 512;           // packets per source waiting for the disk before recording stops

    bool operator==(const RecordingsSettings&) const = default;
};

struct SourceSettings {
    std::string id;     // [A-Za-z0-9_-]{1,32}, unique; names the source in URLs and metrics
    std::string input;  // as for vvr: a file, synthetic:NAME, v4l2:/dev/videoN
    InputSettings input_settings;  // /input, overridden by the source's loop, pace, fallback_fps
    RecordSettings record;

    bool operator==(const SourceSettings&) const = default;
};

struct DaemonConfig {
    ServerSettings server;
    StreamSettings stream;
    InputSettings input = {
        true, Pacing::realtime, 25.0, {}, {}};  // live-like: loop files, real time
    PipelineSettings pipeline;
    RenderSettings render;
    EventSettings events;
    RecordingsSettings recordings;
    // Without a config: the synthetic left-box scene, looping, at real time.
    std::vector<SourceSettings> sources = {
        {"left-box", "synthetic:left-box", {true, Pacing::realtime, 25.0, {}, {}}, {}}};

    bool operator==(const DaemonConfig&) const = default;
};

inline constexpr std::size_t kMaxSources = 16;

// As parse_config (config.hpp): every error at once, each with its JSON pointer.
Result<DaemonConfig> parse_daemon_config(std::string_view text, std::string_view origin);
Result<DaemonConfig> load_daemon_config_file(const std::string& path);

// Reads each /server/tokens entry's token_file into its token (errors name
// the entry); then checks that no two tokens are the same.
Status load_token_files(DaemonConfig& config);

// The MQTT password from /events/mqtt/password_file (read at start; its
// trailing newline dropped), empty without one; an error names the key and
// the file.
Result<std::string> load_mqtt_password(const MqttSettings& mqtt);

// The checks that hold after the command line and the environment have had
// their say: a listen address other than loopback needs a token.
Status check_daemon_config(const DaemonConfig& config);

bool is_loopback_address(std::string_view address);
// [A-Za-z0-9_-]{1,32}
bool valid_source_id(std::string_view id);

}  // namespace vvr::config
