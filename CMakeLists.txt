cmake_minimum_required(VERSION 3.25)

project(vvr
    VERSION 0.1.0
    DESCRIPTION "Video visualization service: horseshoe space-time volumes of surveillance video"
    LANGUAGES CXX)

option(VVR_BUILD_TESTS "Build the tests" ON)
option(VVR_BUILD_BENCH "Build the benchmarks" ON)
option(VVR_WERROR "Treat compiler warnings as errors" OFF)
option(VVR_BUILD_FUZZ "Build the libFuzzer targets (clang; the fuzz preset)" OFF)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
    set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

# Repeated builds (several build trees, CI re-runs) compile once: ccache when
# present, with paths relative to the source tree so that trees share hits.
find_program(VVR_CCACHE ccache)
if(VVR_CCACHE AND NOT CMAKE_CXX_COMPILER_LAUNCHER)
    set(CMAKE_CXX_COMPILER_LAUNCHER
        ${CMAKE_COMMAND} -E env CCACHE_BASEDIR=${CMAKE_SOURCE_DIR} CCACHE_NOHASHDIR=1 ${VVR_CCACHE})
endif()

find_package(Threads REQUIRED)
find_package(OpenCV 4.6 REQUIRED COMPONENTS core imgproc imgcodecs video videoio)
find_package(nlohmann_json 3.11 REQUIRED)
find_package(spdlog REQUIRED)
find_package(CLI11 REQUIRED)
find_package(OpenGL REQUIRED COMPONENTS OpenGL EGL)
find_package(glm REQUIRED)
find_package(PkgConfig REQUIRED)
# JPEG: the pipeline decodes MJPEG cameras, the server encodes its images.
pkg_check_modules(TURBOJPEG REQUIRED IMPORTED_TARGET GLOBAL libturbojpeg)
# Network cameras: FFmpeg's demuxers and decoders, used directly.
pkg_check_modules(FFMPEG REQUIRED IMPORTED_TARGET GLOBAL libavformat libavcodec libavutil libswscale)

# Warnings for our own targets only.
add_library(vvr_warnings INTERFACE)
target_compile_options(vvr_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor)
if(VVR_WERROR)
    target_compile_options(vvr_warnings INTERFACE -Werror)
endif()

configure_file(cmake/version.hpp.in ${CMAKE_BINARY_DIR}/generated/vvr/version.hpp @ONLY)

add_subdirectory(config)
add_subdirectory(pipeline)
add_subdirectory(shaders)
add_subdirectory(render)
add_subdirectory(server)
add_subdirectory(apps/vvr)
add_subdirectory(apps/vvrd)

if(VVR_BUILD_TESTS)
    enable_testing()
    find_package(GTest REQUIRED)
    add_subdirectory(tests)
elseif(VVR_BUILD_BENCH)
    add_subdirectory(tests/v4l2fake)  # the fake camera alone, for the capture benchmark
endif()

if(VVR_BUILD_BENCH)
    find_package(benchmark REQUIRED)
    add_subdirectory(bench)
endif()

if(VVR_BUILD_FUZZ)
    add_subdirectory(tests/fuzz)
endif()
