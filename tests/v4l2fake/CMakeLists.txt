# v4l2fake: a V4L2 capture driver in user space (libv4l2fake.so, loaded with LD_PRELOAD), and the
# capture tests that run the production V4L2 code against it. Symbols stay inside the library:
# only the interposed C calls are exported.
add_library(v4l2fake SHARED v4l2fake.cpp)
target_link_libraries(v4l2fake PRIVATE vvr::pipeline PkgConfig::TURBOJPEG ${CMAKE_DL_LIBS}
                      Threads::Threads vvr_warnings)
set_target_properties(v4l2fake PROPERTIES CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)
target_link_options(v4l2fake PRIVATE -Wl,-Bsymbolic -Wl,--exclude-libs,ALL)

if(VVR_BUILD_TESTS)
    # The test re-executes itself with the fake preloaded (see its main()).
    add_executable(pipeline_v4l2_test v4l2_test.cpp)
    target_link_libraries(pipeline_v4l2_test PRIVATE GTest::gtest vvr::pipeline vvr_warnings)
    target_compile_definitions(pipeline_v4l2_test
                               PRIVATE VVR_V4L2FAKE_LIB="$<TARGET_FILE:v4l2fake>")
    add_dependencies(pipeline_v4l2_test v4l2fake)
    gtest_discover_tests(pipeline_v4l2_test PROPERTIES LABELS unit DISCOVERY_TIMEOUT 60)
endif()
