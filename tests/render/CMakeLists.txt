# render tests, in two folders like the code: gl/ the GL layer's (vvr::render::gl), this folder
# the renderers'. Every tests/render/*_test.cpp is one executable, labelled unit unless it needs
# a GL context (listed below: label gpu; on a machine without a GPU they run on Mesa's llvmpipe).
# The ones with a context share gl/gl_test_support.hpp.
add_subdirectory(gl)

set(VVR_TEST_LIBS vvr::render spdlog::spdlog)
set(gpu_tests brick_ring_test volume_renderer_test illustration_renderer_test)
file(GLOB tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
foreach(src ${tests})
    get_filename_component(name ${src} NAME_WE)
    if(name IN_LIST gpu_tests)
        vvr_add_test(render_${name} gpu ${src})
    else()
        vvr_add_test(render_${name} unit ${src})
    endif()
endforeach()
