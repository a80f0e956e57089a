// Rows for `hatchd decode`: decoded points as CSV, so anyone can check the decoder
// against another tool. Pure formatting into a caller-owned string; the daemon does the I/O.
#pragma once

#include <cstddef>
#include <string>
#include <string_view>

#include "hatch/m8/codec.hpp"
#include "hatch/m8/points.hpp"

namespace hatch::m8 {

/// "host_time_ns,sensor_time_ns,position,laser,return,distance_m,intensity,x_m,y_m,z_m"
std::string_view DecodeCsvHeader();

/// Appends one line per point the projector selects from every firing of `packet` (L frame;
/// distance to 10 µm, x/y/z to 1 µm). Returns the number of lines appended.
std::size_t AppendDecodeCsv(const DecodedPacket& packet,
                            const PointProjector& projector,
                            std::string& out,
                            PointCounters& counters);

}  // namespace hatch::m8
