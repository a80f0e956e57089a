// The core's corners against the analytic hatch's own, through hatch-eval's edge-pair matcher
// (tools/hatch-eval), so that the core tests compare corners by the same rule as hatch-eval and
// the scripts: a corner is the pair of edges that meet, never its index (docs/frames.md "Corners").
#pragma once

#include "hatch/eval/eval.hpp"
#include "hatch/result.hpp"

#include "synthetic_hatch.hpp"

#include <algorithm>
#include <array>
#include <limits>
#include <optional>
#include <string>
#include <vector>

namespace hatch::test {

/// The hatch's four truth corners, each named by its edge pair: x_min is the hatch-local −u
/// side, y_min the −v side (SyntheticHatch::Corner).
inline std::vector<eval::TruthCorner> TruthCornersOf(const SyntheticHatch& h) {
    std::vector<eval::TruthCorner> out;
    for (const int su : {-1, 1}) {
        for (const int sv : {-1, 1}) {
            const std::string name =
                std::string(su < 0 ? "x_min" : "x_max") + "/" + (sv < 0 ? "y_min" : "y_max");
            const Eigen::Vector2d p = h.Corner(su, sv);
            out.push_back({eval::CornerKeyOf(name).value(), {p.x(), p.y()}});
        }
    }
    return out;
}

/// The core's corners keyed by the names of their two edges; a pair that is no corner gets key
/// 0, which matches no truth corner.
inline std::vector<eval::KeyedCorner> KeyedCornersOf(const std::array<Corner, 4>& corners) {
    std::vector<eval::KeyedCorner> out;
    for (const Corner& c : corners) {
        const auto key = eval::CornerKeyOf(std::string(SideName(c.a)) + "/" + SideName(c.b));
        out.push_back({key.value_or(0U), {c.p_m.x(), c.p_m.y()}});
    }
    return out;
}

/// Per truth corner (TruthCornersOf's order): its name and the distance to the found corner of
/// the same edge pair, infinity when the core reported none.
struct CornerError {
    std::string edges;
    double error_m = 0.0;
};
inline std::vector<CornerError> CornerErrorsOf(const std::array<Corner, 4>& corners,
                                               const SyntheticHatch& h) {
    const std::vector<eval::TruthCorner> truth = TruthCornersOf(h);
    const std::vector<std::optional<double>> e = eval::CornerErrors(truth, KeyedCornersOf(corners));
    std::vector<CornerError> out;
    for (std::size_t i = 0; i < truth.size(); ++i) {
        out.push_back({eval::CornerName(truth[i].key),
                       e[i].value_or(std::numeric_limits<double>::infinity())});
    }
    return out;
}

/// The largest of CornerErrorsOf: infinity unless every truth corner was found.
inline double WorstCornerError(const std::array<Corner, 4>& corners, const SyntheticHatch& h) {
    double worst = 0.0;
    for (const CornerError& e : CornerErrorsOf(corners, h)) {
        worst = std::max(worst, e.error_m);
    }
    return worst;
}

/// The same against truth corners the core computed itself (from the truth's lines): the
/// largest distance between corners of the same edge pair, infinity when one has no namesake.
inline double WorstCornerError(const std::array<Corner, 4>& corners,
                               const std::array<Corner, 4>& truth) {
    double worst = 0.0;
    for (const auto& e : eval::CornerErrors(KeyedCornersOf(truth), KeyedCornersOf(corners))) {
        worst = std::max(worst, e.value_or(std::numeric_limits<double>::infinity()));
    }
    return worst;
}

}  // namespace hatch::test
