hatch_add_test(sweep_segmenter_test SOURCES sweep_segmenter_test.cpp LIBS hatch::daemon_lib)
hatch_add_test(cycle_json_test SOURCES cycle_json_test.cpp LIBS hatch::daemon_lib)
hatch_add_test(config_test SOURCES config_test.cpp LIBS hatch::daemon_lib)
hatch_add_test(scan_engine_test SOURCES scan_engine_test.cpp LIBS hatch::daemon_lib)
