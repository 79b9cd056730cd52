// Fuzzes the config readers (config/vvr.json and config/vvrd.json style text): any text is
// either a config or a usage error that names the file; neither reader may crash, throw or
// leak. A daemon config that parses is also put through the post-command-line checks.

#include <cstddef>
#include <cstdint>
#include <string_view>

#include "vvr/config/config.hpp"
#include "vvr/config/daemon.hpp"
#include "vvr/config/result.hpp"

namespace {

constexpr std::string_view kOrigin = "fuzz.json";

template <typename T>
void check_result(const vvr::Result<T>& r) {
    if (r.ok()) return;
    VVR_CHECK(r.error().kind == vvr::ErrorKind::usage, "config errors are usage errors");
    VVR_CHECK(r.error().message.starts_with(kOrigin), "config errors name the file");
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const std::string_view text(reinterpret_cast<const char*>(data), size);

    const auto config = vvr::config::parse_config(text, kOrigin);
    check_result(config);

    const auto daemon = vvr::config::parse_daemon_config(text, kOrigin);
    check_result(daemon);
    if (daemon.ok()) {
        const vvr::Status checked = vvr::config::check_daemon_config(*daemon);
        VVR_CHECK(checked.ok() || !checked.error().message.empty());
    }

    // The seed-selection syntax shared by the command line and the control messages.
    if (size <= 64) {
        const auto seeds = vvr::config::parse_seed_selection(text);
        if (seeds.ok()) (void)vvr::config::seed_selection_name(*seeds);
    }
    return 0;
}
