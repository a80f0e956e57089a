# Pan-tilt driver: the pure register-map codec and angle track, and the libmodbus poller and
# commander. The PT simulator, a test tool, lives in tools/pt-sim.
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
