#include "hatch/transform.hpp"

#include <numbers>

namespace hatch {

namespace {
constexpr double kDegToRad = std::numbers::pi / 180.0;

Eigen::Matrix3d Rx(double a) {
    return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitX()).matrix();
}
Eigen::Matrix3d Ry(double a) {
    return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitY()).matrix();
}
Eigen::Matrix3d Rz(double a) {
    return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitZ()).matrix();
}
}  // namespace

Eigen::Matrix3d RotationFromRpy(double roll_rad, double pitch_rad, double yaw_rad) {
    return Rz(yaw_rad) * Ry(pitch_rad) * Rx(roll_rad);
}

PtMount PtMount::FromXyzRpy(const Eigen::Vector3d& xyz_m,
                            const Eigen::Vector3d& rpy_deg,
                            const Eigen::Vector3d& tilt_axis_offset_m) {
    PtMount m;
    m.R_TL =
        RotationFromRpy(rpy_deg.x() * kDegToRad, rpy_deg.y() * kDegToRad, rpy_deg.z() * kDegToRad);
    m.t_TL_m = xyz_m;
    m.t_BT_m = tilt_axis_offset_m;
    return m;
}

TransformPL TransformPL::At(const PtMount& mount, double pan_rad, double tilt_rad) {
    // Computed in double once per firing; the per-point product runs in float.
    const Eigen::Matrix3d R_PB = Rz(pan_rad);
    const Eigen::Matrix3d R_BT = Ry(tilt_rad);
    TransformPL t;
    t.R_PL_ = (R_PB * R_BT * mount.R_TL).cast<float>();
    t.t_PL_ = (R_PB * (R_BT * mount.t_TL_m + mount.t_BT_m)).cast<float>();
    return t;
}

}  // namespace hatch
