# render: the headless EGL context, GL resource wrappers, shaders and what is drawn with them.
# EGL/GL, glm and pipeline types; no network.

# The GL-free part of the shader machinery: the #include expander with its line map, the
# embedded shaders/ files and the program registry. The build-time tool vvr_shader_expand uses
# it without a GL context.
set(VVR_RENDER_SHADER_SOURCES src/shader_source.cpp src/programs.cpp)
add_library(vvr_render_shaders STATIC ${VVR_RENDER_SHADER_SOURCES})
target_include_directories(vvr_render_shaders PUBLIC include PRIVATE src)
target_link_libraries(vvr_render_shaders
    PUBLIC vvr::config
    PRIVATE vvr_shaders_embedded vvr_warnings)

# Every other render/src/*.cpp.
file(GLOB VVR_RENDER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
list(TRANSFORM VVR_RENDER_SHADER_SOURCES PREPEND ${CMAKE_CURRENT_SOURCE_DIR}/)
list(REMOVE_ITEM VVR_RENDER_SOURCES ${VVR_RENDER_SHADER_SOURCES})
add_library(vvr_render STATIC ${VVR_RENDER_SOURCES})
add_library(vvr::render ALIAS vvr_render)
target_include_directories(vvr_render PUBLIC include PRIVATE src)
target_link_libraries(vvr_render
    PUBLIC vvr_render_shaders vvr::pipeline::volume vvr::pipeline::illustration vvr::config
           OpenGL::OpenGL OpenGL::EGL glm::glm
    PRIVATE vvr_warnings spdlog::spdlog ${CMAKE_DL_LIBS})
# GL debug output (a debug context, messages through spdlog) by default in Debug and
# RelWithDebInfo builds; EglOptions::debug overrides it.
target_compile_definitions(vvr_render PRIVATE
    VVR_RENDER_DEBUG_DEFAULT=$<IF:$<CONFIG:Debug,RelWithDebInfo>,1,0>)

# vvr_shader_expand OUT_DIR [SHADER_DIR]: expanded stages for glslangValidator (tests/render).
add_executable(vvr_shader_expand tools/shader_expand.cpp)
target_link_libraries(vvr_shader_expand PRIVATE vvr_render_shaders vvr_warnings)
