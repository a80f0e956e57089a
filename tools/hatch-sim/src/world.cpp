// Ray casting against the scene, in the hatch frame H where the steel is axis-aligned
// (geometry per config/scenes/README.md).
#include "hatch/sim/world.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace hatch::sim {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

/// Walks the cells of a uniform 2D grid that the ray's xy-projection crosses over [t0, t1], in
/// order, calling visit(i, j, t_in, t_out) until it returns true (then returns true). The loop is
/// bounded by the grid size, so rounding can never make it spin.
template <class Visit>
bool WalkGrid(double ox,
              double oy,
              double dx,
              double dy,
              double gx0,
              double gy0,
              double sx,
              double sy,
              int nx,
              int ny,
              double t0,
              double t1,
              Visit&& visit) {
    const double px = ox + dx * t0;
    const double py = oy + dy * t0;
    int i = std::clamp(static_cast<int>(std::floor((px - gx0) / sx)), 0, nx - 1);
    int j = std::clamp(static_cast<int>(std::floor((py - gy0) / sy)), 0, ny - 1);
    const int step_i = dx > 0 ? 1 : (dx < 0 ? -1 : 0);
    const int step_j = dy > 0 ? 1 : (dy < 0 ? -1 : 0);
    auto next_crossing = [](double o, double d, double g0, double s, int k, int step) {
        if (step == 0) {
            return kInf;
        }
        const double edge = g0 + s * static_cast<double>(step > 0 ? k + 1 : k);
        return (edge - o) / d;
    };
    double tx = next_crossing(ox, dx, gx0, sx, i, step_i);
    double ty = next_crossing(oy, dy, gy0, sy, j, step_j);
    const double dtx = step_i != 0 ? sx / std::abs(dx) : kInf;
    const double dty = step_j != 0 ? sy / std::abs(dy) : kInf;
    double t = t0;
    for (int guard = nx + ny + 4; guard > 0; --guard) {
        const double t_out = std::max(t, std::min({tx, ty, t1}));
        if (visit(i, j, t, t_out)) {
            return true;
        }
        if (t_out >= t1) {
            return false;
        }
        if (tx < ty) {
            i += step_i;
            t = t_out;
            tx += dtx;
        } else {
            j += step_j;
            t = t_out;
            ty += dty;
        }
        if (i < 0 || i >= nx || j < 0 || j >= ny) {
            return false;
        }
    }
    return false;
}

/// Slab clip of the ray o + t·d to an axis-aligned box, narrowing [t_in, t_out] (which start as
/// the allowed range); `axis` is the face the ray enters by, or −1 when it starts inside.
bool ClipToBox(const Eigen::Vector3d& o,
               const Eigen::Vector3d& d,
               const Eigen::Vector3d& lo,
               const Eigen::Vector3d& hi,
               double& t_in,
               double& t_out,
               int& axis) {
    axis = -1;
    for (int k = 0; k < 3; ++k) {
        if (d[k] == 0.0) {
            if (o[k] < lo[k] || o[k] > hi[k]) {
                return false;
            }
            continue;
        }
        double ta = (lo[k] - o[k]) / d[k];
        double tb = (hi[k] - o[k]) / d[k];
        if (ta > tb) {
            std::swap(ta, tb);
        }
        if (ta > t_in) {
            t_in = ta;
            axis = k;
        }
        t_out = std::min(t_out, tb);
    }
    return t_in <= t_out;
}

}  // namespace

// ------------------------------------------------------------------------------- height field

