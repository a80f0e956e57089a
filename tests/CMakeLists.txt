# One folder per room; each holds <module>_test.cpp files (one executable each) and, where the
# room has hot paths, <module>_bench.cpp files (Google Benchmark, never run by ctest).
foreach(room core m8 pt capture daemon sim eval)
    hatch_room_enabled(${room} _on)
    if(_on)
        add_subdirectory(${room})
    endif()
endforeach()
# The YAML rules the daemon and hatch-sim share: built with every room, like their library.
add_subdirectory(yaml)
# The page's tests: with the daemon (the web room has no switch of its own).
hatch_room_enabled(daemon _on)
if(_on)
    add_subdirectory(web)
endif()

# Every tracked C++ file is as clang-format writes it (the style rule from the first day).
add_test(NAME check_format COMMAND ${PROJECT_SOURCE_DIR}/tools/check-format.sh)
set_tests_properties(check_format PROPERTIES SKIP_RETURN_CODE 77)

# Every config key the docs name exists (tools/check-doc-keys.py).
if(TARGET hatchd)
    find_package(Python3 COMPONENTS Interpreter)
    if(Python3_Interpreter_FOUND)
        add_test(NAME check_doc_keys
                 COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/tools/check-doc-keys.py
                         $<TARGET_FILE:hatchd>
                 WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
    endif()
endif()
