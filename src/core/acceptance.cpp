#include "hatch/acceptance.hpp"

#include "hatch/edges.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>

namespace hatch {

namespace {

Family FamilyOf(std::size_t side) {
    return side < 2 ? Family::kAlongY : Family::kAlongX;  // x_min, x_max lie along y
}
bool Negative(std::size_t side) {
    return side == 0 || side == 2;
}
bool Finite(const LineCandidate& c) {
    return std::isfinite(c.line.rho_m) && std::isfinite(c.line.theta_rad) &&
           std::isfinite(c.segment_length_m) && c.segment_start_m.allFinite() &&
           c.segment_end_m.allFinite();
}

}  // namespace

void AcceptanceConfig::Validate() const {
    auto in = [](double v, double lo, double hi, const char* name) {
        if (!(std::isfinite(v) && v >= lo && v <= hi)) {
            throw std::invalid_argument(std::string("hatch.acceptance.") + name + " must be in [" +
                                        std::to_string(lo) + ", " + std::to_string(hi) + "]");
        }
    };
    in(min_expected_fraction, 0.05, 1.0, "min_expected_fraction");
    in(min_segment_m, 0.1, 100.0, "min_segment_m");
    in(min_confidence, 0.0, 1.0, "min_confidence");
    in(gate_sigmas, 0.5, 100.0, "gate_sigmas");
    in(gate_floor_m, 0.01, 10.0, "gate_floor_m");
    in(gate_floor_theta_rad, 0.0001, 0.5, "gate_floor_theta_rad");
}

ExpectedWalls ExpectedFromPrediction(const PredictedWalls& p, const AcceptanceConfig& config) {
    ExpectedWalls out;
    if (!config.enabled || !(p.confidence >= config.min_confidence)) {
        return out;
    }
    for (std::size_t s = 0; s < 4; ++s) {
        ExpectedWall& e = out[s];
        e.line = p.lines[s];
        e.sigma_m = p.sigma_rho_m[s];
        e.sigma_theta_rad = p.sigma_theta_rad[s];
        e.length_m = s < 2 ? p.size_m.y() : p.size_m.x();
        e.source = "track";
        e.known = std::isfinite(e.line.rho_m) && std::isfinite(e.line.theta_rad) &&
                  std::isfinite(e.sigma_m) && std::isfinite(e.sigma_theta_rad) && e.length_m > 0.0;
    }
    return out;
}

ExpectedWalls ExpectedFromKnownSize(std::span<const LineCandidate> candidates,
                                    const Eigen::Vector2d& size_m,
                                    double tolerance_m) {
    ExpectedWalls out;
    for (std::size_t axis = 0; axis < 2; ++axis) {
        const Family fam = axis == 0 ? Family::kAlongY : Family::kAlongX;
        const NearestPair pair = SelectNearest(candidates, fam);
        if (pair.negative.has_value() == pair.positive.has_value()) {
            continue;  // both seen (nothing to expect) or neither (nothing to expect it from)
        }
        const double size = size_m(static_cast<Eigen::Index>(axis));
        const double other = size_m(static_cast<Eigen::Index>(1 - axis));
        if (!(size > 0.0 && other > 0.0)) {
            continue;
        }
        const bool have_negative = pair.negative.has_value();
        const LineCandidate& seen = candidates[have_negative ? *pair.negative : *pair.positive];
        const std::size_t missing = axis * 2 + (have_negative ? 1U : 0U);
        ExpectedWall& e = out[missing];
        e.line = {seen.line.rho_m + (have_negative ? size : -size), seen.line.theta_rad};
        e.sigma_m = tolerance_m;
        e.sigma_theta_rad = 0.0;  // parallel to the wall seen; the gate's floor and c / length
        e.length_m = other;
        e.source = "known size";
        // The expected wall must stay on its own side of the origin (Assumption 2).
        e.known = Negative(missing) ? e.line.rho_m < 0.0 : e.line.rho_m > 0.0;
    }
    return out;
}

int AcceptExpected(std::span<LineCandidate> candidates,
                   const ExpectedWalls& expected,
                   const AcceptanceConfig& config,
                   double cell_size_m) {
    if (!config.enabled) {
        return 0;
    }
    int accepted = 0;
    for (std::size_t s = 0; s < 4; ++s) {
        const ExpectedWall& e = expected[s];
        if (!e.known) {
            continue;
        }
        const Family fam = FamilyOf(s);
        const bool negative = Negative(s);
        auto on_side = [&](const LineCandidate& c) {
            return c.family == fam && (c.line.rho_m < 0.0) == negative && c.line.rho_m != 0.0;
        };
        if (std::any_of(candidates.begin(), candidates.end(),
                        [&](const LineCandidate& c) { return on_side(c) && c.accepted; })) {
            continue;  // the side has a wall by the absolute rule: Eq. (7) decides there
        }
        const double need =
            std::max(config.min_segment_m, config.min_expected_fraction * e.length_m);
        const double gate_m = std::max(config.gate_floor_m, config.gate_sigmas * e.sigma_m);
        const double cos_e = std::cos(e.line.theta_rad), sin_e = std::sin(e.line.theta_rad);
        int best = -1;
        double best_offset = 0.0;
        for (std::size_t i = 0; i < candidates.size(); ++i) {
            const LineCandidate& c = candidates[i];
            if (!on_side(c) || c.duplicate || !Finite(c) || c.segment_length_m < need) {
                continue;
            }
            // Where the segment lies against the expected line, and how far it turns from it
            // (a short segment's own θ is only known to about c / its length).
            const Eigen::Vector2d mid = 0.5 * (c.segment_start_m + c.segment_end_m);
            const double offset = std::abs(mid.x() * cos_e + mid.y() * sin_e - e.line.rho_m);
            const double gate_t =
                std::max(config.gate_floor_theta_rad, config.gate_sigmas * e.sigma_theta_rad) +
                cell_size_m / c.segment_length_m;
            const double dtheta = std::abs(
                std::remainder(c.line.theta_rad - e.line.theta_rad, 2.0 * std::numbers::pi));
            if (offset > gate_m || dtheta > gate_t) {
                continue;
            }
            const bool better =
                best < 0 || offset < best_offset - 1e-9 ||
                (std::abs(offset - best_offset) <= 1e-9 &&
                 c.segment_length_m > candidates[static_cast<std::size_t>(best)].segment_length_m);
            if (better) {
                best = static_cast<int>(i);
                best_offset = offset;
            }
        }
        if (best >= 0) {
            LineCandidate& c = candidates[static_cast<std::size_t>(best)];
            c.accepted = true;
            c.acceptance = Acceptance::kExpected;
            ++accepted;
        }
    }
    return accepted;
}

}  // namespace hatch
