# The web room's tests (src/daemon/web/README.md): one executable per module, the servers on
if(NOT TARGET hatch::web)
    return()
endif()
# loopback only, real clients (Python's http.client, curl, Prometheus, headless Chromium).
find_package(Python3 COMPONENTS Interpreter)
hatch_add_test(http_server_test SOURCES http_server_test.cpp LIBS hatch::web)
target_compile_definitions(http_server_test PRIVATE
    HATCH_WEB_TEST_DIR="${CMAKE_CURRENT_SOURCE_DIR}" PYTHON3="${Python3_EXECUTABLE}")
hatch_add_test(metrics_test SOURCES metrics_test.cpp LIBS hatch::web)
hatch_add_test(scan_view_test SOURCES scan_view_test.cpp LIBS hatch::web PNG::PNG)
if(TARGET hatch::sim)
    # Writes a few hundred MB of captures into the temporary folder, and mounts a tmpfs as root.
    hatch_add_test(record_ring_test SOURCES record_ring_test.cpp
        LIBS hatch::web hatch::daemon_lib hatch::sim)
    target_compile_definitions(record_ring_test PRIVATE
        HATCH_SCENES_DIR="${PROJECT_SOURCE_DIR}/config/scenes")
endif()
