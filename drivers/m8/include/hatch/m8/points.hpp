// Firing → points (docs/m8-wire.md "Geometry"): return selection, range gate, L-frame Cartesian
// coordinates from precomputed angle tables (no trigonometry per point), and P-frame points
// through one hatch::TransformPL per firing plus the geofence of the paper's Eq. (1). Pure.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include <Eigen/Core>

#include "hatch/geofence.hpp"
#include "hatch/m8/codec.hpp"
#include "hatch/transform.hpp"

namespace hatch::m8 {

/// Point-stage configuration (config `lidar`: return selection, range limits, vertical angles).
struct PointConfig {
    ReturnSelection return_selection = ReturnSelection::kReturn0;  ///< vendor default 0
    double min_range_m = 0.0;    ///< inclusive (as the vendor's distance filter)
    double max_range_m = 500.0;  ///< inclusive
    /// Per-laser elevation, packet order (index 0 lowest); the "Geometry" table unless overridden
    /// by the unit's own calibration.
    std::array<double, kLasers> vertical_angles_rad = kDefaultVerticalAnglesRad;
};

/// Where every candidate return went. A candidate is one return slot the selection looks at.
struct PointCounters {
    uint64_t emitted = 0;       ///< written to the output
    uint64_t invalid = 0;       ///< raw distance 0 ("Geometry")
    uint64_t out_of_range = 0;  ///< outside [min_range_m, max_range_m]
    uint64_t duplicate = 0;     ///< "all" mode: equal to return 2, dropped ("Geometry")
    uint64_t out_of_fence = 0;  ///< P stage: outside the geofence
    uint64_t no_room = 0;       ///< output span too small (a caller bug; never written past)

    void Merge(const PointCounters& o);
};

/// A point in the L frame, with its provenance (for `hatchd decode` and checks).
struct LPoint {
    double x_m = 0, y_m = 0, z_m = 0;
    double range_m = 0;
    uint8_t intensity = 0;
    uint8_t laser = 0;
    uint8_t return_index = 0;
};

class PointProjector {
  public:
    /// Most points one firing can yield (8 lasers × 3 returns).
    static constexpr std::size_t kMaxPointsPerFiring = kLasers * kReturns;

    /// @throw std::invalid_argument on a bad range pair, a non-finite or out-of-[−π/2, π/2]
    /// vertical angle, or an unknown return selection (the message names the field).
    explicit PointProjector(const PointConfig& config = {});

    /// L-frame points of one firing of `packet`: x = d·cos v·cos h, y = d·cos v·sin h,
    /// z = d·sin v ("Geometry"), in double. Returns the number written to `out`.
    std::size_t FiringToL(const DecodedPacket& packet,
                          const Firing& firing,
                          std::span<LPoint> out,
                          PointCounters& counters) const;

    /// P-frame points p_P = T_P_L·p_L of one firing, in float, kept only inside `fence`.
    std::size_t FiringToP(const DecodedPacket& packet,
                          const Firing& firing,
                          const TransformPL& T_P_L,
                          const Geofence& fence,
                          std::span<Eigen::Vector3f> out,
                          PointCounters& counters) const;

    /// The tabled horizontal angle's cosine and sine for an encoder count ("Geometry").
    double CosH(uint16_t position) const { return cos_h_[TableIndex(position)]; }
    double SinH(uint16_t position) const { return sin_h_[TableIndex(position)]; }
    const PointConfig& config() const { return config_; }

  private:
    static std::size_t TableIndex(uint16_t position) {
        return static_cast<std::size_t>(position) % static_cast<std::size_t>(kEncoderCounts);
    }

    // Calls emit(return_index, laser, raw) for every selected, valid, in-range return.
    template <class Emit>
    void Select(const DecodedPacket& packet,
                const Firing& firing,
                PointCounters& counters,
                Emit&& emit) const;

    PointConfig config_;
    std::vector<double> cos_h_, sin_h_;  // 10400 entries each, built once
    std::vector<float> cos_hf_, sin_hf_;
    std::array<double, kLasers> cos_v_{}, sin_v_{};
    std::array<float, kLasers> cos_vf_{}, sin_vf_{};
};

}  // namespace hatch::m8
