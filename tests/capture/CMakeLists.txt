# Capture room tests (issue 6): one executable per module.
hatch_add_test(file_reader_test SOURCES file_reader_test.cpp LIBS hatch::capture PkgConfig::PCAP)
hatch_add_test(packet_decode_test SOURCES packet_decode_test.cpp LIBS hatch::capture)
hatch_add_test(ipv4_defrag_test SOURCES ipv4_defrag_test.cpp LIBS hatch::capture)
hatch_add_test(tcp_reassembly_test SOURCES tcp_reassembly_test.cpp LIBS hatch::capture)
hatch_add_test(modbus_tcp_test SOURCES modbus_tcp_test.cpp LIBS hatch::capture)
hatch_add_test(capture_replay_test SOURCES capture_replay_test.cpp LIBS hatch::capture)
hatch_add_test(capture_writer_test SOURCES capture_writer_test.cpp LIBS hatch::capture)