HeightField::HeightField(double x0_m,
                         double y0_m,
                         double x1_m,
                         double y1_m,
                         double cell_m,
                         const std::function<double(double, double)>& depth_fn) {
    if (!(x1_m > x0_m) || !(y1_m > y0_m) || !(cell_m > 0.0)) {
        throw std::invalid_argument("height field: empty domain or non-positive cell size");
    }
    const double cells_x = std::ceil((x1_m - x0_m) / cell_m);
    const double cells_y = std::ceil((y1_m - y0_m) / cell_m);
    if ((cells_x + 1.0) * (cells_y + 1.0) > static_cast<double>(kMaxNodes)) {
        throw std::invalid_argument("height field: more than kMaxNodes nodes (cargo.cell_m)");
    }
    nx_ = std::max(1, static_cast<int>(cells_x));
    ny_ = std::max(1, static_cast<int>(cells_y));
    x0_ = x0_m;
    y0_ = y0_m;
    // Spacing fitted so that the outermost nodes lie exactly on the domain boundary.
    sx_ = (x1_m - x0_m) / nx_;
    sy_ = (y1_m - y0_m) / ny_;
    nodes_.resize(static_cast<std::size_t>(nx_ + 1) * static_cast<std::size_t>(ny_ + 1));
    min_depth_m_ = kInf;
    max_depth_m_ = -kInf;
    for (int j = 0; j <= ny_; ++j) {
        for (int i = 0; i <= nx_; ++i) {
            const double z = depth_fn(x0_ + sx_ * i, y0_ + sy_ * j);
            nodes_[static_cast<std::size_t>(j) * static_cast<std::size_t>(nx_ + 1) +
                   static_cast<std::size_t>(i)] = z;
            min_depth_m_ = std::min(min_depth_m_, z);
            max_depth_m_ = std::max(max_depth_m_, z);
        }
    }
    nbx_ = (nx_ + kBlock - 1) / kBlock;
    nby_ = (ny_ + kBlock - 1) / kBlock;
    block_min_.assign(static_cast<std::size_t>(nbx_) * static_cast<std::size_t>(nby_), kInf);
    for (int bj = 0; bj < nby_; ++bj) {
        for (int bi = 0; bi < nbx_; ++bi) {
            double m = kInf;
            for (int j = bj * kBlock; j <= std::min(ny_, (bj + 1) * kBlock); ++j) {
                for (int i = bi * kBlock; i <= std::min(nx_, (bi + 1) * kBlock); ++i) {
                    m = std::min(m, Node(i, j));
                }
            }
            block_min_[static_cast<std::size_t>(bj) * static_cast<std::size_t>(nbx_) +
                       static_cast<std::size_t>(bi)] = m;
        }
    }
}

double HeightField::DepthAt(double x_m, double y_m) const {
    if (nodes_.empty() || !std::isfinite(x_m) || !std::isfinite(y_m)) {
        return kInf;  // never convert a NaN to a cell index
    }
    const double fx = (x_m - x0_) / sx_;
    const double fy = (y_m - y0_) / sy_;
    const int i = std::clamp(static_cast<int>(std::floor(fx)), 0, nx_ - 1);
    const int j = std::clamp(static_cast<int>(std::floor(fy)), 0, ny_ - 1);
    const double u = std::clamp(fx - i, 0.0, 1.0);
    const double v = std::clamp(fy - j, 0.0, 1.0);
    const double z00 = Node(i, j), z10 = Node(i + 1, j), z01 = Node(i, j + 1),
                 z11 = Node(i + 1, j + 1);
    if (u >= v) {
        return z00 + (z10 - z00) * u + (z11 - z10) * v;
    }
    return z00 + (z11 - z01) * u + (z01 - z00) * v;
}

