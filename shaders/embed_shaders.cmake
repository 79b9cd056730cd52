# cmake -DSHADER_DIR=<dir> -DOUTPUT=<file.cpp> -P embed_shaders.cmake
# Writes every *.glsl under SHADER_DIR into OUTPUT as raw string literals, one table entry
# per file keyed by its path relative to SHADER_DIR (see render/src/embedded_shaders.hpp).
cmake_minimum_required(VERSION 3.25)

file(GLOB_RECURSE files RELATIVE ${SHADER_DIR} ${SHADER_DIR}/*.glsl)
list(SORT files)
if(NOT files)
    message(FATAL_ERROR "${SHADER_DIR}: no *.glsl files to embed")
endif()

set(delimiter "vvr_glsl")
set(out "// Generated from shaders/*.glsl by shaders/embed_shaders.cmake; do not edit.\n\n")
string(APPEND out "#include \"embedded_shaders.hpp\"\n\n")
string(APPEND out "namespace vvr::render::detail {\nnamespace {\n\n")
string(APPEND out "constexpr EmbeddedShaderFile kFiles[] = {\n")
foreach(name IN LISTS files)
    file(READ ${SHADER_DIR}/${name} text)
    string(FIND "${text}" ")${delimiter}\"" clash)
    if(NOT clash EQUAL -1)
        message(FATAL_ERROR "${SHADER_DIR}/${name} contains the raw string delimiter )${delimiter}\"")
    endif()
    string(APPEND out "    {\"${name}\", R\"${delimiter}(${text})${delimiter}\"},\n")
endforeach()
string(APPEND out "};\n\n}  // namespace\n\n")
string(APPEND out "std::span<const EmbeddedShaderFile> embedded_shader_files() { return kFiles; }\n\n")
string(APPEND out "}  // namespace vvr::render::detail\n")

file(WRITE ${OUTPUT} "${out}")
