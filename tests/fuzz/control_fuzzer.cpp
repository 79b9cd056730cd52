// Fuzzes the WebSocket control-message parser (server/include/vvr/server/control.hpp) and the
// replies built from what it returns: any text becomes a message or an error naming a field,
// the reply to either is valid JSON that echoes the id, and applying a render change to the
// default settings stays within the checked ranges. Nothing may crash, throw or leak.

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <variant>

#include <nlohmann/json.hpp>

#include "vvr/config/result.hpp"
#include "vvr/config/settings.hpp"
#include "vvr/server/control.hpp"

namespace {

std::string_view type_of(const vvr::server::ControlMessage& m) {
    if (std::holds_alternative<vvr::server::ViewChange>(m.change)) return "view";
    if (std::holds_alternative<vvr::server::RenderChange>(m.change)) return "render";
    return "playback";
}

void check_reply(const std::string& reply, const nlohmann::json& id, std::string_view type) {
    const nlohmann::json j = nlohmann::json::parse(reply, nullptr, false);
    VVR_CHECK(j.is_object(), "a reply is a JSON object");
    VVR_CHECK(j.value("type", "") == type);
    VVR_CHECK(id.is_null() ? !j.contains("id") : j.at("id") == id, "a reply echoes the id");
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    using namespace vvr::server;
    const std::string_view text(reinterpret_cast<const char*>(data), size);
    const auto parsed = parse_control(text);

    if (const auto* error = std::get_if<ControlError>(&parsed)) {
        VVR_CHECK(error->field.starts_with("/"), "an error names a JSON pointer");
        VVR_CHECK(!error->message.empty());
        check_reply(error_reply(*error), error->id, "error");
        return 0;
    }

    const auto& message = std::get<ControlMessage>(parsed);
    VVR_CHECK(message.id.is_null() || message.id.is_number() || message.id.is_string());
    const std::string_view type = type_of(message);
    check_reply(ack_reply(message.id, type), message.id, "ack");

    if (const auto* render = std::get_if<RenderChange>(&message.change)) {
        vvr::config::RenderSettings settings;
        bool animate = false;
        render->apply(settings, animate);
        (void)layout_name(settings.layout);
        (void)field_name(settings.field);
        (void)span_name(settings.span);
    }
    return 0;
}
