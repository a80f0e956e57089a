# One place for the compile options every hatchd target shares.
include_guard(GLOBAL)

option(HATCH_WERROR "Treat compiler warnings as errors" ON)
set(HATCH_SANITIZE "" CACHE STRING "Build with -fsanitize=<list> (e.g. address,undefined or thread)")

# -Wnull-dereference is left out: Boost 1.74 Asio trips it at -O3 under GCC 12 (false positives).
set(HATCH_WARNINGS -Wall -Wextra -Wpedantic -Wconversion -Wsign-conversion -Wshadow
    -Wnon-virtual-dtor -Wold-style-cast -Wcast-align -Wdouble-promotion
    -Wformat=2 -Wimplicit-fallthrough)

function(hatch_set_target_defaults target)
    target_compile_features(${target} PUBLIC cxx_std_20)
    set_target_properties(${target} PROPERTIES CXX_EXTENSIONS OFF POSITION_INDEPENDENT_CODE ON)
    get_target_property(_type ${target} TYPE)
    if(NOT _type STREQUAL "INTERFACE_LIBRARY")
        target_compile_options(${target} PRIVATE ${HATCH_WARNINGS})
        if(HATCH_WERROR)
            target_compile_options(${target} PRIVATE -Werror)
        endif()
        if(_type STREQUAL "EXECUTABLE" OR _type STREQUAL "SHARED_LIBRARY")
            # Every shared-library symbol bound at start, not on its first call: a first call in
            # the scan-end path (a message formatted for the first time, say) would otherwise
            # pay the lookup inside T2. Read-only relocations come with it (Debian's bindnow).
            target_link_options(${target} PRIVATE LINKER:-z,relro LINKER:-z,now)
        endif()
        if(HATCH_SANITIZE)
            target_compile_options(${target} PRIVATE -fsanitize=${HATCH_SANITIZE}
                                                     -fno-omit-frame-pointer)
            if(HATCH_SANITIZE MATCHES thread AND CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
                # GCC 12 warns that TSan ignores Asio's atomic_thread_fence: not our code.
                target_compile_options(${target} PRIVATE -Wno-tsan)
            endif()
            target_link_options(${target} PRIVATE -fsanitize=${HATCH_SANITIZE})
        endif()
    endif()
endfunction()

# Tests: one GoogleTest executable per module. Data files are found through
# HATCH_TEST_DATA_DIR, so tests run from any working directory.
function(hatch_add_test name)
    cmake_parse_arguments(ARG "" "" "SOURCES;LIBS;PROPERTIES" ${ARGN})
    add_executable(${name} ${ARG_SOURCES})
    hatch_set_target_defaults(${name})
    target_link_libraries(${name} PRIVATE ${ARG_LIBS} GTest::gtest GTest::gmock GTest::gtest_main)
    # The test's own code at -O1 in a Release tree: the code under test is the libraries', which
    # keep -O3, and test files are most of the build (measured: 574 of 1,034 CPU-seconds, and
    # -O1 compiles them 25-30 % faster than -O3).
    target_compile_options(${name} PRIVATE $<$<CONFIG:Release>:-O1>)
    target_compile_definitions(${name} PRIVATE
        HATCH_TEST_DATA_DIR="${PROJECT_SOURCE_DIR}/tests/data"
        HATCH_BINARY_DIR="${PROJECT_BINARY_DIR}")
    gtest_discover_tests(${name} WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
        PROPERTIES ENVIRONMENT "HATCH_TEST_DATA_DIR=${PROJECT_SOURCE_DIR}/tests/data" ${ARG_PROPERTIES}
        DISCOVERY_TIMEOUT 60)
endfunction()

# Benchmarks: Google Benchmark executables, built but never run by ctest.
function(hatch_add_benchmark name)
    cmake_parse_arguments(ARG "" "" "SOURCES;LIBS;PROPERTIES" ${ARGN})
    add_executable(${name} ${ARG_SOURCES})
    hatch_set_target_defaults(${name})
    target_link_libraries(${name} PRIVATE ${ARG_LIBS} benchmark::benchmark)
endfunction()

# libFuzzer targets (clang only; a no-op under GCC). The room's sources are compiled into the
# target itself so they carry the fuzzer's coverage and the sanitizers' instrumentation.
#   hatch_add_fuzzer(NAME SOURCES fuzz.cpp room/src/a.cpp ... INCLUDES dir ... LIBS lib ...)
function(hatch_add_fuzzer name)
    if(NOT CMAKE_CXX_COMPILER_ID MATCHES Clang)
        return()
    endif()
    cmake_parse_arguments(ARG "" "" "SOURCES;INCLUDES;LIBS" ${ARGN})
    add_executable(${name} ${ARG_SOURCES})
    hatch_set_target_defaults(${name})
    target_include_directories(${name} PRIVATE ${ARG_INCLUDES})
    target_link_libraries(${name} PRIVATE ${ARG_LIBS})
    target_compile_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined -g)
    target_link_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined)
endfunction()
