// Compiling and linking programs from the expanded .glsl files (program.hpp).

#include "vvr/render/gl/program.hpp"

#include <spdlog/spdlog.h>

namespace vvr::render {
namespace {

GLenum gl_stage(ShaderStage stage) {
    switch (stage) {
        case ShaderStage::vertex:
            return GL_VERTEX_SHADER;
        case ShaderStage::fragment:
            return GL_FRAGMENT_SHADER;
        case ShaderStage::compute:
            return GL_COMPUTE_SHADER;
    }
    return GL_NONE;
}

std::string shader_log(GLuint id) {
    GLint length = 0;
    glGetShaderiv(id, GL_INFO_LOG_LENGTH, &length);
    std::string log(static_cast<std::size_t>(std::max(length, 0)), '\0');
    if (length > 0) glGetShaderInfoLog(id, length, nullptr, log.data());
    while (!log.empty() && (log.back() == '\0' || log.back() == '\n')) log.pop_back();
    return log;
}

std::string program_log(GLuint id) {
    GLint length = 0;
    glGetProgramiv(id, GL_INFO_LOG_LENGTH, &length);
    std::string log(static_cast<std::size_t>(std::max(length, 0)), '\0');
    if (length > 0) glGetProgramInfoLog(id, length, nullptr, log.data());
    while (!log.empty() && (log.back() == '\0' || log.back() == '\n')) log.pop_back();
    return log;
}

std::string indent(const std::string& text) {
    std::string out = "  ";
    for (const char c : text) {
        out += c;
        if (c == '\n') out += "  ";
    }
    return out;
}

std::string describe_defines(const Defines& defines) {
    if (defines.empty()) return {};
    std::string s = " with";
    for (const Define& d : defines) s += " " + d.name + (d.value.empty() ? "" : "=" + d.value);
    return s;
}

Result<ExpandedShader> expand_stage(const ShaderLibrary& library, std::string_view file,
                                    ShaderStage expected, const Defines& defines) {
    const auto stage = stage_of(file);
    if (stage != expected) {
        return usage_error("shader file \"" + std::string(file) + "\" is not a " +
                           std::string(to_string(expected)) +
                           " shader (expected a name ending in ." +
                           std::string(short_name(expected)) + ".glsl)");
    }
    return library.expand(file, {default_glsl_version(), defines});
}

Result<Program> link(std::vector<const Shader*> shaders, const std::string& what) {
    Program program = Program::create();
    for (const Shader* s : shaders) glAttachShader(program.id(), s->id());
    glLinkProgram(program.id());
    for (const Shader* s : shaders) glDetachShader(program.id(), s->id());
    GLint ok = GL_FALSE;
    glGetProgramiv(program.id(), GL_LINK_STATUS, &ok);
    const std::string log = program_log(program.id());
    if (ok != GL_TRUE) {
        return runtime_error("program " + what + " failed to link:\n" +
                             indent(log.empty() ? "(no log)" : log));
    }
    if (!log.empty()) spdlog::debug("program {} linked:\n{}", what, indent(log));
    return program;
}

}  // namespace

std::string default_glsl_version() {
    GLint major = 0;
    GLint minor = 0;
    glGetIntegerv(GL_MAJOR_VERSION, &major);
    glGetIntegerv(GL_MINOR_VERSION, &minor);
    return major * 10 + minor >= 45 ? "450 core" : "430 core";
}

Result<Shader> compile_shader(ShaderStage stage, const ExpandedShader& source) {
    Shader shader = Shader::create(gl_stage(stage));
    const GLchar* text = source.text.c_str();
    const auto length = static_cast<GLint>(source.text.size());
    glShaderSource(shader.id(), 1, &text, &length);
    glCompileShader(shader.id());
    GLint ok = GL_FALSE;
    glGetShaderiv(shader.id(), GL_COMPILE_STATUS, &ok);
    const std::string log = shader_log(shader.id());
    if (ok != GL_TRUE) {
        return runtime_error(std::string(to_string(stage)) + " shader " + source.file +
                             " failed to compile:\n" +
                             indent(log.empty() ? "(no log)" : source.map_log(log)));
    }
    if (!log.empty()) {
        spdlog::warn("{} shader {}:\n{}", to_string(stage), source.file,
                     indent(source.map_log(log)));
    }
    return shader;
}

Result<Program> build_program(std::string_view vertex_file, std::string_view fragment_file,
                              const Defines& defines, const ShaderLibrary& library) {
    auto vs_source = expand_stage(library, vertex_file, ShaderStage::vertex, defines);
    if (!vs_source) return vs_source.error();
    auto fs_source = expand_stage(library, fragment_file, ShaderStage::fragment, defines);
    if (!fs_source) return fs_source.error();
    auto vs = compile_shader(ShaderStage::vertex, *vs_source);
    if (!vs) return vs.error();
    auto fs = compile_shader(ShaderStage::fragment, *fs_source);
    if (!fs) return fs.error();
    return link({&*vs, &*fs}, std::string(vertex_file) + " + " + std::string(fragment_file) +
                                  describe_defines(defines));
}

Result<Program> build_compute_program(std::string_view compute_file, const Defines& defines,
                                      const ShaderLibrary& library) {
    auto source = expand_stage(library, compute_file, ShaderStage::compute, defines);
    if (!source) return source.error();
    auto cs = compile_shader(ShaderStage::compute, *source);
    if (!cs) return cs.error();
    return link({&*cs}, std::string(compute_file) + describe_defines(defines));
}

Result<Program> build_program(const ProgramSpec& spec, const ShaderLibrary& library) {
    auto program = spec.compute.empty()
                       ? build_program(spec.vertex, spec.fragment, spec.defines, library)
                       : build_compute_program(spec.compute, spec.defines, library);
    if (!program) {
        return Error{program.error().kind, "program " + spec.name + ": " + program.error().message};
    }
    return program;
}

Result<Program> build_registered_program(std::string_view name) {
    if (const ProgramSpec* spec = find_program_spec(name)) return build_program(*spec);
    std::string known;
    for (const ProgramSpec& p : registered_programs())
        known += (known.empty() ? "" : ", ") + p.name;
    return usage_error("no program named \"" + std::string(name) + "\" (registered: " + known +
                       ")");
}

}  // namespace vvr::render
