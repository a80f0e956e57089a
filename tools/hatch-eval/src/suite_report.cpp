// The randomized suite's report as Markdown and JSON (suite.hpp). The JSON holds every figure the
// Markdown shows, so a report can be rebuilt or compared without the captures.
#include <cstdio>

#include "format.hpp"
#include "hatch/eval/suite.hpp"

namespace hatch::eval {

namespace {

using detail::Fixed;
using nlohmann::json;

json Opt(std::optional<double> v) {
    return v ? json(*v) : json(nullptr);
}

std::string Percent(std::optional<double> f) {
    if (!f) {
        return "–";
    }
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.1f %%", 100.0 * *f);
    return buf;
}

std::string Count(std::size_t n) {
    return std::to_string(n);
}

std::string Met(bool met) {
    return met ? "met" : "**not met**";
}

std::string ValidCell(const SuiteMethodStats& m) {
    return Count(m.valid_in_view) + " / " + Count(m.in_view) + " (" + Percent(m.valid_fraction) +
           ")";
}

std::string CornerCell(const SuiteMethodStats& m) {
    const Summary& s = m.corner_error_m;
    return Fixed(s.mean) + " / " + Fixed(s.p) + " / " + Fixed(s.max);
}

std::string Label(const SuiteReport& r, const std::string& key) {
    for (const SuiteMethod& m : r.methods) {
        if (m.key == key) {
            return m.label;
        }
    }
    return key;
}

std::string TargetsMarkdown(const SuiteReport& r, const SuiteGroup& all) {
    const SuiteTargets& t = r.targets;
    std::string md = "## Targets (reported, not asserted)\n\n| target |";
    std::string rule = "|---|";
    for (const SuiteMethod& m : r.methods) {
        md += " " + m.label + " |";
        rule += "---|";
    }
    md += "\n" + rule + "\n";
    std::string valid = "| valid answers among cycles with four walls in view ≥ " +
                        Percent(t.valid_fraction_min) + " |";
    std::string p95 =
        "| corner error p95 of valid answers ≤ " + Fixed(t.corner_p95_max_m, 2) + " m |";
    std::string max =
        "| corner error max of valid answers ≤ " + Fixed(t.corner_max_max_m, 2) + " m |";
    std::string wrong =
        "| valid answers with a corner more than " + Fixed(t.wrong_limit_m, 2) + " m off: none |";
    // Appended piece by piece: GCC 12 warns (wrongly, -Wrestrict) on "literal" + std::string&&.
    const auto judged = [](std::string& row, const std::string& figure, std::optional<bool> met) {
        row += ' ';
        row += figure;
        if (met) {
            row += ", ";
            row += Met(*met);
        }
        row += " |";
    };
    for (const SuiteMethod& method : r.methods) {
        const SuiteMethodStats& m = all.methods.at(method.key);
        const Summary& c = m.corner_error_m;
        const auto below = [](std::optional<double> v, double limit) {
            return v ? std::optional<bool>(*v <= limit) : std::nullopt;
        };
        judged(valid, ValidCell(m),
               m.valid_fraction ? std::optional<bool>(*m.valid_fraction >= t.valid_fraction_min)
                                : std::nullopt);
        judged(p95, Fixed(c.p), below(c.p, t.corner_p95_max_m));
        judged(max, Fixed(c.max), below(c.max, t.corner_max_max_m));
        judged(wrong, Count(m.wrong) + " of " + Count(m.valid), m.wrong == 0);
    }
    return md + valid + "\n" + p95 + "\n" + max + "\n" + wrong + "\n\n";
}

// Whether each method's σ covers its errors: the corner σ goes to the PLC with the corners, and
// a σ that is too small is as wrong as a corner.
std::string SigmaMarkdown(const SuiteReport& r, const SuiteGroup& all) {
    std::string md =
        "## The corners' σ\n\nEach corner of a valid answer that states its σ "
        "(the `corner_sigma_m` of the cycle's `result`): its error against truth over that σ. A σ "
        "that covers the error keeps this under 3.\n\n| method | corners | error / σ: mean / "
        "p99 / max | over 3 σ |\n|---|---|---|---|\n";
    for (const SuiteMethod& method : r.methods) {
        const SuiteMethodStats& m = all.methods.at(method.key);
        const Summary& z = m.corner_z;
        const std::optional<double> share =
            z.count > 0 ? std::optional<double>(static_cast<double>(m.corners_over_3_sigma) /
                                                static_cast<double>(z.count))
                        : std::nullopt;
        md += "| " + method.label + " | " + Count(z.count) + " | " + Fixed(z.mean, 2) + " / " +
              Fixed(z.p, 2) + " / " + Fixed(z.max, 2) + " | " + Count(m.corners_over_3_sigma) +
              " (" + Percent(share) + ") |\n";
    }
    return md + "\n";
}

std::string GroupTable(const SuiteReport& r, const std::string& kind, const std::string& heading) {
    std::string md = "| " + heading + " | scenes | cycles | four walls in view |";
    std::string rule = "|---|---|---|---|";
    for (const SuiteMethod& m : r.methods) {
        md += " " + m.label + ": valid in view | corner mean / p95 / max m | wrong |";
        rule += "---|---|---|";
    }
    md += "\n" + rule + "\n";
    bool any = false;
    for (const SuiteGroup& g : r.groups) {
        if (g.kind != kind) {
            continue;
        }
        any = true;
        const SuiteMethodStats& first = g.methods.at(r.methods.front().key);
        md += "| " + g.name + " | " + Count(g.scenes) + " | " + Count(first.cycles) + " | " +
              Count(first.in_view) + " |";
        for (const SuiteMethod& method : r.methods) {
            const SuiteMethodStats& m = g.methods.at(method.key);
            md += ' ';
            md += ValidCell(m) + " | " + CornerCell(m) + " | " + Count(m.wrong) + " |";
        }
        md += "\n";
    }
    return any ? md + "\n" : "";
}

std::string CaseWhere(const SuiteCase& k) {
    return k.scene + " | " + std::to_string(k.truth_index) + " (" +
           (k.seq ? std::to_string(*k.seq) : std::string("–")) + ")";
}

json StatsJson(const SuiteMethodStats& m) {
    const Summary& c = m.corner_error_m;
    return {{"cycles", m.cycles},
            {"in_view", m.in_view},
            {"valid_in_view", m.valid_in_view},
            {"valid", m.valid},
            {"wrong", m.wrong},
            {"valid_fraction", Opt(m.valid_fraction)},
            {"corner_error_m",
             {{"count", c.count}, {"mean", Opt(c.mean)}, {"p95", Opt(c.p)}, {"max", Opt(c.max)}}},
            {"corner_error_over_sigma",
             {{"count", m.corner_z.count},
              {"mean", Opt(m.corner_z.mean)},
              {"p99", Opt(m.corner_z.p)},
              {"max", Opt(m.corner_z.max)},
              {"over_3", m.corners_over_3_sigma}}}};
}

json CaseJson(const SuiteCase& k) {
    json j = {{"scene", k.scene},
              {"method", k.method},
              {"truth_index", k.truth_index},
              {"seq", k.seq ? json(*k.seq) : json(nullptr)}};
    if (!k.corner.empty()) {
        j["corner"] = k.corner;
        j["error_m"] = k.error_m;
    }
    if (!k.reason.empty()) {
        j["reason"] = k.reason;
    }
    return j;
}

json SceneCycleJson(const CycleEval& c) {
    json corners = json::array();
    for (std::size_t i = 0; i < c.corner_keys.size(); ++i) {
        corners.push_back({{"edges", CornerName(c.corner_keys[i])},
                           {"error_m", Opt(c.result_corner_error_m[i])}});
    }
    json j = {{"truth_index", c.truth_index},
              {"seq", c.matched ? json(c.seq) : json(nullptr)},
              {"in_view", c.all_walls_visible},
              {"valid", c.valid},
              {"from_result", c.result_object},
              {"found", c.found},
              {"corners", corners}};
    if (!c.valid_reason.empty()) {
        j["reason"] = c.valid_reason;
    }
    const auto sides = [](const std::array<double, kSides>& v) {
        json f = json::object();
        for (std::size_t s = 0; s < kSides; ++s) {
            f[kSideNames[s]] = v[s];
        }
        return f;
    };
    if (c.walls_visible_fraction) {
        j["walls_visible_fraction"] = sides(*c.walls_visible_fraction);
    }
    if (c.walls_visible_longest_m) {
        j["walls_visible_longest_m"] = sides(*c.walls_visible_longest_m);
    }
    if (c.walls_face_m) {
        j["walls_face_m"] = sides(*c.walls_face_m);
    }
    return j;
}

}  // namespace

std::string SuiteMarkdown(const SuiteReport& r, const std::string& title, std::size_t max_listed) {
    std::string md = "# " + title + "\n\n";
    if (r.methods.empty() || r.groups.empty()) {
        return md + "No method, nothing to report.\n";
    }
    const SuiteGroup& all = r.groups.front();
    const SuiteMethodStats& first = all.methods.at(r.methods.front().key);
    md +=
        Count(r.scenes) + " scenes, " + Count(first.cycles) + " cycles, " + Count(first.in_view) +
        " of them with all four walls in view (truth.json " +
        "`walls_visible`: at least 1 m of each wall's top edge visible in one piece). " +
        "\"Valid\" is the cycle's `result.valid` (a cycle without `result` counts as valid when " +
        "`found`, with its measured corners). Corner errors are those of valid answers, " +
        "corners matched to truth by their edge pair; \"wrong\" counts valid answers with a " +
        "corner more than " + Fixed(r.targets.wrong_limit_m, 2) + " m from truth.\n\n";
    md += TargetsMarkdown(r, all);
    md += SigmaMarkdown(r, all);
    md += "## Overall and per carrier class\n\n" + GroupTable(r, "all", "scenes") +
          GroupTable(r, "class", "class");
    md +=
        "## Per condition\n\nA scene carries every condition its tags file names "
        "(docs/random-suite.md).\n\n" +
        GroupTable(r, "condition", "condition");
    md +=
        "## Per view of the walls (from truth)\n\nBy cycle: what truth.json says the scan could "
        "see (`walls_visible_fraction`, `walls_visible_longest_m`, `walls_face_m`: how much "
        "of the wall's inner face stands above the cargo; the minimum edge length and b_e are "
        "the scene's config's). A cycle may be in several views.\n\n" +
        GroupTable(r, "view", "view");
    md += "## Valid answers more than " + Fixed(r.targets.wrong_limit_m, 2) + " m wrong\n\n";
    if (r.wrong.empty()) {
        md += "None.\n\n";
    } else {
        md += "| scene | cycle (seq) | method | worst corner | error m |\n|---|---|---|---|---|\n";
        for (const SuiteCase& k : r.wrong) {
            md += "| " + CaseWhere(k) + " | " + Label(r, k.method) + " | " + k.corner + " | " +
                  Fixed(k.error_m) + " |\n";
        }
        md += "\n";
    }
    md += "## Cycles with four walls in view and no valid answer\n\n";
    if (r.not_valid_in_view.empty()) {
        md += "None.\n";
    } else {
        md += Count(r.not_valid_in_view.size()) + " in all" +
              (r.not_valid_in_view.size() > max_listed
                   ? "; the first " + Count(max_listed) + " (the JSON has every one)"
                   : std::string()) +
              ".\n\n| scene | cycle (seq) | method | reason |\n|---|---|---|---|\n";
        for (std::size_t i = 0; i < r.not_valid_in_view.size() && i < max_listed; ++i) {
            const SuiteCase& k = r.not_valid_in_view[i];
            std::string reason = k.reason;
            for (char& ch : reason) {
                ch = ch == '|' || ch == '\n' ? ' ' : ch;  // one table cell
            }
            md += "| " + CaseWhere(k) + " | " + Label(r, k.method) + " | " + reason + " |\n";
        }
    }
    return md;
}

json SuiteJson(const SuiteReport& r,
               const std::string& title,
               const json& info,
               const std::vector<SuiteScene>& scenes) {
    json methods = json::array();
    for (const SuiteMethod& m : r.methods) {
        methods.push_back({{"key", m.key}, {"label", m.label}});
    }
    json groups = json::array();
    for (const SuiteGroup& g : r.groups) {
        json by = json::object();
        for (const auto& [key, m] : g.methods) {
            by[key] = StatsJson(m);
        }
        groups.push_back(
            {{"kind", g.kind}, {"name", g.name}, {"scenes", g.scenes}, {"methods", by}});
    }
    json wrong = json::array(), not_valid = json::array();
    for (const SuiteCase& k : r.wrong) {
        wrong.push_back(CaseJson(k));
    }
    for (const SuiteCase& k : r.not_valid_in_view) {
        not_valid.push_back(CaseJson(k));
    }
    json js = json::array();
    for (const SuiteScene& s : scenes) {
        json by = json::object();
        for (const auto& [key, d] : s.methods) {
            json cycles = json::array();
            for (const CycleEval& c : d.cycles) {
                cycles.push_back(SceneCycleJson(c));
            }
            by[key] = {{"cycles", cycles}};
        }
        js.push_back({{"name", s.name},
                      {"class", s.carrier_class},
                      {"conditions", s.conditions},
                      {"methods", by}});
    }
    const SuiteTargets& t = r.targets;
    return {{"title", title},
            {"info", info},
            {"targets",
             {{"valid_fraction_min", t.valid_fraction_min},
              {"corner_p95_max_m", t.corner_p95_max_m},
              {"corner_max_max_m", t.corner_max_max_m},
              {"wrong_limit_m", t.wrong_limit_m}}},
            {"methods", methods},
            {"scene_count", r.scenes},
            {"groups", groups},
            {"wrong", wrong},
            {"not_valid_in_view", not_valid},
            {"scenes", js}};
}

}  // namespace hatch::eval
