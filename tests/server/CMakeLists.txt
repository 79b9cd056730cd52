# Every tests/server/*_test.cpp is one executable, labelled unit.
set(VVR_TEST_LIBS vvr::server vvr::pipeline::source)
file(GLOB tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
foreach(src ${tests})
    get_filename_component(name ${src} NAME_WE)
    vvr_add_test(server_${name} unit ${src})
endforeach()
# The store's test looks into its SQLite file; the publisher's subscribes to its broker.
target_link_libraries(server_event_store_test PRIVATE PkgConfig::SQLITE3)
target_link_libraries(server_mqtt_publisher_test PRIVATE PkgConfig::MOSQUITTO nlohmann_json::nlohmann_json)
