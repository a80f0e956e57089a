# The PT simulator: a Modbus server (TCP on loopback, or RTU on a tty or pty) with trapezoidal
# axes and fault injection, for the tests, hatch-sim --live and people at a shell. A library
# (hatch::pt_sim) and the `pt-sim` executable.
add_library(hatch_pt_sim STATIC)
target_sources(hatch_pt_sim PRIVATE src/pt_sim.cpp)
target_include_directories(hatch_pt_sim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(hatch_pt_sim PUBLIC hatch::pt_modbus PRIVATE PkgConfig::MODBUS)
hatch_set_target_defaults(hatch_pt_sim)
add_library(hatch::pt_sim ALIAS hatch_pt_sim)

add_executable(pt-sim src/main.cpp)
target_link_libraries(pt-sim PRIVATE hatch::pt_sim)
hatch_set_target_defaults(pt-sim)
