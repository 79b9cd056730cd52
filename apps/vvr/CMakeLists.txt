# vvr: the offline command-line tool.
# main.cpp wires the commands (commands.hpp) to the command line; the commands share
# command_support.hpp and never depend on main.
add_executable(vvr main.cpp command_support.cpp process_command.cpp flow_command.cpp
                   render_command.cpp devices_command.cpp illustrate_command.cpp
                   probe_command.cpp)
target_link_libraries(vvr PRIVATE
    vvr::render vvr::pipeline::source vvr::pipeline::flow vvr::pipeline::volume
    vvr::pipeline::illustration vvr::config CLI11::CLI11 spdlog::spdlog nlohmann_json::nlohmann_json
    vvr_warnings)
