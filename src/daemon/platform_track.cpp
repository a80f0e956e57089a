#include "platform_track.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <sstream>
#include <stdexcept>

namespace hatch::daemon {

TransformWP PlatformPose::Transform() const {
    TransformWP t;
    t.yaw_rad = yaw_deg * (std::numbers::pi / 180.0);
    t.t_WP_m = xyz_m;
    return t;
}

std::optional<Eigen::Vector3d> PlatformFromReading(const pt::PtReading& reading,
                                                   double default_z_m) {
    if ((reading.present & pt::kHasPlatformX) == 0 || (reading.present & pt::kHasPlatformY) == 0) {
        return std::nullopt;
    }
    const double z =
        (reading.present & pt::kHasPlatformZ) != 0 ? reading.platform_m[2] : default_z_m;
    return Eigen::Vector3d(reading.platform_m[0], reading.platform_m[1], z);
}

PlatformTrack::PlatformTrack(const PlatformTrackConfig& config) : config_(config) {
    if (config_.max_age_ns <= 0) {
        throw std::invalid_argument("world.platform.max_age_s: must be > 0");
    }
    if (!(config_.max_motion_m > 0.0) || !std::isfinite(config_.max_motion_m)) {
        throw std::invalid_argument("world.platform.max_motion_m: must be finite and > 0");
    }
    if (!(config_.max_speed_m_s > 0.0) || !std::isfinite(config_.max_speed_m_s)) {
        throw std::invalid_argument("world.platform.max_speed_m_s: must be finite and > 0");
    }
    if (config_.history_ns <= 0 || config_.max_readings < 2) {
        throw std::invalid_argument("world.platform: history must hold at least two readings");
    }
}

PlatformInsert PlatformTrack::Insert(int64_t t_ns, const Eigen::Vector3d& xyz_m) {
    auto count = [this](PlatformInsert s) {
        ++stats_.inserts[static_cast<std::size_t>(s)];
        return s;
    };
    if (!xyz_m.allFinite()) {
        return count(PlatformInsert::kNonFinite);
    }
    if (!readings_.empty()) {
        const Reading& last = readings_.back();
        if (t_ns <= last.t_ns) {
            return count(PlatformInsert::kNotIncreasing);
        }
        const double dt_s = static_cast<double>(t_ns - last.t_ns) * 1e-9;
        // A crane's trolley and gantry move at a few m/s; a jump beyond the bound is a bad
        // register value. The next reading is compared with the last accepted one, so a real
        // step (the crane was moved while the link was down) is accepted once time has passed.
        if ((xyz_m - last.xyz_m).norm() > config_.max_speed_m_s * dt_s) {
            return count(PlatformInsert::kTooFast);
        }
    }
    readings_.push_back({t_ns, xyz_m});
    while (readings_.size() > config_.max_readings ||
           (readings_.size() > 2 && readings_.front().t_ns < t_ns - config_.history_ns)) {
        readings_.pop_front();
    }
    return count(PlatformInsert::kAccepted);
}

PlatformAtScan PlatformTrack::AtScan(int64_t start_ns, int64_t end_ns) {
    PlatformAtScan out;
    // The last reading at or before the end (readings are in time order).
    auto after_end = std::upper_bound(readings_.begin(), readings_.end(), end_ns,
                                      [](int64_t t, const Reading& r) { return t < r.t_ns; });
    if (after_end == readings_.begin()) {
        out.reason = readings_.empty() ? "no platform position read yet"
                                       : "no platform position read before the scan ended";
        ++stats_.scans_stale;
        return out;
    }
    const Reading& at_end = *std::prev(after_end);
    out.xyz_m = at_end.xyz_m;
    out.age_s = static_cast<double>(end_ns - at_end.t_ns) * 1e-9;
    if (end_ns - at_end.t_ns > config_.max_age_ns) {
        std::ostringstream os;
        os.precision(3);
        os << "the platform position is " << out.age_s << " s old at the scan's end (max "
           << static_cast<double>(config_.max_age_ns) * 1e-9 << " s)";
        out.reason = os.str();
        ++stats_.scans_stale;
        return out;
    }
    out.known = true;
    // Travel over the scan: the readings inside it, plus the one in force at its start.
    auto first = std::upper_bound(readings_.begin(), after_end, start_ns,
                                  [](int64_t t, const Reading& r) { return t < r.t_ns; });
    if (first != readings_.begin()) {
        --first;
    }
    Eigen::Vector3d lo = first->xyz_m, hi = first->xyz_m;
    for (auto it = first; it != after_end; ++it) {
        lo = lo.cwiseMin(it->xyz_m);
        hi = hi.cwiseMax(it->xyz_m);
    }
    out.motion_m = (hi - lo).maxCoeff();
    if (out.motion_m > config_.max_motion_m) {
        out.moved = true;
        std::ostringstream os;
        os.precision(3);
        os << "the platform moved " << out.motion_m << " m during the scan (max "
           << config_.max_motion_m << " m)";
        out.reason = os.str();
        ++stats_.scans_moving;
    }
    return out;
}

}  // namespace hatch::daemon
