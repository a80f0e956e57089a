// hatch-eval on hand-made truth and results with known answers (issue 3 "Tests"). Every expected
// number below is computed by hand in the comment next to it, not by the code under test.
#include <gtest/gtest.h>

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

}  // namespace
}  // namespace hatch::eval
