hatch_add_test(sweep_segmenter_test SOURCES sweep_segmenter_test.cpp LIBS hatch::daemon_lib)
hatch_add_test(cycle_json_test SOURCES cycle_json_test.cpp LIBS hatch::daemon_lib)
hatch_add_test(config_test SOURCES config_test.cpp LIBS hatch::daemon_lib)
hatch_add_test(config_schema_test SOURCES config_schema_test.cpp LIBS hatch::daemon_lib)
hatch_add_test(engine_config_test SOURCES engine_config_test.cpp LIBS hatch::daemon_lib)
hatch_add_test(yaml_reader_test SOURCES yaml_reader_test.cpp LIBS hatch::daemon_lib)
hatch_add_test(scan_engine_test SOURCES scan_engine_test.cpp LIBS hatch::daemon_lib)
hatch_add_test(platform_track_test SOURCES platform_track_test.cpp LIBS hatch::daemon_lib)
hatch_add_test(replay_test SOURCES replay_test.cpp LIBS hatch::daemon_lib)
add_dependencies(replay_test hatchd)
hatch_add_test(json_server_test SOURCES json_server_test.cpp LIBS hatch::daemon_lib)
hatch_add_test(json_request_test SOURCES json_request_test.cpp LIBS hatch::daemon_lib)
hatch_add_test(json_commands_test SOURCES json_commands_test.cpp LIBS hatch::daemon_lib)
hatch_add_test(status_json_test SOURCES status_json_test.cpp LIBS hatch::daemon_lib)
hatch_add_test(plc_control_test SOURCES plc_control_test.cpp LIBS hatch::daemon_lib)
hatch_add_test(control_handlers_test SOURCES control_handlers_test.cpp LIBS hatch::daemon_lib)
# health_monitor.hpp logs through spdlog, which the daemon's library links privately; the test
# also installs its own logger.
hatch_add_test(health_monitor_test SOURCES health_monitor_test.cpp
    LIBS hatch::daemon_lib spdlog::spdlog)
add_dependencies(json_server_test hatchctl)
# Corners against truth through hatch-eval's matcher (truth_match.hpp), here and in every test
# that includes live_harness.hpp.
hatch_add_test(sim_replay_test SOURCES sim_replay_test.cpp
    LIBS hatch::daemon_lib hatch::sim hatch::eval)

# libFuzzer targets for the JSON socket (clang only): the pure request parser
# (tests/fuzz/json_request_fuzz.cpp) and a real JsonServer over loopback
# (tests/fuzz/json_server_fuzz.cpp), both seeded from tests/fuzz/json_corpus/.
hatch_add_fuzzer(json_request_fuzz
    SOURCES ${PROJECT_SOURCE_DIR}/tests/fuzz/json_request_fuzz.cpp
            ${PROJECT_SOURCE_DIR}/src/daemon/json_request.cpp
    INCLUDES ${PROJECT_SOURCE_DIR}/src/daemon
    LIBS nlohmann_json::nlohmann_json)
hatch_add_fuzzer(json_server_fuzz
    SOURCES ${PROJECT_SOURCE_DIR}/tests/fuzz/json_server_fuzz.cpp
            ${PROJECT_SOURCE_DIR}/src/daemon/json_server.cpp
            ${PROJECT_SOURCE_DIR}/src/daemon/json_commands.cpp
            ${PROJECT_SOURCE_DIR}/src/daemon/json_request.cpp
    # Only the headers of config.hpp's includes: nothing of those libraries is linked in.
    INCLUDES ${PROJECT_SOURCE_DIR}/src/daemon
             $<TARGET_PROPERTY:hatch::m8_net,INTERFACE_INCLUDE_DIRECTORIES>
             $<TARGET_PROPERTY:hatch::pt_modbus,INTERFACE_INCLUDE_DIRECTORIES>
             $<TARGET_PROPERTY:hatch::core,INTERFACE_INCLUDE_DIRECTORIES>
             $<TARGET_PROPERTY:hatch::capture,INTERFACE_INCLUDE_DIRECTORIES>
             $<TARGET_PROPERTY:hatch::web,INTERFACE_INCLUDE_DIRECTORIES>
    LIBS Eigen3::Eigen nlohmann_json::nlohmann_json Boost::headers Threads::Threads)

