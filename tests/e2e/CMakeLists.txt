# End-to-end tests run the built executables as a user would. Cameras: the fake V4L2 driver,
# preloaded into the executables under test (fake_camera).
set(VVR_TEST_LIBS vvr::pipeline::source nlohmann_json::nlohmann_json fake_camera)
vvr_add_test(e2e_vvr_cli integration vvr_cli_test.cpp)
target_compile_definitions(e2e_vvr_cli PRIVATE VVR_EXE="$<TARGET_FILE:vvr>")
add_dependencies(e2e_vvr_cli vvr)

vvr_add_test(e2e_vvrd integration vvrd_test.cpp)
target_link_libraries(e2e_vvrd PRIVATE ${OpenCV_LIBS})
target_compile_definitions(e2e_vvrd PRIVATE VVRD_EXE="$<TARGET_FILE:vvrd>")
add_dependencies(e2e_vvrd vvrd)

# The daemon on a LAN: hosts, origins, roles and limits.
vvr_add_test(e2e_vvrd_access integration vvrd_access_test.cpp)
target_link_libraries(e2e_vvrd_access PRIVATE ${OpenCV_LIBS})
target_compile_definitions(e2e_vvrd_access PRIVATE VVRD_EXE="$<TARGET_FILE:vvrd>")
add_dependencies(e2e_vvrd_access vvrd)

# Faults that stay inside their source, stops that never wait, seeks while paused.
vvr_add_test(e2e_vvrd_faults integration vvrd_faults_test.cpp)
target_link_libraries(e2e_vvrd_faults PRIVATE ${OpenCV_LIBS})
target_compile_definitions(e2e_vvrd_faults PRIVATE VVRD_EXE="$<TARGET_FILE:vvrd>")
add_dependencies(e2e_vvrd_faults vvrd)

# Several sources in one daemon, each rendered as if alone.
vvr_add_test(e2e_vvrd_sources integration vvrd_sources_test.cpp)
target_link_libraries(e2e_vvrd_sources PRIVATE ${OpenCV_LIBS})
target_compile_definitions(e2e_vvrd_sources PRIVATE VVRD_EXE="$<TARGET_FILE:vvrd>")
add_dependencies(e2e_vvrd_sources vvrd)
