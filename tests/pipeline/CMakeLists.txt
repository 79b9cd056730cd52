# Every tests/pipeline/*_test.cpp is one executable, labelled unit.
set(VVR_TEST_LIBS vvr::pipeline)
file(GLOB tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
foreach(src ${tests})
    get_filename_component(name ${src} NAME_WE)
    vvr_add_test(pipeline_${name} unit ${src})
endforeach()
