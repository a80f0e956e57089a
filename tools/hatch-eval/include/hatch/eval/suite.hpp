#pragma once
// The randomized suite's report ("Targets"): many generated scenes, each replayed with
// several methods (hatchd with its generated config, the paper's method), evaluated cycle by
// cycle against truth and pooled per carrier class, per condition tag and per what the truth
// says the scan could see. The figure that counts is the PLC's answer (`result`): how often it
// is valid when all four walls were in view, how far its corners are from truth when it is, and
// how many valid answers are more than 0.10 m wrong.

#include <array>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "hatch/eval/eval.hpp"

namespace hatch::eval {

/// One way of running hatchd over the suite's captures.
struct SuiteMethod {
    std::string key;    ///< results files are named by it in the manifest ("project", "paper")
    std::string label;  ///< what the report calls it
};

/// One generated scene: what its tags file says it is, and its evaluation by each method.
struct SuiteScene {
    std::string name;
    std::string carrier_class;            ///< tags `class` ("ship", "railcar")
    std::vector<std::string> conditions;  ///< tags `conditions`
    /// The minimum edge lengths the scene's config used (tags `min_edge_length_x_m` for
    /// y_min/y_max, `_y_m` for x_min/x_max), for the "shorter than the minimum" view.
    std::optional<std::array<double, 2>> min_edge_length_m;
    /// The config's b_e (`hatch.wall_depth_m`; tags `b_e_m`): a wall whose face stands less
    /// than this above the cargo makes no pillar, for the "shallow face" view.
    std::optional<double> b_e_m;
    std::map<std::string, DatasetEval> methods;  ///< by SuiteMethod::key
};

/// The randomized suite's targets (reported, never asserted).
struct SuiteTargets {
    double valid_fraction_min = 0.99;  ///< valid answers among cycles with four walls in view
    double corner_p95_max_m = 0.05;    ///< over every corner of every valid answer
    double corner_max_max_m = 0.10;
    double wrong_limit_m = 0.10;  ///< a valid answer with any corner further off is "wrong"
};

struct SuiteMethodStats {
    std::size_t cycles = 0;                ///< truth cycles
    std::size_t in_view = 0;               ///< with all four walls in view (truth `walls_visible`)
    std::size_t valid_in_view = 0;         ///< of those, with a valid answer
    std::size_t valid = 0;                 ///< every valid answer, walls in view or not
    std::size_t wrong = 0;                 ///< valid answers with a corner beyond wrong_limit_m
    std::optional<double> valid_fraction;  ///< valid_in_view / in_view
    Summary corner_error_m;                ///< every corner of every valid answer (p: p95)
    /// |error| / σ of every corner of a valid answer that states its σ (p: p99): whether the
    /// σ the PLC is given covers the error. Above 3 it does not.
    Summary corner_z;
    std::size_t corners_over_3_sigma = 0;
};

/// A set of cycles the report pools: everything, a class, a condition, a view of the walls.
struct SuiteGroup {
    std::string kind;  ///< "all", "class", "condition", "view"
    std::string name;
    std::size_t scenes = 0;  ///< scenes with at least one cycle in the group
    std::map<std::string, SuiteMethodStats> methods;
};

/// A cycle the report names: a valid answer that is wrong, or four walls in view and no valid
/// answer.
struct SuiteCase {
    std::string scene;
    std::string method;
    std::size_t truth_index = 0;
    std::optional<long long> seq;
    std::string corner;    ///< wrong: the worst corner's edge pair
    double error_m = 0.0;  ///< wrong: its error
    std::string reason;    ///< not valid: why (the answer's reason, or "missing")
};

struct SuiteReport {
    std::vector<SuiteMethod> methods;
    SuiteTargets targets;
    std::size_t scenes = 0;
    std::vector<SuiteGroup> groups;  ///< all; then classes, conditions, views, by name
    std::vector<SuiteCase> wrong;
    std::vector<SuiteCase> not_valid_in_view;
};

/// Pools the scenes' cycles. A scene without a method's evaluation counts no cycles for it.
SuiteReport EvaluateSuite(const std::vector<SuiteScene>& scenes,
                          const std::vector<SuiteMethod>& methods,
                          const SuiteTargets& targets = {});

/// The report: the targets against the first method and the others beside it, the groups'
/// tables, the wrong valid answers and (up to max_listed) the in-view cycles without one.
std::string SuiteMarkdown(const SuiteReport& report,
                          const std::string& title,
                          std::size_t max_listed = 40);
/// Everything the Markdown is made from, plus each scene's cycles by method.
nlohmann::json SuiteJson(const SuiteReport& report,
                         const std::string& title,
                         const nlohmann::json& info,
                         const std::vector<SuiteScene>& scenes);

/// A suite manifest (tools/random-suite.py writes it):
///   {"title": "...", "info": {...}, "methods": [{"key": "project", "label": "hatchd"}, ...],
///    "scenes": [{"name": "...", "truth": "truth.json", "tags": "tags.json",
///                "results": {"project": "project.ndjson", ...}}]}
/// Paths are relative to the manifest's folder. `info` (seed, count, ...) is copied into the
/// JSON report. Throws InputError naming the file and the JSON path at fault.
struct SuiteInput {
    std::string title;
    nlohmann::json info;
    std::vector<SuiteMethod> methods;
    std::vector<SuiteScene> scenes;
};
SuiteInput LoadSuite(const std::string& manifest_path, const EvalConfig& config = {});

}  // namespace hatch::eval
