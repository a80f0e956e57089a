hatch_add_test(register_map_test SOURCES register_map_test.cpp LIBS hatch::pt)
