// Closed-form trapezoidal motion (see motion.hpp).
#include "hatch/pt/motion.hpp"

#include <algorithm>
#include <cmath>

namespace hatch::pt {

MotionProfile MotionProfile::Hold(double t0_s, double pos) {
    MotionProfile m;
    m.Push(t0_s, pos, 0.0, 0.0);
    m.end_s_ = t0_s;
    m.target_ = pos;
    return m;
}

MotionProfile MotionProfile::Plan(
    double t0_s, double p0, double v0, double target, double speed, double accel) {
    if (!(speed > 0.0) || !(accel > 0.0) || !std::isfinite(speed) || !std::isfinite(accel) ||
        !std::isfinite(target) || !std::isfinite(p0) || !std::isfinite(v0)) {
        return Hold(t0_s, p0);
    }
    MotionProfile m;
    m.target_ = target;
    double t = t0_s;
    double p = p0;
    double v = v0;
    // Work with the direction of travel positive: s = +1 or −1.
    double d = target - p;
    const double s0 = d >= 0.0 ? 1.0 : -1.0;
    const double stop_dist = v * v / (2.0 * accel);
    if (v * s0 < 0.0 || stop_dist > std::fabs(d)) {
        // Moving away from the target, or too fast to stop before it: brake to rest first.
        const double a = v > 0.0 ? -accel : accel;
        const double tb = std::fabs(v) / accel;
        m.Push(t, p, v, a);
        p += v * tb + 0.5 * a * tb * tb;
        t += tb;
        v = 0.0;
        d = target - p;
    }
    const double s = d >= 0.0 ? 1.0 : -1.0;
    const double dist = std::fabs(d);
    const double u0 = std::fabs(v);  // speed along s (>= 0 here)
    // Peak speed of a triangle from u0 to rest over dist, capped at the speed limit.
    const double peak = std::min(speed, std::sqrt(accel * dist + 0.5 * u0 * u0));
    const double a1 = peak >= u0 ? accel : -accel;  // speed up, or slow down to the new limit
    const double t1 = std::fabs(peak - u0) / accel;
    const double d1 = (peak * peak - u0 * u0) / (2.0 * a1);
    const double d3 = peak * peak / (2.0 * accel);
    const double t3 = peak / accel;
    const double d2 = std::max(0.0, dist - d1 - d3);
    const double t2 = peak > 0.0 ? d2 / peak : 0.0;
    m.Push(t, p, s * u0, s * a1);
    m.Push(t + t1, p + s * d1, s * peak, 0.0);
    m.Push(t + t1 + t2, p + s * (d1 + d2), s * peak, -s * accel);
    m.end_s_ = t + t1 + t2 + t3;
    m.Push(m.end_s_, target, 0.0, 0.0);
    return m;
}

AxisState MotionProfile::At(double t_s) const {
    if (segs_.empty())
        return {};
    // Last segment starting at or before t (before the first: its start state).
    auto it = std::upper_bound(segs_.begin(), segs_.end(), t_s,
                               [](double t, const Segment& sg) { return t < sg.t0_s; });
    if (it == segs_.begin())
        return {segs_.front().p0, segs_.front().v0, false};
    const Segment& sg = *(it - 1);
    const double dt = t_s - sg.t0_s;
    AxisState st;
    st.done = t_s >= end_s_;
    if (st.done) {
        st.pos = segs_.back().p0;
        st.vel = 0.0;
        return st;
    }
    st.pos = sg.p0 + sg.v0 * dt + 0.5 * sg.a * dt * dt;
    st.vel = sg.v0 + sg.a * dt;
    return st;
}

PtKinematics::PtKinematics(AxisLimits pan, AxisLimits tilt, double pan0, double tilt0)
    : pan_limits_(pan),
      tilt_limits_(tilt),
      pan_(MotionProfile::Hold(0.0, pan0)),
      tilt_(MotionProfile::Hold(0.0, tilt0)) {}

void PtKinematics::Command(
    double t_s, double pan_target, double tilt_target, double pan_speed, double tilt_speed) {
    const AxisState p = pan_.At(t_s);
    const AxisState q = tilt_.At(t_s);
    pan_ = MotionProfile::Plan(t_s, p.pos, p.vel, pan_target,
                               std::min(pan_speed, pan_limits_.max_speed_per_s),
                               pan_limits_.max_accel_per_s2);
    tilt_ = MotionProfile::Plan(t_s, q.pos, q.vel, tilt_target,
                                std::min(tilt_speed, tilt_limits_.max_speed_per_s),
                                tilt_limits_.max_accel_per_s2);
}

}  // namespace hatch::pt
