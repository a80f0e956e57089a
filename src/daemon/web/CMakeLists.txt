# The commissioning page and its neighbours (README.md in this folder): the HTTP server, the
# scan view, the Prometheus text, the cycle history and the black-box recording ring. No part of
# the daemon's own library: the daemon links this one and wires it (README.md, "Wiring").
add_library(hatch_web STATIC)
target_sources(hatch_web PRIVATE
    http_server.cpp
    metrics.cpp
    png_encode.cpp
    scan_view.cpp
    record_flows.cpp
    record_ring.cpp
    cycle_history.cpp
)
target_include_directories(hatch_web PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(hatch_web PUBLIC hatch::core nlohmann_json::nlohmann_json Boost::headers
    Threads::Threads hatch::capture hatch::pt PRIVATE PNG::PNG)
hatch_set_target_defaults(hatch_web)
add_library(hatch::web ALIAS hatch_web)

# The page's files, installed beside the daemon (http.static_dir names the folder).
install(DIRECTORY static/ DESTINATION share/hatchd/web)
