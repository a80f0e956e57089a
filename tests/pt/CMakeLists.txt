hatch_add_test(register_map_test SOURCES register_map_test.cpp LIBS hatch::pt)
hatch_add_test(angle_track_test SOURCES angle_track_test.cpp LIBS hatch::pt)
hatch_add_test(motion_test SOURCES motion_test.cpp LIBS hatch::pt)
hatch_add_test(sample_checks_test SOURCES sample_checks_test.cpp LIBS hatch::pt)
hatch_add_test(poller_test SOURCES poller_test.cpp LIBS hatch::pt_sim hatch::pt_modbus)
add_dependencies(poller_test pt-sim)  # PollerLink tests start the pt-sim binary
hatch_add_test(commander_test SOURCES commander_test.cpp LIBS hatch::pt_modbus)
hatch_add_benchmark(pt_bench SOURCES pt_bench.cpp LIBS hatch::pt)
hatch_add_benchmark(poller_bench SOURCES poller_bench.cpp LIBS hatch::pt_sim hatch::pt_modbus)

# libFuzzer target for the pure codec + track (tests/fuzz/pt_fuzz.cpp): clang only.
set(_pt_src ${PROJECT_SOURCE_DIR}/drivers/pt/src)
hatch_add_fuzzer(pt_fuzz
    SOURCES ${PROJECT_SOURCE_DIR}/tests/fuzz/pt_fuzz.cpp ${_pt_src}/register_map.cpp
            ${_pt_src}/angle_track.cpp
    INCLUDES ${PROJECT_SOURCE_DIR}/drivers/pt/include
    LIBS hatch::core)
hatch_add_test(pt_sim_test SOURCES pt_sim_test.cpp LIBS hatch::pt_sim)
