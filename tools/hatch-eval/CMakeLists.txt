# hatch-eval: the paper's §6.3 metrics (ASH, MSH, HSTD, PSTD) and ours (corner error, detection
# rate, T2) for hatchd results against hatch-sim truth. Pure library + thin command.
add_library(hatch_eval STATIC)
target_sources(hatch_eval PRIVATE
    src/corners.cpp
    src/input.cpp
    src/metrics.cpp
    src/report.cpp
    src/targets.cpp
    src/suite.cpp
    src/suite_report.cpp
)
target_include_directories(hatch_eval PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(hatch_eval PUBLIC nlohmann_json::nlohmann_json)
hatch_set_target_defaults(hatch_eval)
add_library(hatch::eval ALIAS hatch_eval)

add_executable(hatch-eval src/main.cpp)
target_link_libraries(hatch-eval PRIVATE hatch::eval CLI11::CLI11)
hatch_set_target_defaults(hatch-eval)
