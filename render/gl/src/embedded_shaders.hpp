#pragma once

// The table that cmake/embed_files.cmake generates from shaders/*.glsl at build time.

#include <span>
#include <string_view>

namespace vvr::render::detail {

struct EmbeddedShaderFile {
    std::string_view name;  // path relative to shaders/, '/'-separated
    std::string_view text;
};

std::span<const EmbeddedShaderFile> embedded_shader_files();

}  // namespace vvr::render::detail
