# vvr_bench: Google Benchmark executable. Benchmarks are named
# <area>/<method>/<W>x<H> so runs compare with --benchmark_filter.
file(GLOB VVR_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(vvr_bench ${VVR_BENCH_SOURCES})
target_link_libraries(vvr_bench PRIVATE vvr::pipeline vvr::render benchmark::benchmark benchmark::benchmark_main vvr_warnings)
