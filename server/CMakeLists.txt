# server: what the daemon adds on top of the pipeline and the renderer (the render thread, the
# sources' runners, libwebsockets, the embedded viewer). It wires them; they know nothing of it.
pkg_check_modules(LWS REQUIRED IMPORTED_TARGET libwebsockets>=4.1)
# The event store and MQTT publishing (README "Events: storage, API and MQTT"); GLOBAL: the
# tests look into the store's file and subscribe to the broker themselves.
pkg_check_modules(SQLITE3 REQUIRED IMPORTED_TARGET GLOBAL sqlite3>=3.35)
pkg_check_modules(MOSQUITTO REQUIRED IMPORTED_TARGET GLOBAL libmosquitto>=2.0)

# web/ (the viewer) embedded into the binary, so vvrd runs from anywhere.
file(GLOB_RECURSE VVR_WEB_FILES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/web/*.html
     ${PROJECT_SOURCE_DIR}/web/*.js ${PROJECT_SOURCE_DIR}/web/*.css ${PROJECT_SOURCE_DIR}/web/*.svg)
list(FILTER VVR_WEB_FILES EXCLUDE REGEX "/web/node_modules/")
set(web_embedded ${CMAKE_CURRENT_BINARY_DIR}/web_assets.cpp)
add_custom_command(
    OUTPUT ${web_embedded}
    COMMAND ${CMAKE_COMMAND} -DDIR=${PROJECT_SOURCE_DIR}/web
            -DPATTERNS=*.html,*.js,*.css,*.svg -DOUTPUT=${web_embedded}
            -DHEADER=web_assets.hpp -DNAMESPACE=vvr::server::detail -DTYPE=WebFile
            -DFUNCTION=web_files -P ${PROJECT_SOURCE_DIR}/cmake/embed_files.cmake
    DEPENDS ${VVR_WEB_FILES} ${PROJECT_SOURCE_DIR}/cmake/embed_files.cmake
    COMMENT "Embedding the web viewer"
    VERBATIM)

file(GLOB VVR_SERVER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(vvr_server STATIC ${VVR_SERVER_SOURCES} ${web_embedded})
add_library(vvr::server ALIAS vvr_server)
target_include_directories(vvr_server PUBLIC include PRIVATE src ${CMAKE_BINARY_DIR}/generated)
target_link_libraries(vvr_server
    PUBLIC vvr::render vvr::pipeline::volume vvr::pipeline::source vvr::pipeline::record vvr::config nlohmann_json::nlohmann_json ${OpenCV_LIBS}
    PRIVATE vvr_warnings PkgConfig::TURBOJPEG PkgConfig::LWS PkgConfig::SQLITE3 PkgConfig::MOSQUITTO
            spdlog::spdlog)
