# Every tests/pipeline/<part>/*_test.cpp is one executable, pipeline_<name>, labelled unit and
# linked with its part alone; a test that drives its part through another names that one here.
set(extra_libs_estimator_test vvr::pipeline::source)  # synthetic scenes with true flow
set(extra_libs_playback_test vvr::pipeline::volume)   # playback drives a pipeline
foreach(part source flow analysis volume illustration)
    file(GLOB tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${part}/*_test.cpp)
    list(FILTER tests EXCLUDE REGEX "/v4l2_test\\.cpp$")
    foreach(src ${tests})
        get_filename_component(name ${src} NAME_WE)
        set(VVR_TEST_LIBS vvr::pipeline::${part} ${extra_libs_${name}})
        vvr_add_test(pipeline_${name} unit ${src})
    endforeach()
endforeach()

# The camera tests run the production V4L2 code against the fake driver (tests/v4l2fake): the
# test re-executes itself with the fake preloaded (see its main()).
add_executable(pipeline_v4l2_test source/v4l2_test.cpp)
target_link_libraries(pipeline_v4l2_test PRIVATE GTest::gtest vvr::pipeline::volume fake_camera
                                                 vvr_warnings)
gtest_discover_tests(pipeline_v4l2_test PROPERTIES LABELS unit DISCOVERY_TIMEOUT 60)
