set(VVR_TEST_LIBS vvr::config)
vvr_add_test(config_test unit config_test.cpp)
vvr_add_test(config_daemon_test unit daemon_config_test.cpp)
