include(GoogleTest)

# vvr_add_test(NAME LABEL source...): one GoogleTest executable, its tests
# discovered by CTest and labelled (unit, integration, browser, gpu).
function(vvr_add_test name label)
    add_executable(${name} ${ARGN})
    target_link_libraries(${name} PRIVATE GTest::gtest GTest::gtest_main vvr_warnings ${VVR_TEST_LIBS})
    target_compile_definitions(${name} PRIVATE
        VVR_BINARY_DIR="${CMAKE_BINARY_DIR}"
        VVR_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
    gtest_discover_tests(${name} PROPERTIES LABELS ${label} DISCOVERY_TIMEOUT 60)
endfunction()

add_subdirectory(config)
add_subdirectory(v4l2fake)
add_subdirectory(pipeline)
add_subdirectory(render)
add_subdirectory(server)
add_subdirectory(e2e)
add_subdirectory(browser)
