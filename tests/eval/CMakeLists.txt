# hatch-eval: metrics on hand-made truth/results with known answers, and the command.
hatch_add_test(eval_test SOURCES eval_test.cpp LIBS hatch::eval)
# One executable per module: the edge-pair matcher, the readers, the metrics.
foreach(module corners input metrics)
    hatch_add_test(eval_${module}_test SOURCES ${module}_test.cpp LIBS hatch::eval)
endforeach()
target_compile_definitions(eval_test PRIVATE HATCH_EVAL_EXE="$<TARGET_FILE:hatch-eval>")
add_dependencies(eval_test hatch-eval)
hatch_add_benchmark(eval_bench SOURCES eval_bench.cpp LIBS hatch::eval)
# tools/plot-results.py: valid PNGs from a hand-made hatch-eval JSON and from
# hatch-eval's own output; skipped (77) where matplotlib is not installed.
find_package(Python3 COMPONENTS Interpreter)
if(Python3_Interpreter_FOUND)
    add_test(NAME plot_results_test
             COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/plot_results_test.py
                     ${CMAKE_SOURCE_DIR}/tools/plot-results.py $<TARGET_FILE:hatch-eval>)
    set_tests_properties(plot_results_test PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300)
endif()
