# render tests, in two folders like the code: gl/ the GL layer's (vvr::render::gl), this folder
# the renderers'. Every tests/render/*_test.cpp is one executable, labelled unit unless it needs
# a GL context (listed below: label gpu; on a machine without a GPU they run on Mesa's llvmpipe).
# The ones with a context share gl/gl_test_support.hpp.
add_subdirectory(gl)

set(VVR_TEST_LIBS vvr::render spdlog::spdlog)
vvr_add_tests(render GPU brick_ring_test volume_renderer_test illustration_renderer_test)
