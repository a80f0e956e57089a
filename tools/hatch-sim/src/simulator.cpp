// The physics stage's time loop: PT script → pose per firing → T_P_L → 8 beams cast in
// the hatch frame → returns filled as docs/m8-wire.md "Geometry" says → sink, in time order.
#include "hatch/sim/simulator.hpp"

#include "hatch/sim/visibility.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace hatch::sim {

namespace {

constexpr std::int64_t kNever = std::numeric_limits<std::int64_t>::max();

std::int64_t SecondsToNs(double s) {
    return std::llround(s * 1e9);
}

/// A plain intensity model: surface reflectivity, a Lambertian-ish incidence term and a gentle
/// range fall-off. The paper does not use intensity (§3.3); it only has to look plausible and
/// rank dust below solid surfaces for the strongest-return rule.
std::uint8_t Intensity(Surface s, double cos_incidence, double distance_m) {
    double reflectivity = 0.35;
    switch (s) {
        case Surface::kWall:
            reflectivity = 0.55;
            break;
        case Surface::kDeck:
        case Surface::kSurround:
            reflectivity = 0.45;
            break;
        case Surface::kFloor:
            reflectivity = 0.30;
            break;
        case Surface::kGrab:
            reflectivity = 0.5;
            break;
        case Surface::kCargo:
        case Surface::kNone:
            break;
    }
    const double fall_off = 1.0 / (1.0 + (distance_m / 80.0) * (distance_m / 80.0));
    const double value = 255.0 * reflectivity * (0.2 + 0.8 * cos_incidence) * fall_off;
    return static_cast<std::uint8_t>(std::clamp(std::lround(value), 1L, 255L));
}

}  // namespace

double EncoderAngleRad(int position) {
    return 2.0 * std::numbers::pi * static_cast<double>((position + 5200) % kEncoderCounts) /
               kEncoderCounts -
           std::numbers::pi;
}

Eigen::Vector3d BeamDirectionL(int position, double v_rad) {
    const double h = EncoderAngleRad(position);
    return {std::cos(v_rad) * std::cos(h), std::cos(v_rad) * std::sin(h), std::sin(v_rad)};
}

Simulator::Simulator(Scene scene)
    : scene_(std::move(scene)),
      mount_(PtMount::FromXyzRpy(
          scene_.pt.mount_xyz_m, scene_.pt.mount_rpy_deg, scene_.pt.tilt_axis_offset_m)),
      world_(scene_),  // validates
      rng_(scene_.seed) {
    start_ns_ = SecondsToNs(scene_.start_unix_s);
    const CyclesConfig& c = scene_.cycles;
    const double sweep_s = SweepDurationS(scene_.pt);
    for (int i = 0; i < c.count; ++i) {
        CycleTruth t = ComputeHatchTruth(scene_.hatch, HatchPoseOfCycle(i));
        t.index = i;
        const double s = c.lead_in_s + c.period_s * i;
        t.scan_start_ns = start_ns_ + SecondsToNs(s);
        t.scan_end_ns = start_ns_ + SecondsToNs(s + sweep_s);
        t.direction = SweepDirection(scene_.pt, i);
        // The walls the scan can see; a hatch that did not move sees what it saw before.
        if (!truth_.empty() && truth_.back().pose.centre_xy_m == t.pose.centre_xy_m &&
            truth_.back().pose.yaw_rad == t.pose.yaw_rad) {
            t.walls = truth_.back().walls;
        } else {
            t.walls = ComputeWallVisibility(scene_, mount_, t.pose, world_);
        }
        truth_.push_back(t);
    }
    end_ns_ = truth_.back().scan_end_ns + SecondsToNs(c.lead_out_s);
    for (int l = 0; l < kLasers; ++l) {
        const double v = scene_.sensor.vertical_angles_deg[static_cast<std::size_t>(l)] * kDegToRad;
        cos_v_[static_cast<std::size_t>(l)] = std::cos(v);
        sin_v_[static_cast<std::size_t>(l)] = std::sin(v);
    }
    cos_h_.resize(kEncoderCounts);
    sin_h_.resize(kEncoderCounts);
    for (int p = 0; p < kEncoderCounts; ++p) {
        cos_h_[static_cast<std::size_t>(p)] = std::cos(EncoderAngleRad(p));
        sin_h_[static_cast<std::size_t>(p)] = std::sin(EncoderAngleRad(p));
    }
}

