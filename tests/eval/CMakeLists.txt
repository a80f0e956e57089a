# hatch-eval (issue 3): metrics on hand-made truth/results with known answers, and the command.
hatch_add_test(eval_test SOURCES eval_test.cpp LIBS hatch::eval)
target_compile_definitions(eval_test PRIVATE HATCH_EVAL_EXE="$<TARGET_FILE:hatch-eval>")
add_dependencies(eval_test hatch-eval)
hatch_add_benchmark(eval_bench SOURCES eval_bench.cpp LIBS hatch::eval)