bool HeightField::CastCell(int i,
                           int j,
                           const Eigen::Vector3d& o,
                           const Eigen::Vector3d& d,
                           double ta,
                           double tb,
                           double& t_hit,
                           double& cos_incidence) const {
    const double z00 = Node(i, j), z10 = Node(i + 1, j), z01 = Node(i, j + 1),
                 z11 = Node(i + 1, j + 1);
    const double zmax_ray = std::max(o.z() + d.z() * ta, o.z() + d.z() * tb);
    if (zmax_ray < std::min({z00, z10, z01, z11})) {
        return false;  // the ray stays above the whole cell
    }
    // Cell coordinates u, v ∈ [0, 1] are linear in t; the diagonal u = v splits the two triangles.
    const double u0 = (o.x() - (x0_ + sx_ * i)) / sx_, u1 = d.x() / sx_;
    const double v0 = (o.y() - (y0_ + sy_ * j)) / sy_, v1 = d.y() / sy_;
    const double w0 = u0 - v0, w1 = u1 - v1;
    double cuts[3] = {ta, tb, tb};
    int n_cuts = 2;
    if (w1 != 0.0) {
        const double td = -w0 / w1;
        if (td > ta && td < tb) {
            cuts[1] = td;
            n_cuts = 3;
        }
    }
    for (int k = 0; k + 1 < n_cuts; ++k) {
        const double a = cuts[k], b = cuts[k + 1];
        const double mid = 0.5 * (a + b);
        const bool lower = (w0 + w1 * mid) >= 0.0;  // u ≥ v: nodes 00, 10, 11
        const double gu = lower ? z10 - z00 : z11 - z01;
        const double gv = lower ? z11 - z10 : z01 - z00;
        // f(t) = ray depth − surface depth; linear on this piece, so the root is exact.
        auto f = [&](double t) {
            return o.z() + d.z() * t - (z00 + gu * (u0 + u1 * t) + gv * (v0 + v1 * t));
        };
        const double fa = f(a), fb = f(b);
        if (fa < 0.0 && fb < 0.0) {
            continue;
        }
        t_hit = fa >= 0.0 ? a : a + (b - a) * fa / (fa - fb);
        const Eigen::Vector3d n(-gu / sx_, -gv / sy_, 1.0);
        cos_incidence = std::abs(d.dot(n)) / (n.norm() * d.norm());
        return true;
    }
    return false;
}

bool HeightField::Cast(const Eigen::Vector3d& o,
                       const Eigen::Vector3d& d,
                       double t_lo,
                       double t_hi,
                       double& t_hit,
                       double& cos_incidence) const {
    if (nodes_.empty() || !o.allFinite() || !d.allFinite() || !std::isfinite(t_lo) ||
        std::isnan(t_hi)) {
        return false;
    }
    // Clip to the domain box [x0, x1] × [y0, y1] × [min depth, ∞).
    const Eigen::Vector3d lo(x0_, y0_, min_depth_m_);
    // No lower bound in depth: the cargo is solid down to the floor, also under max_depth_m_.
    const Eigen::Vector3d hi(x0_ + sx_ * nx_, y0_ + sy_ * ny_, kInf);
    double t_in = t_lo, t_out = t_hi;
    int entry_axis = -1;
    if (!ClipToBox(o, d, lo, hi, t_in, t_out, entry_axis)) {
        return false;
    }
    // Entering through a side below the surface: the cargo's side face (e.g. cargo heaped above
    // the coaming top against a wall, the paper's 'OL') is hit where the ray enters.
    if (entry_axis == 0 || entry_axis == 1) {
        const Eigen::Vector3d p = o + d * t_in;
        if (p.z() >= DepthAt(p.x(), p.y())) {
            t_hit = t_in;
            cos_incidence = std::abs(d[entry_axis]) / d.norm();
            return true;
        }
    }
    // Coarse blocks first (skipped when the ray stays above their shallowest node), then cells.
    const double bsx = sx_ * kBlock, bsy = sy_ * kBlock;
    return WalkGrid(
        o.x(), o.y(), d.x(), d.y(), x0_, y0_, bsx, bsy, nbx_, nby_, t_in, t_out,
        [&](int bi, int bj, double b0, double b1) {
            const double zmax_ray = std::max(o.z() + d.z() * b0, o.z() + d.z() * b1);
            if (zmax_ray <
                block_min_[static_cast<std::size_t>(bj) * static_cast<std::size_t>(nbx_) +
                           static_cast<std::size_t>(bi)]) {
                return false;
            }
            return WalkGrid(o.x(), o.y(), d.x(), d.y(), x0_, y0_, sx_, sy_, nx_, ny_, b0, b1,
                            [&](int i, int j, double c0, double c1) {
                                return CastCell(i, j, o, d, c0, c1, t_hit, cos_incidence);
                            });
        });
}

