// hatch-eval's metrics (metrics.cpp) on truth and results built in memory, so that only the
// evaluation is under test: a live run's results against its poses, the edge offset along the
// truth normal for tilted lines, the answer's σ and size by edge pair. Every expected value is
// worked out by hand in the comment beside it.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <stdexcept>
#include <vector>

#include "hatch/eval/eval.hpp"

namespace hatch::eval {
namespace {

constexpr double kTol = 1e-9;
constexpr double kDeg = std::numbers::pi / 180.0;

std::size_t S(Side s) {
    return static_cast<std::size_t>(s);
}

CornerKey K(const char* name) {
    return CornerKeyOf(name).value_or(0U);
}

/// An axis-aligned outline: x edges at x0, x1, y edges at y0, y1.
struct Box {
    double x0 = -5.0, x1 = 5.0, y0 = -3.0, y1 = 3.0;
};

std::vector<KeyedCorner> CornersOf(const Box& b) {
    return {{K("x_min/y_min"), {b.x0, b.y0}},
            {K("x_max/y_min"), {b.x1, b.y0}},
            {K("x_max/y_max"), {b.x1, b.y1}},
            {K("x_min/y_max"), {b.x0, b.y1}}};
}

TruthCycle TruthOf(const Box& b, std::size_t index = 0, double start = 100.0, double end = 108.0) {
    TruthCycle t;
    t.index = index;
    t.scan_start_s = start;
    t.scan_end_s = end;
    t.edges = {Line{b.x0, 0.0}, Line{b.x1, 0.0}, Line{b.y0, 90.0}, Line{b.y1, 90.0}};
    t.corners = CornersOf(b);
    t.size_m = {b.x1 - b.x0, b.y1 - b.y0};
    return t;
}

ResultCycle FoundOf(const Box& b, long long seq, double start = 100.1, double end = 108.0) {
    ResultCycle r;
    r.seq = seq;
    r.scan_start_s = start;
    r.scan_end_s = end;
    r.found = true;
    r.corners = CornersOf(b);
    r.edges = {Line{b.x0, 0.0}, Line{b.x1, 0.0}, Line{b.y0, 90.0}, Line{b.y1, 90.0}};
    r.size_m = std::array<double, 2>{b.x1 - b.x0, b.y1 - b.y0};
    r.t2_ms = 0.2;
    return r;
}

TEST(EvalMetricsTest, ALiveRunScoresEveryResultAgainstThePoseInEffect) {
    // Pose 0 from t = 1000 s, pose 1 from t = 1100 s with the hatch 0.3 m further along +x.
    TruthDataset live;
    live.live = true;
    Box moved;
    moved.x0 += 0.3;
    moved.x1 += 0.3;
    live.cycles = {TruthOf(Box{}, 0), TruthOf(moved, 1)};
    live.cycles[0].effective_from_s = 1000.0;
    live.cycles[1].effective_from_s = 1100.0;
    // Scans (midpoints): 900–908 (904, before any pose: pose 0), 1050–1058 (1054: pose 0),
    // 1096–1106 (1101: pose 1), 1090–1098 (1094: pose 0). The first three report the first
    // outline, the last the moved one: the third and the fourth are 0.3 m off at every corner.
    const std::vector<ResultCycle> results = {
        FoundOf(Box{}, 11, 900.0, 908.0), FoundOf(Box{}, 12, 1050.0, 1058.0),
        FoundOf(Box{}, 13, 1096.0, 1106.0), FoundOf(moved, 14, 1090.0, 1098.0)};
    const DatasetEval d = Evaluate(live, results, EvalConfig{}, "live");
    EXPECT_EQ(d.truth_cycles, 4U);
    EXPECT_EQ(d.matched, 4U);
    EXPECT_EQ(d.missing, 0U);
    EXPECT_TRUE(d.extras.empty());
    ASSERT_EQ(d.cycles.size(), 4U);
    const double expected[4] = {0.0, 0.0, 0.3, 0.3};
    for (std::size_t i = 0; i < 4; ++i) {
        const CycleEval& c = d.cycles[i];
        EXPECT_EQ(c.truth_index, i);
        EXPECT_EQ(c.seq, results[i].seq);
        EXPECT_DOUBLE_EQ(c.scan_start_s, results[i].scan_start_s);
        for (const auto& e : c.corner_error_m) {
            EXPECT_NEAR(e.value_or(-1.0), expected[i], kTol) << "cycle " << i;
        }
    }
    // The third cycle's x_min at −5 against pose 1's −4.7: 0.3 m towards −x.
    EXPECT_NEAR(d.cycles[2].edge_offset_m[S(Side::kXMin)].value_or(0.0), -0.3, kTol);
    EXPECT_NEAR(d.cycles[3].edge_offset_m[S(Side::kXMin)].value_or(0.0), 0.3, kTol);
    // 16 corners, 8 of them 0.3 m off: mean 0.15; p95 the ceil(0.95·16) = 16th smallest, 0.3.
    EXPECT_EQ(d.corner_error_m.count, 16U);
    EXPECT_NEAR(d.corner_error_m.mean.value_or(0.0), 0.15, kTol);
    EXPECT_NEAR(d.corner_error_m.p.value_or(0.0), 0.3, kTol);
    EXPECT_NEAR(*d.detection_rate, 1.0, kTol);
    // No results: nothing to score, nothing missing.
    const DatasetEval none = Evaluate(live, {}, EvalConfig{}, "live");
    EXPECT_EQ(none.truth_cycles, 0U);
    EXPECT_EQ(none.missing, 0U);
}

TEST(EvalMetricsTest, EdgeOffsetIsAlongTheTruthNormalForATiltedFoundLine) {
    // x_max found at θ = 2° through (5.1, 0): ρ = 5.1·cos 2°. From the truth edge's midpoint
    // (5, 0) along the truth normal (1, 0) the found line is reached at x = 5.1: offset +0.1 m,
    // angle +2°. y_max found at θ = 91° through (0, 3.2): ρ = 3.2·sin 91°; from the midpoint
    // (0, 3) along (0, 1): +0.2 m, angle +1°. x_min found through the midpoint (−5, 0) but
    // written at θ = 178° (ρ = −5·cos 178°): offset 0, angle 178° wrapped into (−90°, 90°], −2°.
    ResultCycle r = FoundOf(Box{}, 1);
    r.edges[S(Side::kXMax)] = Line{5.1 * std::cos(2.0 * kDeg), 2.0};
    r.edges[S(Side::kYMax)] = Line{3.2 * std::sin(91.0 * kDeg), 91.0};
    r.edges[S(Side::kXMin)] = Line{-5.0 * std::cos(178.0 * kDeg), 178.0};
    TruthDataset truth;
    truth.cycles = {TruthOf(Box{})};
    const CycleEval c = Evaluate(truth, {r}, EvalConfig{}, "t").cycles[0];
    EXPECT_NEAR(c.edge_offset_m[S(Side::kXMax)].value_or(0.0), 0.1, kTol);
    EXPECT_NEAR(c.edge_angle_deg[S(Side::kXMax)].value_or(0.0), 2.0, kTol);
    EXPECT_NEAR(c.edge_offset_m[S(Side::kYMax)].value_or(0.0), 0.2, kTol);
    EXPECT_NEAR(c.edge_angle_deg[S(Side::kYMax)].value_or(0.0), 1.0, kTol);
    EXPECT_NEAR(c.edge_offset_m[S(Side::kXMin)].value_or(1.0), 0.0, kTol);
    EXPECT_NEAR(c.edge_angle_deg[S(Side::kXMin)].value_or(0.0), -2.0, kTol);
    // A found x edge at right angles to its truth has no offset along the truth normal.
    r.edges[S(Side::kXMax)] = Line{0.0, 90.0};
    const CycleEval p = Evaluate(truth, {r}, EvalConfig{}, "t").cycles[0];
    EXPECT_FALSE(p.edge_offset_m[S(Side::kXMax)].has_value());
}

TEST(EvalMetricsTest, TheAnswersSigmaAndSizeGoWithTheEdgePair) {
    // The result lists its corners from x_max/y_min on with σ 0.01, 0.02, 0.03, 0.04: in the
    // truth's order (x_min/y_min, x_max/y_min, x_max/y_max, x_min/y_max) that is 0.04, 0.01,
    // 0.02, 0.03. Its x_max/y_max is 0.05 m off along y; its size is its own, not the scan's.
    ResultCycle r = FoundOf(Box{}, 1);
    ResultAnswer a;
    a.valid = true;
    a.source = "track";
    a.corners = {{K("x_max/y_min"), {5.0, -3.0}},
                 {K("x_max/y_max"), {5.0, 3.05}},
                 {K("x_min/y_max"), {-5.0, 3.0}},
                 {K("x_min/y_min"), {-5.0, -3.0}}};
    a.corner_sigma_m = {0.01, 0.02, 0.03, 0.04};
    a.size_m = std::array<double, 2>{10.0, 6.025};
    r.result = a;
    TruthDataset truth;
    truth.cycles = {TruthOf(Box{})};
    const CycleEval c = Evaluate(truth, {r}, EvalConfig{}, "t").cycles[0];
    const double sigma[4] = {0.04, 0.01, 0.02, 0.03};
    const double error[4] = {0.0, 0.0, 0.05, 0.0};
    for (std::size_t i = 0; i < 4; ++i) {
        EXPECT_NEAR(c.result_corner_sigma_m[i].value_or(0.0), sigma[i], kTol) << i;
        EXPECT_NEAR(c.result_corner_error_m[i].value_or(-1.0), error[i], kTol) << i;
    }
    ASSERT_TRUE(c.result_size_m.has_value());
    EXPECT_NEAR((*c.result_size_m)[1], 6.025, kTol);
    const nlohmann::json j = JsonReport({Evaluate(truth, {r}, EvalConfig{}, "t")});
    const auto& answer = j["datasets"][0]["cycles"][0]["answer"];
    EXPECT_NEAR(answer["size_m"][1].get<double>(), 6.025, kTol);
    EXPECT_NEAR(answer["corners"][0]["sigma_m"].get<double>(), 0.04, kTol);
    // Without a `result` the measurement answers, with its own size; a cycle neither found nor
    // answered has no size.
    r.result.reset();
    r.size_m = std::array<double, 2>{10.1, 6.0};
    EXPECT_NEAR((*Evaluate(truth, {r}, EvalConfig{}, "t").cycles[0].result_size_m)[0], 10.1, kTol);
    r.found = false;
    const DatasetEval lost = Evaluate(truth, {r}, EvalConfig{}, "t");
    EXPECT_FALSE(lost.cycles[0].result_size_m.has_value());
    EXPECT_TRUE(JsonReport({lost})["datasets"][0]["cycles"][0]["answer"]["size_m"].is_null());
}

TEST(EvalMetricsTest, AnAnswerWithACarriedWallIsScoredButTheScanIsNot) {
    // The scan lost x_max (not found); the track's answer carries x_max 0.05 m out (x = 5.05).
    // The answer's corners are scored by edge pair (truth order: 0, 0.05, 0.05, 0); the scan's
    // are not (it has none), and nothing enters the corner statistics, which are the scan's.
    ResultCycle r;
    r.seq = 4;
    r.scan_start_s = 100.1;
    r.scan_end_s = 108.0;
    r.found = false;
    r.reason = "no x_max edge";
    r.edges = {Line{-5.0, 0.0}, std::nullopt, Line{-3.0, 90.0}, Line{3.0, 90.0}};
    ResultAnswer a;
    a.valid = true;
    a.source = "track";
    a.corners = {{K("x_max/y_max"), {5.05, 3.0}},
                 {K("x_min/y_max"), {-5.0, 3.0}},
                 {K("x_min/y_min"), {-5.0, -3.0}},
                 {K("x_max/y_min"), {5.05, -3.0}}};
    a.corner_sigma_m.assign(4, std::nullopt);
    a.wall_state = {"seen", "carried", "seen", "inferred"};
    r.result = a;
    TruthDataset truth;
    truth.cycles = {TruthOf(Box{})};
    const DatasetEval d = Evaluate(truth, {r}, EvalConfig{}, "t");
    EXPECT_EQ(d.found, 0U);
    EXPECT_EQ(d.corner_error_m.count, 0U);
    const CycleEval& c = d.cycles[0];
    EXPECT_TRUE(c.matched);
    EXPECT_TRUE(c.valid);
    const double want[4] = {0.0, 0.05, 0.05, 0.0};
    for (std::size_t i = 0; i < 4; ++i) {
        EXPECT_FALSE(c.corner_error_m[i].has_value()) << i;
        EXPECT_NEAR(c.result_corner_error_m[i].value_or(-1.0), want[i], kTol) << i;
    }
    // What tools/demo-table.py and tools/soak.py read: per truth corner, its name and errors.
    const nlohmann::json j = JsonReport({d})["datasets"][0]["cycles"][0];
    ASSERT_EQ(j["corners"].size(), 4U);
    ASSERT_EQ(j["answer"]["corners"].size(), 4U);
    for (std::size_t i = 0; i < 4; ++i) {
        EXPECT_EQ(j["corners"][i]["edges"], CornerName(TruthOf(Box{}).corners[i].key));
        EXPECT_TRUE(j["corners"][i]["error_m"].is_null()) << i;
        EXPECT_EQ(j["answer"]["corners"][i]["edges"], j["corners"][i]["edges"]);
        EXPECT_NEAR(j["answer"]["corners"][i]["error_m"].get<double>(), want[i], kTol) << i;
    }
    EXPECT_EQ(j["answer"]["walls"]["x_max"], "carried");
    EXPECT_EQ(j["answer"]["walls"]["y_max"], "inferred");
}

TEST(EvalMetricsTest, SummaryOfFourValues) {
    // {4, 1, 3, 2}: mean 2.5, the median by nearest rank the ceil(0.5·4) = 2nd smallest, 2.
    const Summary s = Summarise({4.0, 1.0, 3.0, 2.0}, 0.5);
    EXPECT_EQ(s.count, 4U);
    EXPECT_NEAR(s.mean.value_or(0.0), 2.5, kTol);
    EXPECT_NEAR(s.p.value_or(0.0), 2.0, kTol);
    EXPECT_NEAR(s.max.value_or(0.0), 4.0, kTol);
    const Summary none = Summarise({}, 0.95);
    EXPECT_EQ(none.count, 0U);
    EXPECT_FALSE(none.mean || none.p || none.max);
}

TEST(EvalMetricsTest, ANegativeStationaryToleranceIsRefused) {
    EvalConfig cfg;
    cfg.stationary_tolerance_m = -0.01;
    EXPECT_THROW((void)Evaluate(TruthDataset{}, {}, cfg, "t"), std::invalid_argument);
    cfg = EvalConfig{};
    cfg.stationary_tolerance_deg = -1.0;
    EXPECT_THROW((void)Evaluate(TruthDataset{}, {}, cfg, "t"), std::invalid_argument);
}

}  // namespace
}  // namespace hatch::eval
