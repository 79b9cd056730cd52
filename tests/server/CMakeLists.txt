# Every tests/server/*_test.cpp is one executable, labelled unit.
set(VVR_TEST_LIBS vvr::server vvr::pipeline::source)
file(GLOB tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
foreach(src ${tests})
    get_filename_component(name ${src} NAME_WE)
    vvr_add_test(server_${name} unit ${src})
endforeach()
