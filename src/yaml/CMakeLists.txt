# The strict YAML rules (strict_yaml.hpp) that hatchd's config and hatch-sim's scenes are both
# read by. yaml-cpp only: no part of the core, which stays free of I/O and YAML.
add_library(hatch_yaml STATIC strict_yaml.cpp)
target_include_directories(hatch_yaml PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
# PUBLIC: the header takes YAML::Node.
target_link_libraries(hatch_yaml PUBLIC yaml-cpp)
hatch_set_target_defaults(hatch_yaml)
add_library(hatch::yaml ALIAS hatch_yaml)
