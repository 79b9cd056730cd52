# End-to-end tests run the built executables as a user would. Cameras: the fake V4L2 driver,
# preloaded into the executables under test (fake_camera).
set(VVR_TEST_LIBS vvr::pipeline::source nlohmann_json::nlohmann_json fake_camera)
vvr_add_test(e2e_vvr_cli integration vvr_cli_test.cpp)
target_compile_definitions(e2e_vvr_cli PRIVATE VVR_EXE="$<TARGET_FILE:vvr>")
add_dependencies(e2e_vvr_cli vvr)

# vvrd_test(NAME SOURCE [SERIAL]): a test that runs the daemon (vvrd_fixture.hpp). SERIAL:
# its tests bound how long the daemon takes (to stop, to answer), so they run alone rather
# than beside other tests on a two-core machine.
function(vvrd_test name source)
    cmake_parse_arguments(PARSE_ARGV 2 arg "SERIAL" "" "")
    set(VVR_TEST_SERIAL ${arg_SERIAL})
    vvr_add_test(${name} integration ${source})
    target_link_libraries(${name} PRIVATE ${OpenCV_LIBS})
    target_compile_definitions(${name} PRIVATE VVRD_EXE="$<TARGET_FILE:vvrd>")
    add_dependencies(${name} vvrd)
endfunction()

vvrd_test(e2e_vvrd vvrd_test.cpp)
# The daemon on a LAN: hosts, origins, roles and limits.
vvrd_test(e2e_vvrd_access vvrd_access_test.cpp)
# Faults that stay inside their source, stops that never wait, seeks while paused.
vvrd_test(e2e_vvrd_faults vvrd_faults_test.cpp SERIAL)
# Image rates per client, alone and beside others.
vvrd_test(e2e_vvrd_rates vvrd_rates_test.cpp SERIAL)
# Several sources in one daemon, each rendered as if alone.
vvrd_test(e2e_vvrd_sources vvrd_sources_test.cpp)
# Events over MQTT to a real broker on loopback (tests/common/mqtt_broker.hpp).
vvrd_test(e2e_vvrd_mqtt vvrd_mqtt_test.cpp)
target_link_libraries(e2e_vvrd_mqtt PRIVATE PkgConfig::MOSQUITTO)
# Network cameras: GStreamer's RTSP server and another daemon's MJPEG stream on loopback.
vvrd_test(e2e_vvrd_network vvrd_network_test.cpp)
# Recordings: an RTSP camera recorded, listed, exported, and cut by SIGKILL.
vvrd_test(e2e_vvrd_recordings vvrd_recordings_test.cpp)
target_compile_definitions(e2e_vvrd_recordings PRIVATE VVR_EXE="$<TARGET_FILE:vvr>")
add_dependencies(e2e_vvrd_recordings vvr)
