# Pan-tilt driver (design.md "The rooms"): the pure codec and angle track, the libmodbus poller
# and commander, and the Modbus PT simulator.
add_library(hatch_pt STATIC)
target_sources(hatch_pt PRIVATE
    src/register_map.cpp
    src/angle_track.cpp
    src/motion.cpp
    src/sample_checks.cpp
)
target_include_directories(hatch_pt PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(hatch_pt PUBLIC hatch::core)
hatch_set_target_defaults(hatch_pt)
add_library(hatch::pt ALIAS hatch_pt)

# The libmodbus side: the poller thread and the commander that feeds it.
add_library(hatch_pt_modbus STATIC)
target_sources(hatch_pt_modbus PRIVATE
    src/poller.cpp
    src/commander.cpp
)
target_link_libraries(hatch_pt_modbus PUBLIC hatch::pt Threads::Threads PRIVATE PkgConfig::MODBUS)
hatch_set_target_defaults(hatch_pt_modbus)
add_library(hatch::pt_modbus ALIAS hatch_pt_modbus)

# The PT simulator: a library for tests and hatch-sim, and a small executable.
add_library(hatch_pt_sim STATIC)
target_sources(hatch_pt_sim PRIVATE
    src/pt_sim.cpp
)
target_link_libraries(hatch_pt_sim PUBLIC hatch::pt_modbus PRIVATE PkgConfig::MODBUS)
hatch_set_target_defaults(hatch_pt_sim)
add_library(hatch::pt_sim ALIAS hatch_pt_sim)

add_executable(pt-sim src/pt_sim_main.cpp)
target_link_libraries(pt-sim PRIVATE hatch::pt_sim)
hatch_set_target_defaults(pt-sim)
