# Capture room tests (issue 6): one executable per module.
hatch_add_test(file_reader_test SOURCES file_reader_test.cpp LIBS hatch::capture PkgConfig::PCAP)