// ------------------------------------------------------------------------------- world

double CargoDepthAnalytic(const CargoConfig& cargo, double floor_depth_m, double x_m, double y_m) {
    double z = cargo.level_depth_m;
    for (const PileConfig& p : cargo.piles) {
        const double r = std::hypot(x_m - p.centre_xy_m.x(), y_m - p.centre_xy_m.y());
        z = std::min(z, p.peak_depth_m + r * std::tan(p.repose_deg * kDegToRad));
    }
    for (const CraterConfig& c : cargo.craters) {
        const double r = std::hypot(x_m - c.centre_xy_m.x(), y_m - c.centre_xy_m.y());
        if (r < c.radius_m) {
            const double q = r / c.radius_m;
            z += c.depth_m * (1.0 - q * q);
        }
    }
    return std::min(z, floor_depth_m);
}

World::World(const Scene& scene) : hatch_(scene.hatch) {
    Validate(scene);
    const double l2 = hatch_.length_m / 2, w2 = hatch_.width_m / 2, t = hatch_.wall_thickness_m;
    const double ze = hatch_.depth_m, zb = hatch_.depth_m + hatch_.wall_depth_m;
    // The four plates: inner faces on the opening, top faces at h_e (the coaming's inner top edge
    // is the truth outline, docs/frames.md "Edges"). The x plates also cover the corners.
    walls_ = {
        {{-l2 - t, -w2 - t, ze}, {-l2, w2 + t, zb}},  // x_min
        {{l2, -w2 - t, ze}, {l2 + t, w2 + t, zb}},    // x_max
        {{-l2, -w2 - t, ze}, {l2, -w2, zb}},          // y_min
        {{-l2, w2, ze}, {l2, w2 + t, zb}},            // y_max
    };
    const SurroundConfig& o = scene.surround;
    if (o.gap_m > 0.0) {
        slabs_.push_back({l2 + t, w2 + t, hatch_.deck_depth_m, Surface::kDeck});
        slabs_.push_back(
            {l2 + t + o.gap_m, w2 + t + o.gap_m, o.depth_m, Surface::kSurround, o.depth_slope_xy});
    } else {
        slabs_.push_back({l2 + t, w2 + t, o.depth_m, Surface::kSurround, o.depth_slope_xy});
    }
    floor_depth_m_ = hatch_.floor_depth_m;
    const CargoConfig cargo = scene.cargo;
    const double floor_m = floor_depth_m_;
    cargo_ = HeightField(-l2, -w2, l2, w2, cargo.cell_m, [&](double x, double y) {
        return CargoDepthAnalytic(cargo, floor_m, x, y);
    });
    const GrabConfig& g = scene.cycles.grab;
    grab_enabled_ = g.enabled;
    grab_P_ = {{g.centre_xy_m.x() - g.size_m.x() / 2, g.centre_xy_m.y() - g.size_m.y() / 2,
                g.bottom_depth_m - g.size_m.z()},
               {g.centre_xy_m.x() + g.size_m.x() / 2, g.centre_xy_m.y() + g.size_m.y() / 2,
                g.bottom_depth_m}};
    SetHatchPose({hatch_.centre_xy_m, hatch_.yaw_deg * kDegToRad});
}

