# render: what is drawn on the GPU, in two libraries; a library sees the headers of what it links
# and no others, so a wrong-way include fails to compile.
#
#   gl/      the GL layer (vvr::render::gl): the headless EGL context, the GL API, move-only GL
#            resource wrappers, the .glsl #include expander, the program registry and building
#            programs. EGL/GL, glm and OpenCV matrices; no pipeline types, no renderer.
#   include/, src/
#            the renderers (vvr::render): brick ring, volume and illustration renderers, flow
#            geometry, stroke cache, transfer functions. The GL layer and pipeline types; no
#            network.

# The GL-free part of the GL layer's shader machinery: the #include expander with its line map,
# the embedded shaders/ files and the program registry. The build-time tool vvr_shader_expand
# uses it without a GL context.
set(VVR_RENDER_SHADER_SOURCES gl/src/shader_source.cpp gl/src/programs.cpp)
add_library(vvr_render_shaders STATIC ${VVR_RENDER_SHADER_SOURCES})
target_include_directories(vvr_render_shaders PUBLIC gl/include PRIVATE gl/src)
target_link_libraries(vvr_render_shaders
    PUBLIC vvr::config
    PRIVATE vvr_shaders_embedded vvr_warnings)

# The GL layer: every other gl/src/*.cpp.
file(GLOB VVR_RENDER_GL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/gl/src/*.cpp)
list(TRANSFORM VVR_RENDER_SHADER_SOURCES PREPEND ${CMAKE_CURRENT_SOURCE_DIR}/)
list(REMOVE_ITEM VVR_RENDER_GL_SOURCES ${VVR_RENDER_SHADER_SOURCES})
add_library(vvr_render_gl STATIC ${VVR_RENDER_GL_SOURCES})
add_library(vvr::render::gl ALIAS vvr_render_gl)
target_include_directories(vvr_render_gl PUBLIC gl/include PRIVATE gl/src)
target_link_libraries(vvr_render_gl
    PUBLIC vvr_render_shaders vvr::config OpenGL::OpenGL OpenGL::EGL glm::glm ${OpenCV_LIBS}
    PRIVATE vvr_warnings spdlog::spdlog ${CMAKE_DL_LIBS})
# GL debug output (a debug context, messages through spdlog) by default in Debug and
# RelWithDebInfo builds; EglOptions::debug overrides it.
target_compile_definitions(vvr_render_gl PRIVATE
    VVR_RENDER_DEBUG_DEFAULT=$<IF:$<CONFIG:Debug,RelWithDebInfo>,1,0>)

# vvr_shader_expand OUT_DIR [SHADER_DIR]: expanded stages for glslangValidator (tests/render/gl).
add_executable(vvr_shader_expand gl/tools/shader_expand.cpp)
target_link_libraries(vvr_shader_expand PRIVATE vvr_render_shaders vvr_warnings)

# The renderers: src/*.cpp.
file(GLOB VVR_RENDER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(vvr_render STATIC ${VVR_RENDER_SOURCES})
add_library(vvr::render ALIAS vvr_render)
target_include_directories(vvr_render PUBLIC include PRIVATE src)
target_link_libraries(vvr_render
    PUBLIC vvr::render::gl vvr::pipeline::volume vvr::pipeline::illustration vvr::config
           glm::glm
    PRIVATE vvr_warnings spdlog::spdlog)
