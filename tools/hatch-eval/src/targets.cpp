// The targets "What to measure and report", checked per dataset and over the suite,
// and one paragraph per miss written from the data: which scenario, which cycle, which wall,
// and what the result says about it. Reported, never asserted.
#include <algorithm>
#include <cmath>

#include "format.hpp"
#include "hatch/eval/eval.hpp"

namespace hatch::eval {

namespace {

using detail::Fixed;
using detail::Signed;

/// Cycles named one by one in a paragraph before the rest are summarised.
constexpr std::size_t kMaxListed = 5;
/// Corners named in a corner-error paragraph.
constexpr std::size_t kMaxCorners = 3;
/// A reported edge closer to truth than this is "within" in a not-found paragraph, m.
constexpr double kEdgeNoteworthy_m = 0.05;

constexpr std::size_t Idx(Target t) {
    return static_cast<std::size_t>(t);
}

/// +1 when a positive offset (towards +x or +y) points into the opening: x_min and y_min.
double InwardSign(std::size_t side) {
    return side == 0 || side == 2 ? 1.0 : -1.0;
}

std::string CycleName(const CycleEval& c) {
    std::string n = "cycle " + std::to_string(c.truth_index);
    return c.matched ? n + " (seq " + std::to_string(c.seq) + ")" : n + " (no result)";
}

/// x edges are lines of PM^y, y edges of PM^x (docs/frames.md "The grid and the images"); the debug
/// image of the cycle is named by its seq (hatchd replay --debug-dir).
std::string ImageHint(const CycleEval& c, std::size_t side) {
    if (!c.matched) {
        return "";
    }
    return " (image: `cycle_" + std::to_string(c.seq) + (side < 2 ? "_pmy.png" : "_pmx.png") +
           "` from `hatchd replay --debug-dir`)";
}

/// "x_max 0.123 m outside the opening, turned +0.30°, 412 votes over 9.8 m".
std::string DescribeEdge(const CycleEval& c, std::size_t s) {
    std::string t = kSideNames[s];
    if (!c.edge_offset_m[s]) {
        return t + " not reported";
    }
    const double off = *c.edge_offset_m[s];
    t += " " + Fixed(std::abs(off)) + " m " + (off * InwardSign(s) >= 0.0 ? "inside" : "outside") +
         " the opening";
    if (c.edge_angle_deg[s] && std::abs(*c.edge_angle_deg[s]) >= 0.05) {
        t += ", turned " + Signed(*c.edge_angle_deg[s], 2) + "°";
    }
    if (c.edge_votes[s]) {
        t += ", " + Fixed(c.edge_votes[s], 0) + " votes";
        if (c.edge_length_m[s]) {
            t += " over " + Fixed(c.edge_length_m[s], 1) + " m";
        }
    }
    return t;
}

/// The side of the two (or four) given whose reported offset is largest; kSides when none.
std::size_t WorstSide(const CycleEval& c, unsigned mask) {
    std::size_t worst = kSides;
    double top = -1.0;
    for (std::size_t s = 0; s < kSides; ++s) {
        if ((mask & (1U << s)) == 0U) {
            continue;
        }
        const double a = c.edge_offset_m[s] ? std::abs(*c.edge_offset_m[s]) : 1e300;  // absent
        if (a > top) {
            top = a;
            worst = s;
        }
    }
    return worst;
}

std::string CornerLine(const CycleEval& c, std::size_t k) {
    const CornerKey key = c.corner_keys[k];
    std::string t = CycleName(c) + ", corner " + CornerName(key) + " " +
                    Fixed(c.corner_error_m[k]) + " m off: ";
    bool first = true;
    for (std::size_t s = 0; s < kSides; ++s) {
        if ((key & (1U << s)) != 0U) {
            t += (first ? "" : "; ") + DescribeEdge(c, s);
            first = false;
        }
    }
    const std::size_t w = WorstSide(c, key);
    return w < kSides ? t + ImageHint(c, w) : t;
}

struct CornerRef {
    double error_m;
    std::size_t cycle;
    std::size_t corner;
};

std::vector<CornerRef> CornersOf(const DatasetEval& d) {
    std::vector<CornerRef> out;
    for (std::size_t i = 0; i < d.cycles.size(); ++i) {
        for (std::size_t k = 0; k < d.cycles[i].corner_error_m.size(); ++k) {
            if (d.cycles[i].corner_error_m[k]) {
                out.push_back({*d.cycles[i].corner_error_m[k], i, k});
            }
        }
    }
    // Worst first; ties in truth order so the text is deterministic.
    std::stable_sort(out.begin(), out.end(),
                     [](const CornerRef& a, const CornerRef& b) { return a.error_m > b.error_m; });
    return out;
}

void Judge(TargetCheck& c, std::optional<double> value, double limit, const std::string& unit) {
    c.value = value;
    if (!value) {
        c.figure = "–";
        return;
    }
    c.met = std::abs(*value) <= limit;
    c.figure = Fixed(value) + " " + unit;
}

TargetCheck Detection(const DatasetEval& d) {
    TargetCheck c;
    std::size_t eligible = 0, found = 0;
    std::vector<const CycleEval*> missed;
    for (const CycleEval& e : d.cycles) {
        if (!e.all_walls_visible) {
            continue;
        }
        ++eligible;
        found += e.found ? 1U : 0U;
        if (!e.found) {
            missed.push_back(&e);
        }
    }
    if (eligible == 0) {
        c.figure = "– (no cycle with all walls visible)";
        return c;
    }
    c.value = static_cast<double>(found) / static_cast<double>(eligible);
    c.met = found == eligible;
    c.figure = std::to_string(found) + "/" + std::to_string(eligible);
    for (std::size_t k = 0; k < missed.size() && k < kMaxListed; ++k) {
        const CycleEval& e = *missed[k];
        std::string p = "**" + d.name + ", detection**: " + CycleName(e) + ", all four walls " +
                        (e.walls_visible_known ? "visible" : "assumed visible") +
                        ", was not found: " + (e.reason.empty() ? "no reason given" : e.reason) +
                        ".";
        if (e.matched) {
            std::string off, ok;
            for (std::size_t s = 0; s < kSides; ++s) {
                if (!e.edge_offset_m[s] || std::abs(*e.edge_offset_m[s]) > kEdgeNoteworthy_m) {
                    off += (off.empty() ? "" : "; ") + DescribeEdge(e, s);
                } else {
                    ok += (ok.empty() ? "" : ", ") + std::string(kSideNames[s]);
                }
            }
            if (!off.empty()) {
                p += " Against truth: " + off;
                p +=
                    ok.empty() ? "." : "; " + ok + " within " + Fixed(kEdgeNoteworthy_m, 2) + " m.";
                const std::size_t w = WorstSide(e, 0xFU);
                p += w < kSides ? ImageHint(e, w) : "";
            } else {
                p += " Every reported edge lies within " + Fixed(kEdgeNoteworthy_m, 2) +
                     " m of truth.";
            }
        }
        c.misses.push_back(p);
    }
    if (missed.size() > kMaxListed) {
        c.misses.push_back("**" + d.name +
                           ", detection**: " + std::to_string(missed.size() - kMaxListed) +
                           " more cycle(s) not found; per-cycle reasons in the JSON report.");
    }
    return c;
}

TargetCheck CornerCheck(const DatasetEval& d, bool p95, const TargetConfig& t) {
    TargetCheck c;
    const double limit = p95 ? t.corner_p95_max_m : t.corner_max_max_m;
    Judge(c, p95 ? d.corner_error_m.p : d.corner_error_m.max, limit, "m");
    if (!c.met || *c.met) {
        return c;
    }
    const std::vector<CornerRef> corners = CornersOf(d);
    std::size_t above = 0;
    for (const CornerRef& r : corners) {
        above += r.error_m > (p95 ? t.corner_p95_max_m : t.corner_max_max_m) ? 1U : 0U;
    }
    std::string p = "**" + d.name + ", corner " + (p95 ? "p95" : "max") + "**: " + Fixed(c.value) +
                    " m over " + std::to_string(corners.size()) + " corners (target ≤ " +
                    Fixed(limit, 2) + " m); " + std::to_string(above) + " corner(s) above " +
                    Fixed(limit, 2) + " m. ";
    const std::size_t n = std::min<std::size_t>(p95 ? kMaxCorners : 1U, corners.size());
    p += n == 1 ? "Worst: " : "Worst " + std::to_string(n) + ": ";
    for (std::size_t k = 0; k < n; ++k) {
        p += (k == 0 ? "" : " — ") + CornerLine(d.cycles[corners[k].cycle], corners[k].corner);
    }
    c.misses.push_back(p + ".");
    return c;
}

TargetCheck AshCheck(const DatasetEval& d, std::size_t axis, const TargetConfig& t) {
    TargetCheck c;
    Judge(c, d.size[axis].ash_m, t.ash_abs_max_m, "m");
    if (!c.met || *c.met) {
        return c;
    }
    const char* axis_name = axis == 0 ? "x" : "y";
    std::size_t n = 0;
    for (const CycleEval& e : d.cycles) {
        n += e.size_error_m[axis] ? 1U : 0U;
    }
    std::string p = "**" + d.name + ", |ASH| " + axis_name + "**: ASH " + Signed(*c.value) +
                    " m over " + std::to_string(n) + " found cycle(s) (target |ASH| ≤ " +
                    Fixed(t.ash_abs_max_m, 2) + " m): the opening is found " +
                    (*c.value < 0.0 ? "short" : "long") + " along " + axis_name + ".";
    // Which wall carries the bias: the mean offset of each of the axis's two edges.
    std::string sides;
    for (std::size_t s = 2 * axis; s < 2 * axis + 2; ++s) {
        double sum = 0.0;
        std::size_t k = 0;
        for (const CycleEval& e : d.cycles) {
            if (e.found && e.edge_offset_m[s]) {
                sum += *e.edge_offset_m[s];
                ++k;
            }
        }
        if (k > 0) {
            const double mean = sum / static_cast<double>(k);
            sides += (sides.empty() ? "" : ", ") + std::string(kSideNames[s]) + " " +
                     Fixed(std::abs(mean)) + " m " +
                     (mean * InwardSign(s) >= 0.0 ? "inside" : "outside");
        }
    }
    if (!sides.empty()) {
        p += " On average " + sides + " the opening.";
    }
    for (const CycleEval& e : d.cycles) {
        if (e.size_error_m[axis] && d.size[axis].msh_m &&
            *e.size_error_m[axis] == *d.size[axis].msh_m) {
            p += " MSH " + Signed(*d.size[axis].msh_m) + " m in " + CycleName(e) +
                 ImageHint(e, 2 * axis) + ".";
            break;
        }
    }
    c.misses.push_back(p);
    return c;
}

TargetCheck PstdCheck(const DatasetEval& d, const TargetConfig& t) {
    TargetCheck c;
    std::size_t worst = kSides;
    for (std::size_t s = 0; s < kSides; ++s) {
        if (d.pstd_m[s] && (worst == kSides || *d.pstd_m[s] > *d.pstd_m[worst])) {
            worst = s;
        }
    }
    if (worst == kSides) {
        c.figure = "–";
        return c;
    }
    Judge(c, d.pstd_m[worst], t.pstd_max_m, "m");
    c.figure += " at " + std::string(kSideNames[worst]);
    for (std::size_t s = 0; s < kSides; ++s) {
        if (!d.pstd_m[s] || *d.pstd_m[s] <= t.pstd_max_m) {
            continue;
        }
        const CycleEval* top = nullptr;
        std::size_t n = 0;
        for (const CycleEval& e : d.cycles) {
            if (e.stretch_deviation_m[s]) {
                ++n;
                if (top == nullptr ||
                    std::abs(*e.stretch_deviation_m[s]) > std::abs(*top->stretch_deviation_m[s])) {
                    top = &e;
                }
            }
        }
        std::string p = "**" + d.name + ", PSTD " + kSideNames[s] + "**: " + Fixed(d.pstd_m[s]) +
                        " m over " + std::to_string(n) +
                        " cycle(s) where that wall did not move (target ≤ " +
                        Fixed(t.pstd_max_m, 2) + " m).";
        if (top != nullptr) {
            p += " The largest deviation from its stretch's mean: " +
                 Signed(*top->stretch_deviation_m[s]) + " m in " + CycleName(*top) + ", where " +
                 DescribeEdge(*top, s) + ImageHint(*top, s) + ".";
        }
        c.misses.push_back(p);
    }
    return c;
}

TargetCheck T2Check(const DatasetEval& d, const TargetConfig& t) {
    TargetCheck c;
    Judge(c, d.t2_ms.p, t.t2_p99_max_ms, "ms");
    if (!c.met || *c.met) {
        return c;
    }
    const CycleEval* slowest = nullptr;
    std::size_t above = 0;
    for (const CycleEval& e : d.cycles) {
        if (e.t2_ms) {
            above += *e.t2_ms > t.t2_p99_max_ms ? 1U : 0U;
            if (slowest == nullptr || *e.t2_ms > *slowest->t2_ms) {
                slowest = &e;
            }
        }
    }
    std::string p = "**" + d.name + ", T2 p99**: " + Fixed(c.value) + " ms over " +
                    std::to_string(d.t2_ms.count) + " cycle(s) (target ≤ " +
                    Fixed(t.t2_p99_max_ms, 2) + " ms); " + std::to_string(above) +
                    " cycle(s) above the target";
    if (slowest != nullptr) {
        p += ", the slowest " + CycleName(*slowest) + " at " + Fixed(slowest->t2_ms) + " ms";
    }
    c.misses.push_back(p +
                       ". T2 is wall-clock time of the scan-end step and includes whatever "
                       "else the machine ran at that moment.");
    return c;
}

/// The suite row: detection, corner error and T2 pooled over every cycle; |ASH| and PSTD the
/// worst dataset. It needs no paragraphs of its own: a pooled miss always has a dataset miss
/// behind it (for a nearest-rank percentile, Σ⌊(1 − q)·n_i⌋ ≤ ⌊(1 − q)·Σn_i⌋, so if every
/// dataset keeps its values above the limit within its allowance, the pool does too).
TargetRow SuiteRow(const std::vector<DatasetEval>& datasets,
                   const std::vector<TargetRow>& rows,
                   const TargetConfig& t) {
    TargetRow row;
    row.name = "suite";
    std::size_t eligible = 0, found = 0;
    std::vector<double> corners, t2;
    for (const DatasetEval& d : datasets) {
        for (const CycleEval& e : d.cycles) {
            if (e.all_walls_visible) {
                ++eligible;
                found += e.found ? 1U : 0U;
            }
            for (const auto& k : e.corner_error_m) {
                if (k) {
                    corners.push_back(*k);
                }
            }
            if (e.t2_ms) {
                t2.push_back(*e.t2_ms);
            }
        }
    }
    TargetCheck& det = row.checks[Idx(Target::kDetection)];
    if (eligible > 0) {
        det.value = static_cast<double>(found) / static_cast<double>(eligible);
        det.met = found == eligible;
        det.figure = std::to_string(found) + "/" + std::to_string(eligible);
    } else {
        det.figure = "–";
    }
    Judge(row.checks[Idx(Target::kCornerP95)], Percentile(corners, 0.95), t.corner_p95_max_m, "m");
    Judge(row.checks[Idx(Target::kCornerMax)],
          corners.empty()
              ? std::nullopt
              : std::optional<double>(*std::max_element(corners.begin(), corners.end())),
          t.corner_max_max_m, "m");
    Judge(row.checks[Idx(Target::kT2P99)], Percentile(t2, 0.99), t.t2_p99_max_ms, "ms");
    // Worst dataset for the per-dataset statistics.
    for (const Target k : {Target::kAshX, Target::kAshY, Target::kPstd}) {
        const TargetCheck* worst = nullptr;
        std::size_t at = 0;
        for (std::size_t i = 0; i < rows.size(); ++i) {
            const TargetCheck& c = rows[i].checks[Idx(k)];
            if (c.value && (worst == nullptr || std::abs(*c.value) > std::abs(*worst->value))) {
                worst = &c;
                at = i;
            }
        }
        TargetCheck& s = row.checks[Idx(k)];
        if (worst == nullptr) {
            s.figure = "–";
            continue;
        }
        s.value = worst->value;
        s.met = worst->met;
        s.figure = worst->figure + " in " + rows[at].name;
    }
    return row;
}

}  // namespace

std::vector<TargetRow> CheckTargets(const std::vector<DatasetEval>& datasets,
                                    const TargetConfig& targets) {
    std::vector<TargetRow> rows;
    for (const DatasetEval& d : datasets) {
        TargetRow r;
        r.name = d.name;
        r.checks[Idx(Target::kDetection)] = Detection(d);
        r.checks[Idx(Target::kCornerP95)] = CornerCheck(d, true, targets);
        r.checks[Idx(Target::kCornerMax)] = CornerCheck(d, false, targets);
        r.checks[Idx(Target::kAshX)] = AshCheck(d, 0, targets);
        r.checks[Idx(Target::kAshY)] = AshCheck(d, 1, targets);
        r.checks[Idx(Target::kPstd)] = PstdCheck(d, targets);
        r.checks[Idx(Target::kT2P99)] = T2Check(d, targets);
        rows.push_back(std::move(r));
    }
    rows.push_back(SuiteRow(datasets, rows, targets));
    return rows;
}

}  // namespace hatch::eval
