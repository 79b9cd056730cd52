# vvrd: the daemon (server/ does the work).
add_executable(vvrd main.cpp)
target_link_libraries(vvrd PRIVATE vvr::server CLI11::CLI11 spdlog::spdlog vvr_warnings)
target_include_directories(vvrd PRIVATE ${CMAKE_BINARY_DIR}/generated)
