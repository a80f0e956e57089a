# hatch-sim: the scene simulator. The library casts every beam of every firing against a scene
# (world, visibility, simulator) and hands what a real M8 and PT would send to its sinks: the
# truth, the capture (M8 encoder, capture writer, PT register map), the hatchd.yaml beside it, and
# --live (the M8 TCP/UDP server, deviceInfo HTTP and the PT simulator, in real time).
add_library(hatch_sim STATIC)
target_sources(hatch_sim PRIVATE
    src/scene.cpp
    src/scene_yaml.cpp
    src/world.cpp
    src/truth.cpp
    src/simulator.cpp
    src/output.cpp
    src/visibility.cpp
    src/capture_sink.cpp
    src/live.cpp
    src/live_parts.cpp
)
target_include_directories(hatch_sim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
# The hatchd.yaml beside the capture is written with hatchd's own key table (tools depend on the
# daemon, never the other way): hatch-sim needs the daemon's config room.
target_link_libraries(hatch_sim
    PUBLIC hatch::core hatch::m8 hatch::capture hatch::pt hatch::pt_sim Eigen3::Eigen
           nlohmann_json::nlohmann_json Threads::Threads
    PRIVATE hatch::yaml hatch::daemon_config yaml-cpp)
hatch_set_target_defaults(hatch_sim)
add_library(hatch::sim ALIAS hatch_sim)

add_executable(hatch-sim src/main.cpp)
target_link_libraries(hatch-sim PRIVATE hatch::sim CLI11::CLI11)
hatch_set_target_defaults(hatch-sim)