void World::SetHatchPose(const HatchPose& pose) {
    pose_ = pose;
    R_HP_ = Eigen::AngleAxisd(-pose.yaw_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
}

Eigen::Vector3d World::ToHatch(const Eigen::Vector3d& p_P) const {
    return R_HP_ * (p_P - Eigen::Vector3d(pose_.centre_xy_m.x(), pose_.centre_xy_m.y(), 0.0));
}

Eigen::Vector3d World::DirToHatch(const Eigen::Vector3d& d_P) const {
    return R_HP_ * d_P;
}

RayHit World::Cast(const Eigen::Vector3d& origin_P,
                   const Eigen::Vector3d& dir_P,
                   double max_range_m) const {
    return CastInHatch(ToHatch(origin_P), DirToHatch(dir_P), max_range_m);
}

RayHit World::CastInHatch(const Eigen::Vector3d& o,
                          const Eigen::Vector3d& d,
                          double max_range_m) const {
    RayHit hit;
    // Every surface lies below the sensor (Validate), so a beam that does not go down sees nothing.
    // A non-finite ray (e.g. from a faulty pose source) sees nothing either, and never reaches the
    // grid walk, where a NaN would become a cell index.
    if (!(d.z() > 1e-12) || !o.allFinite() || !d.allFinite() || !(max_range_m > 0.0)) {
        return hit;
    }
    double best = max_range_m;
    auto take = [&](double t, Surface s, double c) {
        if (t >= 0.0 && t < best) {
            best = t;
            hit.surface = s;
            hit.cos_incidence = c;
        }
    };
    for (const Box& b : walls_) {
        double t_in = 0.0, t_out = best;
        int axis = -1;
        // axis < 0 would mean the sensor inside a plate, which Validate rules out.
        if (ClipToBox(o, d, b.lo, b.hi, t_in, t_out, axis) && axis >= 0) {
            take(t_in, Surface::kWall, std::abs(d[axis]));
        }
    }
    for (const HoledSlab& s : slabs_) {
        // The plane z = depth + slope · (x, y): a level one gives tz = (depth − o_z) / d_z.
        const double down = d.z() - s.slope.x() * d.x() - s.slope.y() * d.y();
        if (!(down > 1e-12)) {
            continue;  // along or away from a sloped plane: it never meets it going down
        }
        const double tz = (s.depth + s.slope.x() * o.x() + s.slope.y() * o.y() - o.z()) / down;
        if (tz < 0.0 || tz >= best) {
            continue;
        }
        const double px = o.x() + d.x() * tz, py = o.y() + d.y() * tz;
        if (std::abs(px) >= s.half_x || std::abs(py) >= s.half_y) {
            take(tz, s.surface, down / std::sqrt(1.0 + s.slope.squaredNorm()));
            continue;
        }
        // Down the hole: the beam meets the hole's side face where it leaves the rectangle.
        const double tx = d.x() > 0 ? (s.half_x - o.x()) / d.x()
                                    : (d.x() < 0 ? (-s.half_x - o.x()) / d.x() : kInf);
        const double ty = d.y() > 0 ? (s.half_y - o.y()) / d.y()
                                    : (d.y() < 0 ? (-s.half_y - o.y()) / d.y() : kInf);
        take(std::min(tx, ty), s.surface, tx < ty ? std::abs(d.x()) : std::abs(d.y()));
    }
    // The floor lies inside the outer surface's hole only (under the cargo, the plates and the
    // gap); beyond it the outer surface is solid all the way down.
    const double t_floor = (floor_depth_m_ - o.z()) / d.z();
    const HoledSlab& outer = slabs_.back();
    if (std::abs(o.x() + d.x() * t_floor) < outer.half_x &&
        std::abs(o.y() + d.y() * t_floor) < outer.half_y) {
        take(t_floor, Surface::kFloor, d.z());
    }
    double t = 0.0, c = 0.0;
    if (cargo_.Cast(o, d, 0.0, best, t, c)) {
        take(t, Surface::kCargo, c);
    }
    if (grab_visible_) {
        // The grab hangs in P, so it is tested there: back out of H (R_HP is a rotation).
        const Eigen::Vector3d o_P =
            R_HP_.transpose() * o +
            Eigen::Vector3d(pose_.centre_xy_m.x(), pose_.centre_xy_m.y(), 0.0);
        const Eigen::Vector3d d_P = R_HP_.transpose() * d;
        double t_in = 0.0, t_out = best;
        int axis = -1;
        if (ClipToBox(o_P, d_P, grab_P_.lo, grab_P_.hi, t_in, t_out, axis) && axis >= 0) {
            take(t_in, Surface::kGrab, std::abs(d_P[axis]));
        }
    }
    if (hit.surface != Surface::kNone) {
        hit.distance_m = best;
    }
    return hit;
}

}  // namespace hatch::sim
