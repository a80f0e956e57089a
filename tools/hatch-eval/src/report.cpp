// The report: the paper's Table 1 layout (§6.5), our ground-truth columns, and the same as JSON.
#include <cmath>
#include <cstdio>

#include "hatch/eval/eval.hpp"

namespace hatch::eval {

namespace {

using nlohmann::json;

std::string Fixed(std::optional<double> v, int decimals = 3) {
    if (!v) {
        return "–";
    }
    // A value that rounds to zero prints as 0, never as "-0.000".
    const double shown = std::abs(*v) < 0.5 * std::pow(10.0, -decimals) ? 0.0 : *v;
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.*f", decimals, shown);
    return buf;
}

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

json SummaryJson(const Summary& s, const char* p_name) {
    return {{"count", s.count}, {"mean", Opt(s.mean)}, {p_name, Opt(s.p)}, {"max", Opt(s.max)}};
}

json CycleJson(const CycleEval& c) {
    json j = {{"truth_index", c.truth_index}, {"matched", c.matched}, {"found", c.found}};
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
        json e = {{"offset_m", Opt(c.edge_offset_m[s])}, {"angle_deg", Opt(c.edge_angle_deg[s])}};
        if (c.found_edges[s]) {
            e["found"] = {{"rho_m", c.found_edges[s]->rho_m},
                          {"theta_deg", c.found_edges[s]->theta_deg}};
        }
        edges[kSideNames[s]] = e;
    }
    j["edges"] = edges;
    j["size_error_m"] = {Opt(c.size_error_m[0]), Opt(c.size_error_m[1])};
    j["t2_ms"] = Opt(c.t2_ms);
    return j;
}

}  // namespace

std::string MarkdownReport(const std::vector<DatasetEval>& datasets) {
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
    return md;
}

json JsonReport(const std::vector<DatasetEval>& datasets) {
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
    return json{{"datasets", out}};
}

}  // namespace hatch::eval
