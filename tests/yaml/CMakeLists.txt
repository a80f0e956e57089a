# The shared YAML rules (src/yaml): one executable per module.
hatch_add_test(strict_yaml_test SOURCES strict_yaml_test.cpp LIBS hatch::yaml)
