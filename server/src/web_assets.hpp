#pragma once

// The table that cmake/embed_files.cmake generates from web/ at build time.

#include <span>
#include <string_view>

namespace vvr::server::detail {

struct WebFile {
    std::string_view name;  // path relative to web/, '/'-separated
    std::string_view text;
};

std::span<const WebFile> web_files();

}  // namespace vvr::server::detail
