# shaders: the GLSL sources, embedded into the binary at build time and read through the GL
# layer's (vvr::render::gl) ShaderLibrary::embedded(). Every *.glsl below this folder is embedded
# under its path relative to it. *.vert.glsl, *.frag.glsl and *.comp.glsl are stages; the other
# files are include-only and are validated through the stages that include them.
# Folders by concern: common/ (used across the others), volume/ (the video volume's space, ray
# caster and span), flow/ (glyphs and streamlines), illustration/ (iso-surface shading and
# hatching strokes), test/ (the render tests' own). Includes spell the path from this folder
# ("volume/volume_space.glsl"), which the expander tries after the including file's folder.
file(GLOB_RECURSE VVR_SHADER_FILES CONFIGURE_DEPENDS RELATIVE ${CMAKE_CURRENT_SOURCE_DIR} *.glsl)
list(SORT VVR_SHADER_FILES)
set(VVR_SHADER_FILES ${VVR_SHADER_FILES} PARENT_SCOPE)
set(VVR_SHADER_DIR ${CMAKE_CURRENT_SOURCE_DIR} PARENT_SCOPE)

set(sources ${VVR_SHADER_FILES})
list(TRANSFORM sources PREPEND ${CMAKE_CURRENT_SOURCE_DIR}/)
set(embedded ${CMAKE_CURRENT_BINARY_DIR}/embedded_shaders.cpp)
# The script globs the folder itself; DEPENDS makes any edit regenerate the table, and a new
# file re-runs the configure step through CONFIGURE_DEPENDS above.
add_custom_command(
    OUTPUT ${embedded}
    COMMAND ${CMAKE_COMMAND} -DDIR=${CMAKE_CURRENT_SOURCE_DIR} -DPATTERNS=*.glsl
            -DOUTPUT=${embedded} -DHEADER=embedded_shaders.hpp
            -DNAMESPACE=vvr::render::detail -DTYPE=EmbeddedShaderFile
            -DFUNCTION=embedded_shader_files -P ${PROJECT_SOURCE_DIR}/cmake/embed_files.cmake
    DEPENDS ${sources} ${PROJECT_SOURCE_DIR}/cmake/embed_files.cmake
    COMMENT "Embedding GLSL shaders"
    VERBATIM)

add_library(vvr_shaders_embedded STATIC ${embedded})
target_include_directories(vvr_shaders_embedded PRIVATE ${PROJECT_SOURCE_DIR}/render/gl/src)
