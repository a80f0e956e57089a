// Pure PT kinematics: one axis moving to a target with speed and acceleration limits, as
// piecewise constant-acceleration segments evaluated in closed form. The PT simulator and the
// scene simulator (offline) share this motion model.
#pragma once

#include <vector>

namespace hatch::pt {

struct AxisLimits {
    double max_speed_per_s = 30.0;   ///< units/s (the simulator uses degrees)
    double max_accel_per_s2 = 60.0;  ///< units/s²
};

struct AxisState {
    double pos = 0.0;
    double vel = 0.0;
    bool done = true;  ///< at rest on the target
};

/// A move from (p0, v0) at t0 to rest at `target`, at most `speed` and `accel`: a trapezoid or
/// a triangle, preceded by a braking segment when the axis must turn round first.
class MotionProfile {
  public:
    /// At rest at `pos` from t0 on.
    static MotionProfile Hold(double t0_s, double pos);
    /// Non-positive or non-finite speed/accel hold the axis where it is.
    static MotionProfile Plan(
        double t0_s, double p0, double v0, double target, double speed, double accel);

    AxisState At(double t_s) const;
    double end_time_s() const { return end_s_; }
    double target() const { return target_; }

  private:
    struct Segment {
        double t0_s;
        double p0;
        double v0;
        double a;
    };
    void Push(double t0, double p0, double v0, double a) { segs_.push_back({t0, p0, v0, a}); }

    std::vector<Segment> segs_;
    double end_s_ = 0.0;
    double target_ = 0.0;
};

/// Two axes. The offline pose of a commanded sweep: Command at t, then PoseAt.
class PtKinematics {
  public:
    PtKinematics(AxisLimits pan, AxisLimits tilt, double pan0 = 0.0, double tilt0 = 0.0);

    /// Retargets both axes from their state at t; speeds are clamped to the axis limits.
    void Command(
        double t_s, double pan_target, double tilt_target, double pan_speed, double tilt_speed);
    AxisState Pan(double t_s) const { return pan_.At(t_s); }
    AxisState Tilt(double t_s) const { return tilt_.At(t_s); }
    const AxisLimits& pan_limits() const { return pan_limits_; }
    const AxisLimits& tilt_limits() const { return tilt_limits_; }

  private:
    AxisLimits pan_limits_;
    AxisLimits tilt_limits_;
    MotionProfile pan_;
    MotionProfile tilt_;
};

}  // namespace hatch::pt
