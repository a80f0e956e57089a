hatch_add_test(transform_test SOURCES transform_test.cpp LIBS hatch::core)
