# Capture room tests: one executable per module.
# libpcap only to check the reader against it (the project reads captures with its own parser).
pkg_check_modules(PCAP REQUIRED IMPORTED_TARGET libpcap>=1.10)
hatch_add_test(file_reader_test SOURCES file_reader_test.cpp LIBS hatch::capture PkgConfig::PCAP)
hatch_add_test(packet_decode_test SOURCES packet_decode_test.cpp LIBS hatch::capture)
hatch_add_test(ipv4_defrag_test SOURCES ipv4_defrag_test.cpp LIBS hatch::capture)
hatch_add_test(tcp_reassembly_test SOURCES tcp_reassembly_test.cpp LIBS hatch::capture)
hatch_add_test(modbus_tcp_test SOURCES modbus_tcp_test.cpp LIBS hatch::capture)
hatch_add_test(capture_replay_test SOURCES capture_replay_test.cpp LIBS hatch::capture)
hatch_add_test(capture_writer_test SOURCES capture_writer_test.cpp LIBS hatch::capture)
hatch_add_test(pt_record_test SOURCES pt_record_test.cpp LIBS hatch::capture)

if(HATCH_BUILD_BENCHMARKS)
    hatch_add_benchmark(capture_bench SOURCES capture_bench.cpp LIBS hatch::capture)
endif()

# libFuzzer target: a clang build dir only, e.g.
#   CC=clang CXX=clang++ cmake -S . -B build-capture-fuzz -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo
#   cmake --build build-capture-fuzz --target capture_fuzz
#   cp -r tests/fuzz/capture_corpus /tmp/corpus   # two seeds: a pcap and a pcapng writer image
#   build-capture-fuzz/tests/capture/capture_fuzz -max_total_time=60 /tmp/corpus
# The capture sources are compiled into the target itself so they carry the coverage and
# sanitizer instrumentation.
file(GLOB _capture_sources ${PROJECT_SOURCE_DIR}/drivers/capture/src/*.cpp)
hatch_add_fuzzer(capture_fuzz
    SOURCES ${PROJECT_SOURCE_DIR}/tests/fuzz/capture_fuzz.cpp ${_capture_sources}
    INCLUDES ${PROJECT_SOURCE_DIR}/drivers/capture/include
    LIBS hatch::core)
