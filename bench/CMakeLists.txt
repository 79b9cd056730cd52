# vvr_bench: Google Benchmark executable. Benchmarks are named
# <area>/<method>/<W>x<H> so runs compare with --benchmark_filter. What benchmarks share is in
# common/ (bench_support.hpp).
file(GLOB VVR_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(vvr_bench ${VVR_BENCH_SOURCES})
target_include_directories(vvr_bench PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/common)
target_link_libraries(vvr_bench PRIVATE
    vvr::pipeline::flow vvr::pipeline::volume vvr::pipeline::illustration vvr::render
    benchmark::benchmark benchmark::benchmark_main vvr_warnings)

# vvrd_bench VVRD [SECONDS]: the daemon end to end (latency, images/s, CPU with 1 and 20 clients).
add_executable(vvrd_bench service/vvrd_bench.cpp)
target_include_directories(vvrd_bench PRIVATE ${PROJECT_SOURCE_DIR}/tests/e2e
                                              ${PROJECT_SOURCE_DIR}/tests/common)
target_compile_definitions(vvrd_bench PRIVATE VVR_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_link_libraries(vvrd_bench PRIVATE vvr::pipeline::source nlohmann_json::nlohmann_json
                                         Threads::Threads vvr_warnings)
add_dependencies(vvrd_bench vvrd)

# vvrd_capacity VVRD: memory per source, and how many sources run in real time (watched or not).
add_executable(vvrd_capacity service/vvrd_capacity.cpp)
target_include_directories(vvrd_capacity PRIVATE ${PROJECT_SOURCE_DIR}/tests/e2e)
target_link_libraries(vvrd_capacity PRIVATE nlohmann_json::nlohmann_json Threads::Threads vvr_warnings)
add_dependencies(vvrd_capacity vvrd)

# vvrd_soak VVRD [SECONDS] [--sources N] [--ws N] [--mjpeg N]: the daemon for minutes under
# churning WebSocket and MJPEG clients (RSS trend, images/s per client, replies, errors, CPU).
add_executable(vvrd_soak service/vvrd_soak.cpp)
target_include_directories(vvrd_soak PRIVATE ${PROJECT_SOURCE_DIR}/tests/e2e)
target_link_libraries(vvrd_soak PRIVATE nlohmann_json::nlohmann_json Threads::Threads vvr_warnings)
add_dependencies(vvrd_soak vvrd)

# illustration_bench: SPEC §4 on a 256³ volume (preprocessing, strokes, rendering on EGL).
add_executable(illustration_bench illustration/illustration_bench.cpp)
target_include_directories(illustration_bench PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/common)
target_link_libraries(illustration_bench PRIVATE vvr::pipeline::illustration vvr::render
                                                 benchmark::benchmark vvr_warnings)

# capture_bench: camera capture latency and CPU per frame against the fake V4L2 driver (tests/).
if(TARGET v4l2fake)
    add_executable(capture_bench capture/capture_bench.cpp)
    target_link_libraries(capture_bench PRIVATE vvr::pipeline::source fake_camera benchmark::benchmark
                                                PkgConfig::FFMPEG vvr_warnings)
    # The RTSP server of the network camera tests (tests/common).
    target_include_directories(capture_bench PRIVATE ${PROJECT_SOURCE_DIR}/tests/common)
    target_compile_definitions(capture_bench PRIVATE VVR_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()
