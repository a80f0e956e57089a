// hatch-eval on hand-made truth and results with known answers. Every expected
// number below is computed by hand in the comment next to it, not by the code under test.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "hatch/eval/eval.hpp"
#include "hatch/eval/suite.hpp"

namespace hatch::eval {
namespace {

using nlohmann::json;

constexpr double kTol = 1e-9;

/// An axis-aligned hatch for one truth cycle: edges at x = x0, x1 and y = y0, y1 (θ 0° / 90°).
struct Box {
    double x0 = -5.0, x1 = 5.0, y0 = -3.0, y1 = 3.0;
};

double ScanStart(std::size_t i) {
    return 1000.0 + 20.0 * static_cast<double>(i);
}

json TruthCycleJson(std::size_t i, const Box& b) {
    auto corner = [](const char* a, const char* c, double x, double y) {
        return json{{"edges", {a, c}}, {"xy_m", {x, y}}};
    };
    return {{"index", i},
            {"scan", {{"start", ScanStart(i)}, {"end", ScanStart(i) + 8.0}, {"duration_s", 8.0}}},
            {"corners_p",
             {corner("x_min", "y_min", b.x0, b.y0), corner("x_max", "y_min", b.x1, b.y0),
              corner("x_max", "y_max", b.x1, b.y1), corner("x_min", "y_max", b.x0, b.y1)}},
            {"edges",
             {{"x_min", {{"rho_m", b.x0}, {"theta_deg", 0.0}, {"length_m", b.y1 - b.y0}}},
              {"x_max", {{"rho_m", b.x1}, {"theta_deg", 0.0}, {"length_m", b.y1 - b.y0}}},
              {"y_min", {{"rho_m", b.y0}, {"theta_deg", 90.0}, {"length_m", b.x1 - b.x0}}},
              {"y_max", {{"rho_m", b.y1}, {"theta_deg", 90.0}, {"length_m", b.x1 - b.x0}}}}},
            {"size_m", {b.x1 - b.x0, b.y1 - b.y0}}};
}

std::string TruthText(const std::vector<Box>& boxes, json scene = json::object()) {
    json t = {{"cycles", json::array()}, {"scene", scene}};
    for (std::size_t i = 0; i < boxes.size(); ++i) {
        t["cycles"].push_back(TruthCycleJson(i, boxes[i]));
    }
    return t.dump(2);
}

/// A found result for truth cycle `i` reporting box `b` (its corners, edges and size).
json FoundResult(long long seq, std::size_t i, const Box& b, double t2_ms = 0.2) {
    return {{"type", "cycle"},
            {"seq", seq},
            {"scan", {{"start", ScanStart(i) + 0.04}, {"end", ScanStart(i) + 8.03}}},
            {"found", true},
            {"corner_edges", {"x_min/y_min", "x_max/y_min", "x_max/y_max", "x_min/y_max"}},
            {"corners_p", {{b.x0, b.y0}, {b.x1, b.y0}, {b.x1, b.y1}, {b.x0, b.y1}}},
            {"edges",
             {{"x_min", {{"rho_m", b.x0}, {"theta_deg", 0.0}, {"votes", 100}}},
              {"x_max", {{"rho_m", b.x1}, {"theta_deg", 0.0}, {"votes", 100}}},
              {"y_min", {{"rho_m", b.y0}, {"theta_deg", 90.0}, {"votes", 100}}},
              {"y_max", {{"rho_m", b.y1}, {"theta_deg", 90.0}, {"votes", 100}}}}},
            {"size_m", {b.x1 - b.x0, b.y1 - b.y0}},
            {"t2_ms", t2_ms}};
}

json NotFoundResult(long long seq, std::size_t i, const std::string& reason) {
    return {
        {"type", "cycle"},
        {"seq", seq},
        {"scan", {{"start", ScanStart(i) + 0.04}, {"end", ScanStart(i) + 8.03}}},
        {"found", false},
        {"reason", reason},
        {"edges", {{"x_min", nullptr}, {"x_max", nullptr}, {"y_min", nullptr}, {"y_max", nullptr}}},
        {"corners_p", nullptr},
        {"size_m", nullptr},
        {"t2_ms", 0.1}};
}

std::string Ndjson(const std::vector<json>& lines) {
    std::string s;
    for (const json& j : lines) {
        s += j.dump() + "\n";
    }
    return s;
}

DatasetEval EvaluateText(const std::vector<Box>& truth,
                         const std::vector<json>& results,
                         json scene = json::object()) {
    std::istringstream in(Ndjson(results));
    return Evaluate(ParseTruth(TruthText(truth, scene), "truth.json"),
                    ParseResults(in, "results.ndjson"), EvalConfig{}, "test");
}

constexpr CornerKey Key(Side a, Side b) {
    return (1U << static_cast<unsigned>(a)) | (1U << static_cast<unsigned>(b));
}

TEST(EvalTest, CornerOffByExactlyATenthOfAMetre) {
    json r = FoundResult(1, 0, Box{});
    // x_max/y_max moved by (0.06, 0.08): a 3-4-5 triangle scaled by 0.02, so exactly 0.1 m.
    r["corners_p"][2] = {5.06, 3.08};
    const DatasetEval d = EvaluateText({Box{}}, {r});
    ASSERT_EQ(d.cycles.size(), 1U);
    const CycleEval& c = d.cycles[0];
    ASSERT_EQ(c.corner_keys[2], Key(Side::kXMax, Side::kYMax));
    ASSERT_TRUE(c.corner_error_m[2].has_value());
    EXPECT_NEAR(*c.corner_error_m[2], 0.1, kTol);
    for (std::size_t i : {0U, 1U, 3U}) {
        ASSERT_TRUE(c.corner_error_m[i].has_value());
        EXPECT_NEAR(*c.corner_error_m[i], 0.0, kTol);
    }
    // Errors {0, 0, 0, 0.1}: mean 0.025; p95 nearest rank ceil(0.95·4) = 4th → 0.1; max 0.1.
    EXPECT_EQ(d.corner_error_m.count, 4U);
    EXPECT_NEAR(*d.corner_error_m.mean, 0.025, kTol);
    EXPECT_NEAR(*d.corner_error_m.p, 0.1, kTol);
    EXPECT_NEAR(*d.corner_error_m.max, 0.1, kTol);
    EXPECT_NEAR(*d.detection_rate, 1.0, kTol);
}

// The exactly-full-hatch fit scored against truth. Cycle 0: the cycle was not found
// (cargo over x_max), the fit saw three walls and inferred x_max 0.3 m too far out: both x_max
// corners 0.3 m off, over the 0.2 m limit. Cycle 1: found, the fit beside it ("used": false)
// reports y_max seen at 0.25 m from the truth wall: a wall "seen" where there is none.
TEST(EvalTest, FullHatchFitIsScoredAgainstTruth) {
    const Box b;
    auto fit = [&](double x1, double y1, bool x1_seen, bool used) {
        const char* src = x1_seen ? "accepted" : "inferred";
        return json{
            {"found", true},
            {"used", used},
            {"corner_edges", {"x_min/y_min", "x_max/y_min", "x_max/y_max", "x_min/y_max"}},
            {"corners_p", {{b.x0, b.y0}, {x1, b.y0}, {x1, y1}, {b.x0, y1}}},
            {"walls",
             {{"x_min",
               {{"source", "accepted"}, {"observed", true}, {"rho_m", b.x0}, {"theta_deg", 0.0}}},
              {"x_max",
               {{"source", src}, {"observed", x1_seen}, {"rho_m", x1}, {"theta_deg", 0.0}}},
              {"y_min",
               {{"source", "accepted"}, {"observed", true}, {"rho_m", b.y0}, {"theta_deg", 90.0}}},
              {"y_max",
               {{"source", "partial"}, {"observed", true}, {"rho_m", y1}, {"theta_deg", 90.0}}}}}};
    };
    json r0 = NotFoundResult(1, 0, "no edge found for x_max");
    r0["full_hatch"] = fit(b.x1 + 0.3, b.y1, false, true);
    json r1 = FoundResult(2, 1, b);
    r1["full_hatch"] = fit(b.x1, b.y1 + 0.25, true, false);
    json r2 = FoundResult(3, 2, b);  // no fit ran
    const DatasetEval d = EvaluateText({b, b, b}, {r0, r1, r2});
    const auto& f = d.full_hatch;
    EXPECT_EQ(f.fitted, 2U);
    EXPECT_EQ(f.found, 2U);
    EXPECT_EQ(f.used, 1U);
    EXPECT_EQ(f.observed, (std::array<std::size_t, kSides>{2, 1, 2, 2}));
    EXPECT_EQ(f.inferred, (std::array<std::size_t, kSides>{0, 1, 0, 0}));
    // Corner errors: cycle 0 {0, 0.3, 0.3, 0}, cycle 1 {0, 0, 0.25, 0.25}: mean 1.1 / 8; p95 the
    // 8th of 8 sorted = 0.3; four over 0.2 m.
    EXPECT_EQ(f.corner_error_m.count, 8U);
    EXPECT_NEAR(*f.corner_error_m.mean, 1.1 / 8, kTol);
    EXPECT_NEAR(*f.corner_error_m.max, 0.3, kTol);
    EXPECT_EQ(f.corners_over_limit, 4U);
    // Only cycle 1's y_max: seen, 0.25 m from truth. Cycle 0's x_max was inferred, not "seen".
    EXPECT_EQ(f.observed_walls_wrong, 1U);
    ASSERT_TRUE(d.cycles[0].full_hatch_offset_m[1].has_value());
    EXPECT_NEAR(*d.cycles[0].full_hatch_offset_m[1], 0.3, kTol);
    EXPECT_FALSE(d.cycles[2].full_hatch);
    // The cycle's own statistics are untouched by the fit.
    EXPECT_EQ(d.found, 2U);
    EXPECT_NEAR(*d.corner_error_m.max, 0.0, kTol);
    const std::string md = MarkdownReport({d});
    EXPECT_NE(md.find("## The exactly full hatch"), std::string::npos);
    EXPECT_NE(md.find("| test | 2 | 2 | 1 | 2 / 1 / 2 / 2 | 0 / 1 / 0 / 0 |"), std::string::npos)
        << md;
    EXPECT_EQ(JsonReport({d})["datasets"][0]["full_hatch"]["observed_walls_wrong"], 1);
}

TEST(EvalTest, EdgeOffsetIsMeasuredAtTheTruthMidpointAlongTheTruthNormal) {
    json r = FoundResult(1, 0, Box{});
    r["edges"]["x_max"]["rho_m"] = 5.06;  // 6 cm outwards (+x)
    r["edges"]["y_max"]["rho_m"] = 2.95;  // 5 cm inwards (−y)
    // x_min tilted by 1° through (−5.1, 0), the truth midpoint (−5, 0) shifted 0.1 m towards −x:
    // ρ = −5.1·cos 1° + 0·sin 1°. At y = 0 the found line is at x = −5.1, so the offset is −0.1.
    const double th = 1.0 * std::numbers::pi / 180.0;
    r["edges"]["x_min"]["rho_m"] = -5.1 * std::cos(th);
    r["edges"]["x_min"]["theta_deg"] = 1.0;
    // y_min reported as the same line with the opposite normal (ρ, θ) → (−ρ, θ+180°): +3 at 270°.
    r["edges"]["y_min"]["rho_m"] = 3.0;
    r["edges"]["y_min"]["theta_deg"] = 270.0;
    const CycleEval c = EvaluateText({Box{}}, {r}).cycles.at(0);
    const auto xmin = static_cast<std::size_t>(Side::kXMin);
    const auto xmax = static_cast<std::size_t>(Side::kXMax);
    const auto ymin = static_cast<std::size_t>(Side::kYMin);
    const auto ymax = static_cast<std::size_t>(Side::kYMax);
    EXPECT_NEAR(*c.edge_offset_m[xmax], 0.06, kTol);
    EXPECT_NEAR(*c.edge_angle_deg[xmax], 0.0, kTol);
    EXPECT_NEAR(*c.edge_offset_m[ymax], -0.05, kTol);
    EXPECT_NEAR(*c.edge_offset_m[xmin], -0.1, kTol);
    EXPECT_NEAR(*c.edge_angle_deg[xmin], 1.0, kTol);
    EXPECT_NEAR(*c.edge_offset_m[ymin], 0.0, kTol);
    EXPECT_NEAR(*c.edge_angle_deg[ymin], 0.0, kTol);
}

TEST(EvalTest, MissingExtraAndNotFoundCycles) {
    // Truth 0 found; truth 1 has no result (missing); truth 2 not found; one result at a time no
    // truth scan covers (extra).
    json extra = FoundResult(9, 0, Box{});
    extra["scan"] = {{"start", 5000.0}, {"end", 5008.0}};
    const DatasetEval d = EvaluateText(
        {Box{}, Box{}, Box{}},
        {FoundResult(1, 0, Box{}), NotFoundResult(2, 2, "too few lines in PM^x"), extra});
    EXPECT_EQ(d.truth_cycles, 3U);
    EXPECT_EQ(d.result_cycles, 3U);
    EXPECT_EQ(d.matched, 2U);
    EXPECT_EQ(d.missing, 1U);
    EXPECT_EQ(d.found, 1U);
    ASSERT_EQ(d.extras.size(), 1U);
    EXPECT_EQ(d.extras[0].seq, 9);
    EXPECT_EQ(d.extras[0].line, 3U);
    EXPECT_NEAR(*d.detection_rate, 1.0 / 3.0, kTol);
    EXPECT_FALSE(d.cycles[1].matched);
    EXPECT_TRUE(d.cycles[2].matched);
    EXPECT_FALSE(d.cycles[2].found);
    EXPECT_EQ(d.cycles[2].reason, "too few lines in PM^x");
    // Only cycle 0's four corners and one size sample enter the errors.
    EXPECT_EQ(d.corner_error_m.count, 4U);
    EXPECT_FALSE(d.cycles[2].size_error_m[0].has_value());
    EXPECT_FALSE(d.size[0].hstd_m.has_value());  // one sample: no standard deviation
    // T2 counts every matched result: 0.2 (found) and 0.1 (not found) → mean 0.15, max 0.2.
    EXPECT_EQ(d.t2_ms.count, 2U);
    EXPECT_NEAR(*d.t2_ms.mean, 0.15, kTol);
    EXPECT_NEAR(*d.t2_ms.max, 0.2, kTol);
    const std::string md = MarkdownReport({d});
    EXPECT_NE(md.find("test cycle 1: missing"), std::string::npos) << md;
    EXPECT_NE(md.find("test cycle 2: too few lines in PM^x"), std::string::npos) << md;
}

TEST(EvalTest, AshMshHstdOnThreeCycles) {
    // Found x sizes 10.1, 9.8, 10.04 against 10 → errors +0.1, −0.2, +0.04:
    //   ASH = −0.06/3 = −0.02; MSH = −0.2 (largest magnitude, sign kept);
    //   deviations +0.12, −0.18, +0.06 → Σ² = 0.0504 → HSTD = √(0.0504/2) = √0.0252.
    // Found y sizes 6.03, 5.95, 6.02 against 6 → errors +0.03, −0.05, +0.02:
    //   ASH = 0; MSH = −0.05; Σ² = 0.0009 + 0.0025 + 0.0004 = 0.0038 → HSTD = √0.0019.
    const std::vector<Box> found = {
        {-5.0, 5.1, -3.0, 3.03}, {-4.9, 4.9, -2.95, 3.0}, {-5.02, 5.02, -3.01, 3.01}};
    std::vector<json> results;
    for (std::size_t i = 0; i < 3; ++i) {
        results.push_back(FoundResult(static_cast<long long>(i) + 1, i, found[i]));
    }
    const DatasetEval d = EvaluateText({Box{}, Box{}, Box{}}, results);
    EXPECT_NEAR(*d.size[0].ash_m, -0.02, kTol);
    EXPECT_NEAR(*d.size[0].msh_m, -0.2, kTol);
    EXPECT_NEAR(*d.size[0].hstd_m, std::sqrt(0.0252), kTol);
    EXPECT_NEAR(*d.size[1].ash_m, 0.0, kTol);
    EXPECT_NEAR(*d.size[1].msh_m, -0.05, kTol);
    EXPECT_NEAR(*d.size[1].hstd_m, std::sqrt(0.0019), kTol);
    EXPECT_NEAR(*d.cycles[1].size_error_m[0], -0.2, kTol);
}

TEST(EvalTest, PstdOnlyOverStationaryStretchesOfAMovedHatch) {
    // The hatch steps +0.5 m in x after cycle 1; y edges stay; y_max creeps 5 cm per cycle.
    std::vector<Box> truth;
    for (std::size_t i = 0; i < 4; ++i) {
        const double dx = i < 2 ? 0.0 : 0.5;
        truth.push_back({-5.0 + dx, 5.0 + dx, -3.0, 3.0 + 0.05 * static_cast<double>(i)});
    }
    // Found x_min offsets: +0.02, −0.02 | +0.05, +0.01 (stretches split at the step):
    //   stretch means 0 and 0.03, Σ² = 0.0008 + 0.0008 = 0.0016 over 2 dof → PSTD = √0.0008.
    //   (Unpooled over all four it would be √(0.0041/3) ≈ 0.037; over positions, ≈ 0.29.)
    // Found y_min offsets 0, +0.01, 0, +0.01 (one stretch): mean 0.005, Σ² = 0.0001 over 3 dof.
    // x_max exact: 0. y_max moves every cycle: no stationary stretch of two cycles → none.
    const std::vector<double> dxmin = {0.02, -0.02, 0.05, 0.01};
    const std::vector<double> dymin = {0.0, 0.01, 0.0, 0.01};
    std::vector<json> results;
    for (std::size_t i = 0; i < 4; ++i) {
        Box f = truth[i];
        f.x0 += dxmin[i];
        f.y0 += dymin[i];
        results.push_back(FoundResult(static_cast<long long>(i) + 1, i, f));
    }
    const DatasetEval d = EvaluateText(truth, results);
    EXPECT_NEAR(*d.pstd_m[static_cast<std::size_t>(Side::kXMin)], std::sqrt(0.0008), kTol);
    EXPECT_NEAR(*d.pstd_m[static_cast<std::size_t>(Side::kXMax)], 0.0, kTol);
    EXPECT_NEAR(*d.pstd_m[static_cast<std::size_t>(Side::kYMin)], std::sqrt(0.0001 / 3.0), kTol);
    EXPECT_FALSE(d.pstd_m[static_cast<std::size_t>(Side::kYMax)].has_value());
}

TEST(EvalTest, PstdIsTheScatterOfTheFoundPositionNotOfTheError) {
    // y_min's truth creeps 3 mm per cycle (within the 1 cm stationary tolerance) while the found
    // line stays at −3.0: the estimate did not scatter, so PSTD = 0 (the error 0, 3, 6, 9 mm
    // would have scattered). y_max's truth stays at 3.0 while the found line reads 3.000, 3.003,
    // 3.006, 3.009: deviations ∓4.5, ∓1.5 mm → Σ² = 4.5e−5 over 3 dof → PSTD = √1.5e−5.
    std::vector<Box> truth;
    std::vector<json> results;
    for (std::size_t i = 0; i < 4; ++i) {
        const double creep = 0.003 * static_cast<double>(i);
        truth.push_back({-5.0, 5.0, -3.0 - creep, 3.0});
        results.push_back(
            FoundResult(static_cast<long long>(i) + 1, i, Box{-5.0, 5.0, -3.0, 3.0 + creep}));
    }
    const DatasetEval d = EvaluateText(truth, results);
    EXPECT_NEAR(*d.pstd_m[static_cast<std::size_t>(Side::kYMin)], 0.0, kTol);
    EXPECT_NEAR(*d.pstd_m[static_cast<std::size_t>(Side::kYMax)], std::sqrt(1.5e-5), kTol);
    EXPECT_NEAR(*d.cycles[3].edge_offset_m[static_cast<std::size_t>(Side::kYMin)], 0.009, kTol);
}

TEST(EvalTest, CornersMatchByEdgePairWhenC0Flips) {
    // The result lists the same corners starting from x_max/y_min (c0 flipped): matched by
    // edge pair every error is 0; matched by index each would be 10 m or 6 m off.
    json r = FoundResult(1, 0, Box{});
    r["corner_edges"] = {"y_min/x_max", "x_max/y_max", "x_min/y_max", "x_min/y_min"};
    r["corners_p"] = {{5.0, -3.0}, {5.0, 3.0}, {-5.0, 3.0}, {-5.0, -3.0}};
    const DatasetEval d = EvaluateText({Box{}}, {r});
    EXPECT_EQ(d.corner_error_m.count, 4U);
    EXPECT_NEAR(*d.corner_error_m.max, 0.0, kTol);
}

TEST(EvalTest, ResultMatchedToTheScanItOverlapsMost) {
    // A result straddling truth 0's end (8 s) and truth 1's start (20 s): overlaps 0 by 1 s
    // and 1 by 5 s, so it belongs to 1; a second result for 1 with 7.99 s overlap wins, the
    // straddler becomes an extra.
    json straddle = FoundResult(5, 0, Box{});
    straddle["scan"] = {{"start", ScanStart(0) + 7.0}, {"end", ScanStart(1) + 5.0}};
    const DatasetEval d = EvaluateText({Box{}, Box{}}, {straddle, FoundResult(6, 1, Box{})});
    EXPECT_FALSE(d.cycles[0].matched);
    EXPECT_EQ(d.cycles[1].seq, 6);
    ASSERT_EQ(d.extras.size(), 1U);
    EXPECT_EQ(d.extras[0].seq, 5);
}

TEST(EvalTest, HatchCargoGapAndOverlap) {
    json scene = {{"hatch", {{"depth_m", 28.0}}},
                  {"cargo", {{"level_depth_m", 33.0}, {"piles", {{{"peak_depth_m", 30.5}}}}}}};
    // Shallowest cargo 30.5 m below the PT, coaming top at 28 m: gap 2.5 m.
    EXPECT_NEAR(*EvaluateText({Box{}}, {}, scene).hatch_cargo_gap_m, 2.5, kTol);
    scene["cargo"]["piles"].push_back({{"peak_depth_m", 27.0}});  // above the coaming: 'OL'
    const DatasetEval d = EvaluateText({Box{}}, {}, scene);
    EXPECT_NEAR(*d.hatch_cargo_gap_m, -1.0, kTol);
    EXPECT_NE(MarkdownReport({d}).find("| test | 1 | OL |"), std::string::npos);
    EXPECT_FALSE(EvaluateText({Box{}}, {}).hatch_cargo_gap_m.has_value());
}

TEST(EvalTest, PercentileIsNearestRank) {
    std::vector<double> v;
    for (int i = 100; i >= 1; --i) {
        v.push_back(static_cast<double>(i));
    }
    EXPECT_DOUBLE_EQ(*Percentile(v, 0.99), 99.0);  // ceil(0.99·100) = 99th smallest
    EXPECT_DOUBLE_EQ(*Percentile(v, 0.95), 95.0);
    EXPECT_DOUBLE_EQ(*Percentile({1.0, 2.0, 3.0}, 0.95), 3.0);  // ceil(2.85) = 3rd
    EXPECT_DOUBLE_EQ(*Percentile({4.0}, 0.0), 4.0);
    EXPECT_FALSE(Percentile({}, 0.5).has_value());
}

TEST(EvalTest, MalformedInputNamesFileAndLine) {
    std::istringstream bad_json(Ndjson({FoundResult(1, 0, Box{})}) + "{\"seq\": 2,\n");
    try {
        ParseResults(bad_json, "r.ndjson");
        FAIL() << "no error";
    } catch (const InputError& e) {
        EXPECT_NE(std::string(e.what()).find("r.ndjson:2:"), std::string::npos) << e.what();
    }
    json no_scan = FoundResult(1, 0, Box{});
    no_scan.erase("scan");
    std::istringstream missing(
        Ndjson({FoundResult(1, 0, Box{}), FoundResult(2, 1, Box{}), no_scan}));
    try {
        ParseResults(missing, "r.ndjson");
        FAIL() << "no error";
    } catch (const InputError& e) {
        EXPECT_NE(std::string(e.what()).find("r.ndjson:3: scan: missing"), std::string::npos)
            << e.what();
    }
    json bad_corner = FoundResult(1, 0, Box{});
    bad_corner["corner_edges"][1] = "x_min/x_max";
    std::istringstream parallel(Ndjson({bad_corner}));
    EXPECT_THROW(ParseResults(parallel, "r.ndjson"), InputError);

    try {
        ParseTruth("{\n  \"cycles\": [\n    {,\n", "t.json");
        FAIL() << "no error";
    } catch (const InputError& e) {
        EXPECT_NE(std::string(e.what()).find("t.json:3:"), std::string::npos) << e.what();
    }
    json t = json::parse(TruthText({Box{}, Box{}}));
    t["cycles"][1]["scan"].erase("start");
    try {
        ParseTruth(t.dump(2), "t.json");
        FAIL() << "no error";
    } catch (const InputError& e) {
        EXPECT_NE(std::string(e.what()).find("cycles[1].scan.start: missing"), std::string::npos)
            << e.what();
    }
    // Non-cycle lines (other message types) and blank lines are skipped, not errors.
    std::istringstream mixed("{\"type\":\"status\"}\n\n" + Ndjson({FoundResult(1, 0, Box{})}));
    EXPECT_EQ(ParseResults(mixed, "r.ndjson").size(), 1U);
}

const TargetCheck& Check(const std::vector<TargetRow>& rows, std::size_t row, Target t) {
    return rows.at(row).checks[static_cast<std::size_t>(t)];
}

std::string AllMisses(const std::vector<TargetRow>& rows) {
    std::string s;
    for (const TargetRow& r : rows) {
        for (const TargetCheck& c : r.checks) {
            for (const std::string& m : c.misses) {
                s += m + "\n";
            }
        }
    }
    return s;
}

TEST(EvalTargetsTest, CornerOffByFifteenCentimetresFailsTheP95TargetOnly) {
    json r = FoundResult(1, 0, Box{});
    // x_max/y_max moved by (0.09, 0.12): a 3-4-5 triangle scaled by 0.03, so exactly 0.15 m.
    r["corners_p"][2] = {5.09, 3.12};
    const std::vector<TargetRow> rows = CheckTargets({EvaluateText({Box{}}, {r})}, {});
    ASSERT_EQ(rows.size(), 2U);  // the dataset, then the suite
    EXPECT_EQ(rows[1].name, "suite");
    // Errors {0, 0, 0.15, 0}: p95 = 4th of 4 = 0.15 > 0.10; max 0.15 ≤ 0.20.
    const TargetCheck& p95 = Check(rows, 0, Target::kCornerP95);
    ASSERT_TRUE(p95.met.has_value());
    EXPECT_FALSE(*p95.met);
    EXPECT_NEAR(*p95.value, 0.15, kTol);
    EXPECT_EQ(p95.figure, "0.150 m");
    EXPECT_TRUE(*Check(rows, 0, Target::kCornerMax).met);
    EXPECT_FALSE(*Check(rows, 1, Target::kCornerP95).met);  // pooled over the suite too
    // Everything else is met: found, sizes exact, T2 0.2 ms; PSTD needs two cycles.
    EXPECT_TRUE(*Check(rows, 0, Target::kDetection).met);
    EXPECT_EQ(Check(rows, 0, Target::kDetection).figure, "1/1");
    EXPECT_TRUE(*Check(rows, 0, Target::kAshX).met);
    EXPECT_TRUE(*Check(rows, 0, Target::kAshY).met);
    EXPECT_TRUE(*Check(rows, 0, Target::kT2P99).met);
    EXPECT_FALSE(Check(rows, 0, Target::kPstd).met.has_value());
    ASSERT_EQ(p95.misses.size(), 1U);
    const std::string& m = p95.misses[0];
    EXPECT_NE(m.find("**test, corner p95**: 0.150 m over 4 corners"), std::string::npos) << m;
    EXPECT_NE(m.find("1 corner(s) above 0.10 m"), std::string::npos) << m;
    EXPECT_NE(m.find("cycle 0 (seq 1), corner x_max/y_max 0.150 m off"), std::string::npos) << m;
    // The pooled suite figure fails only because this dataset does: no second paragraph.
    EXPECT_TRUE(Check(rows, 1, Target::kCornerP95).misses.empty());
}

TEST(EvalTargetsTest, AWallFoundOutsideTheOpeningIsNamedWithItsImage) {
    // x_max found 0.15 m outside (+x): corners x_max/y_min and x_max/y_max 0.15 m off, size
    // along x +0.15 → |ASH| x 0.15 > 0.10 fails too.
    json r = FoundResult(4, 0, Box{-5.0, 5.15, -3.0, 3.0});
    r["edges"]["x_max"]["votes"] = 57;
    r["edges"]["x_max"]["length_m"] = 5.9;
    const std::vector<TargetRow> rows = CheckTargets({EvaluateText({Box{}}, {r})}, {});
    const TargetCheck& ash = Check(rows, 0, Target::kAshX);
    EXPECT_FALSE(*ash.met);
    EXPECT_NEAR(*ash.value, 0.15, 1e-9);
    const std::string m = AllMisses(rows);
    EXPECT_NE(m.find("x_max 0.150 m outside the opening, 57 votes over 5.9 m"), std::string::npos)
        << m;
    EXPECT_NE(m.find("`cycle_4_pmy.png`"), std::string::npos) << m;  // x edges live in PM^y
    EXPECT_NE(m.find("**test, |ASH| x**: ASH +0.150 m over 1 found cycle(s)"), std::string::npos)
        << m;
    EXPECT_NE(m.find("found long along x"), std::string::npos) << m;
}

TEST(EvalTargetsTest, T2OfSixTenthsOfAMillisecondFailsTheTarget) {
    const std::vector<TargetRow> slow =
        CheckTargets({EvaluateText({Box{}}, {FoundResult(1, 0, Box{}, 0.6)})}, {});
    const TargetCheck& t2 = Check(slow, 0, Target::kT2P99);
    EXPECT_FALSE(*t2.met);
    EXPECT_EQ(t2.figure, "0.600 ms");
    ASSERT_EQ(t2.misses.size(), 1U);
    EXPECT_NE(t2.misses[0].find("the slowest cycle 0 (seq 1) at 0.600 ms"), std::string::npos)
        << t2.misses[0];
    const std::vector<TargetRow> fast =
        CheckTargets({EvaluateText({Box{}}, {FoundResult(1, 0, Box{}, 0.4)})}, {});
    EXPECT_TRUE(*Check(fast, 0, Target::kT2P99).met);
    EXPECT_TRUE(AllMisses(fast).empty()) << AllMisses(fast);
}

TEST(EvalTargetsTest, NotFoundWithAllWallsVisibleFailsDetectionUnlessAWallWasHidden) {
    json r = NotFoundResult(2, 1, "no edge found for x_min (PM^y: 0 candidate line(s))");
    r["edges"]["x_max"] = {{"rho_m", 5.0}, {"theta_deg", 0.0}, {"votes", 80}};
    r["edges"]["y_min"] = {{"rho_m", -3.0}, {"theta_deg", 90.0}};
    r["edges"]["y_max"] = {{"rho_m", 3.02}, {"theta_deg", 90.0}};
    const std::vector<json> results = {FoundResult(1, 0, Box{}), r, FoundResult(3, 2, Box{})};
    const std::vector<TargetRow> rows =
        CheckTargets({EvaluateText({Box{}, Box{}, Box{}}, results)}, {});
    const TargetCheck& det = Check(rows, 0, Target::kDetection);
    EXPECT_FALSE(*det.met);
    EXPECT_EQ(det.figure, "2/3");
    EXPECT_NEAR(*det.value, 2.0 / 3.0, kTol);
    ASSERT_EQ(det.misses.size(), 1U);
    const std::string& m = det.misses[0];
    EXPECT_NE(m.find("**test, detection**: cycle 1 (seq 2), all four walls assumed visible, was "
                     "not found: no edge found for x_min"),
              std::string::npos)
        << m;
    // The reported x_max sits on truth; the missing x_min is what the paragraph names.
    EXPECT_NE(m.find("Against truth: x_min not reported"), std::string::npos) << m;
    EXPECT_NE(m.find("x_max, y_min, y_max within 0.05 m"), std::string::npos) << m;
    EXPECT_NE(m.find("`cycle_2_pmy.png`"), std::string::npos) << m;  // x_min lives in PM^y
    EXPECT_EQ(Check(rows, 1, Target::kDetection).figure, "2/3");

    // The same cycle with x_min out of view (truth says so) is not held against detection.
    json t = json::parse(TruthText({Box{}, Box{}, Box{}}));
    t["cycles"][1]["walls_visible"] = {{"x_min", false}};
    std::istringstream in(Ndjson(results));
    const DatasetEval hidden =
        Evaluate(ParseTruth(t.dump(), "t.json"), ParseResults(in, "r"), EvalConfig{}, "hidden");
    EXPECT_FALSE(hidden.cycles[1].all_walls_visible);
    EXPECT_TRUE(hidden.cycles[1].walls_visible_known);
    const std::vector<TargetRow> ok = CheckTargets({hidden}, {});
    EXPECT_TRUE(*Check(ok, 0, Target::kDetection).met);
    EXPECT_EQ(Check(ok, 0, Target::kDetection).figure, "2/2");
    // The detection rate itself still counts every truth cycle.
    EXPECT_NEAR(*hidden.detection_rate, 2.0 / 3.0, kTol);

    t["cycles"][1]["walls_visible"] = {{"x_min", "no"}};
    EXPECT_THROW(ParseTruth(t.dump(), "t.json"), InputError);
    t["cycles"][1]["walls_visible"] = {{"left", true}};
    EXPECT_THROW(ParseTruth(t.dump(), "t.json"), InputError);
}

TEST(EvalTargetsTest, PstdAboveFiveCentimetresNamesTheWall) {
    // y_min found alternately 6 cm out and in on a hatch that does not move: deviations ±0.06
    // about a zero mean, Σ² = 4·0.0036 = 0.0144 over 3 dof → PSTD = √0.0048 ≈ 0.0693 > 0.05.
    std::vector<json> results;
    for (std::size_t i = 0; i < 4; ++i) {
        const double dy = i % 2 == 0 ? 0.06 : -0.06;
        results.push_back(
            FoundResult(static_cast<long long>(i) + 1, i, Box{-5.0, 5.0, -3.0 + dy, 3.0}));
    }
    const DatasetEval d = EvaluateText({Box{}, Box{}, Box{}, Box{}}, results);
    EXPECT_NEAR(*d.pstd_m[static_cast<std::size_t>(Side::kYMin)], std::sqrt(0.0048), 1e-9);
    EXPECT_NEAR(*d.cycles[1].stretch_deviation_m[static_cast<std::size_t>(Side::kYMin)], -0.06,
                1e-9);
    const std::vector<TargetRow> rows = CheckTargets({d}, {});
    const TargetCheck& p = Check(rows, 0, Target::kPstd);
    EXPECT_FALSE(*p.met);
    EXPECT_EQ(p.figure, "0.069 m at y_min");
    ASSERT_EQ(p.misses.size(), 1U);
    EXPECT_NE(p.misses[0].find("**test, PSTD y_min**: 0.069 m over 4 cycle(s)"), std::string::npos)
        << p.misses[0];
    EXPECT_NE(p.misses[0].find("_pmx.png"), std::string::npos) << p.misses[0];
    EXPECT_EQ(Check(rows, 1, Target::kPstd).figure, "0.069 m at y_min in test");
}

TEST(EvalTargetsTest, SuitePoolsCornersAndT2AndTakesTheWorstDatasetForAshAndPstd) {
    // Dataset a: one cycle, T2 0.6 ms, a corner 0.15 m off, x_max 0.12 m out (size x +0.12).
    // Dataset b: 99 exact cycles at T2 0.4 ms.
    json slow = FoundResult(1, 0, Box{-5.0, 5.12, -3.0, 3.0}, 0.6);
    std::vector<json> rb;
    for (std::size_t i = 0; i < 99; ++i) {
        rb.push_back(FoundResult(static_cast<long long>(i) + 1, i, Box{}, 0.4));
    }
    const std::vector<TargetRow> rows = CheckTargets(
        {EvaluateText({Box{}}, {slow}), EvaluateText(std::vector<Box>(99, Box{}), rb)}, {});
    ASSERT_EQ(rows.size(), 3U);
    EXPECT_FALSE(*Check(rows, 0, Target::kT2P99).met);
    EXPECT_TRUE(*Check(rows, 1, Target::kT2P99).met);
    // Pooled T2 {0.4 ×99, 0.6}: p99 = 99th of 100 = 0.4 → met over the suite.
    EXPECT_TRUE(*Check(rows, 2, Target::kT2P99).met);
    EXPECT_NEAR(*Check(rows, 2, Target::kT2P99).value, 0.4, kTol);
    // Pooled corners: 2 of 400 at 0.12 m; p95 = 380th = 0 → met; max 0.12 ≤ 0.20 → met.
    EXPECT_FALSE(*Check(rows, 0, Target::kCornerP95).met);
    EXPECT_NEAR(*Check(rows, 2, Target::kCornerP95).value, 0.0, kTol);
    EXPECT_NEAR(*Check(rows, 2, Target::kCornerMax).value, 0.12, 1e-9);
    // |ASH| is per dataset: the suite shows the worst one, a's +0.12, and fails with it.
    EXPECT_FALSE(*Check(rows, 2, Target::kAshX).met);
    EXPECT_EQ(Check(rows, 2, Target::kAshX).figure, "0.120 m in test");
    EXPECT_EQ(Check(rows, 2, Target::kDetection).figure, "100/100");
}

TEST(EvalTargetsTest, ReportCarriesTheTargetsTableAndJson) {
    json r = FoundResult(1, 0, Box{});
    r["corners_p"][2] = {5.09, 3.12};
    const DatasetEval d = EvaluateText({Box{}}, {r});
    const std::string md = MarkdownReport({d});
    EXPECT_NE(md.find("## Targets"), std::string::npos);
    EXPECT_NE(md.find("| test | met (1/1) | **not met** (0.150 m) | met (0.150 m) |"),
              std::string::npos)
        << md;
    EXPECT_NE(md.find("| **suite** | met (1/1) | **not met** (0.150 m) |"), std::string::npos)
        << md;
    EXPECT_NE(md.find("### Where we fall short\n\n**test, corner p95**"), std::string::npos) << md;
    const json j = JsonReport({d});
    const json& rows = j["targets"]["rows"];
    ASSERT_EQ(rows.size(), 2U);
    EXPECT_EQ(rows[0]["checks"]["corner_p95"]["met"], false);
    EXPECT_EQ(rows[0]["checks"]["corner_max"]["met"], true);
    EXPECT_EQ(rows[0]["checks"]["pstd"]["met"], nullptr);
    EXPECT_EQ(rows[1]["name"], "suite");
    EXPECT_NEAR(j["targets"]["thresholds"]["t2_p99_max_ms"].get<double>(), 0.5, kTol);
    // Per-cycle positions for the plots: truth ρ and truth + offset.
    const json& xmax = j["datasets"][0]["cycles"][0]["edges"]["x_max"];
    EXPECT_NEAR(xmax["truth_position_m"].get<double>(), 5.0, kTol);
    EXPECT_NEAR(xmax["found_position_m"].get<double>(), 5.0, kTol);
    EXPECT_NEAR(j["datasets"][0]["cycles"][0]["truth_size_m"][0].get<double>(), 10.0, kTol);
    EXPECT_NEAR(j["datasets"][0]["cycles"][0]["found_size_m"][1].get<double>(), 6.0, kTol);
}

TEST(EvalTargetsTest, EmptyInputHasNothingToJudge) {
    const std::vector<TargetRow> none = CheckTargets({}, {});
    ASSERT_EQ(none.size(), 1U);
    for (const TargetCheck& c : none[0].checks) {
        EXPECT_FALSE(c.met.has_value());
    }
    const std::vector<TargetRow> no_results = CheckTargets({EvaluateText({Box{}}, {})}, {});
    // The one truth cycle has no result: detection fails, nothing else can be judged.
    EXPECT_FALSE(*Check(no_results, 0, Target::kDetection).met);
    EXPECT_NE(AllMisses(no_results).find("cycle 0 (no result)"), std::string::npos);
    EXPECT_FALSE(Check(no_results, 0, Target::kCornerP95).met.has_value());
    EXPECT_FALSE(Check(no_results, 0, Target::kT2P99).met.has_value());
}

/// A scratch directory removed at the end of the test.
class TempDir {
  public:
    TempDir() {
        std::string tmpl = (std::filesystem::temp_directory_path() / "hatch-eval-XXXXXX").string();
        if (mkdtemp(tmpl.data()) == nullptr) {
            throw std::runtime_error("mkdtemp failed");
        }
        path_ = tmpl;
    }
    ~TempDir() {
        std::error_code ec;
        std::filesystem::remove_all(path_, ec);
    }
    TempDir(const TempDir&) = delete;
    TempDir& operator=(const TempDir&) = delete;
    std::string operator/(const std::string& name) const { return (path_ / name).string(); }

