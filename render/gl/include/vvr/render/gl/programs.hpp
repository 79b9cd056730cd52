#pragma once

// The registry of GL programs: every {name, stage files, defines} the renderer builds. Tests
// compile and link each one on Mesa, and vvr_shader_expand writes each one's expanded stages for
// glslangValidator, so a program that is used belongs here. Add entries in
// render/gl/src/programs.cpp. No GL here.

#include <string>
#include <string_view>
#include <vector>

#include "vvr/render/gl/shader_source.hpp"

namespace vvr::render {

struct ProgramSpec {
    std::string name;    // [a-z0-9_]+, also a file name for vvr_shader_expand
    std::string vertex;  // stage files below shaders/; both empty for a compute program
    std::string fragment;
    std::string compute;  // non-empty: a compute program
    Defines defines;
};

const std::vector<ProgramSpec>& registered_programs();
// nullptr if there is none of that name.
const ProgramSpec* find_program_spec(std::string_view name);

}  // namespace vvr::render
