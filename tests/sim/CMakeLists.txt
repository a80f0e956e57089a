# hatch-sim physics: one executable per module, plus the scan-speed benchmark.
foreach(module scene scene_yaml world truth simulator output visibility)
    hatch_add_test(sim_${module}_test SOURCES ${module}_test.cpp LIBS hatch::sim)
endforeach()
foreach(test sim_scene_test sim_simulator_test sim_output_test)
    target_compile_definitions(${test} PRIVATE HATCH_SCENES_DIR="${PROJECT_SOURCE_DIR}/config/scenes")
endforeach()
# The binary itself: what `hatch-sim --out` does when its capture cannot be written.
target_compile_definitions(sim_output_test PRIVATE HATCH_SIM_BIN="$<TARGET_FILE:hatch-sim>")
add_dependencies(sim_output_test hatch-sim)
hatch_add_benchmark(sim_bench SOURCES sim_bench.cpp LIBS hatch::sim)
hatch_add_test(sim_capture_sink_test SOURCES capture_sink_test.cpp LIBS hatch::sim)
# live_parts.hpp is private to hatch-sim: its test reads the source folder's header.
hatch_add_test(sim_live_parts_test SOURCES live_parts_test.cpp LIBS hatch::sim hatch::m8)
target_include_directories(sim_live_parts_test PRIVATE ${PROJECT_SOURCE_DIR}/tools/hatch-sim/src)
hatch_add_test(sim_live_test SOURCES live_test.cpp LIBS hatch::sim hatch::m8 PkgConfig::MODBUS)
target_compile_definitions(sim_live_test PRIVATE HATCH_SIM_BIN="$<TARGET_FILE:hatch-sim>"
                                                 HATCHD_BIN="$<TARGET_FILE:hatchd>")
add_dependencies(sim_live_test hatch-sim hatchd)
# tools/random-suite.py: deterministic per seed, draws in their documented ranges,
# every scene and config accepted by hatch-sim and hatchd.
find_package(Python3 COMPONENTS Interpreter)
if(Python3_Interpreter_FOUND)
    add_test(NAME random_suite_test
             COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/random_suite_test.py
                     ${CMAKE_SOURCE_DIR}/tools/random-suite.py $<TARGET_FILE:hatch-sim>
                     $<TARGET_FILE:hatchd>)
    set_tests_properties(random_suite_test PROPERTIES TIMEOUT 120)
endif()
