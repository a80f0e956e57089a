# One folder per room; each holds <module>_test.cpp files (one executable each) and, where the
# room has hot paths, <module>_bench.cpp files (Google Benchmark, never run by ctest).
foreach(room core m8 pt capture daemon sim eval yaml web)
    add_subdirectory(${room})
endforeach()

# Every tracked C++ file is as clang-format writes it (the style rule from the first day).
add_test(NAME check_format COMMAND ${PROJECT_SOURCE_DIR}/tools/check-format.sh)
set_tests_properties(check_format PROPERTIES SKIP_RETURN_CODE 77)

# Every config key the docs name exists (tools/check-doc-keys.py).
find_package(Python3 COMPONENTS Interpreter)
if(Python3_Interpreter_FOUND)
    add_test(NAME check_doc_keys
             COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/tools/check-doc-keys.py
                     $<TARGET_FILE:hatchd>
             WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
endif()
