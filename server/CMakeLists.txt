# server: what the daemon adds on top of the pipeline and the renderer. It
# wires them; they know nothing of it.
find_package(PkgConfig REQUIRED)
pkg_check_modules(TURBOJPEG REQUIRED IMPORTED_TARGET libturbojpeg)

file(GLOB VVR_SERVER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(vvr_server STATIC ${VVR_SERVER_SOURCES})
add_library(vvr::server ALIAS vvr_server)
target_include_directories(vvr_server PUBLIC include PRIVATE src)
target_link_libraries(vvr_server
    PUBLIC vvr::config ${OpenCV_LIBS}
    PRIVATE vvr_warnings PkgConfig::TURBOJPEG)
