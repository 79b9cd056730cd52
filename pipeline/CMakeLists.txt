# pipeline: everything between a video source and the bricks the renderer draws, and the
# preprocessing of scalar volumes for illustration. OpenCV and the C++ library only: no GL,
# no network. One library per concern; a part sees the headers of the parts it depends on and
# no others, so a wrong-way include fails to compile.
#
#   source        files, synthetic scenes, V4L2 and network cameras, recordings, playback control
#   flow          optical flow: Horn–Schunck, hs-pyramid, the OpenCV references, .flo files
#   analysis      per-frame fields of what is in the scene: the object field
#   volume        preprocessing, seeds, bricks and the threads that build them
#                 (its headers show source and analysis; flow stays inside it)
#   illustration  scalar volumes, curvature, the pyramid, hatching strokes
#   record        a source's encoded packets into Matroska segments, with retention

# vvr_pipeline_part(NAME [DEPENDS part...] [USES part...] [PUBLIC lib...] [PRIVATE lib...]): the
# library vvr::pipeline::NAME from NAME/src/*.cpp, its public headers in
# NAME/include/vvr/pipeline/NAME/. DEPENDS: parts its headers include (its users see them too);
# USES: parts only its sources include.
function(vvr_pipeline_part name)
    cmake_parse_arguments(PARSE_ARGV 1 arg "" "" "DEPENDS;USES;PUBLIC;PRIVATE")
    file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${name}/src/*.cpp)
    set(target vvr_pipeline_${name})
    add_library(${target} STATIC ${sources})
    add_library(vvr::pipeline::${name} ALIAS ${target})
    target_include_directories(${target} PUBLIC ${name}/include PRIVATE ${name}/src)
    list(TRANSFORM arg_DEPENDS PREPEND vvr_pipeline_)
    list(TRANSFORM arg_USES PREPEND vvr_pipeline_)
    target_link_libraries(${target}
        PUBLIC ${arg_DEPENDS} vvr::config ${OpenCV_LIBS} ${arg_PUBLIC}
        PRIVATE ${arg_USES} vvr_warnings spdlog::spdlog ${arg_PRIVATE})
endfunction()

vvr_pipeline_part(source PRIVATE PkgConfig::TURBOJPEG PkgConfig::FFMPEG nlohmann_json::nlohmann_json)
vvr_pipeline_part(flow PRIVATE Threads::Threads)  # Horn–Schunck's row threads
vvr_pipeline_part(analysis)
vvr_pipeline_part(volume DEPENDS source analysis USES flow PUBLIC Threads::Threads)
vvr_pipeline_part(illustration)
vvr_pipeline_part(record DEPENDS source PRIVATE PkgConfig::FFMPEG)