  private:
    std::filesystem::path path_;
};

void Write(const std::string& path, const std::string& text) {
    std::ofstream(path) << text;
}

std::string ReadFile(const std::string& path) {
    std::ifstream in(path);
    std::ostringstream s;
    s << in.rdbuf();
    return s.str();
}

TEST(EvalTest, CommandOnAGeneratedPair) {
    const TempDir dir;
    Write(dir / "t1.json", TruthText({Box{}, Box{}}));
    json r = FoundResult(1, 0, Box{});
    r["corners_p"][2] = {5.06, 3.08};  // 0.1 m off
    Write(dir / "r1.ndjson", Ndjson({r, NotFoundResult(2, 1, "no wall")}));
    Write(dir / "t2.json", TruthText({Box{}}));
    Write(dir / "r2.ndjson", Ndjson({FoundResult(1, 0, Box{})}));
    const std::string cmd = std::string(HATCH_EVAL_EXE) + " --truth " + (dir / "t1.json") + " " +
                            (dir / "r1.ndjson") + " --truth " + (dir / "t2.json") + " " +
                            (dir / "r2.ndjson") + " --name first --name second --markdown " +
                            (dir / "out.md") + " --json " + (dir / "out.json") + " > " +
                            (dir / "stdout.txt");
    ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
    const json j = json::parse(ReadFile(dir / "out.json"));
    ASSERT_EQ(j["datasets"].size(), 2U);
    const json& a = j["datasets"][0];
    EXPECT_EQ(a["name"], "first");
    EXPECT_EQ(a["truth_cycles"], 2);
    EXPECT_EQ(a["found"], 1);
    EXPECT_NEAR(a["detection_rate"].get<double>(), 0.5, kTol);
    EXPECT_NEAR(a["corner_error_m"]["max"].get<double>(), 0.1, kTol);
    EXPECT_NEAR(a["cycles"][0]["corners"][2]["error_m"].get<double>(), 0.1, kTol);
    EXPECT_EQ(a["cycles"][0]["corners"][2]["edges"], "x_max/y_max");
    EXPECT_EQ(a["cycles"][1]["reason"], "no wall");
    EXPECT_NEAR(j["datasets"][1]["detection_rate"].get<double>(), 1.0, kTol);
    const std::string md = ReadFile(dir / "out.md");
    EXPECT_EQ(md, ReadFile(dir / "stdout.txt"));
    EXPECT_NE(md.find("| first | 2 | "), std::string::npos) << md;
    EXPECT_NE(md.find("| second | 1 | "), std::string::npos) << md;

    // Malformed results: non-zero exit, and the message names the file and the line.
    Write(dir / "bad.ndjson", Ndjson({FoundResult(1, 0, Box{})}) + "not json\n");
    const std::string bad = std::string(HATCH_EVAL_EXE) + " --truth " + (dir / "t1.json") + " " +
                            (dir / "bad.ndjson") + " > /dev/null 2> " + (dir / "err.txt");
    EXPECT_NE(std::system(bad.c_str()), 0);
    EXPECT_NE(ReadFile(dir / "err.txt").find("bad.ndjson:2:"), std::string::npos)
        << ReadFile(dir / "err.txt");
}

// `--reference`: a run against another run of the same scene, cycle by cycle, as
// tools/measure-loss.py reads it. The second run moved corner 2 (x_max/y_max, the truth's third)
// by 0.1 m in cycle 0 and did not find cycle 1.
TEST(EvalTest, CommandComparesARunWithAReferenceRun) {
    const TempDir dir;
    Write(dir / "ref.ndjson", Ndjson({FoundResult(1, 0, Box{}), FoundResult(2, 1, Box{})}));
    json r = FoundResult(1, 0, Box{});
    r["corners_p"][2] = {5.06, 3.08};
    Write(dir / "run.ndjson", Ndjson({r, NotFoundResult(2, 1, "no wall")}));
    const std::string cmd = std::string(HATCH_EVAL_EXE) + " --reference " + (dir / "ref.ndjson") +
                            " " + (dir / "run.ndjson") + " > " + (dir / "out.json");
    ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
    const json j = json::parse(ReadFile(dir / "out.json"));
    EXPECT_EQ(j["type"], "corner_shifts");
    ASSERT_EQ(j["files"].size(), 1U);
    const json& c = j["files"][0]["cycles"];
    ASSERT_EQ(c.size(), 2U);
    EXPECT_TRUE(c[0]["found"].get<bool>());
    EXPECT_NEAR(c[0]["max_shift_m"].get<double>(), 0.1, kTol);
    EXPECT_NEAR(c[0]["corners"]["x_max/y_max"].get<double>(), 0.1, kTol);
    EXPECT_NEAR(c[0]["corners"]["x_min/y_min"].get<double>(), 0.0, kTol);
    EXPECT_FALSE(c[1]["found"].get<bool>());
    EXPECT_TRUE(c[1]["reference_found"].get<bool>());
    EXPECT_TRUE(c[1]["max_shift_m"].is_null());
    // --reference with --truth is a usage error.
    const std::string both = std::string(HATCH_EVAL_EXE) + " --reference " + (dir / "ref.ndjson") +
                             " --truth " + (dir / "ref.ndjson") + " " + (dir / "run.ndjson") +
                             " > /dev/null 2>&1";
    EXPECT_EQ(WEXITSTATUS(std::system(both.c_str())), 2);
}

// ---- The PLC's answer (`result`, docs/cycle-object.md) and the randomized suite ----

/// hatchd's `result` for box `b`: valid or not, source, corners by edge pair with a σ each.
json Answer(bool valid, const Box& b, const std::string& reason = "") {
    json a = {{"valid", valid},
              {"reason", reason.empty() ? json(nullptr) : json(reason)},
              {"source", "track"},
              {"corner_edges", {"x_min/y_min", "x_max/y_min", "x_max/y_max", "x_min/y_max"}},
              {"corners_p", {{b.x0, b.y0}, {b.x1, b.y0}, {b.x1, b.y1}, {b.x0, b.y1}}},
              {"corner_sigma_m", {0.01, 0.02, 0.03, 0.04}},
              {"walls",
               {{"x_min", {{"state", "seen"}}},
                {"x_max", {{"state", "carried"}}},
                {"y_min", {{"state", "seen"}}},
                {"y_max", {{"state", "seen"}}}}}};
    return a;
}

TEST(EvalAnswerTest, TheResultIsTheAnswerWhereACycleHasOne) {
    // Cycle 0: measured exactly, but the answer (the track) has x_max 0.2 m out: its x_max
    // corners are 0.2 m off while the measured ones are right. Cycle 1: not found this scan,
    // but the answer carries the hatch and is valid, 0.05 m off along y.
    json r0 = FoundResult(1, 0, Box{});
    Box out;
    out.x1 = 5.2;
    r0["result"] = Answer(true, out);
    json r1 = NotFoundResult(2, 1, "no edge found for x_max");
    Box shifted;
    shifted.y0 = -2.95;
    shifted.y1 = 3.05;
    r1["result"] = Answer(true, shifted);
    const DatasetEval d = EvaluateText({Box{}, Box{}}, {r0, r1});
    const CycleEval& c0 = d.cycles[0];
    EXPECT_TRUE(c0.result_object);
    EXPECT_TRUE(c0.valid);
    EXPECT_EQ(c0.result_source, "track");
    EXPECT_EQ(c0.result_wall_state[static_cast<std::size_t>(Side::kXMax)], "carried");
    ASSERT_EQ(c0.corner_keys[1], Key(Side::kXMax, Side::kYMin));
    EXPECT_NEAR(*c0.result_corner_error_m[1], 0.2, kTol);
    EXPECT_NEAR(*c0.result_corner_error_m[0], 0.0, kTol);
    EXPECT_NEAR(*c0.result_corner_sigma_m[1], 0.02, kTol);
    EXPECT_NEAR(*c0.corner_error_m[1], 0.0, kTol);  // the measurement keeps its own errors
    const CycleEval& c1 = d.cycles[1];
    EXPECT_FALSE(c1.found);
    EXPECT_TRUE(c1.valid);
    for (const auto& e : c1.result_corner_error_m) {
        EXPECT_NEAR(*e, 0.05, kTol);
    }
    // An invalid answer keeps its reason; its corners are scored but it is not valid.
    json r2 = FoundResult(3, 0, Box{});
    r2["result"] = Answer(false, Box{}, "corner sigma 0.31 m above 0.20 m");
    const CycleEval c2 = EvaluateText({Box{}}, {r2}).cycles[0];
    EXPECT_FALSE(c2.valid);
    EXPECT_EQ(c2.valid_reason, "corner sigma 0.31 m above 0.20 m");
    // A null corners_p (source none) is a valid-false answer with no corners.
    json r3 = NotFoundResult(4, 0, "no points");
    r3["result"] = {{"valid", false},
                    {"reason", "no points"},
                    {"source", "none"},
                    {"corners_p", nullptr},
                    {"corner_edges", nullptr}};
    const CycleEval c3 = EvaluateText({Box{}}, {r3}).cycles[0];
    EXPECT_FALSE(c3.valid);
    EXPECT_FALSE(c3.result_corner_error_m[0].has_value());
}

TEST(EvalAnswerTest, WithoutAResultTheMeasurementIsTheAnswer) {
    json r = FoundResult(1, 0, Box{});
    r["corners_p"][2] = {5.06, 3.08};  // 0.1 m off
    const DatasetEval d =
        EvaluateText({Box{}, Box{}}, {r, NotFoundResult(2, 1, "no edge found for y_min")});
    EXPECT_FALSE(d.cycles[0].result_object);
    EXPECT_TRUE(d.cycles[0].valid);
    EXPECT_EQ(d.cycles[0].result_source, "measurement");
    EXPECT_NEAR(*d.cycles[0].result_corner_error_m[2], 0.1, kTol);
    EXPECT_FALSE(d.cycles[1].valid);
    EXPECT_EQ(d.cycles[1].valid_reason, "no edge found for y_min");
    EXPECT_FALSE(d.cycles[1].result_corner_error_m[0].has_value());
    // A truth cycle no result overlaps is not valid either.
    const DatasetEval none = EvaluateText({Box{}}, {});
    EXPECT_FALSE(none.cycles[0].valid);
    EXPECT_NE(none.cycles[0].valid_reason.find("missing"), std::string::npos);
}

TEST(EvalAnswerTest, MalformedResultsAndVisibilityNameThePath) {
    const auto error = [](const std::string& truth, const json& result) {
        std::istringstream in(result.dump() + "\n");
        try {
            (void)Evaluate(ParseTruth(truth, "truth.json"), ParseResults(in, "r.ndjson"), {}, "t");
        } catch (const InputError& e) {
            return std::string(e.what());
        }
        return std::string();
    };
    const std::string truth = TruthText({Box{}});
    json r = FoundResult(1, 0, Box{});
    r["result"] = {{"valid", "yes"}};
    EXPECT_NE(error(truth, r).find("r.ndjson:1: result.valid"), std::string::npos);
    r["result"] = {{"valid", true}, {"corners_p", nullptr}};
    EXPECT_NE(error(truth, r).find("result.corners_p: a valid result needs four corners"),
              std::string::npos);
    r["result"] = Answer(true, Box{});
    r["result"]["corner_sigma_m"] = {0.1};
    EXPECT_NE(error(truth, r).find("result.corner_sigma_m"), std::string::npos);
    r["result"] = Answer(true, Box{});
    r["result"]["corner_edges"][0] = "x_min/x_max";
    EXPECT_NE(error(truth, r).find("result.corner_edges[0]"), std::string::npos);
    r["result"] = Answer(true, Box{});
    EXPECT_EQ(error(truth, r), "");
    // truth.json's visibility: four sides, numbers ≥ 0.
    json t = json::parse(truth);
    t["cycles"][0]["walls_visible_fraction"] = {
        {"x_min", 1.0}, {"x_max", 0.5}, {"y_min", 1.0}, {"y_max", -0.1}};
    EXPECT_NE(error(t.dump(), FoundResult(1, 0, Box{}))
                  .find("cycles[0].walls_visible_fraction.y_max: must be >= 0"),
              std::string::npos);
    t["cycles"][0]["walls_visible_fraction"] = {{"x_min", 1.0}};
    EXPECT_NE(error(t.dump(), FoundResult(1, 0, Box{})).find("walls_visible_fraction.x_max"),
              std::string::npos);
    t["cycles"][0]["walls_visible_fraction"] = {
        {"x_min", 1.0}, {"x_max", 0.5}, {"y_min", 1.0}, {"y_max", 1.0}};
    t["cycles"][0]["walls_face_m"] = {
        {"x_min", 0.2}, {"x_max", 3.0}, {"y_min", 3.0}, {"y_max", 3.0}};
    std::istringstream in(FoundResult(1, 0, Box{}).dump() + "\n");
    const DatasetEval d =
        Evaluate(ParseTruth(t.dump(), "truth.json"), ParseResults(in, "r.ndjson"), {}, "t");
    EXPECT_NEAR((*d.cycles[0].walls_visible_fraction)[1], 0.5, kTol);
    EXPECT_NEAR((*d.cycles[0].walls_face_m)[0], 0.2, kTol);
}

/// A truth cycle with its visibility: every wall in view and whole, unless changed.
json VisibleTruthCycle(std::size_t i, const Box& b) {
    json c = TruthCycleJson(i, b);
    c["walls_visible"] = {{"x_min", true}, {"x_max", true}, {"y_min", true}, {"y_max", true}};
    c["walls_visible_fraction"] = {{"x_min", 1.0}, {"x_max", 1.0}, {"y_min", 1.0}, {"y_max", 1.0}};
    c["walls_visible_longest_m"] = {{"x_min", b.y1 - b.y0},
                                    {"x_max", b.y1 - b.y0},
                                    {"y_min", b.x1 - b.x0},
                                    {"y_max", b.x1 - b.x0}};
    c["walls_face_m"] = {{"x_min", 2.0}, {"x_max", 2.0}, {"y_min", 2.0}, {"y_max", 2.0}};
    return c;
}

/// Two scenes, two methods, every figure known:
/// - ship "s1" (conditions a, b), three cycles in view. hatchd: valid, valid 0.12 m off at
///   x_max/y_max (wrong), not valid ("no x_max"). paper: valid 0.03 m off, valid, valid.
/// - railcar "r1" (condition a), two cycles: cycle 0 in view but its x_min visible over 1.5 m
///   only (under the 2 m minimum) and its y_max face 0.3 m (under b_e 0.5 m), cycle 1 with x_max
///   out of view. hatchd: not valid ("x_min too short"), valid (out of view, exact). paper:
///   valid 0.05 m off, not valid.
std::vector<SuiteScene> TwoScenes() {
    std::vector<SuiteScene> scenes(2);
    json ts = {
        {"cycles",
         {VisibleTruthCycle(0, Box{}), VisibleTruthCycle(1, Box{}), VisibleTruthCycle(2, Box{})}}};
    const TruthDataset ship = ParseTruth(ts.dump(), "s1/truth.json");
    json tr = {{"cycles", {VisibleTruthCycle(0, Box{}), VisibleTruthCycle(1, Box{})}}};
    tr["cycles"][0]["walls_visible_fraction"]["x_min"] = 0.25;
    tr["cycles"][0]["walls_visible_longest_m"]["x_min"] = 1.5;
    tr["cycles"][0]["walls_face_m"]["y_max"] = 0.3;
    tr["cycles"][1]["walls_visible"]["x_max"] = false;
    tr["cycles"][1]["walls_visible_fraction"]["x_max"] = 0.0;
    const TruthDataset car = ParseTruth(tr.dump(), "r1/truth.json");
    const auto eval = [](const TruthDataset& t, const std::vector<json>& results) {
        std::istringstream in(Ndjson(results));
        return Evaluate(t, ParseResults(in, "r.ndjson"), {}, "x");
    };
    json wrong = FoundResult(2, 1, Box{});
    wrong["corners_p"][2] = {5.072, 3.096};  // 0.12 m: 3-4-5 scaled by 0.024
    json close = FoundResult(1, 0, Box{});
    close["corners_p"][0] = {-5.03, -3.0};
    json near = FoundResult(1, 0, Box{});
    near["corners_p"][3] = {-5.0, 3.05};
    scenes[0].name = "s1";
    scenes[0].carrier_class = "ship";
    scenes[0].conditions = {"a", "b"};
    scenes[0].methods["project"] =
        eval(ship, {FoundResult(1, 0, Box{}), wrong, NotFoundResult(3, 2, "no x_max")});
    scenes[0].methods["paper"] =
        eval(ship, {close, FoundResult(2, 1, Box{}), FoundResult(3, 2, Box{})});
    scenes[1].name = "r1";
    scenes[1].carrier_class = "railcar";
    scenes[1].conditions = {"a"};
    scenes[1].min_edge_length_m = std::array<double, 2>{5.0, 2.0};
    scenes[1].b_e_m = 0.5;
    scenes[1].methods["project"] =
        eval(car, {NotFoundResult(1, 0, "x_min too short"), FoundResult(2, 1, Box{})});
    scenes[1].methods["paper"] = eval(car, {near, NotFoundResult(2, 1, "no x_max")});
    return scenes;
}

const SuiteGroup& Group(const SuiteReport& r, const std::string& kind, const std::string& name) {
    for (const SuiteGroup& g : r.groups) {
        if (g.kind == kind && g.name == name) {
            return g;
        }
    }
    throw std::runtime_error("no group " + kind + " " + name);
}

const std::vector<SuiteMethod> kMethods = {{"project", "hatchd"}, {"paper", "paper's method"}};

TEST(EvalSuiteTest, PoolsByClassConditionAndViewWithKnownFigures) {
    const SuiteReport r = EvaluateSuite(TwoScenes(), kMethods);
    EXPECT_EQ(r.scenes, 2U);
    const SuiteGroup& all = Group(r, "all", "all scenes");
    EXPECT_EQ(all.scenes, 2U);
    const SuiteMethodStats& p = all.methods.at("project");
    // Five cycles, four in view (r1's cycle 1 is not); valid in view: s1 0 and 1 → 2 of 4.
    EXPECT_EQ(p.cycles, 5U);
    EXPECT_EQ(p.in_view, 4U);
    EXPECT_EQ(p.valid_in_view, 2U);
    EXPECT_EQ(p.valid, 3U);  // and r1's cycle 1, out of view
    EXPECT_NEAR(*p.valid_fraction, 0.5, kTol);
    EXPECT_EQ(p.wrong, 1U);
    // 12 corners of valid answers: eleven at 0, one at 0.12. Mean 0.01; p95 rank ceil(11.4) =
    // 12th → 0.12; max 0.12.
    EXPECT_EQ(p.corner_error_m.count, 12U);
    EXPECT_NEAR(*p.corner_error_m.mean, 0.01, kTol);
    EXPECT_NEAR(*p.corner_error_m.p, 0.12, kTol);
    const SuiteMethodStats& q = all.methods.at("paper");
    // Valid in view: s1 all three, r1 cycle 0: 4 of 4. Errors 0.03, 0.05 and ten zeros.
    EXPECT_EQ(q.valid_in_view, 4U);
    EXPECT_NEAR(*q.valid_fraction, 1.0, kTol);
    EXPECT_EQ(q.wrong, 0U);
    EXPECT_NEAR(*q.corner_error_m.max, 0.05, kTol);
    EXPECT_NEAR(*q.corner_error_m.p, 0.05, kTol);  // rank 16 of 16
    EXPECT_NEAR(*q.corner_error_m.mean, 0.08 / 16.0, kTol);
    // Classes and conditions.
    EXPECT_EQ(Group(r, "class", "ship").methods.at("project").valid_in_view, 2U);
    EXPECT_EQ(Group(r, "class", "railcar").methods.at("project").in_view, 1U);
    EXPECT_EQ(Group(r, "condition", "a").scenes, 2U);
    EXPECT_EQ(Group(r, "condition", "b").scenes, 1U);
    EXPECT_EQ(Group(r, "condition", "b").methods.at("paper").cycles, 3U);
    // Views, by cycle: three whole (s1), r1 cycle 0 partly hidden, short and shallow, r1 cycle
    // 1 out of view.
    EXPECT_EQ(Group(r, "view", "four walls whole in view").methods.at("project").cycles, 3U);
    EXPECT_EQ(Group(r, "view", "four in view, some partly hidden").methods.at("paper").cycles, 1U);
    const SuiteGroup& shorter =
        Group(r, "view", "four in view, one shorter than the minimum edge length");
    EXPECT_EQ(shorter.scenes, 1U);
    EXPECT_EQ(shorter.methods.at("project").valid_in_view, 0U);
    EXPECT_EQ(shorter.methods.at("paper").valid_in_view, 1U);
    EXPECT_EQ(Group(r, "view", "four in view, one face less than b_e above the cargo")
                  .methods.at("paper")
                  .cycles,
              1U);
    EXPECT_EQ(Group(r, "view", "four in view, none short or shallow").methods.at("project").in_view,
              3U);
    const SuiteGroup& out = Group(r, "view", "a wall out of view");
    EXPECT_EQ(out.methods.at("project").cycles, 1U);
    EXPECT_EQ(out.methods.at("project").in_view, 0U);
    EXPECT_FALSE(out.methods.at("project").valid_fraction.has_value());
    // The cycles named: one wrong valid answer, three in-view cycles without one.
    ASSERT_EQ(r.wrong.size(), 1U);
    EXPECT_EQ(r.wrong[0].scene, "s1");
    EXPECT_EQ(r.wrong[0].truth_index, 1U);
    EXPECT_EQ(r.wrong[0].seq, 2);
    EXPECT_EQ(r.wrong[0].corner, "x_max/y_max");
    EXPECT_NEAR(r.wrong[0].error_m, 0.12, kTol);
    ASSERT_EQ(r.not_valid_in_view.size(), 2U);
    EXPECT_EQ(r.not_valid_in_view[0].reason, "no x_max");
    EXPECT_EQ(r.not_valid_in_view[1].scene, "r1");
    EXPECT_EQ(r.not_valid_in_view[1].reason, "x_min too short");
}

TEST(EvalSuiteTest, MarkdownJudgesTheTargetsAndNamesTheCycles) {
    const std::vector<SuiteScene> scenes = TwoScenes();
    const SuiteReport r = EvaluateSuite(scenes, kMethods);
    const std::string md = SuiteMarkdown(r, "Randomized suite: seed 7, N = 2", 1);
    EXPECT_EQ(md.rfind("# Randomized suite: seed 7, N = 2\n", 0), 0U) << md;
    EXPECT_NE(md.find("| valid answers among cycles with four walls in view ≥ 99.0 % | "
                      "2 / 4 (50.0 %), **not met** | 4 / 4 (100.0 %), met |"),
              std::string::npos)
        << md;
    EXPECT_NE(md.find("0 of 4, met"), std::string::npos) << md;
    EXPECT_NE(md.find("1 of 3, **not met**"), std::string::npos) << md;
    EXPECT_NE(md.find("| s1 | 1 (2) | hatchd | x_max/y_max | 0.120 |"), std::string::npos) << md;
    // max_listed 1: one of the two in-view cycles without a valid answer is listed.
    EXPECT_NE(md.find("2 in all; the first 1"), std::string::npos) << md;
    EXPECT_NE(md.find("| s1 | 2 (3) | hatchd | no x_max |"), std::string::npos) << md;
    EXPECT_EQ(md.find("x_min too short"), std::string::npos) << md;
    EXPECT_NE(md.find("| railcar | 1 | 2 | 1 |"), std::string::npos) << md;
    const json j = SuiteJson(r, "t", {{"seed", 7}}, scenes);
    EXPECT_EQ(j["info"]["seed"], 7);
    EXPECT_EQ(j["groups"][0]["methods"]["project"]["valid_in_view"], 2);
    EXPECT_NEAR(j["groups"][0]["methods"]["paper"]["corner_error_m"]["max"].get<double>(), 0.05,
                kTol);
    EXPECT_EQ(j["not_valid_in_view"].size(), 2U);
    EXPECT_EQ(j["scenes"][1]["methods"]["project"]["cycles"][1]["in_view"], false);
    EXPECT_NEAR(
        j["scenes"][0]["methods"]["project"]["cycles"][1]["corners"][2]["error_m"].get<double>(),
        0.12, kTol);
}

TEST(EvalSuiteTest, TheCornersErrorsAreWeighedAgainstTheirSigma) {
    // Cycle 0: the answer's x_max 0.2 m out; its corners' σ 0.01, 0.02, 0.03, 0.04 m (Answer)
    // give errors over σ 0, 10, 6.67, 0. Cycle 1: 0.05 m off along y: 5, 2.5, 1.67, 1.25.
    json truth = {{"cycles", {VisibleTruthCycle(0, Box{}), VisibleTruthCycle(1, Box{})}}};
    const TruthDataset t = ParseTruth(truth.dump(), "s/truth.json");
    json r0 = FoundResult(1, 0, Box{});
    Box out;
    out.x1 = 5.2;
    r0["result"] = Answer(true, out);
    json r1 = FoundResult(2, 1, Box{});
    Box shifted;
    shifted.y0 = -2.95;
    shifted.y1 = 3.05;
    r1["result"] = Answer(true, shifted);
    std::istringstream in(Ndjson({r0, r1}));
    std::vector<SuiteScene> scenes(1);
    scenes[0].name = "s";
    scenes[0].carrier_class = "ship";
    scenes[0].methods["project"] = Evaluate(t, ParseResults(in, "r.ndjson"), {}, "x");
    const SuiteReport r = EvaluateSuite(scenes, {{"project", "hatchd"}});
    const SuiteMethodStats& m = Group(r, "all", "all scenes").methods.at("project");
    ASSERT_EQ(m.corner_z.count, 8U);
    EXPECT_NEAR(*m.corner_z.mean, (10.0 + 0.2 / 0.03 + 5.0 + 2.5 + 0.05 / 0.03 + 1.25) / 8.0, 1e-9);
    EXPECT_NEAR(*m.corner_z.p, 10.0, 1e-9);  // p99: rank 8 of 8
    EXPECT_NEAR(*m.corner_z.max, 10.0, 1e-9);
    EXPECT_EQ(m.corners_over_3_sigma, 3U);  // 10, 6.67 and 5
    const std::string md = SuiteMarkdown(r, "t");
    EXPECT_NE(md.find("| hatchd | 8 | 3.39 / 10.00 / 10.00 | 3 (37.5 %) |"), std::string::npos)
        << md;
    const json j = SuiteJson(r, "t", json::object(), scenes);
    EXPECT_EQ(j["groups"][0]["methods"]["project"]["corner_error_over_sigma"]["over_3"], 3);
    // Answers without a σ (the measurement alone) count no corner here.
    const SuiteReport none = EvaluateSuite(TwoScenes(), kMethods);
    EXPECT_EQ(Group(none, "all", "all scenes").methods.at("project").corner_z.count, 0U);
}

TEST(EvalSuiteTest, CommandReadsAManifestAndNamesWhatIsMissing) {
    const TempDir dir;
    std::filesystem::create_directories(dir / "s1");
    json t = {{"cycles", {VisibleTruthCycle(0, Box{}), VisibleTruthCycle(1, Box{})}}};
    Write(dir / "s1/truth.json", t.dump());
    Write(dir / "s1/tags.json", json({{"class", "ship"},
                                      {"conditions", {"dust"}},
                                      {"min_edge_length_x_m", 5.0},
                                      {"min_edge_length_y_m", 5.0},
                                      {"b_e_m", 0.5}})
                                    .dump());
    json r = FoundResult(1, 0, Box{});
    r["result"] = Answer(true, Box{});
    Write(dir / "s1/project.ndjson", Ndjson({r, NotFoundResult(2, 1, "no wall")}));
    Write(dir / "s1/paper.ndjson", Ndjson({FoundResult(1, 0, Box{}), FoundResult(2, 1, Box{})}));
    json m = {{"title", "Randomized suite: seed 3, N = 1"},
              {"info", {{"seed", 3}, {"count", 1}}},
              {"methods",
               {{{"key", "project"}, {"label", "hatchd"}},
                {{"key", "paper"}, {"label", "paper's method"}}}},
              {"scenes",
               {{{"name", "s1"},
                 {"truth", "s1/truth.json"},
                 {"tags", "s1/tags.json"},
                 {"results", {{"project", "s1/project.ndjson"}, {"paper", "s1/paper.ndjson"}}}}}}};
    Write(dir / "manifest.json", m.dump());
    const std::string exe = std::string(HATCH_EVAL_EXE);
    const std::string cmd = exe + " --suite " + (dir / "manifest.json") + " --markdown " +
                            (dir / "out.md") + " --json " + (dir / "out.json") + " > /dev/null";
    ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
    const std::string md = ReadFile(dir / "out.md");
    EXPECT_EQ(md.rfind("# Randomized suite: seed 3, N = 1\n", 0), 0U) << md;
    EXPECT_NE(md.find("| dust | 1 | 2 | 2 | 1 / 2 (50.0 %)"), std::string::npos) << md;
    const json j = json::parse(ReadFile(dir / "out.json"));
    EXPECT_EQ(j["info"]["count"], 1);
    EXPECT_EQ(j["scenes"][0]["methods"]["project"]["cycles"][0]["from_result"], true);
    EXPECT_EQ(j["scenes"][0]["methods"]["paper"]["cycles"][1]["valid"], true);
    // A file the manifest names that is not there; a method it does not declare.
    const auto fails_with = [&](const json& manifest, const std::string& what) {
        Write(dir / "bad.json", manifest.dump());
        const std::string c =
            exe + " --suite " + (dir / "bad.json") + " > /dev/null 2> " + (dir / "err.txt");
        EXPECT_NE(std::system(c.c_str()), 0);
        EXPECT_NE(ReadFile(dir / "err.txt").find(what), std::string::npos)
            << ReadFile(dir / "err.txt");
    };
    json missing = m;
    missing["scenes"][0]["results"]["paper"] = "s1/nothing.ndjson";
    fails_with(missing, "s1/nothing.ndjson: cannot open");
    json unknown = m;
    unknown["scenes"][0]["results"]["other"] = "s1/paper.ndjson";
    fails_with(unknown, "scenes[0].results.other: no such method");
    json no_class = m;
    Write(dir / "s1/tags.json", json({{"conditions", {"dust"}}}).dump());
    fails_with(no_class, "tags.class");
    const std::string both =
        exe + " --suite " + (dir / "manifest.json") + " --truth x y 2>/dev/null";
    EXPECT_NE(std::system(both.c_str()), 0);
}

}  // namespace
}  // namespace hatch::eval
