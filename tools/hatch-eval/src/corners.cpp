// The edge-pair contract: a corner is the pair of edges that meet there (docs/frames.md "Corners"),
// so every comparison of corners, in hatch-eval, in the tests and in the scripts that read
// hatch-eval's JSON, goes through the one matcher here.
#include <algorithm>
#include <cmath>

#include "hatch/eval/eval.hpp"

namespace hatch::eval {

namespace {

std::optional<std::size_t> SideIndex(std::string_view name) {
    for (std::size_t s = 0; s < kSides; ++s) {
        if (name == kSideNames[s]) {
            return s;
        }
    }
    return std::nullopt;
}

bool IsXEdge(std::size_t side) {
    return side == static_cast<std::size_t>(Side::kXMin) ||
           side == static_cast<std::size_t>(Side::kXMax);
}

}  // namespace

std::optional<CornerKey> CornerKeyOf(std::string_view name) {
    const std::size_t slash = name.find('/');
    if (slash == std::string_view::npos) {
        return std::nullopt;
    }
    const auto a = SideIndex(name.substr(0, slash));
    const auto b = SideIndex(name.substr(slash + 1));
    if (!a || !b || IsXEdge(*a) == IsXEdge(*b)) {
        return std::nullopt;
    }
    return (1U << *a) | (1U << *b);
}

std::string CornerName(CornerKey key) {
    std::string n;
    for (std::size_t s = 0; s < kSides; ++s) {
        if ((key & (1U << s)) != 0U) {
            n += n.empty() ? "" : "/";
            n += kSideNames[s];
        }
    }
    return n;
}

std::vector<std::optional<std::size_t>> MatchCorners(const std::vector<TruthCorner>& truth,
                                                     const std::vector<KeyedCorner>& found) {
    std::vector<std::optional<std::size_t>> out(truth.size());
    for (std::size_t i = 0; i < truth.size(); ++i) {
        for (std::size_t k = 0; k < found.size(); ++k) {
            if (found[k].key == truth[i].key) {
                out[i] = k;
                break;
            }
        }
    }
    return out;
}

std::vector<std::optional<double>> CornerErrors(const std::vector<TruthCorner>& truth,
                                                const std::vector<KeyedCorner>& found) {
    return CornerErrors(truth, found, MatchCorners(truth, found));
}

std::vector<std::optional<double>> CornerErrors(
    const std::vector<TruthCorner>& truth,
    const std::vector<KeyedCorner>& found,
    const std::vector<std::optional<std::size_t>>& match) {
    std::vector<std::optional<double>> out(truth.size());
    for (std::size_t i = 0; i < truth.size() && i < match.size(); ++i) {
        if (match[i] && *match[i] < found.size()) {
            const KeyedCorner& f = found[*match[i]];
            out[i] = std::hypot(f.xy_m[0] - truth[i].xy_m[0], f.xy_m[1] - truth[i].xy_m[1]);
        }
    }
    return out;
}

std::vector<CycleShift> CornerShifts(const std::vector<ResultCycle>& results,
                                     const std::vector<ResultCycle>& reference) {
    std::vector<CycleShift> out;
    for (std::size_t i = 0; i < std::max(results.size(), reference.size()); ++i) {
        CycleShift s;
        s.index = i;
        const ResultCycle* here = i < results.size() ? &results[i] : nullptr;
        const ResultCycle* ref = i < reference.size() ? &reference[i] : nullptr;
        s.found = here && here->found && !here->corners.empty();
        s.reference_found = ref && ref->found && !ref->corners.empty();
        if (s.reference_found) {
            const std::vector<std::optional<double>> e =
                CornerErrors(ref->corners, s.found ? here->corners : std::vector<KeyedCorner>{});
            double worst = 0.0;
            bool all = true;
            for (std::size_t k = 0; k < e.size(); ++k) {
                s.corners.emplace_back(ref->corners[k].key, e[k]);
                all = all && e[k].has_value();
                worst = std::max(worst, e[k].value_or(0.0));
            }
            if (all) {
                s.max_shift_m = worst;
            }
        }
        out.push_back(std::move(s));
    }
    return out;
}

}  // namespace hatch::eval
