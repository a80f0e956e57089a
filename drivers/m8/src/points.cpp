#include "hatch/m8/points.hpp"

#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>

namespace hatch::m8 {

void PointCounters::Merge(const PointCounters& o) {
    emitted += o.emitted;
    invalid += o.invalid;
    out_of_range += o.out_of_range;
    duplicate += o.duplicate;
    out_of_fence += o.out_of_fence;
    no_room += o.no_room;
}

PointProjector::PointProjector(const PointConfig& config) : config_(config) {
    if (!(std::isfinite(config_.min_range_m) && std::isfinite(config_.max_range_m) &&
          config_.min_range_m >= 0.0 && config_.max_range_m >= config_.min_range_m)) {
        throw std::invalid_argument(
            "m8 points: need 0 <= min_range_m <= max_range_m, got min_range_m=" +
            std::to_string(config_.min_range_m) +
            ", max_range_m=" + std::to_string(config_.max_range_m));
    }
    if (static_cast<unsigned>(config_.return_selection) > 3u) {
        throw std::invalid_argument("m8 points: return_selection must be 0, 1, 2 or all");
    }
    for (std::size_t l = 0; l < kLasers; ++l) {
        const double v = config_.vertical_angles_rad[l];
        if (!std::isfinite(v) || std::abs(v) > std::numbers::pi / 2) {
            throw std::invalid_argument("m8 points: vertical_angles_rad[" + std::to_string(l) +
                                        "] must be finite and within ±π/2");
        }
        cos_v_[l] = std::cos(v);
        sin_v_[l] = std::sin(v);
        cos_vf_[l] = static_cast<float>(cos_v_[l]);
        sin_vf_[l] = static_cast<float>(sin_v_[l]);
    }
    // The angle of docs/m8-wire.md "Geometry" tabled, one entry per encoder count.
    const auto n = static_cast<std::size_t>(kEncoderCounts);
    cos_h_.resize(n);
    sin_h_.resize(n);
    cos_hf_.resize(n);
    sin_hf_.resize(n);
    for (std::size_t p = 0; p < n; ++p) {
        const double h = HorizontalAngleRad(static_cast<uint16_t>(p));
        cos_h_[p] = std::cos(h);
        sin_h_[p] = std::sin(h);
        cos_hf_[p] = static_cast<float>(cos_h_[p]);
        sin_hf_[p] = static_cast<float>(sin_h_[p]);
    }
}

template <class Emit>
void PointProjector::Select(const DecodedPacket& packet,
                            const Firing& firing,
                            PointCounters& counters,
                            Emit&& emit) const {
    const double unit = packet.distance_unit_m;
    auto gate = [&](std::size_t r, std::size_t l, uint32_t raw) {
        if (raw == 0) {
            ++counters.invalid;
            return;
        }
        const double d = static_cast<double>(raw) * unit;
        if (d < config_.min_range_m || d > config_.max_range_m) {
            ++counters.out_of_range;
            return;
        }
        emit(r, l, d);
    };
    if (config_.return_selection != ReturnSelection::kAll) {
        const auto r = static_cast<std::size_t>(config_.return_selection);
        if (!packet.HasReturn(static_cast<int>(r))) {
            return;
        }
        for (std::size_t l = 0; l < kLasers; ++l) {
            gate(r, l, firing.distance_raw[r][l]);
        }
        return;
    }
    // "all" (docs/m8-wire.md "Geometry"): return 0 and 1 when nonzero and not equal to return 2
    // (exact raw values), then return 2 when nonzero. Returns a packet lacks are no candidates.
    for (std::size_t l = 0; l < kLasers; ++l) {
        const uint32_t r2 = firing.distance_raw[2][l];
        for (std::size_t r = 0; r < 2; ++r) {
            if (!packet.HasReturn(static_cast<int>(r))) {
                continue;
            }
            const uint32_t raw = firing.distance_raw[r][l];
            if (raw != 0 && raw == r2) {
                ++counters.duplicate;
                continue;
            }
            gate(r, l, raw);
        }
        if (packet.HasReturn(2)) {
            gate(2, l, r2);
        }
    }
}

std::size_t PointProjector::FiringToL(const DecodedPacket& packet,
                                      const Firing& firing,
                                      std::span<LPoint> out,
                                      PointCounters& counters) const {
    const std::size_t pi = firing.position % static_cast<std::size_t>(kEncoderCounts);
    const double ch = cos_h_[pi];
    const double sh = sin_h_[pi];
    std::size_t n = 0;
    Select(packet, firing, counters, [&](std::size_t r, std::size_t l, double d) {
        if (n >= out.size()) {
            ++counters.no_room;
            return;
        }
        LPoint& q = out[n++];
        const double dc = d * cos_v_[l];
        q.x_m = dc * ch;
        q.y_m = dc * sh;
        q.z_m = d * sin_v_[l];
        q.range_m = d;
        q.intensity = firing.intensity[r][l];
        q.laser = static_cast<uint8_t>(l);
        q.return_index = static_cast<uint8_t>(r);
        ++counters.emitted;
    });
    return n;
}

std::size_t PointProjector::FiringToP(const DecodedPacket& packet,
                                      const Firing& firing,
                                      const TransformPL& T_P_L,
                                      const Geofence& fence,
                                      std::span<Eigen::Vector3f> out,
                                      PointCounters& counters) const {
    const std::size_t pi = firing.position % static_cast<std::size_t>(kEncoderCounts);
    const float ch = cos_hf_[pi];
    const float sh = sin_hf_[pi];
    // One rotation per laser per firing: p_P = d·(R_PL·u_l) + t_PL with u_l the unit direction.
    std::array<Eigen::Vector3f, kLasers> dir_P;
    const Eigen::Matrix3f& R = T_P_L.R_PL();
    for (std::size_t l = 0; l < kLasers; ++l) {
        dir_P[l] = R * Eigen::Vector3f(cos_vf_[l] * ch, cos_vf_[l] * sh, sin_vf_[l]);
    }
    const Eigen::Vector3f& t = T_P_L.t_PL();
    std::size_t n = 0;
    Select(packet, firing, counters, [&](std::size_t, std::size_t l, double d) {
        const Eigen::Vector3f p = static_cast<float>(d) * dir_P[l] + t;
        if (!fence.Contains(p)) {
            ++counters.out_of_fence;
            return;
        }
        if (n >= out.size()) {
            ++counters.no_room;
            return;
        }
        out[n++] = p;
        ++counters.emitted;
    });
    return n;
}

}  // namespace hatch::m8
