#pragma once
// hatch-eval: hatchd results against hatch-sim truth, measured like the paper (§6.3 metrics,
// Table 1 layout) plus what the paper could not measure without ground truth.
//
// Edge and corner identity follow docs/frames.md "Edges", "Corners": edges are named by side, a
// corner is the pair of edges that meet there (never its index c0..c3, which may flip).

#include <array>
#include <cstddef>
#include <istream>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

namespace hatch::eval {

/// Malformed input: the message names the file and the line (or the JSON path) at fault.
class InputError : public std::runtime_error {
  public:
    using std::runtime_error::runtime_error;
};

/// Sides in the order used by every array here (docs/frames.md "Edges").
enum class Side : std::size_t { kXMin = 0, kXMax = 1, kYMin = 2, kYMax = 3 };
inline constexpr std::size_t kSides = 4;
inline constexpr std::array<const char*, kSides> kSideNames = {"x_min", "x_max", "y_min", "y_max"};
/// Table 1 column names for the same sides (the paper calls our y-edges its x-edges, but its
/// PSTD columns X−/X+/Y−/Y+ are by position axis, which matches our naming).
inline constexpr std::array<const char*, kSides> kSideColumns = {"X-", "X+", "Y-", "Y+"};

/// A corner's identity: the two sides meeting there, as a bit mask (1 << side).
using CornerKey = unsigned;

struct Line {
    double rho_m = 0.0;      ///< ρ = x cos θ + y sin θ, signed
    double theta_deg = 0.0;  ///< θ
};

/// A corner named by its edge pair, at a point in P: truth's and hatchd's alike.
struct KeyedCorner {
    CornerKey key = 0;
    std::array<double, 2> xy_m{};
};
using TruthCorner = KeyedCorner;
using ResultCorner = KeyedCorner;

/// The key of a corner name, "x_min/y_min" (either order of the two edges); empty unless the
/// name joins one x edge and one y edge.
std::optional<CornerKey> CornerKeyOf(std::string_view name);
/// "x_min/y_min" for a key: the x edge first, as hatchd and hatch-sim write it.
std::string CornerName(CornerKey key);

/// The edge-pair matcher, the one rule every comparison of corners follows: for each truth
/// corner, the index in `found` of the corner with the same edge pair; empty where `found` has
/// none. Never by index or by position: c0 may change between cycles (docs/frames.md "Corners").
std::vector<std::optional<std::size_t>> MatchCorners(const std::vector<TruthCorner>& truth,
                                                     const std::vector<KeyedCorner>& found);
/// For each truth corner, the Euclidean distance in P to its match in `found` (m); empty where
/// there is none.
std::vector<std::optional<double>> CornerErrors(const std::vector<TruthCorner>& truth,
                                                const std::vector<KeyedCorner>& found);
/// The same from a match already made (MatchCorners(truth, found)), for a caller that also needs
/// the indices: one match, not two that could disagree.
std::vector<std::optional<double>> CornerErrors(
    const std::vector<TruthCorner>& truth,
    const std::vector<KeyedCorner>& found,
    const std::vector<std::optional<std::size_t>>& match);

struct TruthCycle {
    std::size_t index = 0;
    double scan_start_s = 0.0;  ///< UNIX s
    double scan_end_s = 0.0;    ///< UNIX s
    /// A live run's pose (TruthDataset::live): the UNIX time from which it holds, until the next
    /// pose's; a live truth has no scan times (the PT moved as hatchd commanded).
    double effective_from_s = 0.0;
    std::array<Line, kSides> edges{};
    std::vector<TruthCorner> corners;  ///< four, each naming its two sides
    std::array<double, 2> size_m{};    ///< extent along x, along y
    /// Which walls the scan saw (truth.json `walls_visible`, per side), when hatch-sim says; the
    /// detection target counts only cycles with all four walls visible.
    std::optional<std::array<bool, kSides>> walls_visible;
    /// How much of each wall's top edge was visible (`walls_visible_fraction`) and its longest
    /// visible stretch (`walls_visible_longest_m`), when hatch-sim says.
    std::optional<std::array<double, kSides>> walls_visible_fraction;
    std::optional<std::array<double, kSides>> walls_visible_longest_m;
    /// How much of each wall's inner face stands above the cargo (`walls_face_m`).
    std::optional<std::array<double, kSides>> walls_face_m;
};

struct TruthDataset {
    std::vector<TruthCycle> cycles;
    /// hatch-sim --live --truth-out: `cycles` are poses in time, not scans (Evaluate says how
    /// results meet them).
    bool live = false;
    /// Table 1 column 3: smallest depth of cargo (flat level or pile peak) minus h_e, m; empty
    /// when the scene does not say. ≤ 0 means the cargo rises above the coaming top ('OL').
    std::optional<double> hatch_cargo_gap_m;
};

/// One wall of hatchd's exactly-full-hatch fit ("full_hatch"."walls").
struct ResultFullHatchWall {
    bool present = false;   ///< the fit placed this wall (not null)
    bool observed = false;  ///< seen in this cycle (accepted or partial), not inferred
    std::string source;     ///< accepted, partial, inferred
    Line line;
};

/// hatchd's "full_hatch" object of a cycle, when the known-size fit ran.
struct ResultFullHatch {
    bool found = false;
    bool used = true;  ///< its walls replaced the cycle's for the track (false: evaluation only)
    std::string reason;
    std::array<ResultFullHatchWall, kSides> walls{};
    std::vector<ResultCorner> corners;  ///< by edge pair ("corner_edges"), when found
};

/// hatchd's `result` of a cycle (docs/cycle-object.md): the one answer the PLC acts on.
struct ResultAnswer {
    bool valid = false;
    std::string reason;                 ///< why not valid
    std::string source;                 ///< track, measurement, none
    std::vector<ResultCorner> corners;  ///< by `corner_edges`; empty when `corners_p` is null
    std::vector<std::optional<double>> corner_sigma_m;  ///< parallel to `corners`
    std::optional<std::array<double, 2>> size_m;        ///< `size_m`, when there is one
    std::array<std::string, kSides> wall_state{};       ///< seen, carried, inferred ("": absent)
};

struct ResultCycle {
    std::size_t line = 0;  ///< line in the results file, for messages
    long long seq = 0;
    double scan_start_s = 0.0;
    double scan_end_s = 0.0;
    bool found = false;
    std::string reason;
    std::array<std::optional<Line>, kSides> edges{};
    std::vector<ResultCorner> corners;
    std::optional<std::array<double, 2>> size_m;
    std::optional<double> t2_ms;
    /// Hough votes and segment length of each reported edge, for the shortfall paragraphs.
    std::array<std::optional<double>, kSides> edge_votes{};
    std::array<std::optional<double>, kSides> edge_length_m{};
    std::optional<ResultFullHatch> full_hatch;
    /// The cycle's `result`; empty when the cycle has none (a daemon from before it), and then
    /// the answer is the measurement: valid = found, its corners.
    std::optional<ResultAnswer> result;
};

/// Parsing: the one reader of truth.json and of hatchd's cycle objects. Each throws InputError
/// naming `source` and the line / JSON path at fault.
TruthDataset ParseTruth(const std::string& text, const std::string& source);
/// One JSON object per line; lines whose "type" is present and is not "cycle" are skipped, so
/// are blank lines.
std::vector<ResultCycle> ParseResults(std::istream& in, const std::string& source);
/// One cycle object (docs/cycle-object.md), as a test or a client holds it.
ResultCycle ParseCycle(const nlohmann::json& cycle, const std::string& source);
/// The keyed corners of any object that has `corners_p` and `corner_edges`: a cycle, its
/// `result`, `tracked` or `full_hatch`. Empty when `corners_p` is null.
std::vector<KeyedCorner> ParseCorners(const nlohmann::json& object, const std::string& source);
/// A truth cycle's `corners_p` (truth.json: [{"edges": [a, b], "xy_m": [x, y]}, ...]).
std::vector<TruthCorner> ParseTruthCorners(const nlohmann::json& corners_p,
                                           const std::string& source);

/// One cycle against the cycle of the same position in another run of the same scene (a capture
/// with loss against the same capture without): the measurement's corners by edge pair.
struct CycleShift {
    std::size_t index = 0;         ///< position among the cycles of both runs
    bool found = false;            ///< this run's cycle found, with corners
    bool reference_found = false;  ///< the reference run's
    /// For each reference corner, in its order: its name and the distance to its namesake here;
    /// empty where this cycle has none.
    std::vector<std::pair<CornerKey, std::optional<double>>> corners;
    /// The largest of those; empty unless every reference corner has its namesake here.
    std::optional<double> max_shift_m;
};

/// Cycle i of `results` against cycle i of `reference`, for every i either has (a cycle only one
/// run has is there, not found on the other side).
std::vector<CycleShift> CornerShifts(const std::vector<ResultCycle>& results,
                                     const std::vector<ResultCycle>& reference);

struct EvalConfig {
    /// A truth edge counts as not moved while its ρ stays within this of the stretch's first
    /// cycle and θ within `stationary_tolerance_deg` (the sim's per-cycle drift moves a slanted
    /// edge by millimetres perpendicular to itself; the paper's cells are 5 cm, §6.4).
    double stationary_tolerance_m = 0.01;
    double stationary_tolerance_deg = 0.05;
};

/// One truth cycle against the result matched to it by scan-time overlap.
struct CycleEval {
    std::size_t truth_index = 0;
    double scan_start_s = 0.0;  ///< the truth scan, UNIX s
    double scan_end_s = 0.0;
    std::array<Line, kSides> truth_edges{};
    std::array<double, 2> truth_size_m{};
    /// False only when truth.json says a wall was out of view; true when it does not say.
    bool all_walls_visible = true;
    bool walls_visible_known = false;
    bool matched = false;  ///< false: "missing" (no result overlaps this scan)
    long long seq = 0;
    double overlap_s = 0.0;
    bool found = false;
    std::string reason;
    /// Per truth corner, in the truth's order: the truth corner's key and the Euclidean error of
    /// the found corner with the same edge pair (empty when not found or that pair is absent).
    std::vector<CornerKey> corner_keys;
    std::vector<std::optional<double>> corner_error_m;
    /// Signed perpendicular offset (m) of the found line from the truth line, measured at the
    /// truth edge's midpoint along the truth normal, and θ found − θ truth (deg). A cycle that
    /// was not found keeps the offsets of the edges it did report, for diagnosis only: they
    /// enter no statistic.
    std::array<std::optional<double>, kSides> edge_offset_m{};
    std::array<std::optional<double>, kSides> edge_angle_deg{};
    std::array<std::optional<double>, 2> size_error_m{};    ///< found − truth, x and y
    std::array<std::optional<Line>, kSides> found_edges{};  ///< found cycles only, for PSTD
    std::array<std::optional<double>, kSides> edge_votes{};
    std::array<std::optional<double>, kSides> edge_length_m{};
    std::optional<std::array<double, 2>> found_size_m;  ///< found cycles only
    /// Deviation of the found edge position from its stationary stretch's mean (the terms of
    /// PSTD); empty outside a stretch of two or more found cycles.
    std::array<std::optional<double>, kSides> stretch_deviation_m{};
    std::optional<double> t2_ms;
    /// The exactly-full-hatch fit against truth, when the cycle carried one.
    bool full_hatch = false;
    bool full_hatch_found = false;
    bool full_hatch_used = false;
    std::array<bool, kSides> full_hatch_observed{};  ///< wall seen (accepted / partial)
    std::array<bool, kSides> full_hatch_inferred{};  ///< wall placed from the size
    /// Signed offset of each placed wall from the truth wall at its midpoint.
    std::array<std::optional<double>, kSides> full_hatch_offset_m{};
    std::vector<std::optional<double>> full_hatch_corner_error_m;  ///< in the truth's order
    /// The PLC's answer: the cycle's `result`, or (no `result`) the measurement itself.
    bool result_object = false;  ///< the cycle carried a `result`
    bool valid = false;
    std::string valid_reason;   ///< `result.reason`, or the measurement's reason
    std::string result_source;  ///< `result.source` ("measurement" without a `result`)
    std::array<std::string, kSides> result_wall_state{};
    /// Per truth corner, in the truth's order: the answer's corner with the same edge pair, valid
    /// or not (statistics take only valid ones).
    std::vector<std::optional<double>> result_corner_error_m;
    std::vector<std::optional<double>> result_corner_sigma_m;
    std::optional<std::array<double, 2>> result_size_m;  ///< the answer's size, when it has one
    /// From truth.json, when it says (see TruthCycle).
    std::optional<std::array<double, kSides>> walls_visible_fraction;
    std::optional<std::array<double, kSides>> walls_visible_longest_m;
    std::optional<std::array<double, kSides>> walls_face_m;
};

struct ExtraResult {
    long long seq = 0;
    std::size_t line = 0;
    double scan_start_s = 0.0;
    double scan_end_s = 0.0;
};

/// Size statistics along one axis (§6.3); all empty when no cycle was found.
struct SizeStats {
    std::optional<double> ash_m;   ///< mean size error
    std::optional<double> msh_m;   ///< size error of largest magnitude, signed
    std::optional<double> hstd_m;  ///< sample standard deviation of the size error (n ≥ 2)
};

struct Summary {
    std::optional<double> mean, p, max;  ///< p: p95 for corners, p99 for T2 (nearest rank)
    std::size_t count = 0;
};

struct DatasetEval {
    std::string name;
    std::size_t truth_cycles = 0;
    std::size_t result_cycles = 0;
    std::size_t matched = 0;
    std::size_t missing = 0;
    std::size_t found = 0;
    std::optional<double> detection_rate;  ///< found / truth cycles
    std::optional<double> hatch_cargo_gap_m;
    std::array<SizeStats, 2> size{};
    /// Pooled within-stretch sample standard deviation of each found edge's position, over the
    /// stretches where that truth edge did not move (§6.3 PSTD); the position is measured along
    /// the normal of the stretch's first truth line at its midpoint. Empty when no stretch has
    /// two found cycles.
    std::array<std::optional<double>, kSides> pstd_m{};
    Summary corner_error_m;  ///< over every matched corner of every found cycle
    Summary t2_ms;           ///< over every matched result that reports T2
    /// The exactly-full-hatch fit: how often it ran and was found, which walls were
    /// seen or inferred, the error of its corners, and the two things it must never do.
    struct FullHatch {
        std::size_t fitted = 0, found = 0, used = 0;
        std::array<std::size_t, kSides> observed{}, inferred{};
        Summary corner_error_m;              ///< p95
        std::size_t corners_over_limit = 0;  ///< fitted corners more than limit_m off truth
        /// Walls reported seen that lie more than limit_m from the truth wall: a wall "seen"
        /// where there is none (cargo taken for steel), or one truth says was out of view.
        std::size_t observed_walls_wrong = 0;
        double limit_m = 0.2;
    } full_hatch;
    std::vector<CycleEval> cycles;
    std::vector<ExtraResult> extras;
};

/// Matches results to truth by scan-time overlap (each result to the truth cycle it overlaps
/// most; a truth cycle keeps the result overlapping it most, the others become extras) and
/// computes the per-cycle errors and the dataset metrics. A live truth has poses instead of
/// scans: every result is a cycle of its own (its index its place among the results), against
/// the pose in effect at its scan's midpoint (the first pose before that one begins); none is
/// missing or extra.
DatasetEval Evaluate(const TruthDataset& truth,
                     const std::vector<ResultCycle>& results,
                     const EvalConfig& config,
                     const std::string& name);

/// Nearest-rank percentile (the smallest value with at least q·n values ≤ it); empty input → empty.
std::optional<double> Percentile(std::vector<double> values, double q);
/// Count, mean, the q percentile (nearest rank) and max of `values`; empty fields for none.
Summary Summarise(const std::vector<double>& values, double q);

/// The targets "What to measure and report" (reported, never asserted).
struct TargetConfig {
    double corner_p95_max_m = 0.10;  ///< corner error p95 at most this
    double corner_max_max_m = 0.20;  ///< corner error max at most this
    double ash_abs_max_m = 0.10;     ///< |ASH| along x and along y at most this
    double pstd_max_m = 0.05;        ///< PSTD of every edge at most this
    double t2_p99_max_ms = 0.5;      ///< T2 p99 at most this
};

/// The checks, in table order. Detection: every cycle with all four walls visible is found.
enum class Target : std::size_t {
    kDetection = 0,
    kCornerP95 = 1,
    kCornerMax = 2,
    kAshX = 3,
    kAshY = 4,
    kPstd = 5,
    kT2P99 = 6
};
inline constexpr std::size_t kTargets = 7;
/// JSON keys and Markdown labels of the checks, in Target order.
inline constexpr std::array<const char*, kTargets> kTargetKeys = {
    "detection", "corner_p95", "corner_max", "ash_x", "ash_y", "pstd", "t2_p99"};
inline constexpr std::array<const char*, kTargets> kTargetLabels = {
    "detection", "corner p95", "corner max", "|ASH| x", "|ASH| y", "PSTD", "T2 p99"};

struct TargetCheck {
    std::optional<bool> met;          ///< empty: nothing to judge (no data)
    std::optional<double> value;      ///< the figure compared (detection: the found fraction)
    std::string figure;               ///< the figure as the table shows it
    std::vector<std::string> misses;  ///< one Markdown paragraph per miss, from the data
};

/// One row of the targets table: a dataset, or the whole suite (name "suite"). Over the suite,
/// detection, corner error and T2 pool every cycle; |ASH| and PSTD, being per-dataset
/// statistics (§6.3), report the worst dataset.
struct TargetRow {
    std::string name;
    std::array<TargetCheck, kTargets> checks{};
};

/// One row per dataset, then the suite row.
std::vector<TargetRow> CheckTargets(const std::vector<DatasetEval>& datasets,
                                    const TargetConfig& targets);

/// Table 1 layout, our extra columns, the targets table and the shortfall paragraphs, as
/// Markdown; the same as JSON (with per-cycle details, for tools/plot-results.py).
std::string MarkdownReport(const std::vector<DatasetEval>& datasets,
                           const TargetConfig& targets = {});
nlohmann::json JsonReport(const std::vector<DatasetEval>& datasets,
                          const TargetConfig& targets = {});

}  // namespace hatch::eval