# libFuzzer target for config loading (clang only): tests/fuzz/config_fuzz.cpp, seeds in
# tests/fuzz/config_corpus/.
hatch_add_fuzzer(config_fuzz
    SOURCES ${PROJECT_SOURCE_DIR}/tests/fuzz/config_fuzz.cpp
            ${PROJECT_SOURCE_DIR}/src/daemon/config.cpp
            ${PROJECT_SOURCE_DIR}/src/daemon/config_schema.cpp
            ${PROJECT_SOURCE_DIR}/src/daemon/yaml_reader.cpp
            ${PROJECT_SOURCE_DIR}/src/yaml/strict_yaml.cpp
            ${PROJECT_SOURCE_DIR}/src/daemon/sweep_segmenter.cpp
    INCLUDES ${PROJECT_SOURCE_DIR}/src/daemon ${PROJECT_SOURCE_DIR}/src/yaml
    # What else config.cpp calls (the loss policy's Validate, in scan_engine.cpp) comes from the
    # daemon's library; the fuzzed code is the five sources above (config_schema.cpp: the key
    # table every key is read through).
    LIBS hatch::core hatch::m8 hatch::m8_net hatch::pt hatch::pt_modbus yaml-cpp hatch::daemon_lib)

# systemd notify against a real AF_UNIX datagram socket (NOTIFY_SOCKET), and the unit checks
# (systemd-analyze verify + security score; skipped when systemd-analyze is missing).
hatch_add_test(notify_test SOURCES notify_test.cpp LIBS hatch::daemon_lib)
add_dependencies(notify_test hatchd)  # HatchdRunSaysReadyPingsAndStopsOnSigterm
add_test(NAME check_unit
    COMMAND ${PROJECT_SOURCE_DIR}/tools/check-unit.sh --hatchd $<TARGET_FILE:hatchd> 2.0)
set_tests_properties(check_unit PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 120)
# The .deb from this build dir: binaries, the unit as in systemd/, the conffile, Depends.
add_test(NAME check_package
    COMMAND ${PROJECT_SOURCE_DIR}/tools/check-unit.sh --package ${PROJECT_BINARY_DIR})
set_tests_properties(check_package PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300)
if(HATCH_BUILD_BENCHMARKS)
    hatch_add_benchmark(notify_bench SOURCES notify_bench.cpp LIBS hatch::daemon_lib)
    # box_traffic.hpp checks its packets with gtest's EXPECT: gtest without its main.
    hatch_add_benchmark(scan_engine_bench SOURCES scan_engine_bench.cpp
        LIBS hatch::daemon_lib GTest::gtest)
endif()

# PT latency calibration on a generated bidirectional rail-car capture.
hatch_add_test(calibrate_test SOURCES calibrate_test.cpp
    LIBS hatch::daemon_lib hatch::sim hatch::eval)
target_compile_definitions(calibrate_test PRIVATE HATCH_SCENES_DIR="${PROJECT_SOURCE_DIR}/config/scenes")
# The mount from the level ground around generated rail cars whose config's mount is wrong.
hatch_add_test(calibrate_mount_test SOURCES calibrate_mount_test.cpp
    LIBS hatch::daemon_lib hatch::sim hatch::eval)
target_compile_definitions(calibrate_mount_test PRIVATE
    HATCH_SCENES_DIR="${PROJECT_SOURCE_DIR}/config/scenes")
hatch_add_test(track_json_test SOURCES track_json_test.cpp LIBS hatch::daemon_lib hatch::eval)
hatch_add_test(scan_controller_test SOURCES scan_controller_test.cpp LIBS hatch::daemon_lib)
# `hatchd record`'s file read back through replay's own reader; the debug images decoded with
# libpng (the daemon's library links it privately, so the test names it itself).
hatch_add_test(record_test SOURCES record_test.cpp LIBS hatch::daemon_lib)
hatch_add_test(debug_images_test SOURCES debug_images_test.cpp LIBS hatch::daemon_lib PNG::PNG)
# Real time on both sides: never beside another test on a 2-core machine. Label `realtime`: CI
# runs these beside the ASan build at nice 19, which gets only what they leave (run-ci-extras.sh).
hatch_add_test(live_test SOURCES live_test.cpp
    LIBS hatch::daemon_lib hatch::sim hatch::eval spdlog::spdlog
    PROPERTIES RUN_SERIAL TRUE LABELS realtime)
target_compile_definitions(live_test PRIVATE
    HATCH_SCENES_DIR="${PROJECT_SOURCE_DIR}/config/scenes" HATCHD_BINARY="$<TARGET_FILE:hatchd>")
