# The web room's tests (src/daemon/web/README.md): one executable per module, the servers on
# loopback only, real clients (Python's http.client, curl, Prometheus, headless Chromium).
find_package(Python3 COMPONENTS Interpreter)
hatch_add_test(http_server_test SOURCES http_server_test.cpp LIBS hatch::web)
target_compile_definitions(http_server_test PRIVATE
    HATCH_WEB_TEST_DIR="${CMAKE_CURRENT_SOURCE_DIR}" PYTHON3="${Python3_EXECUTABLE}")
hatch_add_test(cycle_history_test SOURCES cycle_history_test.cpp LIBS hatch::web)
hatch_add_test(metrics_test SOURCES metrics_test.cpp LIBS hatch::web)
hatch_add_test(scan_view_test SOURCES scan_view_test.cpp LIBS hatch::web hatch::eval PNG::PNG)
hatch_add_test(png_encode_test SOURCES png_encode_test.cpp LIBS hatch::web PNG::PNG)
hatch_add_test(record_flows_test SOURCES record_flows_test.cpp LIBS hatch::web)
# Writes a few hundred MB of captures into the temporary folder, and mounts a tmpfs as root.
hatch_add_test(record_ring_test SOURCES record_ring_test.cpp
    LIBS hatch::web hatch::daemon_lib hatch::sim)
target_compile_definitions(record_ring_test PRIVATE
    HATCH_SCENES_DIR="${PROJECT_SOURCE_DIR}/config/scenes")
# Serves a simulated scene's cycles with the page (the browser and Prometheus tests).
add_executable(web_harness web_harness.cpp)
target_link_libraries(web_harness PRIVATE hatch::web hatch::daemon_lib hatch::sim)
hatch_set_target_defaults(web_harness)
if(Python3_Interpreter_FOUND)
    # Debian's python3-selenium is for Debian's python3: these run under /usr/bin/python3 when
    # it is there. Both skip (77) when their packages are missing.
    find_program(HATCH_DEBIAN_PYTHON3 python3 PATHS /usr/bin NO_DEFAULT_PATH)
    if(NOT HATCH_DEBIAN_PYTHON3)
        set(HATCH_DEBIAN_PYTHON3 ${Python3_EXECUTABLE})
    endif()
    foreach(scene ship-s3-empty railcar-s1-empty)
        add_test(NAME web_browser_${scene}
            COMMAND ${HATCH_DEBIAN_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/browser_test.py
                --harness $<TARGET_FILE:web_harness>
                --static ${PROJECT_SOURCE_DIR}/src/daemon/web/static
                --scene ${PROJECT_SOURCE_DIR}/config/scenes/${scene}.yaml
                --screenshot ${PROJECT_BINARY_DIR}/web/${scene}.png)
        set_tests_properties(web_browser_${scene} PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 180)
    endforeach()
    # The same page as hatchd itself serves it: `hatchd replay --serve` on a simulated capture.
    add_test(NAME web_browser_replay_serve
        COMMAND ${HATCH_DEBIAN_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/browser_test.py
            --hatchd $<TARGET_FILE:hatchd> --hatch-sim $<TARGET_FILE:hatch-sim>
            --scene ${PROJECT_SOURCE_DIR}/config/scenes/railcar-s1-empty.yaml
            --screenshot ${PROJECT_BINARY_DIR}/web/replay-serve.png)
    set_tests_properties(web_browser_replay_serve PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 240)
    add_test(NAME web_prometheus
        COMMAND ${HATCH_DEBIAN_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/prometheus_test.py
            --harness $<TARGET_FILE:web_harness>
            --static ${PROJECT_SOURCE_DIR}/src/daemon/web/static
            --scene ${PROJECT_SOURCE_DIR}/config/scenes/railcar-s1-empty.yaml)
    set_tests_properties(web_prometheus PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 180)
endif()
