hatch_add_test(register_map_test SOURCES register_map_test.cpp LIBS hatch::pt)
hatch_add_test(angle_track_test SOURCES angle_track_test.cpp LIBS hatch::pt)
hatch_add_test(motion_test SOURCES motion_test.cpp LIBS hatch::pt)
hatch_add_test(poller_test SOURCES poller_test.cpp LIBS hatch::pt_sim hatch::pt_modbus)
