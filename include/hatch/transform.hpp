// L→P transform of docs/frames.md "From a firing to a point in P, and to W":
// p_P = Rz(α)·(Ry(β)·(R_TL·p_L + t_TL) + t_BT).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace hatch {

/// Rotation from roll-pitch-yaw in radians, applied as R = Rz(yaw)·Ry(pitch)·Rx(roll).
Eigen::Matrix3d RotationFromRpy(double roll_rad, double pitch_rad, double yaw_rad);

/// The fixed part of the PT geometry: how the M8 sits on the tilt platform and where the tilt
/// axis is relative to the pan axis. Config `lidar.mount` and `pt.tilt_axis_offset`.
struct PtMount {
    Eigen::Matrix3d R_TL = Eigen::Matrix3d::Identity();  ///< L axes expressed in T
    Eigen::Vector3d t_TL_m = Eigen::Vector3d::Zero();    ///< L origin in T, metres
    Eigen::Vector3d t_BT_m = Eigen::Vector3d::Zero();    ///< T origin (tilt axis) in B, metres

    /// Mount from config values: `xyz_m` and `rpy_deg` of the M8 on the platform.
    static PtMount FromXyzRpy(const Eigen::Vector3d& xyz_m,
                              const Eigen::Vector3d& rpy_deg,
                              const Eigen::Vector3d& tilt_axis_offset_m = Eigen::Vector3d::Zero());
};

/// T_P_L for one firing: one rotation and one translation, computed once per firing from the
/// pan angle α and tilt angle β, then applied to each of that firing's points in float.
class TransformPL {
  public:
    TransformPL() = default;

    /// Composes Rz(α)·Ry(β)·R_TL and Rz(α)·(Ry(β)·t_TL + t_BT).
    static TransformPL At(const PtMount& mount, double pan_rad, double tilt_rad);

    Eigen::Vector3f Apply(const Eigen::Vector3f& p_L) const { return R_PL_ * p_L + t_PL_; }
    Eigen::Vector3d ApplyD(const Eigen::Vector3d& p_L) const {
        return R_PL_.cast<double>() * p_L + t_PL_.cast<double>();
    }

    const Eigen::Matrix3f& R_PL() const { return R_PL_; }
    const Eigen::Vector3f& t_PL() const { return t_PL_; }

  private:
    Eigen::Matrix3f R_PL_ = Eigen::Matrix3f::Identity();
    Eigen::Vector3f t_PL_ = Eigen::Vector3f::Zero();
};

/// P → W: p_W = Rz(ψ_W)·p_P + t_WP, with t_WP the platform position from the carrier's encoders.
struct TransformWP {
    double yaw_rad = 0.0;
    Eigen::Vector3d t_WP_m = Eigen::Vector3d::Zero();

    Eigen::Vector3d Apply(const Eigen::Vector3d& p_P) const {
        return Eigen::AngleAxisd(yaw_rad, Eigen::Vector3d::UnitZ()) * p_P + t_WP_m;
    }
    Eigen::Vector2d Apply2(const Eigen::Vector2d& p_P) const {
        const Eigen::Vector3d w = Apply(Eigen::Vector3d(p_P.x(), p_P.y(), 0.0));
        return {w.x(), w.y()};
    }
};

}  // namespace hatch
