# hatch-sim: the scene simulator. The physics library and a first `hatch-sim` command;
# the capture, hatchd.yaml and --live plug the M8 encoder, the pcap writer and the PT simulator
# into it later, as SimSinks.
add_library(hatch_sim STATIC)
target_sources(hatch_sim PRIVATE
    src/scene.cpp
    src/scene_yaml.cpp
    src/world.cpp
    src/truth.cpp
    src/simulator.cpp
    src/output.cpp
    src/visibility.cpp
)
target_include_directories(hatch_sim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(hatch_sim
    PUBLIC hatch::core Eigen3::Eigen nlohmann_json::nlohmann_json
    PRIVATE hatch::yaml yaml-cpp)
hatch_set_target_defaults(hatch_sim)
add_library(hatch::sim ALIAS hatch_sim)

# The command. Today: truth.json (+ points.csv); the capture and hatchd.yaml come with the encoders.
add_executable(hatch-sim src/main.cpp)
target_link_libraries(hatch-sim PRIVATE hatch::sim CLI11::CLI11)
hatch_set_target_defaults(hatch-sim)

# The capture output (M8 encoder, capture writer, PT register map) as one more SimSink.
target_sources(hatch_sim PRIVATE src/capture_sink.cpp)
target_link_libraries(hatch_sim PUBLIC hatch::m8 hatch::capture hatch::pt)
# The hatchd.yaml beside the capture is written with hatchd's own key table (tools depend on the
# daemon, never the other way): hatch-sim needs the daemon room.
target_link_libraries(hatch_sim PRIVATE hatch::daemon_config)

# hatch-sim --live: the M8 TCP/UDP server, deviceInfo HTTP and the PT simulator (Modbus/TCP or
# RTU on a pty), in real time (live.hpp).
target_sources(hatch_sim PRIVATE src/live.cpp src/live_parts.cpp)
target_link_libraries(hatch_sim PUBLIC hatch::pt_sim Threads::Threads)
