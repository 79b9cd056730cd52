# pipeline: sources, filters, optical flow, seeds, bricks and the threads that
# run them. OpenCV and the C++ library only: no GL, no network.
file(GLOB VVR_PIPELINE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(vvr_pipeline STATIC ${VVR_PIPELINE_SOURCES})
add_library(vvr::pipeline ALIAS vvr_pipeline)
target_include_directories(vvr_pipeline PUBLIC include PRIVATE src)
target_link_libraries(vvr_pipeline
    PUBLIC vvr::config ${OpenCV_LIBS} Threads::Threads
    PRIVATE vvr_warnings spdlog::spdlog PkgConfig::TURBOJPEG)
