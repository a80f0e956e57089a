// hatch-eval's readers (input.cpp): truth.json as hatch-sim writes it (a scripted run and a
// live one), hatchd's cycle objects as docs/cycle-object.md describes them, and the messages
// that name the file and the JSON path of what is wrong.
#include <gtest/gtest.h>

#include <sstream>
#include <string>

#include <nlohmann/json.hpp>

#include "hatch/eval/eval.hpp"

namespace hatch::eval {
namespace {

using nlohmann::json;

constexpr double kTol = 1e-12;

CornerKey K(const char* name) {
    return CornerKeyOf(name).value_or(0U);
}

std::size_t S(Side s) {
    return static_cast<std::size_t>(s);
}

/// The message of the InputError `f` throws ("" when it throws none).
template <class F>
std::string ErrorOf(F f) {
    try {
        f();
    } catch (const InputError& e) {
        return e.what();
    }
    return "";
}

json TruthCornersJson() {
    return json::array({{{"edges", {"x_min", "y_min"}}, {"xy_m", {-5.0, -3.0}}},
                        {{"edges", {"x_max", "y_min"}}, {"xy_m", {5.0, -3.0}}},
                        {{"edges", {"x_max", "y_max"}}, {"xy_m", {5.0, 3.0}}},
                        {{"edges", {"x_min", "y_max"}}, {"xy_m", {-5.0, 3.0}}}});
}

json EdgesJson(double dx = 0.0) {
    return {{"x_min", {{"rho_m", -5.0 + dx}, {"theta_deg", 0.0}}},
            {"x_max", {{"rho_m", 5.0 + dx}, {"theta_deg", 0.0}}},
            {"y_min", {{"rho_m", -3.0}, {"theta_deg", 90.0}}},
            {"y_max", {{"rho_m", 3.0}, {"theta_deg", 90.0}}}};
}

// A `result`'s "walls": each side's state (seen, carried, inferred).
json WallStates(const char* x_min, const char* x_max, const char* y_min, const char* y_max) {
    return {{"x_min", {{"state", x_min}}},
            {"x_max", {{"state", x_max}}},
            {"y_min", {{"state", y_min}}},
            {"y_max", {{"state", y_max}}}};
}

// A found cycle object with every field hatch-eval reads, the corners listed from x_max/y_min
// on, and a `result` from the track that lists them from x_min/y_min on.
json CycleObject() {
    return {{"type", "cycle"},
            {"seq", 7},
            {"run_id", 12345},
            {"scan", {{"start", 1700000010.25}, {"end", 1700000020.5}, {"direction", 1}}},
            {"found", true},
            {"reason", nullptr},
            {"corner_edges", {"x_max/y_min", "x_max/y_max", "x_min/y_max", "x_min/y_min"}},
            {"corners_p", {{5.01, -3.0}, {5.01, 3.0}, {-4.99, 3.0}, {-4.99, -3.0}}},
            {"size_m", {10.0, 6.0}},
            {"edges",
             {{"x_min", {{"rho_m", -4.99}, {"theta_deg", 0.1}, {"votes", 311}, {"length_m", 5.5}}},
              {"x_max", {{"rho_m", 5.01}, {"theta_deg", 0.1}, {"votes", 290}, {"length_m", 5.0}}},
              {"y_min", {{"rho_m", -3.0}, {"theta_deg", 90.1}, {"votes", 480}}},
              {"y_max", nullptr}}},
            {"t2_ms", 0.25},
            {"result",
             {{"valid", true},
              {"reason", nullptr},
              {"source", "track"},
              {"corner_edges", {"x_min/y_min", "x_max/y_min", "x_max/y_max", "x_min/y_max"}},
              {"corners_p", {{-5.0, -3.0}, {5.0, -3.0}, {5.0, 3.0}, {-5.0, 3.0}}},
              {"corner_sigma_m", {0.011, 0.012, nullptr, 0.014}},
              {"size_m", {10.0, 6.0}},
              {"walls", WallStates("seen", "seen", "seen", "carried")}}}};
}

TEST(EvalInputTest, ACycleObjectIsReadFieldByField) {
    const ResultCycle r = ParseCycle(CycleObject(), "cycle");
    EXPECT_EQ(r.seq, 7);
    EXPECT_NEAR(r.scan_start_s, 1700000010.25, 1e-6);
    EXPECT_NEAR(r.scan_end_s, 1700000020.5, 1e-6);
    EXPECT_TRUE(r.found);
    EXPECT_EQ(r.reason, "");
    ASSERT_EQ(r.corners.size(), 4U);
    EXPECT_EQ(r.corners[0].key, K("x_max/y_min"));
    EXPECT_NEAR(r.corners[0].xy_m[0], 5.01, kTol);
    EXPECT_EQ(r.corners[3].key, K("x_min/y_min"));
    ASSERT_TRUE(r.size_m.has_value());
    EXPECT_NEAR((*r.size_m)[1], 6.0, kTol);
    ASSERT_TRUE(r.edges[S(Side::kXMin)].has_value());
    EXPECT_NEAR(r.edges[S(Side::kXMin)]->rho_m, -4.99, kTol);
    EXPECT_NEAR(r.edges[S(Side::kYMin)]->theta_deg, 90.1, kTol);
    EXPECT_FALSE(r.edges[S(Side::kYMax)].has_value());  // null: not reported
    EXPECT_NEAR(r.edge_votes[S(Side::kXMax)].value_or(0.0), 290.0, kTol);
    EXPECT_NEAR(r.edge_length_m[S(Side::kXMin)].value_or(0.0), 5.5, kTol);
    EXPECT_FALSE(r.edge_length_m[S(Side::kYMin)].has_value());
    EXPECT_NEAR(r.t2_ms.value_or(0.0), 0.25, kTol);
    EXPECT_FALSE(r.full_hatch.has_value());
    ASSERT_TRUE(r.result.has_value());
    const ResultAnswer& a = *r.result;
    EXPECT_TRUE(a.valid);
    EXPECT_EQ(a.source, "track");
    ASSERT_EQ(a.corners.size(), 4U);
    EXPECT_EQ(a.corners[2].key, K("x_max/y_max"));
    ASSERT_EQ(a.corner_sigma_m.size(), 4U);
    EXPECT_NEAR(a.corner_sigma_m[1].value_or(0.0), 0.012, kTol);
    EXPECT_FALSE(a.corner_sigma_m[2].has_value());
    ASSERT_TRUE(a.size_m.has_value());
    EXPECT_NEAR((*a.size_m)[0], 10.0, kTol);
    EXPECT_EQ(a.wall_state[S(Side::kYMax)], "carried");
}

TEST(EvalInputTest, ParseResultsReadsTheSameObjectAsParseCycle) {
    // One reader: a results file's line gives what ParseCycle gives for the same object, plus
    // the line it came from.
    std::istringstream in("{\"type\":\"status\"}\n" + CycleObject().dump() + "\n");
    const auto lines = ParseResults(in, "r.ndjson");
    ASSERT_EQ(lines.size(), 1U);
    EXPECT_EQ(lines[0].line, 2U);
    const ResultCycle one = ParseCycle(CycleObject(), "cycle");
    EXPECT_EQ(lines[0].seq, one.seq);
    ASSERT_EQ(lines[0].corners.size(), one.corners.size());
    for (std::size_t i = 0; i < one.corners.size(); ++i) {
        EXPECT_EQ(lines[0].corners[i].key, one.corners[i].key);
        EXPECT_EQ(lines[0].corners[i].xy_m, one.corners[i].xy_m);
    }
    EXPECT_EQ(lines[0].result->corner_sigma_m, one.result->corner_sigma_m);
}

TEST(EvalInputTest, ACycleObjectsFaultsNameTheSourceAndPath) {
    json j = CycleObject();
    j.erase("scan");
    EXPECT_EQ(ErrorOf([&] { (void)ParseCycle(j, "cycle"); }), "cycle: scan: missing");
    j = CycleObject();
    j.erase("size_m");  // a found cycle must give its size
    EXPECT_EQ(ErrorOf([&] { (void)ParseCycle(j, "cycle"); }), "cycle: size_m: missing");
    j = CycleObject();
    j["scan"]["end"] = 1700000000.0;
    EXPECT_EQ(ErrorOf([&] { (void)ParseCycle(j, "cycle"); }),
              "cycle: scan: scan ends before it starts");
    j = CycleObject();
    j["corner_edges"][2] = "x_mid/y_max";
    EXPECT_EQ(ErrorOf([&] { (void)ParseCycle(j, "cycle"); }),
              "cycle: corner_edges[2]: unknown edge name 'x_mid'");
    j = CycleObject();
    j["result"]["corner_edges"][1] = "y_min/y_max";
    EXPECT_EQ(ErrorOf([&] { (void)ParseCycle(j, "cycle"); }),
              "cycle: result.corner_edges[1]: a corner joins an x edge and a y edge");
    j = CycleObject();
    j["result"]["size_m"] = {10.0};
    EXPECT_EQ(ErrorOf([&] { (void)ParseCycle(j, "cycle"); }),
              "cycle: result.size_m: expected [x, y]");
    EXPECT_EQ(ErrorOf([] { (void)ParseCycle(json::array(), "cycle"); }),
              "cycle: cycle: expected a JSON object");
    // A cycle not found needs neither corners nor size.
    j = {{"seq", 1},
         {"scan", {{"start", 1.0}, {"end", 2.0}}},
         {"found", false},
         {"reason", "no points"},
         {"corners_p", nullptr}};
    const ResultCycle r = ParseCycle(j, "cycle");
    EXPECT_FALSE(r.found);
    EXPECT_EQ(r.reason, "no points");
    EXPECT_TRUE(r.corners.empty());
}

TEST(EvalInputTest, CornersOfAnyObjectThatCarriesThem) {
    // hatchd's `tracked` has corners_p and corner_edges but no scan: its corners are read alike.
    const json tracked = {{"track_id", 3},
                          {"corner_edges", {"x_min/y_max", "x_min/y_min"}},
                          {"corners_p", {{-5.0, 3.0}, {-5.0, -3.0}}}};
    const auto c = ParseCorners(tracked, "tracked");
    ASSERT_EQ(c.size(), 2U);
    EXPECT_EQ(c[0].key, K("x_min/y_max"));
    EXPECT_NEAR(c[1].xy_m[1], -3.0, kTol);
    EXPECT_TRUE(ParseCorners(json{{"corners_p", nullptr}}, "result").empty());
    EXPECT_EQ(ErrorOf([] {
                  (void)ParseCorners(json{{"found", false}}, "result");
              }),
              "result: corners_p: missing");
    const json uneven = {{"corner_edges", {"x_min/y_max"}},
                         {"corners_p", {{-5.0, 3.0}, {-5.0, -3.0}}}};
    EXPECT_EQ(ErrorOf([&] { (void)ParseCorners(uneven, "tracked"); }),
              "tracked: corners_p: expected up to four corners with as many corner_edges");
}

TEST(EvalInputTest, TruthCornersNameTheirEdges) {
    const auto t = ParseTruthCorners(TruthCornersJson(), "truth.json");
    ASSERT_EQ(t.size(), 4U);
    EXPECT_EQ(t[1].key, K("x_max/y_min"));
    EXPECT_NEAR(t[2].xy_m[0], 5.0, kTol);
    json j = TruthCornersJson();
    j[3]["edges"] = {"x_min", "y_min"};
    EXPECT_EQ(ErrorOf([&] { (void)ParseTruthCorners(j, "t.json"); }),
              "t.json: corners_p[3].edges: corner repeated");
    j = TruthCornersJson();
    j[0]["edges"] = {"x_min", "x_max"};
    EXPECT_EQ(ErrorOf([&] { (void)ParseTruthCorners(j, "t.json"); }),
              "t.json: corners_p[0].edges: a corner joins an x edge and a y edge");
    j = TruthCornersJson();
    j[1]["edges"] = {"x_max"};
    EXPECT_EQ(ErrorOf([&] { (void)ParseTruthCorners(j, "t.json"); }),
              "t.json: corners_p[1].edges: expected two edge names");
    j = TruthCornersJson();
    j.erase(3);
    EXPECT_EQ(ErrorOf([&] { (void)ParseTruthCorners(j, "t.json"); }),
              "t.json: corners_p: expected four corners");
}

TEST(EvalInputTest, AWallNotSeenIsCarriedInTheAnswerAndTheCornersStillGoByEdgePair) {
    // The scan lost x_max (not found: no measured outline). The track's answer still has four
    // corners: x_max carried from where it was last seen (x = 5.05, 0.05 m out) and y_max
    // inferred from y_min and the known size (exact). Its corner names come y edge first and c0
    // is x_max/y_max. Against the 10 × 6 truth: the two x_max corners 0.05 m off, the others 0.
    const json cycle = {
        {"type", "cycle"},
        {"seq", 12},
        {"scan", {{"start", 1700000030.0}, {"end", 1700000040.0}}},
        {"found", false},
        {"reason", "no x_max edge"},
        {"corners_p", nullptr},
        {"size_m", nullptr},
        {"edges",
         {{"x_min", {{"rho_m", -5.0}, {"theta_deg", 0.0}}},
          {"x_max", nullptr},
          {"y_min", {{"rho_m", -3.0}, {"theta_deg", 90.0}}},
          {"y_max", {{"rho_m", 3.0}, {"theta_deg", 90.0}}}}},
        {"result",
         {{"valid", true},
          {"reason", nullptr},
          {"source", "track"},
          {"corner_edges", {"y_max/x_max", "y_max/x_min", "y_min/x_min", "y_min/x_max"}},
          {"corners_p", {{5.05, 3.0}, {-5.0, 3.0}, {-5.0, -3.0}, {5.05, -3.0}}},
          {"corner_sigma_m", {0.03, 0.01, 0.01, 0.03}},
          {"size_m", {10.05, 6.0}},
          {"walls", WallStates("seen", "carried", "seen", "inferred")}}}};
    const ResultCycle r = ParseCycle(cycle, "cycle");
    EXPECT_FALSE(r.found);
    EXPECT_TRUE(r.corners.empty());
    EXPECT_FALSE(r.edges[S(Side::kXMax)].has_value());
    ASSERT_TRUE(r.edges[S(Side::kYMax)].has_value());
    ASSERT_TRUE(r.result.has_value());
    const ResultAnswer& a = *r.result;
    EXPECT_EQ(a.wall_state[S(Side::kXMin)], "seen");
    EXPECT_EQ(a.wall_state[S(Side::kXMax)], "carried");
    EXPECT_EQ(a.wall_state[S(Side::kYMax)], "inferred");
    ASSERT_EQ(a.corners.size(), 4U);
    EXPECT_EQ(a.corners[0].key, K("x_max/y_max"));
    EXPECT_EQ(a.corners[3].key, K("x_max/y_min"));
    const auto truth = ParseTruthCorners(TruthCornersJson(), "truth.json");
    const auto e = CornerErrors(truth, a.corners);
    const double want[4] = {0.0, 0.05, 0.05, 0.0};  // truth order: x_min/y_min, x_max/y_min, ...
    for (std::size_t i = 0; i < 4; ++i) {
        EXPECT_NEAR(e[i].value_or(-1.0), want[i], 1e-9) << CornerName(truth[i].key);
    }
    // The measurement has no corners to match: every truth corner unmatched.
    for (const auto& m : CornerErrors(truth, r.corners)) {
        EXPECT_FALSE(m.has_value());
    }
}

TEST(EvalInputTest, TruthCornersMayNameTheYEdgeFirst) {
    // The pair is the identity, in either order: "y_min", "x_max" is x_max/y_min.
    json j = TruthCornersJson();
    j[1]["edges"] = {"y_min", "x_max"};
    j[3]["edges"] = {"y_max", "x_min"};
    const auto t = ParseTruthCorners(j, "truth.json");
    EXPECT_EQ(t[1].key, K("x_max/y_min"));
    EXPECT_EQ(t[3].key, K("x_min/y_max"));
    EXPECT_EQ(CornerName(t[1].key), "x_max/y_min");
}

// truth.json of hatch-sim --live --truth-out: poses in time, no scans
// (tools/hatch-sim/src/live.cpp).
json LiveTruth() {
    json cycles = json::array();
    for (int i = 0; i < 2; ++i) {
        cycles.push_back({{"index", i},
                          {"effective_from_unix_s", 1700000000.0 + 60.0 * i},
                          {"corners_p", TruthCornersJson()},
                          {"edges", EdgesJson()},
                          {"size_m", {10.0, 6.0}}});
    }
    return {{"scene", json::object()},
            {"cycles", cycles},
            {"live", {{"motion", true}, {"motion_period_s", 60.0}}}};
}

TEST(EvalInputTest, ALiveTruthIsPosesInTime) {
    const TruthDataset d = ParseTruth(LiveTruth().dump(2), "live.json");
    EXPECT_TRUE(d.live);
    ASSERT_EQ(d.cycles.size(), 2U);
    EXPECT_NEAR(d.cycles[1].effective_from_s, 1700000060.0, 1e-6);
    EXPECT_EQ(d.cycles[1].corners.size(), 4U);
    json j = LiveTruth();
    j["cycles"][1].erase("effective_from_unix_s");
    EXPECT_EQ(ErrorOf([&] { (void)ParseTruth(j.dump(), "live.json"); }),
              "live.json: cycles[1].effective_from_unix_s: missing");
    j = LiveTruth();
    j["cycles"][1]["effective_from_unix_s"] = 1699999999.0;
    EXPECT_EQ(ErrorOf([&] { (void)ParseTruth(j.dump(), "live.json"); }),
              "live.json: cycles[1].effective_from_unix_s: poses out of time order");
    // Without "live", the same cycles are scans that lack their times.
    j = LiveTruth();
    j.erase("live");
    EXPECT_EQ(ErrorOf([&] { (void)ParseTruth(j.dump(), "t.json"); }),
              "t.json: cycles[0].scan: missing");
}

TEST(EvalInputTest, WallsLeftOutOfWallsVisibleAreVisible) {
    json t = {{"cycles",
               {{{"index", 0},
                 {"scan", {{"start", 1.0}, {"end", 9.0}}},
                 {"corners_p", TruthCornersJson()},
                 {"edges", EdgesJson()},
                 {"size_m", {10.0, 6.0}},
                 {"walls_visible", {{"y_max", false}}}}}}};
    const TruthDataset d = ParseTruth(t.dump(), "t.json");
    EXPECT_FALSE(d.live);
    ASSERT_TRUE(d.cycles[0].walls_visible.has_value());
    const auto& v = *d.cycles[0].walls_visible;
    EXPECT_TRUE(v[S(Side::kXMin)] && v[S(Side::kXMax)] && v[S(Side::kYMin)]);
    EXPECT_FALSE(v[S(Side::kYMax)]);
    EXPECT_FALSE(d.hatch_cargo_gap_m.has_value());  // no scene: no gap to report
    t["cycles"][0]["walls_visible"] = {{"y_max", 0}};
    EXPECT_EQ(ErrorOf([&] { (void)ParseTruth(t.dump(), "t.json"); }),
              "t.json: cycles[0].walls_visible.y_max: expected true or false");
    t["cycles"][0]["walls_visible"] = {{"z_max", false}};
    EXPECT_EQ(ErrorOf([&] { (void)ParseTruth(t.dump(), "t.json"); }),
              "t.json: cycles[0].walls_visible.z_max: unknown edge name 'z_max'");
}

TEST(EvalInputTest, TheHatchCargoGapIsTheShallowestCargoBelowTheCoamingTop) {
    // Coaming top 7 m down; cargo level at 9 m, one pile's apex at 7.5 m, one pile without an
    // apex depth (ignored): the shallowest cargo is 7.5 m, the gap 0.5 m.
    const json scene = {
        {"hatch", {{"depth_m", 7.0}}},
        {"cargo",
         {{"level_depth_m", 9.0}, {"piles", {{{"peak_depth_m", 7.5}}, {{"repose_deg", 30}}}}}}};
    json t = LiveTruth();
    t["scene"] = scene;
    EXPECT_NEAR(ParseTruth(t.dump(), "t.json").hatch_cargo_gap_m.value_or(-9.0), 0.5, kTol);
    t["scene"]["cargo"].erase("level_depth_m");
    EXPECT_FALSE(ParseTruth(t.dump(), "t.json").hatch_cargo_gap_m.has_value());
}

}  // namespace
}  // namespace hatch::eval
