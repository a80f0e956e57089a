# The config's keys (config_schema.hpp) and the strict reader under them: a library of its own,
# so that hatch-sim writes its hatchd.yaml with the same table hatchd reads it with. It uses the
# daemon's config structs (headers) and the core and driver libraries; nothing of the daemon's
# own logic.
add_library(hatch_daemon_config STATIC
    config_schema.cpp
    yaml_reader.cpp
)
add_library(hatch::daemon_config ALIAS hatch_daemon_config)
target_include_directories(hatch_daemon_config PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(hatch_daemon_config
    PUBLIC hatch::core hatch::m8 hatch::m8_net hatch::pt hatch::capture hatch::web hatch::yaml
           nlohmann_json::nlohmann_json yaml-cpp Boost::headers)
hatch_set_target_defaults(hatch_daemon_config)

# The daemon's own logic, as a library so the tests (and the replay tool) reuse it; `hatchd` is
# its thin main.
add_library(hatch_daemon_lib STATIC
    # config, the engine and its JSON
    config.cpp
    sweep_segmenter.cpp
    scan_engine.cpp
    engine_config.cpp
    platform_track.cpp
    cycle_json.cpp
    track_json.cpp
    debug_images.cpp
    # replay and calibrate (replays a bidirectional capture at trial latencies; the mount from
    # sweeps over a level surface)
    replay.cpp
    calibrate.cpp
    calibrate_mount.cpp
    # the live graph (hatchd run / record): the loop's wiring, its control commands, its health
    # warnings, scan controller, recorder, systemd notify
    live.cpp
    control_handlers.cpp
    status_json.cpp
    health_monitor.cpp
    scan_controller.cpp
    record.cpp
    notify.cpp
    # the JSON socket and the PLC's Modbus/TCP register block (docs/plc.md)
    json_server.cpp
    json_commands.cpp
    json_request.cpp
    plc_registers.cpp
    plc_control.cpp
    plc_modbus.cpp
    # the page, /metrics and the black-box ring (src/daemon/web) wired into run and replay
    web_wiring.cpp
)
add_library(hatch::daemon_lib ALIAS hatch_daemon_lib)
target_include_directories(hatch_daemon_lib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
# PUBLIC: what the daemon's headers include (config.hpp names every module's config; asio in the
# servers' and the loop's headers). hatch_web depends on core, capture and pt only, never on this
# library. PRIVATE: what only the sources use (a static library still passes them to the link).
target_link_libraries(hatch_daemon_lib
    PUBLIC hatch::daemon_config hatch::core hatch::m8 hatch::m8_net hatch::pt hatch::pt_modbus hatch::capture
           hatch::web nlohmann_json::nlohmann_json yaml-cpp Boost::headers Threads::Threads
    PRIVATE hatch::yaml spdlog::spdlog PNG::PNG PkgConfig::SYSTEMD PkgConfig::MODBUS)
hatch_set_target_defaults(hatch_daemon_lib)
# A daemon run from its build tree finds the page in the source tree (config.cpp
# DefaultStaticDir); an installed one finds <prefix>/share/hatchd/web beside its binary first.
set_source_files_properties(config.cpp PROPERTIES COMPILE_DEFINITIONS
    HATCH_WEB_SOURCE_DIR="${PROJECT_SOURCE_DIR}/src/daemon/web/static")

# `hatchd --version`, `status` and /metrics: the version and the commit built (written at build
# time by version.cmake, so the commit is never the one of the last configure).
set(_hatch_version_cpp ${CMAKE_CURRENT_BINARY_DIR}/version_info.cpp)
add_custom_target(hatch_version_info
    COMMAND ${CMAKE_COMMAND} -DOUT=${_hatch_version_cpp} -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
            -DVERSION=${PROJECT_VERSION} -DBUILD_TYPE=${CMAKE_BUILD_TYPE}
            -P ${CMAKE_CURRENT_SOURCE_DIR}/version.cmake
    BYPRODUCTS ${_hatch_version_cpp}
    COMMENT "hatchd version info"
    VERBATIM)
target_sources(hatch_daemon_lib PRIVATE ${_hatch_version_cpp})
add_dependencies(hatch_daemon_lib hatch_version_info)

add_executable(hatchd main.cpp)
target_link_libraries(hatchd PRIVATE hatch::daemon_lib CLI11::CLI11 spdlog::spdlog)
hatch_set_target_defaults(hatchd)
install(TARGETS hatchd RUNTIME DESTINATION bin)
