# v4l2fake: a V4L2 capture driver in user space (libv4l2fake.so, loaded with LD_PRELOAD), for the
# camera tests (tests/pipeline/source/v4l2_test.cpp), the daemon's and the capture benchmark.
# Symbols stay inside the library: only the interposed C calls are exported.
add_library(v4l2fake SHARED v4l2fake.cpp)
target_link_libraries(v4l2fake PRIVATE vvr::pipeline::source PkgConfig::TURBOJPEG ${CMAKE_DL_LIBS}
                      Threads::Threads vvr_warnings)
set_target_properties(v4l2fake PROPERTIES CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)
target_link_options(v4l2fake PRIVATE -Wl,-Bsymbolic -Wl,--exclude-libs,ALL)


# fake_camera: for the executables that use the fake, its set-up (fake_camera.hpp) and the
# library's path (VVR_V4L2FAKE_LIB); the fake is built before them.
add_library(fake_camera INTERFACE)
target_include_directories(fake_camera INTERFACE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(fake_camera INTERFACE VVR_V4L2FAKE_LIB="$<TARGET_FILE:v4l2fake>")
add_dependencies(fake_camera v4l2fake)
