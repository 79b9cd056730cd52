// The daemon's config (daemon.hpp).

#include "vvr/config/daemon.hpp"

#include <algorithm>
#include <cctype>

#include "vvr/config/config.hpp"
#include "vvr/config/json_reader.hpp"

namespace vvr::config {

bool valid_source_id(std::string_view id) {
    return !id.empty() && id.size() <= 32 && std::all_of(id.begin(), id.end(), [](char c) {
        return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
               c == '_' || c == '-';
    });
}

namespace {

// Host names, or origins ("http://host[:port]"): what a browser sends,
// without paths, spaces or wildcards.
void read_names(ObjectReader& r, std::string_view key, std::vector<std::string>& out,
                bool origins) {
    std::vector<std::string> names;
    if (!r.strings(key, names)) return;
    for (std::size_t i = 0; i < names.size(); ++i) {
        const std::string& n = names[i];
        std::string_view rest = n;
        bool ok = !n.empty() && n.size() <= 255;
        if (origins) {
            const bool scheme = rest.starts_with("http://") || rest.starts_with("https://");
            ok = ok && scheme;
            if (scheme) rest.remove_prefix(rest.find("//") + 2);
        }
        ok = ok && !rest.empty() && std::all_of(rest.begin(), rest.end(), [&](char c) {
                 return std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '.' ||
                        c == '_' || c == '[' || c == ']' || (c == ':' && origins);
             });
        if (!ok) {
            r.errors().add(
                r.pointer() + "/" + std::string(key) + "/" + std::to_string(i),
                origins ? "must be an origin such as \"https://nvr.example.org:8443\", got \"" + n +
                              "\""
                        : "must be a host name such as \"nvr.example.org\" or "
                          "\".example.org\", got \"" +
                              n + "\"");
        }
    }
    out = std::move(names);
}

void read_server(ObjectReader r, ServerSettings& out) {
    r.string("listen", out.listen);
    if (out.listen.empty()) r.error("listen", "must not be empty (e.g. 127.0.0.1 or 0.0.0.0)");
    r.integer("port", out.port, {0, 65535});
    r.integer("max_clients", out.max_clients, {1, 4096});
    r.integer("max_message_bytes", out.max_message_bytes, {256, 16 << 20});
    r.string("token", out.token);
    r.objects("tokens", 0, 64, [&](ObjectReader& t) {
        TokenSettings entry;
        t.string("name", entry.name);
        if (!valid_source_id(entry.name))
            t.error("name",
                    "must be 1 to 32 letters, digits, '_' or '-', got \"" + entry.name + "\"");
        t.string("token", entry.token);
        t.string("token_file", entry.token_file);
        if (entry.token.empty() == entry.token_file.empty())
            t.error("token", "give exactly one of token and token_file");
        t.choice("role", entry.role,
                 {std::pair{std::string_view("viewer"), TokenRole::viewer},
                  std::pair{std::string_view("operator"), TokenRole::operator_}});
        out.tokens.push_back(std::move(entry));
    });
    read_names(r, "allowed_hosts", out.allowed_hosts, false);
    read_names(r, "allowed_origins", out.allowed_origins, true);
    r.number("control_rate_hz", out.control_rate_hz, {0.1, 1000.0});
    r.integer("control_burst", out.control_burst, {1, 10000});
    r.number("keepalive_s", out.keepalive_s, {2.0, 3600.0});
    r.number("snapshot_timeout_s", out.snapshot_timeout_s, {0.5, 60.0});
    r.integer("memory_budget_mb", out.memory_budget_mb, {16, 1 << 20});
    r.string("tls_cert", out.tls_cert);
    r.string("tls_key", out.tls_key);
    r.string("web_dir", out.web_dir);
    if (out.tls_cert.empty() != out.tls_key.empty()) {
        r.error(out.tls_cert.empty() ? "tls_cert" : "tls_key",
                "TLS needs both tls_cert and tls_key");
    }
    r.finish();
}

void read_stream(ObjectReader r, StreamSettings& out) {
    r.integer("jpeg_quality", out.jpeg_quality, {1, 100});
    r.integer("stroke_builds", out.stroke_builds, {1, 16});
    r.number("live_edge_hz", out.live_edge_hz, {0.0, 60.0});
    r.number("preview_scale", out.preview_scale, {0.05, 1.0});
    r.number("animate_hz", out.animate_hz, {0.0, 60.0, true, false});
    r.number("animate_speed", out.animate_speed, {-100.0, 100.0});
    r.number("render_budget", out.render_budget, {0.0, 1.0, true, false});
    r.integer("tile_width", out.tile_width, {32, 1920});
    r.integer("tile_height", out.tile_height, {32, 1080});
    r.number("tile_hz", out.tile_hz, {0.0, 30.0, true, false});
    r.finish();
}

void read_event_store(ObjectReader r, EventStoreSettings& out) {
    r.string("dir", out.dir);
    r.number("retain_days", out.retain_days, {0.0, 36500.0, true, false});
    r.number("retain_mb", out.retain_mb, {1.0, 100000.0});
    r.integer("queue", out.queue, {1, 65536});
    r.finish();
}

void read_mqtt(ObjectReader r, MqttSettings& out) {
    r.string("host", out.host);
    if (!out.host.empty() && std::any_of(out.host.begin(), out.host.end(), [](char c) {
            return std::isspace(static_cast<unsigned char>(c)) || c == '/';
        })) {
        r.error("host",
                "must be a host name or address such as \"broker.lan\", got \"" + out.host + "\"");
    }
    r.integer("port", out.port, {1, 65535});
    r.string("topic_prefix", out.topic_prefix);
    // MQTT topics: levels split by '/', no wildcards in a topic that is published to.
    const std::string& t = out.topic_prefix;
    if (t.empty() || t.size() > 200 || t.front() == '/' || t.back() == '/' ||
        t.find("//") != std::string::npos || std::any_of(t.begin(), t.end(), [](char c) {
            return c == '+' || c == '#' || std::iscntrl(static_cast<unsigned char>(c)) || c == ' ';
        })) {
        r.error("topic_prefix",
                "must be 1 to 200 characters of MQTT topic levels without '+', '#', spaces or "
                "an empty level, such as \"vvr\" or \"site/vvr\", got \"" +
                    t + "\"");
    }
    r.string("client_id", out.client_id);
    if (out.client_id.size() > 128) r.error("client_id", "must be at most 128 characters");
    r.string("username", out.username);
    r.string("password_file", out.password_file);
    if (!out.password_file.empty() && out.username.empty())
        r.error("password_file", "a password needs /events/mqtt/username");
    r.boolean("tls", out.tls);
    r.string("ca_file", out.ca_file);
    if (!out.ca_file.empty() && !out.tls) r.error("ca_file", "is for TLS: set tls to true");
    r.integer("queue", out.queue, {1, 100000});
    r.finish();
}

void read_recordings(ObjectReader r, RecordingsSettings& out) {
    r.string("dir", out.dir);
    r.number("budget_gb", out.budget_gb, {0.001, 1e6});
    r.integer("queue", out.queue, {16, 65536});
    r.finish();
}

void read_record(ObjectReader r, RecordSettings& out) {
    r.boolean("enabled", out.enabled);
    r.number("segment_s", out.segment_s, {1.0, 3600.0});
    r.number("retain_hours", out.retain_hours, {0.0, 87600.0, true, false});
    r.number("retain_gb", out.retain_gb, {0.0, 1e6});
    r.finish();
}

void read_events(ObjectReader r, EventSettings& out) {
    read_event_rule_fields(r, out.rules);
    read_event_store(r.object("store"), out.store);
    read_mqtt(r.object("mqtt"), out.mqtt);
    r.finish();
}

}  // namespace

Result<DaemonConfig> parse_daemon_config(std::string_view text, std::string_view origin) {
    DaemonConfig config;
    const Status read = read_config_json(text, origin, [&config](ObjectReader& root) {
        read_server(root.object("server"), config.server);
        read_stream(root.object("stream"), config.stream);
        read_common_sections(root, config.input, config.pipeline, config.render);
        read_events(root.object("events"), config.events);
        read_recordings(root.object("recordings"), config.recordings);
        std::vector<SourceSettings> sources;
        const bool given = root.objects("sources", 1, kMaxSources, [&](ObjectReader& r) {
            SourceSettings s;
            s.input_settings = config.input;
            r.string("id", s.id);
            if (!valid_source_id(s.id)) {
                r.error("id", "must be 1 to 32 letters, digits, '_' or '-', got \"" + s.id + "\"");
            } else if (std::any_of(sources.begin(), sources.end(),
                                   [&](const SourceSettings& o) { return o.id == s.id; })) {
                r.error("id", "\"" + s.id + "\" names an earlier source too");
            }
            r.string("input", s.input);
            if (s.input.empty())
                r.error("input", "must name a file, synthetic:NAME or v4l2:DEVICE");
            read_input_fields(r, s.input_settings);
            read_record(r.object("record"), s.record);
            sources.push_back(std::move(s));
        });
        if (given) config.sources = std::move(sources);
    });
    if (!read) return read.error();
    return config;
}

bool is_loopback_address(std::string_view address) {
    return address == "localhost" || address == "::1" || address.starts_with("127.");
}

Status load_token_files(DaemonConfig& config) {
    ErrorList errors;
    auto& tokens = config.server.tokens;
    for (std::size_t i = 0; i < tokens.size(); ++i) {
        const std::string at = "/server/tokens/" + std::to_string(i);
        TokenSettings& t = tokens[i];
        if (!t.token_file.empty()) {
            auto text = read_text_file(t.token_file);
            if (!text) {
                errors.add(at + "/token_file", text.error().message);
                continue;
            }
            std::string token = *text;
            while (!token.empty() && std::isspace(static_cast<unsigned char>(token.back())))
                token.pop_back();
            if (token.empty()) errors.add(at + "/token_file", t.token_file + " holds no token");
            t.token = std::move(token);
        }
        if (!t.token.empty() && t.token == config.server.token) {
            errors.add(at + "/token", "is the same as /server/token");
        }
        for (std::size_t j = 0; j < i; ++j) {
            if (!t.token.empty() && tokens[j].token == t.token)
                errors.add(at + "/token", "is the same as /server/tokens/" + std::to_string(j));
        }
    }
    if (!errors.empty()) return usage_error(errors.joined());
    return {};
}

Result<std::string> load_mqtt_password(const MqttSettings& mqtt) {
    if (mqtt.password_file.empty()) return std::string();
    return read_password_file(mqtt.password_file, "/events/mqtt/password_file");
}

Status check_daemon_config(const DaemonConfig& config) {
    if (!is_loopback_address(config.server.listen) && config.server.token.empty() &&
        config.server.tokens.empty()) {
        return usage_error("/server/listen: \"" + config.server.listen +
                           "\" is not a loopback address; set /server/token (or VVR_TOKEN) so "
                           "that only holders of the token can watch");
    }
    return {};
}

Result<DaemonConfig> load_daemon_config_file(const std::string& path) {
    auto text = read_text_file(path);
    if (!text) return text.error();
    return parse_daemon_config(*text, path);
}

}  // namespace vvr::config
