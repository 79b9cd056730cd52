#pragma once

// Building GL programs from the .glsl files (shader_source.hpp): expand the stages, compile,
// link. A compile error names the original file and line, also inside an included file:
//   "fragment shader volume/raycast.frag.glsl failed to compile:\n"
//   "  volume/volume_space.glsl:42(7): error: ..."
//
// Thread: the thread where the EglContext is current.

#include <string>
#include <string_view>

#include "vvr/config/result.hpp"
#include "vvr/render/gl/gl.hpp"
#include "vvr/render/gl/programs.hpp"
#include "vvr/render/gl/shader_source.hpp"

namespace vvr::render {

// "450 core" on a GL 4.5 context, "430 core" on 4.3: the #version injected into stage files
// that have none.
std::string default_glsl_version();

// Compiles one expanded stage. The info log of a failure is mapped back through the line map.
Result<Shader> compile_shader(ShaderStage stage, const ExpandedShader& source);

Result<Program> build_program(std::string_view vertex_file, std::string_view fragment_file,
                              const Defines& defines = {},
                              const ShaderLibrary& library = ShaderLibrary::embedded());
Result<Program> build_compute_program(std::string_view compute_file, const Defines& defines = {},
                                      const ShaderLibrary& library = ShaderLibrary::embedded());
// Either of the two above, as the spec says.
Result<Program> build_program(const ProgramSpec& spec,
                              const ShaderLibrary& library = ShaderLibrary::embedded());
// A registered program by name (programs.hpp); an unknown name is an error listing the known ones.
Result<Program> build_registered_program(std::string_view name);

}  // namespace vvr::render
