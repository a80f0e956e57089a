# M8 driver. hatch_m8: the pure codec, framing, points and tracking (core only);
# hatch_m8_net: the Asio transports.
add_library(hatch_m8 STATIC)
target_sources(hatch_m8 PRIVATE
    src/codec.cpp
    src/device_info.cpp
    src/csv.cpp
    src/encoder.cpp
    src/framer.cpp
    src/points.cpp
    src/tracking.cpp
)
target_include_directories(hatch_m8 PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(hatch_m8 PUBLIC hatch::core)
hatch_set_target_defaults(hatch_m8)
add_library(hatch::m8 ALIAS hatch_m8)

add_library(hatch_m8_net STATIC)
target_sources(hatch_m8_net PRIVATE src/net.cpp)
target_link_libraries(hatch_m8_net PUBLIC hatch_m8 Boost::boost Threads::Threads)
hatch_set_target_defaults(hatch_m8_net)
# Boost 1.74 Asio's scheduler, inlined here at -O3, trips GCC 12's flow-based
# -Wnull-dereference (not suppressible as a system-header warning).
target_compile_options(hatch_m8_net PRIVATE -Wno-null-dereference)
add_library(hatch::m8_net ALIAS hatch_m8_net)