HatchPose Simulator::HatchPoseOfCycle(int i) const {
    const MotionConfig& m = scene_.cycles.motion;
    HatchPose pose{scene_.hatch.centre_xy_m + m.drift_xy_m_per_cycle * i,
                   scene_.hatch.yaw_deg * kDegToRad};
    if (m.step_at_cycle >= 0 && i >= m.step_at_cycle) {
        pose.centre_xy_m += m.step_xy_m;
    }
    return pose;
}

int Simulator::CycleAt(std::int64_t t_ns) const {
    const std::int64_t first_end = truth_.front().scan_end_ns;
    if (t_ns <= first_end) {
        return 0;
    }
    const double k =
        std::ceil(static_cast<double>(t_ns - first_end) * 1e-9 / scene_.cycles.period_s);
    return static_cast<int>(std::clamp(k, 0.0, static_cast<double>(scene_.cycles.count - 1)));
}

PtPose Simulator::TruePoseAt(std::int64_t t_ns) const {
    if (pose_source_) {
        return pose_source_(t_ns);
    }
    const PtConfig& p = scene_.pt;
    const CyclesConfig& c = scene_.cycles;
    const double rel_s = static_cast<double>(t_ns - start_ns_) * 1e-9;
    const double dir = p.sweep_to_deg > p.sweep_from_deg ? 1.0 : -1.0;
    const double sweep_s = SweepDurationS(p);
    // The cycle whose sweep started last; before the first sweep the PT waits at the start.
    const double k = std::floor((rel_s - c.lead_in_s) / c.period_s);
    const double i = std::clamp(k, 0.0, static_cast<double>(c.count - 1));
    const double local_s = rel_s - (c.lead_in_s + c.period_s * i);
    const double span_deg = std::abs(p.sweep_to_deg - p.sweep_from_deg);
    if (p.bidirectional) {
        // Cycle i sweeps from where cycle i − 1 stopped, in the other direction, and the PT
        // holds at its end until the next sweep: no return leg (scene README, `pt`).
        const int cycle = static_cast<int>(i);
        const int sweep_dir = SweepDirection(p, cycle);
        const double begin_deg =
            sweep_dir == static_cast<int>(dir) ? p.sweep_from_deg : p.sweep_to_deg;
        const double progress_deg =
            local_s > 0.0 ? MoveProgressDeg(span_deg, p.speed_deg_s, p.accel_deg_s2, local_s) : 0.0;
        const double b_deg = begin_deg + sweep_dir * progress_deg;
        if (p.pattern == ScanPattern::kSwipe) {
            return {p.fixed_deg * kDegToRad, b_deg * kDegToRad};
        }
        return {b_deg * kDegToRad, p.fixed_deg * kDegToRad};
    }
    double a_deg = p.sweep_from_deg;
    if (local_s > 0.0 && local_s <= sweep_s) {
        a_deg = p.sweep_from_deg +
                dir * MoveProgressDeg(span_deg, p.speed_deg_s, p.accel_deg_s2, local_s);
    } else if (local_s > sweep_s) {
        // Back to the start at the return speed, then hold until the next sweep.
        a_deg = p.sweep_to_deg - dir * MoveProgressDeg(span_deg, p.return_speed_deg_s,
                                                       p.accel_deg_s2, local_s - sweep_s);
    }
    if (p.pattern == ScanPattern::kSwipe) {
        return {p.fixed_deg * kDegToRad, a_deg * kDegToRad};
    }
    return {a_deg * kDegToRad, p.fixed_deg * kDegToRad};
}

