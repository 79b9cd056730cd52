# config: validated settings structs and their JSON loader. The lowest layer:
# everything else may depend on it, it depends on nothing of ours.
add_library(vvr_config STATIC
    src/config.cpp
    src/daemon.cpp
    src/json_reader.cpp
)
add_library(vvr::config ALIAS vvr_config)
target_include_directories(vvr_config PUBLIC include ${CMAKE_BINARY_DIR}/generated)
target_link_libraries(vvr_config
    PUBLIC nlohmann_json::nlohmann_json
    PRIVATE vvr_warnings)
