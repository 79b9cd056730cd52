// The daemon's config (daemon.hpp).

#include "vvr/config/daemon.hpp"

#include <algorithm>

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

void read_server(ObjectReader r, ServerSettings& out) {
    r.string("listen", out.listen);
    if (out.listen.empty()) r.error("listen", "must not be empty (e.g. 127.0.0.1 or 0.0.0.0)");
    r.integer("port", out.port, {0, 65535});
    r.integer("max_clients", out.max_clients, {1, 4096});
    r.integer("max_message_bytes", out.max_message_bytes, {256, 16 << 20});
    r.string("token", out.token);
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
    r.number("live_edge_hz", out.live_edge_hz, {0.0, 60.0});
    r.number("preview_scale", out.preview_scale, {0.05, 1.0});
    r.number("animate_hz", out.animate_hz, {0.0, 60.0, true, false});
    r.number("animate_speed", out.animate_speed, {-100.0, 100.0});
    r.finish();
}

}  // namespace

Result<DaemonConfig> parse_daemon_config(std::string_view text, std::string_view origin) {
    DaemonConfig config;
    const Status read = read_config_json(text, origin, [&config](ObjectReader& root) {
        read_server(root.object("server"), config.server);
        read_stream(root.object("stream"), config.stream);
        read_common_sections(root, config.input, config.pipeline, config.render);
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

Status check_daemon_config(const DaemonConfig& config) {
    if (!is_loopback_address(config.server.listen) && config.server.token.empty()) {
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
