# Every tests/pipeline/<part>/*_test.cpp is one executable, pipeline_<name>, labelled unit and
# linked with its part alone; a test that drives its part through another names that one here.
set(extra_libs_estimator_test vvr::pipeline::source)  # synthetic scenes with true flow
set(extra_libs_playback_test vvr::pipeline::volume)   # playback drives a pipeline
set(extra_libs_background_scenes_test vvr::pipeline::source)  # scenes with true masks
set(extra_libs_gaussian_mixture_test vvr::pipeline::source)   # scenes to compare with MOG2
set(extra_libs_event_scenes_test vvr::pipeline::source spdlog::spdlog)  # scenes with true events
foreach(part source flow analysis volume illustration)
    set(VVR_TEST_LIBS vvr::pipeline::${part})
    vvr_add_tests(pipeline DIR ${part} EXCLUDE v4l2_test network_test)
endforeach()

# The camera tests run the production V4L2 code against the fake driver (tests/v4l2fake): the
# test re-executes itself with the fake preloaded (see its main()).
add_executable(pipeline_v4l2_test source/v4l2_test.cpp)
target_link_libraries(pipeline_v4l2_test PRIVATE GTest::gtest vvr::pipeline::volume fake_camera
                                                 vvr_warnings)
gtest_discover_tests(pipeline_v4l2_test PROPERTIES LABELS unit DISCOVERY_TIMEOUT 60)

# Network cameras against real servers on loopback (GStreamer's RTSP server, an MJPEG server).
set(VVR_TEST_LIBS vvr::pipeline::source)
vvr_add_test(pipeline_network_test integration source/network_test.cpp)
# Recording a network camera's packets (the RTSP server again).
set(VVR_TEST_LIBS vvr::pipeline::record vvr::pipeline::source)
vvr_add_test(pipeline_recorder_test integration record/recorder_test.cpp)