bool Simulator::GrabVisibleAt(std::int64_t t_ns) const {
    const GrabConfig& g = scene_.cycles.grab;
    if (!g.enabled) {
        return false;
    }
    // The window may reach into the previous cycle, so look at the two nearest scan starts.
    const double rel_s = static_cast<double>(t_ns - start_ns_) * 1e-9;
    const double k = std::floor((rel_s - scene_.cycles.lead_in_s) / scene_.cycles.period_s);
    for (const double i : {k, k + 1.0}) {
        if (i < 0.0 || i >= scene_.cycles.count) {
            continue;
        }
        const double local_s = rel_s - (scene_.cycles.lead_in_s + scene_.cycles.period_s * i);
        if (local_s >= g.visible_from_s && local_s <= g.visible_to_s) {
            return true;
        }
    }
    return false;
}

std::int64_t Simulator::FiringTimeNs(std::uint64_t k) const {
    return start_ns_ + std::llround(static_cast<double>(k) * 1e9 / scene_.sensor.firing_rate_hz);
}

std::int64_t Simulator::SampleTimeNs(std::uint64_t j) const {
    return start_ns_ + std::llround(static_cast<double>(j) * 1e9 / scene_.pt.poll_rate_hz);
}

bool Simulator::Advance(std::int64_t until_ns, SimSink& sink) {
    SimFiring firing;
    for (;;) {
        const std::int64_t tf = FiringTimeNs(next_firing_);
        const std::int64_t ts = SampleTimeNs(next_sample_);
        const std::int64_t t_fire = tf <= end_ns_ ? tf : kNever;
        const std::int64_t t_sample = ts <= end_ns_ ? ts : kNever;
        const std::int64_t t_cycle =
            next_cycle_ < truth_.size() ? truth_[next_cycle_].scan_end_ns : kNever;
        const std::int64_t t = std::min({t_fire, t_sample, t_cycle});
        if (t == kNever) {
            return false;
        }
        if (t >= until_ns) {
            return true;
        }
        if (t_sample <= t_fire && t_sample <= t_cycle) {
            // The reported angle is the true one of `latency_s` earlier (docs/frames.md "Time").
            const PtPose pose = TruePoseAt(ts - SecondsToNs(scene_.pt.latency_s));
            sink.OnPtSample({ts, pose.pan_rad * kRadToDeg, pose.tilt_rad * kRadToDeg});
            ++next_sample_;
            ++stats_.pt_samples;
        } else if (t_fire <= t_cycle) {
            MakeFiring(next_firing_, firing);
            sink.OnFiring(firing);
            ++next_firing_;
            ++stats_.firings;
        } else {
            sink.OnCycleEnd(truth_[next_cycle_]);
            ++next_cycle_;
            ++stats_.cycles;
        }
    }
}

