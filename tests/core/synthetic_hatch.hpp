// An analytic hatch in P for the core tests: four inner wall faces from the coaming top down to
// the cargo, a level cargo surface, a coaming top face and the outer surface around it. Points
// are sampled on a regular grid of each surface (the geometry, not the sensor, is under test).
#pragma once

#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

namespace hatch::test {

struct SyntheticHatch {
    double length_x_m = 23.75;  // the paper's §6.2 hatch
    double width_y_m = 15.3;
    Eigen::Vector2d centre_m{4.1, 2.2};
    double yaw_rad = 0.0;
    double coaming_top_m = 25.0;  // h_e: depth of the inner top edge
    double cargo_m = 33.0;        // depth of the level cargo surface inside
    double outer_m = 26.5;        // h_o: depth of the deck around the coaming
    double coaming_width_m = 0.4;
    double outer_ring_m = 3.0;  // how far beyond the coaming the deck is sampled
    double spacing_m = 0.03;
    double noise_m = 0.0;                        // uniform ±noise on every coordinate
    bool walls[4] = {true, true, true, true};    // x_min, x_max, y_min, y_max
    double wall_extent_m[4] = {-1, -1, -1, -1};  // >0: only this much of that wall is present
    double wall_piece_at_m[4] = {0, 0, 0, 0};    // ... centred this far along it from its middle

    // Hatch-local (u along length, v along width) → P.
    Eigen::Vector3f ToP(double u, double v, double z) const {
        const double c = std::cos(yaw_rad), s = std::sin(yaw_rad);
        return {static_cast<float>(centre_m.x() + c * u - s * v),
                static_cast<float>(centre_m.y() + s * u + c * v), static_cast<float>(z)};
    }

    // Truth corner of the inner top edge at hatch-local signs (su, sv).
    Eigen::Vector2d Corner(int su, int sv) const {
        const Eigen::Vector3f p = ToP(su * length_x_m / 2, sv * width_y_m / 2, 0);
        return {static_cast<double>(p.x()), static_cast<double>(p.y())};
    }

    std::vector<Eigen::Vector3f> Points(uint32_t seed = 1) const {
        std::vector<Eigen::Vector3f> pts;
        const double hl = length_x_m / 2, hw = width_y_m / 2, d = spacing_m;
        auto add = [&](double u, double v, double z) { pts.push_back(ToP(u, v, z)); };
        // Inner wall faces, from the coaming top down to the cargo; wall i (x_min, x_max, y_min,
        // y_max) is present at `along` from its middle.
        auto shown = [&](int i, double along) {
            return walls[i] && (wall_extent_m[i] < 0 ||
                                std::abs(along - wall_piece_at_m[i]) < wall_extent_m[i] / 2);
        };
        for (double z = coaming_top_m; z <= cargo_m; z += d) {
            for (double u = -hl; u <= hl; u += d) {
                if (shown(2, u)) {
                    add(u, -hw, z);
                }
                if (shown(3, u)) {
                    add(u, hw, z);
                }
            }
            for (double v = -hw; v <= hw; v += d) {
                if (shown(0, v)) {
                    add(-hl, v, z);
                }
                if (shown(1, v)) {
                    add(hl, v, z);
                }
            }
        }
        // Cargo surface, inside the walls.
        for (double u = -hl + d; u < hl; u += 2 * d) {
            for (double v = -hw + d; v < hw; v += 2 * d) {
                add(u, v, cargo_m);
            }
        }
        // Coaming top face and the outer surface around it.
        const double ow = hl + coaming_width_m + outer_ring_m,
                     oh = hw + coaming_width_m + outer_ring_m;
        for (double u = -ow; u <= ow; u += 2 * d) {
            for (double v = -oh; v <= oh; v += 2 * d) {
                const double au = std::abs(u), av = std::abs(v);
                if (au <= hl && av <= hw) {
                    continue;
                }
                const bool coaming = au <= hl + coaming_width_m && av <= hw + coaming_width_m;
                add(u, v, coaming ? coaming_top_m : outer_m);
            }
        }
        if (noise_m > 0) {
            std::mt19937 rng(seed);
            std::uniform_real_distribution<float> u(-static_cast<float>(noise_m),
                                                    static_cast<float>(noise_m));
            for (auto& p : pts) {
                p += Eigen::Vector3f(u(rng), u(rng), u(rng));
            }
        }
        return pts;
    }
};

}  // namespace hatch::test
