// The scene's geometry and the ray caster ("Ray casting"). Everything is solved in the
// hatch frame H (docs/frames.md's P, turned by the hatch yaw, moved to the opening's centre), where
// the steel is axis-aligned: the wall plates are boxes, deck and outer surface are half-spaces with
// a rectangular hole, the floor is a plane and the cargo a piecewise-linear height field walked
// with a two-level grid DDA. The nearest hit wins, so occlusion is real.
#pragma once

#include <cstdint>
#include <functional>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "hatch/enum_table.hpp"
#include "hatch/sim/scene.hpp"

namespace hatch::sim {

/// Where the hatch sits in P for one cycle.
struct HatchPose {
    Eigen::Vector2d centre_xy_m = Eigen::Vector2d::Zero();
    double yaw_rad = 0.0;
};

enum class Surface : std::uint8_t { kNone, kWall, kDeck, kSurround, kFloor, kCargo, kGrab };
inline constexpr int kSurfaceCount = 7;
inline constexpr auto kSurfaceNames = std::to_array<EnumName<Surface>>({
    {Surface::kNone, "none"},
    {Surface::kWall, "wall"},
    {Surface::kDeck, "deck"},
    {Surface::kSurround, "surround"},
    {Surface::kFloor, "floor"},
    {Surface::kCargo, "cargo"},
    {Surface::kGrab, "grab"},
});
constexpr const char* SurfaceName(Surface s) {
    return NameOf(kSurfaceNames, s, "none");
}

struct RayHit {
    Surface surface = Surface::kNone;
    double distance_m = 0.0;     ///< along the (unit) ray; meaningful only when surface != kNone
    double cos_incidence = 0.0;  ///< |cos| of the angle between the ray and the surface normal
};

/// Cargo surface depth on a regular grid of nodes, piecewise linear between them (two triangles
/// per cell, split along the u = v diagonal). The solid is {inside the domain, z ≥ depth}.
class HeightField {
  public:
    HeightField() = default;
    /// Nodes over [x0, x1] × [y0, y1] spaced at most `cell_m`; depth_fn(x, y) gives each node's
    /// depth. Throws std::invalid_argument on an empty domain or more than kMaxNodes nodes.
    HeightField(double x0_m,
                double y0_m,
                double x1_m,
                double y1_m,
                double cell_m,
                const std::function<double(double, double)>& depth_fn);

    static constexpr std::size_t kMaxNodes = 8'000'000;

    /// First t in [t_lo, t_hi] where the ray o + t·d enters the solid (top surface or the side of
    /// the domain). d need not be unit. Returns false when there is none.
    bool Cast(const Eigen::Vector3d& o,
              const Eigen::Vector3d& d,
              double t_lo,
              double t_hi,
              double& t_hit,
              double& cos_incidence) const;

    /// The interpolated surface depth (clamped to the domain).
    double DepthAt(double x_m, double y_m) const;
    double min_depth_m() const { return min_depth_m_; }
    double max_depth_m() const { return max_depth_m_; }
    bool empty() const { return nodes_.empty(); }

  private:
    static constexpr int kBlock = 8;  // cells per coarse block side
    double Node(int i, int j) const {
        return nodes_[static_cast<std::size_t>(j) * static_cast<std::size_t>(nx_ + 1) +
                      static_cast<std::size_t>(i)];
    }
    bool CastCell(int i,
                  int j,
                  const Eigen::Vector3d& o,
                  const Eigen::Vector3d& d,
                  double ta,
                  double tb,
                  double& t_hit,
                  double& cos_incidence) const;

    double x0_ = 0, y0_ = 0, sx_ = 1, sy_ = 1;
    int nx_ = 0, ny_ = 0, nbx_ = 0, nby_ = 0;
    std::vector<double> nodes_;      // (nx+1)·(ny+1), row j major
    std::vector<double> block_min_;  // nbx·nby: the shallowest node of each block
    double min_depth_m_ = 0, max_depth_m_ = 0;
};

/// The analytic cargo surface of CargoConfig at (x, y) in H: level, piles, craters, floor clamp.
double CargoDepthAnalytic(const CargoConfig& cargo, double floor_depth_m, double x_m, double y_m);

class World {
  public:
    /// Builds the steel and the cargo height field (validates the scene first).
    explicit World(const Scene& scene);

    /// Moves the hatch (and the cargo inside it) for a cycle; cheap.
    void SetHatchPose(const HatchPose& pose);
    const HatchPose& hatch_pose() const { return pose_; }
    /// Shows or hides the grab box (cycles.grab); it never shows when the scene has none.
    void SetGrabVisible(bool visible) { grab_visible_ = visible && grab_enabled_; }
    bool grab_visible() const { return grab_visible_; }

    /// Nearest hit of the ray from origin_P along unit dir_P within max_range_m.
    RayHit Cast(const Eigen::Vector3d& origin_P,
                const Eigen::Vector3d& dir_P,
                double max_range_m) const;
    /// Same, with origin and unit direction already in H (the simulator's hot path).
    RayHit CastInHatch(const Eigen::Vector3d& o_H,
                       const Eigen::Vector3d& d_H,
                       double max_range_m) const;

    Eigen::Vector3d ToHatch(const Eigen::Vector3d& p_P) const;
    Eigen::Vector3d DirToHatch(const Eigen::Vector3d& d_P) const;
    const Eigen::Matrix3d& R_HP() const { return R_HP_; }

    /// The cargo surface the rays see (height field interpolation) at (x, y) in H.
    double CargoDepthAt(double x_H_m, double y_H_m) const { return cargo_.DepthAt(x_H_m, y_H_m); }
    const HeightField& cargo() const { return cargo_; }

  private:
    struct Box {
        Eigen::Vector3d lo, hi;
    };
    /// {z ≥ depth} minus the open rectangle |x| < half_x, |y| < half_y (deck, outer surface).
    struct HoledSlab {
        double half_x, half_y, depth;
        Surface surface;
        Eigen::Vector2d slope{0.0, 0.0};  // depth grows by slope · (x, y) in H
    };

    HatchConfig hatch_;
    std::vector<Box> walls_;
    std::vector<HoledSlab> slabs_;  // deck (with a gap), then the outer surface: never empty
    double floor_depth_m_ = 0;
    HeightField cargo_;
    Box grab_P_{};  // axis-aligned in P, not in H
    bool grab_enabled_ = false;
    bool grab_visible_ = false;
    HatchPose pose_;
    Eigen::Matrix3d R_HP_ = Eigen::Matrix3d::Identity();
};

}  // namespace hatch::sim
