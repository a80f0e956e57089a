# Pan-tilt driver (design.md "The rooms"): the pure codec and angle track, the libmodbus poller
# and commander, and the Modbus PT simulator.
add_library(hatch_pt STATIC)
target_sources(hatch_pt PRIVATE
    src/register_map.cpp
    src/angle_track.cpp
    src/motion.cpp
)
target_include_directories(hatch_pt PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(hatch_pt PUBLIC hatch::core)
hatch_set_target_defaults(hatch_pt)
add_library(hatch::pt ALIAS hatch_pt)
