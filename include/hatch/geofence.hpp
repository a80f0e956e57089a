// The geofence of the paper's Eq. (1), in P, depth z positive downwards (docs/frames.md "Frames").
#pragma once

#include <Eigen/Core>

namespace hatch {

struct Geofence {
    double x_min_m = -20.0, x_max_m = 20.0;
    double y_min_m = -15.0, y_max_m = 15.0;
    double z_min_m = 20.0, z_max_m = 36.0;  ///< depths below the PT (h_e lower and upper bound)

    /// Eq. (1): strict inequalities on every axis. NaN is never inside.
    bool Contains(const Eigen::Vector3f& p) const {
        const double x = static_cast<double>(p.x());
        const double y = static_cast<double>(p.y());
        const double z = static_cast<double>(p.z());
        return x > x_min_m && x < x_max_m && y > y_min_m && y < y_max_m && z > z_min_m &&
               z < z_max_m;
    }
    bool Empty() const { return !(x_max_m > x_min_m && y_max_m > y_min_m && z_max_m > z_min_m); }
};

}  // namespace hatch
