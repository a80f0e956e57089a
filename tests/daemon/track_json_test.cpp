// The "tracked" and "full_hatch" objects (track_json.hpp), and the tracker run over a real
// replay of the suite's ship-moving scene (tests/data/track/, hatch-sim → hatchd replay).
#include "track_json.hpp"

#include "truth_match.hpp"

#include "hatch/edges.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <map>
#include <numbers>
#include <string>
#include <vector>

namespace hatch::daemon {
namespace {

constexpr double kHalfPi = std::numbers::pi / 2;
constexpr std::array<Side, 4> kSides = {Side::kXMin, Side::kXMax, Side::kYMin, Side::kYMax};

// The §6.2 hatch, axis-aligned: walls at x = −7.775, 15.975 and y = −5.45, 9.85.
CycleResult AxisAlignedCycle(double dx = 0.0) {
    CycleResult r;
    const std::array<Line, 4> lines = {Line{-7.775 + dx, 0.0}, Line{15.975 + dx, 0.0},
                                       Line{-5.45, kHalfPi}, Line{9.85, kHalfPi}};
    for (const Side s : kSides) {
        r.edges[static_cast<std::size_t>(s)] = {true, lines[static_cast<std::size_t>(s)], 300,
                                                15.0};
    }
    r.corners = *CornersFromEdges(r.edges);
    r.found = true;
    return r;
}

TEST(TrackJson, NoTrack) {
    HatchTracker tracker{TrackerConfig{}};
    const nlohmann::json j = TrackToJson(tracker.Update(CycleResult{}, 0.0));
    EXPECT_EQ(j["valid"], false);
    EXPECT_EQ(j["status"], "no_track");
    EXPECT_NE(j["note"].get<std::string>().find("0 of 4 walls"), std::string::npos);
    EXPECT_FALSE(j.contains("corners_p"));
}

TEST(TrackJson, StartedTrackHasCornersSigmaAndObservedEdges) {
    HatchTracker tracker{TrackerConfig{}};
    TransformWP wp;
    wp.t_WP_m = {100.0, 200.0, 0.0};
    const nlohmann::json j = TrackToJson(tracker.Update(AxisAlignedCycle(), 10.0), &wp);
    EXPECT_EQ(j["valid"], true);
    EXPECT_EQ(j["status"], "started");
    EXPECT_EQ(j["track_id"], 1);
    EXPECT_NEAR(j["centre_m"][0].get<double>(), 4.1, 1e-6);
    EXPECT_NEAR(j["centre_m"][1].get<double>(), 2.2, 1e-6);
    EXPECT_NEAR(j["size_m"][0].get<double>(), 23.75, 1e-6);
    EXPECT_NEAR(j["yaw_deg"].get<double>(), 0.0, 1e-9);
    ASSERT_EQ(j["corners_p"].size(), 4U);
    // c0 = x_min/y_min, nearest the origin; corners_w = corners_p + the platform offset.
    EXPECT_EQ(j["corner_edges"][0], "x_min/y_min");
    EXPECT_NEAR(j["corners_p"][0][0].get<double>(), -7.775, 1e-6);
    EXPECT_NEAR(j["corners_p"][0][1].get<double>(), -5.45, 1e-6);
    EXPECT_NEAR(j["corners_w"][0][0].get<double>(), 92.225, 1e-6);
    EXPECT_NEAR(j["corners_w"][0][1].get<double>(), 194.55, 1e-6);
    EXPECT_GT(j["sigma"]["edges_m"]["x_min"].get<double>(), 0.0);
    EXPECT_LT(j["sigma"]["edges_m"]["x_min"].get<double>(), 0.05);
    EXPECT_EQ(j["velocity_m_s"].size(), 2U);
    EXPECT_EQ(j["edges_observed"], 4);
    for (const char* s : {"x_min", "x_max", "y_min", "y_max"}) {
        EXPECT_EQ(j["edges"][s]["observed"], true) << s;
        EXPECT_EQ(j["edges"][s]["state"], "observed") << s;
        EXPECT_EQ(j["edges"][s]["carried"], false) << s;
        EXPECT_TRUE(j["edges"][s].contains("measured")) << s;
    }
    EXPECT_NEAR(j["edges"]["y_max"]["theta_deg"].get<double>(), 90.0, 1e-9);
    const double conf = j["confidence"].get<double>();
    EXPECT_GT(conf, 0.0);
    EXPECT_LE(conf, 1.0);
}

TEST(TrackJson, CarriedAndGatedWallsSaySo) {
    HatchTracker tracker{TrackerConfig{}};
    for (int k = 0; k < 6; ++k) {
        tracker.Update(AxisAlignedCycle(), 30.0 * k);
    }
    CycleResult c = AxisAlignedCycle();
    c.edges[static_cast<std::size_t>(Side::kYMax)] = Edge{};           // hidden
    c.edges[static_cast<std::size_t>(Side::kXMax)].line.rho_m += 0.4;  // cargo
    c.found = false;
    const nlohmann::json j = TrackToJson(tracker.Update(c, 180.0));
    const nlohmann::json& y_max = j["edges"]["y_max"];
    EXPECT_EQ(y_max["observed"], false);
    EXPECT_EQ(y_max["carried"], true);
    EXPECT_EQ(y_max["state"], "missing");
    EXPECT_FALSE(y_max.contains("measured"));
    EXPECT_EQ(y_max["note"], "y_max carried from the track (size 15.30 m, 1 cycles old)");
    EXPECT_NEAR(y_max["rho_m"].get<double>(), 9.85, 0.01);
    const nlohmann::json& x_max = j["edges"]["x_max"];
    EXPECT_EQ(x_max["state"], "gated");
    EXPECT_EQ(x_max["observed"], false);
    EXPECT_NEAR(x_max["measured"]["rho_m"].get<double>(), 16.375, 1e-9);
    EXPECT_NEAR(x_max["measured"]["innovation_m"].get<double>(), 0.4, 0.01);
    EXPECT_NEAR(x_max["rho_m"].get<double>(), 15.975, 0.01);
    EXPECT_NE(x_max["note"].get<std::string>().find("gated out"), std::string::npos);
    EXPECT_EQ(j["edges_observed"], 2);
    EXPECT_EQ(j["cycles_since_full_observation"], 1);
}

TEST(TrackJson, FullHatchFitWithInferredWall) {
    CycleResult r;
    auto add = [&](Family f, double rho, bool accepted) {
        LineCandidate c;
        c.family = f;
        c.line = {rho, f == Family::kAlongX ? kHalfPi : 0.0};
        c.segment_length_m = 10.0;
        c.segment_hits = 200;
        c.accepted = accepted;
        c.segment_start_m =
            f == Family::kAlongX ? Eigen::Vector2d(-1, rho) : Eigen::Vector2d(rho, -1);
        c.segment_end_m = f == Family::kAlongX ? Eigen::Vector2d(9, rho) : Eigen::Vector2d(rho, 9);
        r.candidates.push_back(c);
    };
    add(Family::kAlongY, -7.775, true);
    add(Family::kAlongX, -5.45, true);
    add(Family::kAlongX, 9.85, true);
    const FullHatchFit fit =
        FitFullHatch(r, KnownSizeFromConfig(Eigen::Vector2d(23.75, 15.3)), FullHatchConfig{});
    const nlohmann::json j = FullHatchToJson(fit);
    EXPECT_EQ(j["found"], true);
    EXPECT_EQ(j["walls_observed"], 3);
    EXPECT_EQ(j["walls"]["x_max"]["source"], "inferred");
    EXPECT_EQ(j["walls"]["x_max"]["observed"], false);
    EXPECT_FALSE(j["walls"]["x_max"].contains("fill"));
    EXPECT_NEAR(j["walls"]["x_max"]["rho_m"].get<double>(), 15.975, 1e-9);
    EXPECT_EQ(j["walls"]["x_min"]["source"], "accepted");
    EXPECT_EQ(j["walls"]["x_min"]["steel"], true);
    EXPECT_NEAR(j["size_m"][0].get<double>(), 23.75, 1e-9);
    EXPECT_EQ(j["corners_p"].size(), 4U);
}

// ---- The suite's ship-moving scene (config/scenes/ship-moving.yaml: 20 cycles, 3° yaw, a drift
// of 0.02 m a cycle in x and a 0.6 m step after the tenth), simulated by hatch-sim and replayed
// by hatchd; tests/data/track/ holds the cycle objects and the truth, trimmed to the fields used.

std::string DataDir() {
    const char* env = std::getenv("HATCH_TEST_DATA_DIR");
    return std::string(env != nullptr ? env : HATCH_TEST_DATA_DIR) + "/track";
}

constexpr double kDegToRad = std::numbers::pi / 180.0;

CycleResult CycleFromJson(const nlohmann::json& j) {
    CycleResult r;
    r.found = j.value("found", false);
    for (const Side s : kSides) {
        const nlohmann::json& e = j["edges"][SideName(s)];
        if (e.is_object()) {
            r.edges[static_cast<std::size_t>(s)] = {
                true,
                {e["rho_m"].get<double>(), e["theta_deg"].get<double>() * kDegToRad},
                e.value("votes", 0U),
                e.value("length_m", 0.0)};
        }
    }
    if (r.found && j["corners_p"].is_array()) {
        for (std::size_t i = 0; i < 4; ++i) {
            const std::string pair = j["corner_edges"][i].get<std::string>();
            r.corners[i].p_m = {j["corners_p"][i][0].get<double>(),
                                j["corners_p"][i][1].get<double>()};
            r.corners[i].a = pair.rfind("x_min", 0) == 0 ? Side::kXMin : Side::kXMax;
            r.corners[i].b = pair.find("y_min") != std::string::npos ? Side::kYMin : Side::kYMax;
        }
    }
    return r;
}

struct TruthCycle {
    double scan_end = 0.0;
    nlohmann::json corners_json;                     // truth.json's corners_p, for hatch-eval
    std::map<std::string, Eigen::Vector2d> corners;  // "x_min/y_min" → xy, for EdgeError
};

// Sample standard deviation (n − 1), by Welford's running update.
double StdDev(const std::vector<double>& v) {
    double mean = 0.0, m2 = 0.0;
    std::size_t n = 0;
    for (const double x : v) {
        ++n;
        const double d = x - mean;
        mean += d / static_cast<double>(n);
        m2 += d * (x - mean);
    }
    return n < 2 ? 0.0 : std::sqrt(m2 / static_cast<double>(n - 1));
}

// Offset of a found line from the truth edge, at the truth edge's midpoint along the found
// line's normal (hatch-eval's edge error).
double EdgeError(const Line& found, const TruthCycle& t, Side s) {
    Eigen::Vector2d mid = Eigen::Vector2d::Zero();
    for (const auto& [pair, xy] : t.corners) {
        if (pair.find(SideName(s)) != std::string::npos) {
            mid += 0.5 * xy;
        }
    }
    return found.rho_m -
           (mid.x() * std::cos(found.theta_rad) + mid.y() * std::sin(found.theta_rad));
}

TEST(TrackSuite, ShipMovingRawAgainstTracked) {
    std::ifstream results(DataDir() + "/ship-moving.ndjson");
    std::ifstream truth_file(DataDir() + "/ship-moving-truth.json");
    ASSERT_TRUE(results && truth_file) << DataDir();
    std::vector<TruthCycle> truth;
    const nlohmann::json truth_json = nlohmann::json::parse(truth_file);
    for (const nlohmann::json& c : truth_json["cycles"]) {
        TruthCycle t;
        t.scan_end = c["scan"]["end"].get<double>();
        t.corners_json = c["corners_p"];
        for (const nlohmann::json& k : c["corners_p"]) {
            t.corners[k["edges"][0].get<std::string>() + "/" + k["edges"][1].get<std::string>()] = {
                k["xy_m"][0].get<double>(), k["xy_m"][1].get<double>()};
        }
        truth.push_back(t);
    }
    ASSERT_EQ(truth.size(), 20U);

    HatchTracker tracker{TrackerConfig{}};
    std::array<std::vector<double>, 4> raw_err, trk_err;
    std::vector<double> raw_corner, trk_corner;
    std::string line;
    int cycles = 0, raw_found = 0, tracked_valid = 0;
    while (std::getline(results, line)) {
        const nlohmann::json j = nlohmann::json::parse(line);
        const double end = j["scan"]["end"].get<double>();
        const auto t =
            std::min_element(truth.begin(), truth.end(), [&](const auto& a, const auto& b) {
                return std::abs(a.scan_end - end) < std::abs(b.scan_end - end);
            });
        ASSERT_LT(std::abs(t->scan_end - end), 5.0);
        const CycleResult raw = CycleFromJson(j);
        const TrackedHatch trk = tracker.Update(raw, end);
        ++cycles;
        if (raw.found) {
            ++raw_found;
            for (const Side s : kSides) {
                raw_err[static_cast<std::size_t>(s)].push_back(
                    EdgeError(raw.edges[static_cast<std::size_t>(s)].line, *t, s));
            }
            // Corners against truth by their edge pair, as hatch-eval matches them.
            for (const test::TruthCornerError& e : test::CornerErrors(j, t->corners_json)) {
                raw_corner.push_back(e.error_m);
            }
        }
        if (trk.valid && trk.corners_valid) {
            ++tracked_valid;
            for (const Side s : kSides) {
                trk_err[static_cast<std::size_t>(s)].push_back(
                    EdgeError(trk.edges[static_cast<std::size_t>(s)].line, *t, s));
            }
            for (const test::TruthCornerError& e :
                 test::CornerErrors(TrackToJson(trk), t->corners_json)) {
                trk_corner.push_back(e.error_m);
            }
        }
        std::cout << "cycle " << cycles << ": raw " << (raw.found ? "found" : "not found")
                  << ", tracked " << TrackStatusName(trk.status) << " (" << trk.edges_observed
                  << " walls used, confidence " << trk.confidence << ")"
                  << (trk.note.empty() ? "" : ": " + trk.note) << "\n";
    }
    auto stats = [](std::vector<double> v) {
        std::sort(v.begin(), v.end());
        double mean = 0;
        for (double x : v) {
            mean += x / static_cast<double>(v.size());
        }
        const std::size_t p95 =
            static_cast<std::size_t>(std::ceil(0.95 * static_cast<double>(v.size()))) - 1;
        return std::array<double, 3>{mean, v[p95], v.back()};
    };
    ASSERT_FALSE(raw_corner.empty());
    ASSERT_FALSE(trk_corner.empty());
    const auto rc = stats(raw_corner), tc = stats(trk_corner);
    std::cout << "corner error raw: mean " << rc[0] << " p95 " << rc[1] << " max " << rc[2] << " ("
              << raw_found << " of " << cycles << " cycles found)\n"
              << "corner error tracked: mean " << tc[0] << " p95 " << tc[1] << " max " << tc[2]
              << " (" << tracked_valid << " of " << cycles << " cycles)\n";
    for (const Side s : kSides) {
        const auto i = static_cast<std::size_t>(s);
        std::cout << SideName(s) << " edge error scatter (σ): raw " << StdDev(raw_err[i])
                  << ", tracked " << StdDev(trk_err[i]) << "\n";
    }
    const TrackerCounters& n = tracker.counters();
    std::cout << "tracker: " << n.updated << " updated, " << n.rejected << " rejected, "
              << n.started_first << " first + " << n.started_moved << " moved restarts\n";

    EXPECT_EQ(cycles, 20);
    EXPECT_EQ(tracked_valid, cycles);  // every cycle has a tracked hatch
    EXPECT_EQ(n.started_moved, 1U);    // the 0.6 m step, restarted at once
    EXPECT_LE(tc[2], 0.10);
    EXPECT_LE(tc[1], 0.05);
    EXPECT_LT(tc[0], rc[0]);
    EXPECT_EQ(n.rejected, 1U);  // the step; cycle 19's wrong x_min is one gated wall
    EXPECT_EQ(n.edges_gated[static_cast<std::size_t>(Side::kXMin)], 2U);
    // The y walls do not move (PSTD in the paper's sense): the track is at least as steady.
    for (const Side s : {Side::kYMin, Side::kYMax}) {
        const auto i = static_cast<std::size_t>(s);
        EXPECT_LE(StdDev(trk_err[i]), StdDev(raw_err[i]) + 1e-3) << SideName(s);
    }
}

}  // namespace
}  // namespace hatch::daemon
