# M8 driver tests: one executable per module, plus the corpus generator and benchmarks.
foreach(module codec encoder points framer tracking stream csv device_info)
    hatch_add_test(m8_${module}_test SOURCES ${module}_test.cpp LIBS hatch::m8)
endforeach()
hatch_add_test(m8_net_test SOURCES net_test.cpp LIBS hatch::m8_net)

# Writes tests/data/m8/malformed/ (run once by hand; the files are committed).
add_executable(m8_make_malformed make_malformed.cpp)
hatch_set_target_defaults(m8_make_malformed)
target_link_libraries(m8_make_malformed PRIVATE hatch::m8)

if(HATCH_BUILD_BENCHMARKS)
    hatch_add_benchmark(m8_bench SOURCES m8_bench.cpp LIBS hatch::m8)
endif()

# libFuzzer target for framer + codec: clang only (tests/fuzz/m8_fuzz.cpp). The driver sources
# are compiled into it so that libFuzzer sees their coverage.
set(_m8_src ${PROJECT_SOURCE_DIR}/drivers/m8/src)
hatch_add_fuzzer(m8_fuzz
    SOURCES ${PROJECT_SOURCE_DIR}/tests/fuzz/m8_fuzz.cpp ${_m8_src}/codec.cpp ${_m8_src}/framer.cpp
            ${_m8_src}/points.cpp ${_m8_src}/tracking.cpp ${_m8_src}/device_info.cpp
    INCLUDES ${PROJECT_SOURCE_DIR}/drivers/m8/include
    LIBS hatch::core)

target_compile_options(m8_net_test PRIVATE -Wno-null-dereference)  # Boost 1.74 Asio, see drivers/m8
