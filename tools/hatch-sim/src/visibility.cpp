// Wall visibility for truth.json (visibility.hpp): sample each top edge, and for every sample ask
// the three questions a real scan would: is it buried, does any beam point at it, is the sight
// line clear.
#include "hatch/sim/visibility.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

namespace hatch::sim {

namespace {

/// The sensor at one scan-axis angle of the sweep: P → L rotation and the sensor origin in P.
struct SensorPose {
    Eigen::Matrix3d R_LP;
    Eigen::Vector3d origin_P;
};

std::vector<SensorPose> SweepPoses(const Scene& s, const PtMount& mount, double step_deg) {
    const PtConfig& p = s.pt;
    const double lo = std::min(p.sweep_from_deg, p.sweep_to_deg);
    const double hi = std::max(p.sweep_from_deg, p.sweep_to_deg);
    const int n = std::max(2, static_cast<int>(std::ceil((hi - lo) / step_deg)) + 1);
    std::vector<SensorPose> poses;
    poses.reserve(static_cast<std::size_t>(n));
    for (int k = 0; k < n; ++k) {
        const double a_rad = (lo + (hi - lo) * k / (n - 1)) * kDegToRad;
        const double fixed_rad = p.fixed_deg * kDegToRad;
        const bool swipe = p.pattern == ScanPattern::kSwipe;
        const TransformPL T =
            TransformPL::At(mount, swipe ? fixed_rad : a_rad, swipe ? a_rad : fixed_rad);
        poses.push_back({T.R_PL().cast<double>().transpose(), T.t_PL().cast<double>()});
    }
    return poses;
}

}  // namespace

std::array<WallVisibility, 4> ComputeWallVisibility(const Scene& scene,
                                                    const PtMount& mount,
                                                    const HatchPose& pose,
                                                    World& world,
                                                    const VisibilityConfig& config) {
    world.SetHatchPose(pose);
    world.SetGrabVisible(false);
    const HatchConfig& h = scene.hatch;
    const SensorConfig& m = scene.sensor;
    const std::vector<SensorPose> sweep = SweepPoses(scene, mount, config.angle_step_deg);
    const auto [v_lo, v_hi] =
        std::minmax_element(m.vertical_angles_deg.begin(), m.vertical_angles_deg.end());
    const double sin_lo = std::sin(*v_lo * kDegToRad), sin_hi = std::sin(*v_hi * kDegToRad);
    const double sin_mid = 0.5 * (sin_lo + sin_hi);
    std::array<double, 8> sin_beam{};
    for (std::size_t l = 0; l < sin_beam.size(); ++l) {
        sin_beam[l] = std::sin(m.vertical_angles_deg[l] * kDegToRad);
    }

    const Eigen::Vector2d ex(std::cos(pose.yaw_rad), std::sin(pose.yaw_rad));  // H x in P
    const Eigen::Vector2d ey(-ex.y(), ex.x());                                 // H y in P
    const auto to_p = [&](double x_h, double y_h) {
        const Eigen::Vector2d xy = pose.centre_xy_m + ex * x_h + ey * y_h;
        return Eigen::Vector3d(xy.x(), xy.y(), h.depth_m);
    };
    const double l2 = h.length_m / 2, w2 = h.width_m / 2;
    // Per side: a point of the edge at parameter u ∈ [−1, 1] along it, and the outward normal.
    struct Side {
        double x0, y0, dx, dy, nx, ny, length;
    };
    const std::array<Side, 4> sides = {{
        {-l2, 0.0, 0.0, w2, -1.0, 0.0, h.width_m},   // x_min
        {l2, 0.0, 0.0, w2, 1.0, 0.0, h.width_m},     // x_max
        {0.0, -w2, l2, 0.0, 0.0, -1.0, h.length_m},  // y_min
        {0.0, w2, l2, 0.0, 0.0, 1.0, h.length_m},    // y_max
    }};
    std::array<WallVisibility, 4> out{};
    std::vector<double> faces;
    for (std::size_t side = 0; side < sides.size(); ++side) {
        const Side& sd = sides[side];
        const int n = std::max(1, static_cast<int>(std::ceil(sd.length / config.sample_spacing_m)));
        const double spacing = sd.length / n;
        int visible = 0, run = 0, longest = 0;
        faces.clear();
        for (int i = 0; i < n; ++i) {
            const double u = -1.0 + (2.0 * i + 1.0) / n;
            const double x = sd.x0 + sd.dx * u, y = sd.y0 + sd.dy * u;
            // Buried: the cargo just inside the edge reaches the coaming top ('OL').
            const double inward_m = 0.01;
            const double cargo_m = std::min(
                world.CargoDepthAt(x - sd.nx * inward_m, y - sd.ny * inward_m), h.floor_depth_m);
            bool seen = cargo_m > h.depth_m;
            if (seen) {
                faces.push_back(std::min(cargo_m - h.depth_m, h.wall_depth_m));
            }
            // In the sweep: enough beams pass over the middle of the top face. A beam passes
            // when, between two neighbouring angles, the elevation of the point in L crosses the
            // beam's (the sweep is continuous, so a fan as thin as one beam still passes over
            // it). The sight line is tried at the angle whose elevation lies nearest the fan's
            // middle.
            const double half_t = h.wall_thickness_m / 2;
            const Eigen::Vector3d target = to_p(x + sd.nx * half_t, y + sd.ny * half_t);
            const SensorPose* best = nullptr;
            double best_off = 0.0, prev_sin = 0.0;
            bool prev_ok = false;
            std::array<bool, 8> crossed{};
            for (const SensorPose& sp : sweep) {
                if (!seen) {
                    break;
                }
                const Eigen::Vector3d d = sp.R_LP * (target - sp.origin_P);
                const double r = d.norm();
                const bool ok = r >= m.min_range_m && r <= m.max_range_m;
                const double sin_el = d.z() / r;
                const double lo = ok && prev_ok ? std::min(prev_sin, sin_el) : sin_el;
                const double hi = ok && prev_ok ? std::max(prev_sin, sin_el) : sin_el;
                for (std::size_t l = 0; ok && l < crossed.size(); ++l) {
                    crossed[l] = crossed[l] || (lo <= sin_beam[l] && sin_beam[l] <= hi);
                }
                if (ok && lo <= sin_hi && hi >= sin_lo &&
                    (best == nullptr || std::abs(sin_el - sin_mid) < best_off)) {
                    best = &sp;
                    best_off = std::abs(sin_el - sin_mid);
                }
                prev_sin = sin_el;
                prev_ok = ok;
            }
            const int beams = static_cast<int>(std::count(crossed.begin(), crossed.end(), true));
            seen = seen && best != nullptr && beams >= config.min_beams;
            if (seen) {
                const Eigen::Vector3d to = target - best->origin_P;
                const double dist = to.norm();
                const RayHit hit = world.Cast(best->origin_P, to / dist, m.max_range_m);
                seen = hit.surface != Surface::kNone &&
                       hit.distance_m >= dist - config.sight_tolerance_m;
            }
            run = seen ? run + 1 : 0;
            longest = std::max(longest, run);
            visible += seen ? 1 : 0;
        }
        WallVisibility& w = out[side];
        w.fraction = static_cast<double>(visible) / n;
        w.longest_m = longest * spacing;
        w.in_view = w.longest_m >= kWallInViewMinLengthM;
        if (!faces.empty()) {
            std::nth_element(faces.begin(),
                             faces.begin() + static_cast<std::ptrdiff_t>(faces.size() / 2),
                             faces.end());
            w.face_m = faces[faces.size() / 2];
        }
    }
    return out;
}

}  // namespace hatch::sim
