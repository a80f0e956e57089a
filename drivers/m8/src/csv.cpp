#include "hatch/m8/csv.hpp"

#include <array>
#include <charconv>

namespace hatch::m8 {

namespace {

template <class T>
void AppendInt(std::string& out, T v) {
    std::array<char, 24> b{};
    const auto r = std::to_chars(b.data(), b.data() + b.size(), v);
    out.append(b.data(), r.ptr);
}

void AppendFixed(std::string& out, double v, int decimals) {
    std::array<char, 64> b{};
    const auto r =
        std::to_chars(b.data(), b.data() + b.size(), v, std::chars_format::fixed, decimals);
    out.append(b.data(), r.ptr);
}

}  // namespace

std::string_view DecodeCsvHeader() {
    return "host_time_ns,sensor_time_ns,position,laser,return,distance_m,intensity,x_m,y_m,z_m";
}

std::size_t AppendDecodeCsv(const DecodedPacket& packet,
                            const PointProjector& projector,
                            std::string& out,
                            PointCounters& counters) {
    std::array<LPoint, PointProjector::kMaxPointsPerFiring> pts;
    std::size_t lines = 0;
    for (const Firing& f : packet.firings) {
        const std::size_t n = projector.FiringToL(packet, f, pts, counters);
        for (std::size_t i = 0; i < n; ++i) {
            const LPoint& p = pts[i];
            AppendInt(out, f.host_time_ns);
            out += ',';
            AppendInt(out, f.sensor_time_ns);
            out += ',';
            AppendInt(out, f.position);
            out += ',';
            AppendInt(out, p.laser);
            out += ',';
            AppendInt(out, p.return_index);
            out += ',';
            AppendFixed(out, p.range_m, 5);
            out += ',';
            AppendInt(out, p.intensity);
            out += ',';
            AppendFixed(out, p.x_m, 6);
            out += ',';
            AppendFixed(out, p.y_m, 6);
            out += ',';
            AppendFixed(out, p.z_m, 6);
            out += '\n';
        }
        lines += n;
    }
    return lines;
}

}  // namespace hatch::m8