add_dependencies(live_test hatchd)

# A short soak through the live path (the two-hour run is in docs/soak.md):
# tools/soak.py runs hatch-sim --live and `hatchd run` for 100 s with a fault every 30 s and
# checks RSS and fds flat, no seq gap, every cycle found or (near a fault) not found with its
# reason, never wrong. Serial: it is a real-time run. PT gaps up to 300 ms are bridged, as in the
# live tests: the test VM stalls threads for 50-100 ms at times (docs/soak.md).
find_package(Python3 COMPONENTS Interpreter)
if(Python3_Interpreter_FOUND)
    add_test(NAME soak_short
             COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/tools/soak.py
                     --build-dir ${PROJECT_BINARY_DIR} --duration-s 100 --warmup-s 30
                     --fault-every-s 30 --pt-max-gap-ms 300 --max-incomplete 1 --check)
    set_tests_properties(soak_short PROPERTIES RUN_SERIAL TRUE TIMEOUT 400 LABELS "soak;realtime")
endif()

# The binary's exit codes and signals as systemd sees them (config and usage errors 1, run-time
# failures 2, SIGHUP never kills), and the unit's RestartPreventExitStatus matching them.
hatch_add_test(hatchd_cli_test SOURCES hatchd_cli_test.cpp)
target_compile_definitions(hatchd_cli_test PRIVATE
    HATCHD_BINARY="$<TARGET_FILE:hatchd>" HATCH_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    HATCH_VERSION="${PROJECT_VERSION}")
add_dependencies(hatchd_cli_test hatchd)

# The PLC's Modbus/TCP register block against pymodbus (tests/daemon/plc_client.py) and mbpoll.
hatch_add_test(plc_registers_test SOURCES plc_registers_test.cpp LIBS hatch::daemon_lib)
target_compile_definitions(plc_registers_test PRIVATE HATCH_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
hatch_add_test(plc_modbus_test SOURCES plc_modbus_test.cpp LIBS hatch::daemon_lib)
target_compile_definitions(plc_modbus_test PRIVATE HATCH_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# Real time against hatch-sim, like live_test: never beside another test.
hatch_add_test(plc_live_test SOURCES plc_live_test.cpp
    LIBS hatch::daemon_lib hatch::sim hatch::eval PkgConfig::MODBUS
    PROPERTIES RUN_SERIAL TRUE LABELS realtime)
target_compile_definitions(plc_live_test PRIVATE
    HATCH_SCENES_DIR="${PROJECT_SOURCE_DIR}/config/scenes"
    HATCH_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# docs/json-schema/ against real cycle objects (hatch-sim, then hatchd replay) and every reply a
# real JsonServer gives.
hatch_add_test(json_schema_test SOURCES json_schema_test.cpp LIBS hatch::daemon_lib)
target_compile_definitions(json_schema_test PRIVATE
    HATCHD_BINARY="$<TARGET_FILE:hatchd>" HATCH_SIM_BINARY="$<TARGET_FILE:hatch-sim>"
    HATCH_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(json_schema_test hatchd hatch-sim)

# The package carries the PLC's contract: the JSON Schemas and the Modbus gateway example, where
# docs/plc.md and tools/hatchctl/README.md say (an install into a scratch prefix, as CPack's).
add_test(NAME install_ships_the_plc_contract
    COMMAND sh -c "d=$(mktemp -d) && cmake --install '${PROJECT_BINARY_DIR}' --prefix \"$d/usr\" >/dev/null && \
for f in json-schema/request.schema.json json-schema/reply.schema.json json-schema/cycle.schema.json \
plc.md json-protocol.md examples/plc-gateway.py; do test -f \"$d/usr/share/doc/hatchd/$f\" || { echo \"missing $f\"; rc=1; }; done; \
test -x \"$d/usr/share/doc/hatchd/examples/plc-gateway.py\" || rc=1; rm -rf \"$d\"; exit \${rc:-0}")

# The page, /metrics and the recording ring wired into the service (web_wiring.cpp): a live run
# against hatch-sim in real time, so never beside another test.
hatch_add_test(web_wiring_test SOURCES web_wiring_test.cpp
    LIBS hatch::daemon_lib hatch::sim hatch::eval PROPERTIES RUN_SERIAL TRUE LABELS realtime)
target_compile_definitions(web_wiring_test PRIVATE
    HATCH_SCENES_DIR="${PROJECT_SOURCE_DIR}/config/scenes")
