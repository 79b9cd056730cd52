set(VVR_TEST_LIBS vvr::config)
vvr_add_test(config_test unit config_test.cpp)