void Simulator::MakeFiring(std::uint64_t k, SimFiring& f) {
    const SensorConfig& m = scene_.sensor;
    f.index = k;
    f.host_time_ns = FiringTimeNs(k);
    if (m.clock == ClockSource::kGps) {
        f.sensor_stamp_ns = f.host_time_ns;
    } else {
        // Free-running: seconds since the sensor booted, ticking at (1 + drift) of true time.
        const std::int64_t elapsed =
            f.host_time_ns - (start_ns_ - SecondsToNs(m.uptime_at_start_s));
        f.sensor_stamp_ns =
            elapsed + std::llround(static_cast<double>(elapsed) * m.drift_ppm * 1e-6);
    }
    // The motor turns at spin_rate_hz whatever the firing rate (docs/m8-wire.md "Timing").
    const double counts = m.start_position + kEncoderCounts * m.spin_rate_hz *
                                                 (static_cast<double>(k) / m.firing_rate_hz);
    const int pos = static_cast<int>(std::fmod(std::floor(counts), kEncoderCounts));
    f.position = static_cast<std::uint16_t>(pos);
    f.pose = TruePoseAt(f.host_time_ns);
    f.cycle = CycleAt(f.host_time_ns);
    if (f.cycle != world_cycle_) {
        world_.SetHatchPose(HatchPoseOfCycle(f.cycle));
        world_cycle_ = f.cycle;
    }
    world_.SetGrabVisible(GrabVisibleAt(f.host_time_ns));

    // p_P = T_P_L(α, β)·p_L (docs/frames.md), then into the hatch frame: the steel axis-aligned.
    const TransformPL T = TransformPL::At(mount_, f.pose.pan_rad, f.pose.tilt_rad);
    const Eigen::Matrix3d M = world_.R_HP() * T.R_PL().cast<double>();
    const Eigen::Vector3d o_H = world_.ToHatch(T.t_PL().cast<double>());
    const double ch = cos_h_[static_cast<std::size_t>(pos)],
                 sh = sin_h_[static_cast<std::size_t>(pos)];

    for (std::size_t l = 0; l < kLasers; ++l) {
        ++stats_.rays;
        const Eigen::Vector3d d_L(cos_v_[l] * ch, cos_v_[l] * sh, sin_v_[l]);
        const Eigen::Vector3d d_H = (M * d_L).normalized();
        const RayHit hit = world_.CastInHatch(o_H, d_H, m.max_range_m);

        bool surface = hit.surface != Surface::kNone && hit.distance_m >= m.min_range_m;
        double d_surface = 0.0;
        std::uint8_t i_surface = 0;
        if (surface && m.dropout_probability > 0.0 && rng_.Uniform() < m.dropout_probability) {
            surface = false;
            ++stats_.dropouts;
        } else if (surface) {
            d_surface = hit.distance_m;
            if (m.range_noise_m > 0.0) {
                d_surface += m.range_noise_m * rng_.Normal();  // along the beam
            }
            surface = d_surface >= m.min_range_m && d_surface <= m.max_range_m;
            i_surface = Intensity(hit.surface, hit.cos_incidence, d_surface);
        }
        bool dust = false;
        double d_dust = 0.0;
        if (m.dust_probability > 0.0 && rng_.Uniform() < m.dust_probability) {
            d_dust =
                m.dust_range_m.x() + (m.dust_range_m.y() - m.dust_range_m.x()) * rng_.Uniform();
            dust = d_dust >= m.min_range_m && (!surface || d_dust < d_surface);
        }
        const auto i_dust = static_cast<std::uint8_t>(m.dust_intensity);

        // docs/m8-wire.md "Geometry": return 0 strongest, 1 first, 2 last; one echo fills all 3.
        auto set = [&](int r, double d, std::uint8_t i) {
            f.distance_m[static_cast<std::size_t>(r)][l] = static_cast<float>(d);
            f.intensity[static_cast<std::size_t>(r)][l] = i;
        };
        if (surface && dust) {
            set(1, d_dust, i_dust);
            set(2, d_surface, i_surface);
            if (i_dust > i_surface) {
                set(0, d_dust, i_dust);
            } else {
                set(0, d_surface, i_surface);
            }
        } else {
            const double d = surface ? d_surface : (dust ? d_dust : 0.0);
            const std::uint8_t i = surface ? i_surface : (dust ? i_dust : 0);
            for (int r = 0; r < kReturns; ++r) {
                set(r, d, i);
            }
        }
        stats_.hits += surface ? 1U : 0U;
        stats_.misses += (!surface && hit.surface == Surface::kNone) ? 1U : 0U;
        stats_.dust_echoes += dust ? 1U : 0U;
    }
}

Eigen::Vector3d Simulator::PointInP(const SimFiring& f, int r, int l) const {
    const double d = f.distance_m[static_cast<std::size_t>(r)][static_cast<std::size_t>(l)];
    if (!(d > 0.0)) {
        return Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
    }
    const double v = scene_.sensor.vertical_angles_deg[static_cast<std::size_t>(l)] * kDegToRad;
    const TransformPL T = TransformPL::At(mount_, f.pose.pan_rad, f.pose.tilt_rad);
    return T.ApplyD(BeamDirectionL(f.position, v) * d);
}

}  // namespace hatch::sim
