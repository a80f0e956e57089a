// A cycle object's corners against a truth cycle (truth.json, hatch-sim --truth-out), matched by
// edge pair: corner i of a cycle joins the two edges named in corner_edges[i] (frames.md), and
// truth.json names each of its corners' edges. One place for every test that compares.
#pragma once

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <string>
#include <vector>

namespace hatch::daemon::test {

/// For each of the four corners of `obj` (a cycle object, or its "tracked"): the distance to the
/// truth corner with the same edge pair; infinity when the truth has none (never a match by
/// position alone).
inline std::vector<double> CornerErrors(const nlohmann::json& obj,
                                        const nlohmann::json& truth_corners) {
    std::vector<double> out;
    for (std::size_t k = 0; k < 4; ++k) {
        const std::string edges = obj["corner_edges"][k].get<std::string>();
        double d = std::numeric_limits<double>::infinity();
        for (const auto& t : truth_corners) {
            if (t["edges"][0].get<std::string>() + "/" + t["edges"][1].get<std::string>() ==
                edges) {
                d = std::hypot(obj["corners_p"][k][0].get<double>() - t["xy_m"][0].get<double>(),
                               obj["corners_p"][k][1].get<double>() - t["xy_m"][1].get<double>());
            }
        }
        out.push_back(d);
    }
    return out;
}

inline double WorstCornerError(const nlohmann::json& obj, const nlohmann::json& truth_corners) {
    const std::vector<double> e = CornerErrors(obj, truth_corners);
    return *std::max_element(e.begin(), e.end());
}

}  // namespace hatch::daemon::test
