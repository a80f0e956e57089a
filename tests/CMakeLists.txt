# One folder per room; each holds <module>_test.cpp files (one executable each) and, where the
# room has hot paths, <module>_bench.cpp files (Google Benchmark, never run by ctest).
foreach(room core m8 pt capture daemon sim eval integration)
    if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${room}/CMakeLists.txt)
        add_subdirectory(${room})
    endif()
endforeach()
