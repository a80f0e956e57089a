// The report: the paper's Table 1 layout (§6.5), our ground-truth columns, and the same as JSON.
#include "format.hpp"
#include "hatch/eval/eval.hpp"

namespace hatch::eval {

namespace {

using detail::Fixed;
using nlohmann::json;

/// Table 1 column 3: 'OL' when the cargo reaches above the coaming top (§6.5).
std::string Gap(std::optional<double> gap_m) {
    if (!gap_m) {
        return "–";
    }
    return *gap_m <= 0.0 ? "OL" : Fixed(gap_m, 2);
}

json Opt(std::optional<double> v) {
    return v ? json(*v) : json(nullptr);
}

json SummaryJson(const Summary& s, const char* p_name) {
    return {{"count", s.count}, {"mean", Opt(s.mean)}, {p_name, Opt(s.p)}, {"max", Opt(s.max)}};
}

json Pair(const std::array<double, 2>& v) {
    return json::array({v[0], v[1]});
}

json CycleJson(const CycleEval& c) {
    json j = {{"truth_index", c.truth_index}, {"matched", c.matched}, {"found", c.found}};
    j["scan"] = {{"start", c.scan_start_s}, {"end", c.scan_end_s}};
    j["all_walls_visible"] = c.all_walls_visible;
    j["walls_visible_known"] = c.walls_visible_known;
    if (c.matched) {
        j["seq"] = c.seq;
        j["overlap_s"] = c.overlap_s;
    }
    if (!c.reason.empty()) {
        j["reason"] = c.reason;
    }
    json corners = json::array();
    for (std::size_t i = 0; i < c.corner_keys.size(); ++i) {
        corners.push_back(
            {{"edges", CornerName(c.corner_keys[i])}, {"error_m", Opt(c.corner_error_m[i])}});
    }
    j["corners"] = corners;
    json edges = json::object();
    for (std::size_t s = 0; s < kSides; ++s) {
        // Positions along the truth normal at the truth edge's midpoint (the midpoint lies on
        // the truth line, so the truth position is ρ): what tools/plot-results.py draws per
        // cycle, as the paper's Figure 12.
        const double truth_pos = c.truth_edges[s].rho_m;
        json e = {{"offset_m", Opt(c.edge_offset_m[s])},
                  {"angle_deg", Opt(c.edge_angle_deg[s])},
                  {"truth", {{"rho_m", truth_pos}, {"theta_deg", c.truth_edges[s].theta_deg}}},
                  {"truth_position_m", truth_pos},
                  {"found_position_m",
                   c.edge_offset_m[s] ? json(truth_pos + *c.edge_offset_m[s]) : json(nullptr)},
                  {"votes", Opt(c.edge_votes[s])},
                  {"length_m", Opt(c.edge_length_m[s])},
                  {"stretch_deviation_m", Opt(c.stretch_deviation_m[s])}};
        if (c.found_edges[s]) {
            e["found"] = {{"rho_m", c.found_edges[s]->rho_m},
                          {"theta_deg", c.found_edges[s]->theta_deg}};
        }
        edges[kSideNames[s]] = e;
    }
    j["edges"] = edges;
    j["truth_size_m"] = Pair(c.truth_size_m);
    j["found_size_m"] = c.found_size_m ? Pair(*c.found_size_m) : json(nullptr);
    j["size_error_m"] = {Opt(c.size_error_m[0]), Opt(c.size_error_m[1])};
    j["t2_ms"] = Opt(c.t2_ms);
    // The PLC's answer (`result`, or the measurement when the cycle has none).
    json answer = {
        {"from_result", c.result_object}, {"valid", c.valid}, {"source", c.result_source}};
    if (!c.valid_reason.empty()) {
        answer["reason"] = c.valid_reason;
    }
    json answer_corners = json::array();
    for (std::size_t i = 0; i < c.corner_keys.size(); ++i) {
        answer_corners.push_back({{"edges", CornerName(c.corner_keys[i])},
                                  {"error_m", Opt(c.result_corner_error_m[i])},
                                  {"sigma_m", Opt(c.result_corner_sigma_m[i])}});
    }
    answer["corners"] = answer_corners;
    answer["size_m"] = c.result_size_m ? Pair(*c.result_size_m) : json(nullptr);
    json walls = json::object();
    for (std::size_t s = 0; s < kSides; ++s) {
        if (!c.result_wall_state[s].empty()) {
            walls[kSideNames[s]] = c.result_wall_state[s];
        }
    }
    answer["walls"] = walls;
    j["answer"] = answer;
    if (c.walls_visible_fraction) {
        json f = json::object();
        for (std::size_t s = 0; s < kSides; ++s) {
            f[kSideNames[s]] = (*c.walls_visible_fraction)[s];
        }
        j["walls_visible_fraction"] = f;
    }
    return j;
}

std::string Cell(const TargetCheck& c) {
    if (!c.met) {
        return c.figure;
    }
    return (*c.met ? "met (" : "**not met** (") + c.figure + ")";
}

std::string TargetsMarkdown(const std::vector<TargetRow>& rows, const TargetConfig& t) {
    std::string md = "\n## Targets (\"What to measure and report\")\n\n";
    md +=
        "Detection counts the cycles whose four walls are all visible (truth.json "
        "`walls_visible`; where hatch-sim does not say, all four count as visible). Over the "
        "suite, detection, corner error and T2 pool every cycle; |ASH| and PSTD are per-dataset "
        "statistics, so the suite row shows the worst dataset (PSTD: its worst edge).\n\n";
    md += "| Dataset | every cycle found | corner p95 ≤ " + Fixed(t.corner_p95_max_m, 2) +
          " m | corner max ≤ " + Fixed(t.corner_max_max_m, 2) + " m | \\|ASH\\| x ≤ " +
          Fixed(t.ash_abs_max_m, 2) + " m | \\|ASH\\| y ≤ " + Fixed(t.ash_abs_max_m, 2) +
          " m | PSTD ≤ " + Fixed(t.pstd_max_m, 2) + " m | T2 p99 ≤ " + Fixed(t.t2_p99_max_ms, 1) +
          " ms |\n";
    md += "|---|---|---|---|---|---|---|---|\n";
    for (const TargetRow& r : rows) {
        md += "| " + (r.name == "suite" ? std::string("**suite**") : r.name);
        for (const TargetCheck& c : r.checks) {
            md += " | " + Cell(c);
        }
        md += " |\n";
    }
    std::string why;
    for (const TargetRow& r : rows) {
        for (const TargetCheck& c : r.checks) {
            for (const std::string& m : c.misses) {
                why += (why.empty() ? "" : "\n") + m + "\n";
            }
        }
    }
    md += "\n### Where we fall short\n\n";
    md += why.empty() ? "Every target is met on every scenario and over the suite.\n" : why;
    return md;
}

json TargetsJson(const std::vector<TargetRow>& rows, const TargetConfig& t) {
    json out = {{"thresholds",
                 {{"corner_p95_max_m", t.corner_p95_max_m},
                  {"corner_max_max_m", t.corner_max_max_m},
                  {"ash_abs_max_m", t.ash_abs_max_m},
                  {"pstd_max_m", t.pstd_max_m},
                  {"t2_p99_max_ms", t.t2_p99_max_ms}}},
                {"rows", json::array()}};
    for (const TargetRow& r : rows) {
        json checks = json::object();
        for (std::size_t k = 0; k < kTargets; ++k) {
            const TargetCheck& c = r.checks[k];
            checks[kTargetKeys[k]] = {{"met", c.met ? json(*c.met) : json(nullptr)},
                                      {"value", Opt(c.value)},
                                      {"figure", c.figure},
                                      {"misses", c.misses}};
        }
        out["rows"].push_back({{"name", r.name}, {"checks", checks}});
    }
    return out;
}

// The exactly-full-hatch fit against truth, for the datasets whose cycles carry one.
std::string FullHatchMarkdown(const std::vector<DatasetEval>& datasets) {
    std::string rows;
    for (const DatasetEval& d : datasets) {
        const auto& f = d.full_hatch;
        if (f.fitted == 0) {
            continue;
        }
        std::string seen, inferred;
        for (std::size_t s = 0; s < kSides; ++s) {
            seen += (s ? " / " : "") + std::to_string(f.observed[s]);
            inferred += (s ? " / " : "") + std::to_string(f.inferred[s]);
        }
        rows += "| " + d.name + " | " + std::to_string(f.fitted) + " | " + std::to_string(f.found) +
                " | " + std::to_string(f.used) + " | " + seen + " | " + inferred + " | " +
                Fixed(f.corner_error_m.mean) + " | " + Fixed(f.corner_error_m.p) + " | " +
                Fixed(f.corner_error_m.max) + " | " + std::to_string(f.corners_over_limit) + " | " +
                std::to_string(f.observed_walls_wrong) + " |\n";
    }
    if (rows.empty()) {
        return "";
    }
    return "\n## The exactly full hatch (the known-size fit, \"full_hatch\")\n\n"
           "Cycles whose result carries the fit; walls per side x_min / x_max / y_min / y_max, "
           "seen (accepted or partial) or inferred from the size; corner error of the fit's own "
           "corners against truth. It must never be more than 0.2 m wrong, and never report as "
           "seen a wall that lies more than 0.2 m from the truth wall (or that truth says was out "
           "of view).\n\n"
           "| Dataset | Fitted | Found | Used | Walls seen | Walls inferred | Corner mean (m) | "
           "Corner p95 (m) | Corner max (m) | Corners > 0.2 m | Seen walls wrong |\n"
           "|---|---:|---:|---:|---|---|---:|---:|---:|---:|---:|\n" +
           rows;
}

}  // namespace

std::string MarkdownReport(const std::vector<DatasetEval>& datasets, const TargetConfig& targets) {
    std::string md;
    md += "## Table 1 layout (Jiang et al. 2022, §6.5)\n\n";
    md +=
        "Size errors are found − truth (m); HSTD and PSTD are sample standard deviations (m), "
        "PSTD pooled over the stretches where that truth edge did not move.\n\n";
    md +=
        "| Dataset | # Cycle | Hatch-Cargo Gap (m) | X ASH | X MSH | X HSTD | Y ASH | Y MSH | "
        "Y HSTD | X− PSTD | X+ PSTD | Y− PSTD | Y+ PSTD |\n";
    md += "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n";
    for (const DatasetEval& d : datasets) {
        md += "| " + d.name + " | " + std::to_string(d.truth_cycles) + " | " +
              Gap(d.hatch_cargo_gap_m);
        for (const SizeStats& s : d.size) {
            md += " | " + Fixed(s.ash_m) + " | " + Fixed(s.msh_m) + " | " + Fixed(s.hstd_m);
        }
        for (const auto& p : d.pstd_m) {
            md += " | " + Fixed(p);
        }
        md += " |\n";
    }
    md += "\n## Against ground truth (what the paper could not measure)\n\n";
    md +=
        "| Dataset | Truth cycles | Results | Found | Missing | Extra | Detection | "
        "Corner mean (m) | Corner p95 (m) | Corner max (m) | T2 mean (ms) | T2 p99 (ms) | "
        "T2 max (ms) |\n";
    md += "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n";
    for (const DatasetEval& d : datasets) {
        md += "| " + d.name + " | " + std::to_string(d.truth_cycles) + " | " +
              std::to_string(d.result_cycles) + " | " + std::to_string(d.found) + " | " +
              std::to_string(d.missing) + " | " + std::to_string(d.extras.size()) + " | " +
              Fixed(d.detection_rate) + " | " + Fixed(d.corner_error_m.mean) + " | " +
              Fixed(d.corner_error_m.p) + " | " + Fixed(d.corner_error_m.max) + " | " +
              Fixed(d.t2_ms.mean) + " | " + Fixed(d.t2_ms.p) + " | " + Fixed(d.t2_ms.max) + " |\n";
    }
    // Why a cycle was not found: the user's first question after the detection rate.
    std::string why;
    for (const DatasetEval& d : datasets) {
        for (const CycleEval& c : d.cycles) {
            if (!c.found) {
                why += "- " + d.name + " cycle " + std::to_string(c.truth_index) + ": " +
                       (c.reason.empty() ? std::string("not found") : c.reason) + "\n";
            }
        }
    }
    if (!why.empty()) {
        md += "\n### Cycles not found\n\n" + why;
    }
    md += FullHatchMarkdown(datasets);
    md += TargetsMarkdown(CheckTargets(datasets, targets), targets);
    return md;
}

json JsonReport(const std::vector<DatasetEval>& datasets, const TargetConfig& targets) {
    json out = json::array();
    for (const DatasetEval& d : datasets) {
        json j;
        j["name"] = d.name;
        j["truth_cycles"] = d.truth_cycles;
        j["result_cycles"] = d.result_cycles;
        j["matched"] = d.matched;
        j["missing"] = d.missing;
        j["extra"] = d.extras.size();
        j["found"] = d.found;
        j["detection_rate"] = Opt(d.detection_rate);
        j["hatch_cargo_gap_m"] = Opt(d.hatch_cargo_gap_m);
        j["overlapped"] = d.hatch_cargo_gap_m ? json(*d.hatch_cargo_gap_m <= 0.0) : json(nullptr);
        const char* axes[2] = {"x", "y"};
        for (std::size_t a = 0; a < 2; ++a) {
            j["size"][axes[a]] = {{"ash_m", Opt(d.size[a].ash_m)},
                                  {"msh_m", Opt(d.size[a].msh_m)},
                                  {"hstd_m", Opt(d.size[a].hstd_m)}};
        }
        for (std::size_t s = 0; s < kSides; ++s) {
            j["pstd_m"][kSideNames[s]] = Opt(d.pstd_m[s]);
        }
        j["corner_error_m"] = SummaryJson(d.corner_error_m, "p95");
        j["t2_ms"] = SummaryJson(d.t2_ms, "p99");
        {
            const auto& f = d.full_hatch;
            json fh = {{"fitted", f.fitted},
                       {"found", f.found},
                       {"used", f.used},
                       {"corner_error_m", SummaryJson(f.corner_error_m, "p95")},
                       {"corners_over_limit", f.corners_over_limit},
                       {"observed_walls_wrong", f.observed_walls_wrong},
                       {"limit_m", f.limit_m}};
            for (std::size_t s = 0; s < kSides; ++s) {
                fh["walls_observed"][kSideNames[s]] = f.observed[s];
                fh["walls_inferred"][kSideNames[s]] = f.inferred[s];
            }
            j["full_hatch"] = fh;
        }
        json cycles = json::array();
        for (const CycleEval& c : d.cycles) {
            cycles.push_back(CycleJson(c));
        }
        j["cycles"] = cycles;
        json extras = json::array();
        for (const ExtraResult& e : d.extras) {
            extras.push_back({{"seq", e.seq},
                              {"line", e.line},
                              {"scan_start", e.scan_start_s},
                              {"scan_end", e.scan_end_s}});
        }
        j["extras"] = extras;
        out.push_back(j);
    }
    return json{{"datasets", out},
                {"targets", TargetsJson(CheckTargets(datasets, targets), targets)}};
}

}  // namespace hatch::eval
