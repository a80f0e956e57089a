// A cycle object's corners against a truth cycle (truth.json, hatch-sim --truth-out), through
// hatch-eval's reader and edge-pair matcher (tools/hatch-eval), so that the daemon tests compare
// corners by the one rule hatch-eval and the scripts use: a corner is the pair of edges that meet
// there, never its index (docs/frames.md "Corners"). This file only turns the library's answer
// into what a gtest assertion wants.
#pragma once

#include "hatch/eval/eval.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cstddef>
#include <limits>
#include <optional>
#include <string>
#include <vector>

namespace hatch::daemon::test {

/// One truth corner's name ("x_min/y_min") and the distance to the corner of `obj` with the same
/// edge pair; infinity when `obj` has none (never a match by position alone).
struct TruthCornerError {
    std::string edges;
    double error_m = 0.0;
};

/// For each corner of `reference`, in its order, the distance to the corner of `obj` with the
/// same edge pair. `obj` is a cycle object, or anything else carrying `corners_p` and
/// `corner_edges` (its "tracked", its "result").
inline std::vector<TruthCornerError> CornerErrors(const nlohmann::json& obj,
                                                  const std::vector<eval::TruthCorner>& reference) {
    const std::vector<std::optional<double>> e =
        eval::CornerErrors(reference, eval::ParseCorners(obj, "cycle"));
    std::vector<TruthCornerError> out;
    for (std::size_t i = 0; i < reference.size(); ++i) {
        out.push_back({eval::CornerName(reference[i].key),
                       e[i].value_or(std::numeric_limits<double>::infinity())});
    }
    return out;
}

/// Against a truth cycle's `corners_p` (truth.json), in the truth's order.
inline std::vector<TruthCornerError> CornerErrors(const nlohmann::json& obj,
                                                  const nlohmann::json& truth_corners) {
    return CornerErrors(obj, eval::ParseTruthCorners(truth_corners, "truth.json"));
}

/// Against another cycle object's corners (the same scene replayed another way), in its order.
inline std::vector<TruthCornerError> CornerShifts(const nlohmann::json& obj,
                                                  const nlohmann::json& reference_cycle) {
    return CornerErrors(obj, eval::ParseCorners(reference_cycle, "reference cycle"));
}

/// The largest of CornerErrors: infinity unless every truth corner has its namesake in `obj`.
inline double WorstCornerError(const nlohmann::json& obj, const nlohmann::json& truth_corners) {
    double worst = 0.0;
    for (const TruthCornerError& e : CornerErrors(obj, truth_corners)) {
        worst = std::max(worst, e.error_m);
    }
    return worst;
}

}  // namespace hatch::daemon::test
