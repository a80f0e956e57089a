// The platform position polled from Modbus registers (`world.platform.source: modbus`, README.md
// "Deployment"). The PT poller reads the
// platform_x/y/z signals of the register map with every poll; the engine keeps the recent
// readings here and asks, at the end of each scan, where the platform was and whether it held
// still while the scan ran. Pure: no I/O, no clock; times are engine ns (host UNIX live, capture
// time in replay), so live and replay decide the same.
#pragma once

#include "hatch/enum_table.hpp"
#include "hatch/pt/register_map.hpp"
#include "hatch/transform.hpp"

#include <Eigen/Core>

#include <array>
#include <cstddef>
#include <cstdint>
#include <deque>
#include <optional>
#include <string>
#include <string_view>

namespace hatch::daemon {

struct PlatformTrackConfig {
    /// The last reading at or before a scan's end may be at most this old, or corners_w are not
    /// given (the platform position is unknown).
    int64_t max_age_ns = 1'000'000'000;
    /// The platform's travel between the scan's start and end (max − min per axis, the largest
    /// axis): beyond this, the points of the scan do not share one P frame and the cycle is
    /// reported not found (docs/frames.md "Frames": P stands still within a cycle; the paper
    /// scans from a stationary crane, §3).
    double max_motion_m = 0.05;
    /// A reading implying a faster move than this from the previous one is refused (a wrong
    /// register value, not a crane).
    double max_speed_m_s = 10.0;
    /// How far back readings are kept (at least the longest scan plus its finish delay).
    int64_t history_ns = 120'000'000'000;
    std::size_t max_readings = 16384;  ///< hard cap on the history (50 Hz × 327 s)
};

/// Where the platform's position comes from (world.platform.source). Here rather than in
/// config.hpp so that the cycle object's default source can name it.
enum class PlatformSource : uint8_t { kStatic, kJson, kModbus };
inline constexpr auto kPlatformSourceNames = std::to_array<EnumName<PlatformSource>>({
    {PlatformSource::kStatic, "static"},
    {PlatformSource::kJson, "json"},
    {PlatformSource::kModbus, "modbus"},
});
constexpr const char* PlatformSourceName(PlatformSource s) {
    return NameOf(kPlatformSourceNames, s);
}

enum class PlatformInsert : uint8_t { kAccepted, kNonFinite, kNotIncreasing, kTooFast };
inline constexpr std::size_t kPlatformInsertCount = 4;
inline constexpr auto kPlatformInsertNames = std::to_array<EnumName<PlatformInsert>>({
    {PlatformInsert::kAccepted, "accepted"},
    {PlatformInsert::kNonFinite, "non_finite"},
    {PlatformInsert::kNotIncreasing, "not_increasing"},
    {PlatformInsert::kTooFast, "too_fast"},
});
constexpr std::string_view PlatformInsertName(PlatformInsert s) {
    return NameOf(kPlatformInsertNames, s);
}

struct PlatformTrackStats {
    std::array<uint64_t, kPlatformInsertCount> inserts{};
    uint64_t scans_stale = 0;   ///< scans whose platform position was unknown (no corners_w)
    uint64_t scans_moving = 0;  ///< scans during which the platform moved (not found)
};

/// Where the platform was for one scan.
struct PlatformAtScan {
    bool known = false;                               ///< a reading recent enough at the end
    Eigen::Vector3d xyz_m = Eigen::Vector3d::Zero();  ///< the last reading at or before the end
    double age_s = -1.0;    ///< scan end − that reading's time (−1: none at all)
    double motion_m = 0.0;  ///< the largest per-axis travel over the scan's readings
    bool moved = false;     ///< motion_m > max_motion_m
    std::string reason;     ///< why not known, or how it moved (for the cycle's reason)
};

/// Where the platform stands in W for world.platform.source static and json: the loaded
/// world.platform.xyz_m and world.yaw_deg at start, then (json) what set_platform last set.
/// Run-time state, held apart from the config, which stays as it was loaded.
struct PlatformPose {
    Eigen::Vector3d xyz_m = Eigen::Vector3d::Zero();
    double yaw_deg = 0.0;  ///< ψ_W

    /// T_W_P as the engine takes it.
    TransformWP Transform() const;
};

/// The platform position in a PT reading: x and y must be there; z comes from the reading when
/// mapped, else `default_z_m` (world.platform.xyz_m's z). Nothing when x or y is missing.
std::optional<Eigen::Vector3d> PlatformFromReading(const pt::PtReading& reading,
                                                   double default_z_m);

class PlatformTrack {
  public:
    /// @throw std::invalid_argument naming the field (world.platform.*).
    explicit PlatformTrack(const PlatformTrackConfig& config);

    /// One reading (x, y from the map; z too when mapped, else the configured z).
    PlatformInsert Insert(int64_t t_ns, const Eigen::Vector3d& xyz_m);
    /// The platform over [start_ns, end_ns]: the reading at or before the end, its age, the
    /// travel over the readings inside the interval (and the last one before it, so that a move
    /// between two polls still counts).
    PlatformAtScan AtScan(int64_t start_ns, int64_t end_ns);

    const PlatformTrackStats& stats() const { return stats_; }
    /// The newest reading, if any.
    bool has_reading() const { return !readings_.empty(); }
    int64_t last_t_ns() const { return readings_.empty() ? 0 : readings_.back().t_ns; }
    Eigen::Vector3d last_xyz_m() const {
        return readings_.empty() ? Eigen::Vector3d::Zero() : readings_.back().xyz_m;
    }

  private:
    struct Reading {
        int64_t t_ns;
        Eigen::Vector3d xyz_m;
    };
    PlatformTrackConfig config_;
    std::deque<Reading> readings_;
    PlatformTrackStats stats_;
};

}  // namespace hatch::daemon
