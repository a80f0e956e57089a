# The daemon's own logic, as a library so the tests (and the replay tool) reuse it.
add_library(hatch_daemon_lib STATIC)
target_sources(hatch_daemon_lib PRIVATE
    config.cpp
    cycle_json.cpp
    platform_track.cpp
    scan_engine.cpp
    sweep_segmenter.cpp
    yaml_reader.cpp
)
target_include_directories(hatch_daemon_lib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(hatch_daemon_lib PUBLIC hatch::core hatch::m8 hatch::m8_net hatch::pt hatch::pt_modbus
    nlohmann_json::nlohmann_json yaml-cpp)
hatch_set_target_defaults(hatch_daemon_lib)
add_library(hatch::daemon_lib ALIAS hatch_daemon_lib)

target_sources(hatch_daemon_lib PRIVATE replay.cpp)
target_link_libraries(hatch_daemon_lib PUBLIC hatch::capture)

add_executable(hatchd main.cpp)
target_link_libraries(hatchd PRIVATE hatch::daemon_lib CLI11::CLI11 spdlog::spdlog)
hatch_set_target_defaults(hatchd)
install(TARGETS hatchd RUNTIME DESTINATION bin)

target_sources(hatch_daemon_lib PRIVATE json_server.cpp)
target_sources(hatch_daemon_lib PRIVATE json_request.cpp)
target_link_libraries(hatch_daemon_lib PUBLIC Boost::headers Threads::Threads)

target_sources(hatch_daemon_lib PRIVATE debug_images.cpp)
target_link_libraries(hatch_daemon_lib PUBLIC PNG::PNG)

# systemd notify (READY, STATUS, WATCHDOG, STOPPING) through libsystemd.
target_sources(hatch_daemon_lib PRIVATE notify.cpp)
target_link_libraries(hatch_daemon_lib PUBLIC PkgConfig::SYSTEMD)

# The live graph (hatchd run / record): scan controller, recorder, the loop's wiring.
target_sources(hatch_daemon_lib PRIVATE scan_controller.cpp record.cpp live.cpp)
target_link_libraries(hatch_daemon_lib PUBLIC spdlog::spdlog)

# The page, /metrics and the black-box ring (src/daemon/web) wired into run and replay. hatch_web
# depends on core, capture and pt only, never on this library.
target_sources(hatch_daemon_lib PRIVATE web_wiring.cpp)
target_link_libraries(hatch_daemon_lib PUBLIC hatch::web)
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

# PT latency self-calibration (hatchd calibrate): replays a bidirectional capture at trial latencies.
target_sources(hatch_daemon_lib PRIVATE calibrate.cpp)

# The tracked hatch and the full-hatch fit as JSON (issue 5).
target_sources(hatch_daemon_lib PRIVATE track_json.cpp)

# The PLC's Modbus/TCP register block (docs/plc.md): the pure map, and the server thread.
target_sources(hatch_daemon_lib PRIVATE plc_registers.cpp plc_modbus.cpp)
target_link_libraries(hatch_daemon_lib PRIVATE PkgConfig::MODBUS)
