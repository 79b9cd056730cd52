# libFuzzer targets (README "Fuzzing"), built by the fuzz preset: clang, ASan + UBSan, the
# libraries instrumented for coverage (-fsanitize=fuzzer-no-link in the preset's flags) and
# each fuzzer linked with libFuzzer's main. `vvr_fuzz` builds them all and only the libraries
# they need; tests/fuzz/run.sh runs them (make fuzz).
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "VVR_BUILD_FUZZ needs clang and libFuzzer: configure with --preset fuzz")
endif()

add_custom_target(vvr_fuzz)

# vvr_add_fuzzer(NAME source... LIBS lib...): the executable fuzz_NAME.
function(vvr_add_fuzzer name)
    cmake_parse_arguments(PARSE_ARGV 1 arg "" "" "SOURCES;LIBS")
    add_executable(fuzz_${name} ${arg_SOURCES})
    target_link_libraries(fuzz_${name} PRIVATE vvr_warnings ${arg_LIBS})
    target_compile_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
    target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
    add_dependencies(vvr_fuzz fuzz_${name})
endfunction()

vvr_add_fuzzer(config SOURCES config_fuzzer.cpp LIBS vvr::config)

# The control messages are pure (JSON in, structs and reply texts out): their one source file
# is compiled in, instead of vvr_server, which would bring the renderer, GL and libwebsockets.
vvr_add_fuzzer(control
    SOURCES control_fuzzer.cpp ${PROJECT_SOURCE_DIR}/server/src/control.cpp
    LIBS vvr::config)
target_include_directories(fuzz_control PRIVATE ${PROJECT_SOURCE_DIR}/server/include)

# The request checks (Host, Origin, path, tokens) are pure functions of the request head too.
vvr_add_fuzzer(request
    SOURCES request_fuzzer.cpp ${PROJECT_SOURCE_DIR}/server/src/request_rules.cpp
    LIBS vvr::config)
target_include_directories(fuzz_request PRIVATE ${PROJECT_SOURCE_DIR}/server/include)

# The pipeline's readers alone, for the same reason, and because its Horn–Schunck kernels are
# written for g++ (per-function vector widths and inline-asm operand sizes clang rejects).
add_library(vvr_fuzz_pipeline STATIC
    ${PROJECT_SOURCE_DIR}/pipeline/flow/src/flow_io.cpp
    ${PROJECT_SOURCE_DIR}/pipeline/source/src/v4l2_device.cpp)
target_include_directories(vvr_fuzz_pipeline PUBLIC
    ${PROJECT_SOURCE_DIR}/pipeline/flow/include ${PROJECT_SOURCE_DIR}/pipeline/source/include)
target_link_libraries(vvr_fuzz_pipeline
    PUBLIC vvr::config ${OpenCV_LIBS}
    PRIVATE vvr_warnings PkgConfig::TURBOJPEG)

vvr_add_fuzzer(flo SOURCES flo_fuzzer.cpp LIBS vvr_fuzz_pipeline)
vvr_add_fuzzer(mjpeg SOURCES mjpeg_fuzzer.cpp LIBS vvr_fuzz_pipeline)
