# Capture I/O: pcap/pcapng reading and writing, IPv4 defragmentation, TCP stream
# reassembly, Modbus/TCP matching. The file formats are parsed here, not through libpcap
# (file_reader.hpp says why), so the library itself needs only the core.
add_library(hatch_capture STATIC)
target_sources(hatch_capture PRIVATE
    src/capture_replay.cpp
    src/capture_writer.cpp
    src/file_reader.cpp
    src/ipv4_defrag.cpp
    src/modbus_tcp.cpp
    src/packet_decode.cpp
    src/pt_record.cpp
    src/tcp_reassembly.cpp
)
target_include_directories(hatch_capture PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(hatch_capture PUBLIC hatch::core)
hatch_set_target_defaults(hatch_capture)
add_library(hatch::capture ALIAS hatch_capture)
