include(GoogleTest)

# vvr_add_test(NAME LABEL source...): one GoogleTest executable, its tests
# discovered by CTest and labelled (unit, integration, browser, gpu).
function(vvr_add_test name label)
    add_executable(${name} ${ARGN})
    target_link_libraries(${name} PRIVATE GTest::gtest GTest::gtest_main vvr_warnings ${VVR_TEST_LIBS})
    # Helpers more than one folder's tests use (tests/common).
    target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_FUNCTION_LIST_DIR}/common)
    target_compile_definitions(${name} PRIVATE
        VVR_BINARY_DIR="${CMAKE_BINARY_DIR}"
        VVR_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
    # VVR_TEST_SERIAL set: its tests run alone (they bound how long the daemon takes).
    set(serial)
    if(VVR_TEST_SERIAL)
        set(serial RUN_SERIAL TRUE)
    endif()
    gtest_discover_tests(${name} PROPERTIES LABELS ${label} ${serial} DISCOVERY_TIMEOUT 60)
endfunction()

# vvr_add_tests(PREFIX [DIR dir] [GPU name...] [EXCLUDE name...]): every *_test.cpp of the
# calling folder (or its subfolder DIR) but those EXCLUDEd is one test executable
# PREFIX_<name>, linked with ${VVR_TEST_LIBS} and ${extra_libs_<name>}, labelled gpu if named
# in GPU (it needs a GL context; without a GPU it runs on Mesa's llvmpipe), else unit.
function(vvr_add_tests prefix)
    cmake_parse_arguments(PARSE_ARGV 1 arg "" "DIR" "GPU;EXCLUDE")
    file(GLOB tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${arg_DIR}/*_test.cpp)
    set(folder_libs ${VVR_TEST_LIBS})
    foreach(src ${tests})
        get_filename_component(name ${src} NAME_WE)
        if(name IN_LIST arg_EXCLUDE)
            continue()
        endif()
        set(label unit)
        if(name IN_LIST arg_GPU)
            set(label gpu)
        endif()
        set(VVR_TEST_LIBS ${folder_libs} ${extra_libs_${name}})
        vvr_add_test(${prefix}_${name} ${label} ${src})
    endforeach()
endfunction()

add_subdirectory(config)
add_subdirectory(v4l2fake)
add_subdirectory(pipeline)
add_subdirectory(render)
add_subdirectory(server)
add_subdirectory(e2e)
add_subdirectory(browser)
