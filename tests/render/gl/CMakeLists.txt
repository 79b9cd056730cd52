# GL layer tests: every tests/render/gl/*_test.cpp is one executable, linked against
# vvr::render::gl alone, labelled unit unless it needs a GL context (listed below: label gpu; on
# a machine without a GPU they run on Mesa's llvmpipe). gl_test_support.hpp is also the
# renderer tests' (tests/render/).
set(VVR_TEST_LIBS vvr::render::gl spdlog::spdlog)
vvr_add_tests(render GPU egl_context_test gl_test program_test)

# glslangValidator on every stage after #include expansion: vvr_shader_expand writes the
# expanded stages (fixture setup), then one test per stage file of shaders/ and one for the
# registered programs with their defines. Include-only files are checked through their stages.
find_program(GLSLANG_VALIDATOR glslangValidator REQUIRED)
set(expanded ${CMAKE_CURRENT_BINARY_DIR}/expanded_shaders)
add_test(NAME render_shaders_expand COMMAND vvr_shader_expand ${expanded})
set_tests_properties(render_shaders_expand PROPERTIES
    FIXTURES_SETUP render_expanded_shaders LABELS unit)
foreach(file ${VVR_SHADER_FILES})
    if(file MATCHES "\\.(vert|frag|comp)\\.glsl$")
        add_test(NAME render_glslang.${file} COMMAND ${GLSLANG_VALIDATOR} ${expanded}/${file})
        set_tests_properties(render_glslang.${file} PROPERTIES
            FIXTURES_REQUIRED render_expanded_shaders LABELS unit)
    endif()
endforeach()
add_test(NAME render_glslang.programs
    COMMAND ${CMAKE_COMMAND} -DVALIDATOR=${GLSLANG_VALIDATOR} -DDIR=${expanded}/programs
            -P ${CMAKE_CURRENT_SOURCE_DIR}/glslang_dir.cmake)
set_tests_properties(render_glslang.programs PROPERTIES
    FIXTURES_REQUIRED render_expanded_shaders LABELS unit)
