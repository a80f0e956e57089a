# hatch-sim: the scene simulator (issue 10). The physics library first; the `hatch-sim` command
# (capture + truth.json + hatchd.yaml, and --live) plugs the M8 encoder, the pcap writer and the
# PT simulator into it later.
add_library(hatch_sim STATIC)
target_sources(hatch_sim PRIVATE
    src/scene.cpp
    src/scene_yaml.cpp
    src/world.cpp
    src/truth.cpp
    src/simulator.cpp
)
target_include_directories(hatch_sim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(hatch_sim
    PUBLIC hatch::core Eigen3::Eigen nlohmann_json::nlohmann_json
    PRIVATE yaml-cpp)
hatch_set_target_defaults(hatch_sim)
add_library(hatch::sim ALIAS hatch_sim)
