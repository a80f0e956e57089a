// The hatch tracker (tracker.hpp): cycles made by hand from a known hatch, with seeded noise.
#include "hatch/tracker.hpp"
#include "hatch/edges.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>
#include <random>
#include <vector>

namespace hatch {
namespace {

constexpr std::array<Side, 4> kSides = {Side::kXMin, Side::kXMax, Side::kYMin, Side::kYMax};

struct TruthHatch {
    Eigen::Vector2d centre_m{4.1, 2.2};
    double yaw_rad = 0.02;
    Eigen::Vector2d size_m{23.75, 15.3};

    // The true edge line of one side (tracker.hpp's measurement model, by hand).
    Line EdgeLine(Side s) const {
        const double c = std::cos(yaw_rad), sn = std::sin(yaw_rad);
        const double d_x = centre_m.x() * c + centre_m.y() * sn;
        const double d_y = -centre_m.x() * sn + centre_m.y() * c;
        switch (s) {
            case Side::kXMin:
                return {d_x - size_m.x() / 2, yaw_rad};
            case Side::kXMax:
                return {d_x + size_m.x() / 2, yaw_rad};
            case Side::kYMin:
                return {d_y - size_m.y() / 2, yaw_rad + std::numbers::pi / 2};
            case Side::kYMax:
                return {d_y + size_m.y() / 2, yaw_rad + std::numbers::pi / 2};
        }
        return {};
    }
};

// Distance of point p from line l, signed along the normal.
double Offset(const Line& l, const Eigen::Vector2d& p) {
    return p.x() * std::cos(l.theta_rad) + p.y() * std::sin(l.theta_rad) - l.rho_m;
}

// A cycle whose four walls are the truth moved by N(0, σ) across each line at the wall's
// midpoint and turned by N(0, σ_θ) about it, each with its candidate line and segment.
CycleResult MakeCycle(const TruthHatch& h,
                      std::mt19937& rng,
                      double sigma_m,
                      double sigma_theta_rad = 0.001) {
    std::normal_distribution<double> n_off(0.0, sigma_m), n_th(0.0, sigma_theta_rad);
    CycleResult r;
    for (const Side s : kSides) {
        const Line truth = h.EdgeLine(s);
        const bool x_edge = s == Side::kXMin || s == Side::kXMax;
        const double half = (x_edge ? h.size_m.y() : h.size_m.x()) / 2 - 0.5;
        const Eigen::Vector2d n(std::cos(truth.theta_rad), std::sin(truth.theta_rad));
        const Eigen::Vector2d t(-n.y(), n.x());
        // The wall's midpoint: the centre projected on the line.
        const Eigen::Vector2d mid = h.centre_m + n * (truth.rho_m - n.dot(h.centre_m));
        const double dth = sigma_theta_rad > 0 ? n_th(rng) : 0.0;
        const double off = sigma_m > 0 ? n_off(rng) : 0.0;
        Line l{0.0, truth.theta_rad + dth};
        const Eigen::Vector2d mid_m = mid + n * off;
        l.rho_m = mid_m.x() * std::cos(l.theta_rad) + mid_m.y() * std::sin(l.theta_rad);
        LineCandidate c;
        c.family = x_edge ? Family::kAlongY : Family::kAlongX;
        c.line = l;
        c.votes = 300;
        c.segment_start_m = mid_m - t * half;
        c.segment_end_m = mid_m + t * half;
        c.segment_length_m = 2 * half;
        c.segment_hits = static_cast<uint32_t>(2 * half / 0.05);
        c.accepted = true;
        r.candidates.push_back(c);
        r.edges[static_cast<std::size_t>(s)] = {true, l, c.votes, c.segment_length_m};
    }
    if (const auto corners = CornersFromEdges(r.edges)) {
        r.corners = *corners;
        r.found = true;
    }
    r.size_m = h.size_m;
    return r;
}

double StdDev(const std::vector<double>& v) {
    double mean = 0;
    for (double x : v) {
        mean += x / static_cast<double>(v.size());
    }
    double ss = 0;
    for (double x : v) {
        ss += (x - mean) * (x - mean);
    }
    return std::sqrt(ss / static_cast<double>(v.size() - 1));
}

// Cycles 0..n−1 of a stationary hatch, 30 s apart: a settled track.
void WarmUp(HatchTracker& tracker, const TruthHatch& h, std::mt19937& rng, int n) {
    for (int k = 0; k < n; ++k) {
        tracker.Update(MakeCycle(h, rng, 0.02), 30.0 * k);
    }
}

const TrackedEdge& EdgeOf(const TrackedHatch& t, Side s) {
    return t.edges[static_cast<std::size_t>(s)];
}

TEST(Tracker, EmptyCycleStartsNoTrack) {
    HatchTracker tracker{TrackerConfig{}};
    const TrackedHatch t = tracker.Update(CycleResult{}, 0.0);
    EXPECT_FALSE(t.valid);
    EXPECT_EQ(t.status, TrackStatus::kNoTrack);
    EXPECT_EQ(t.confidence, 0.0);
    EXPECT_NE(t.note.find("0 of 4 walls"), std::string::npos) << t.note;
    EXPECT_EQ(tracker.counters().no_track, 1U);
    EXPECT_FALSE(tracker.Size().has_value());
}

TEST(Tracker, ConfigIsValidated) {
    TrackerConfig c;
    c.gate_chi2 = 0.0;
    try {
        HatchTracker t{c};
        FAIL() << "no throw";
    } catch (const std::invalid_argument& e) {
        EXPECT_NE(std::string(e.what()).find("gate_chi2"), std::string::npos) << e.what();
    }
    TrackerConfig k;
    k.known_size_m = Eigen::Vector2d(-1.0, 15.0);
    EXPECT_THROW(HatchTracker{k}, std::invalid_argument);
    TrackerConfig m;
    m.max_rejected_cycles = 1;
    m.move_confirm_cycles = 2;
    EXPECT_THROW(HatchTracker{m}, std::invalid_argument);
}

TEST(Tracker, FirstFullCycleStartsTrackAtItsEdges) {
    HatchTracker tracker{TrackerConfig{}};
    const TruthHatch h;
    std::mt19937 rng(1);
    const TrackedHatch t = tracker.Update(MakeCycle(h, rng, 0.0, 0.0), 100.0);
    ASSERT_TRUE(t.valid);
    EXPECT_EQ(t.status, TrackStatus::kStarted);
    EXPECT_EQ(t.edges_observed, 4U);
    EXPECT_NEAR(t.centre_m.x(), 4.1, 1e-6);
    EXPECT_NEAR(t.centre_m.y(), 2.2, 1e-6);
    EXPECT_NEAR(t.yaw_rad, 0.02, 1e-9);
    EXPECT_NEAR(t.size_m.x(), 23.75, 1e-6);
    EXPECT_NEAR(t.size_m.y(), 15.3, 1e-6);
    ASSERT_TRUE(t.corners_valid);
    // c0 is x_min/y_min here (nearest the origin) and sits on both true lines.
    EXPECT_NEAR(Offset(h.EdgeLine(t.corners[0].a), t.corners[0].p_m), 0.0, 1e-6);
    EXPECT_NEAR(Offset(h.EdgeLine(t.corners[0].b), t.corners[0].p_m), 0.0, 1e-6);
    EXPECT_EQ(tracker.counters().started_first, 1U);
}

TEST(Tracker, StationaryNoisyCyclesShrinkSigmaAndHalvePstd) {
    HatchTracker tracker{TrackerConfig{}};
    const TruthHatch h;
    std::mt19937 rng(20261213);
    std::array<std::vector<double>, 4> raw, tracked;
    std::array<double, 4> first_sigma{}, last_sigma{};
    const int n = 30;
    for (int k = 0; k < n; ++k) {
        const CycleResult cycle = MakeCycle(h, rng, 0.03);
        const TrackedHatch t = tracker.Update(cycle, 30.0 * k);
        ASSERT_TRUE(t.valid);
        for (const Side s : kSides) {
            const auto i = static_cast<std::size_t>(s);
            EXPECT_TRUE(t.edges[i].observed)
                << "cycle " << k << " " << SideName(s) << ": " << t.edges[i].note;
            raw[i].push_back(cycle.edges[i].line.rho_m);
            tracked[i].push_back(t.edges[i].line.rho_m);
            (k == 0 ? first_sigma : last_sigma)[i] = t.edges[i].sigma_m;
        }
    }
    for (const Side s : kSides) {
        const auto i = static_cast<std::size_t>(s);
        EXPECT_LT(last_sigma[i], first_sigma[i] / 2) << SideName(s);
        const double raw_pstd = StdDev(raw[i]), tracked_pstd = StdDev(tracked[i]);
        EXPECT_GT(raw_pstd, 0.015) << SideName(s);  // the noise is really there
        EXPECT_LE(tracked_pstd, raw_pstd / 2)
            << SideName(s) << ": raw " << raw_pstd << " tracked " << tracked_pstd;
        EXPECT_NEAR(tracked[i].back(), h.EdgeLine(s).rho_m, 0.03) << SideName(s);
    }
    EXPECT_EQ(tracker.counters().updated, static_cast<uint64_t>(n - 1));
    EXPECT_EQ(tracker.counters().rejected, 0U);
}

TEST(Tracker, DriftVelocityRecovered) {
    HatchTracker tracker{TrackerConfig{}};
    TruthHatch h;
    std::mt19937 rng(7);
    const double v = 0.02, dt = 15.0;
    TrackedHatch t;
    for (int k = 0; k < 40; ++k) {
        h.centre_m = Eigen::Vector2d(4.1 + v * dt * k, 2.2);
        t = tracker.Update(MakeCycle(h, rng, 0.03), dt * k);
        ASSERT_TRUE(t.valid);
        EXPECT_EQ(t.edges_observed, 4U) << "cycle " << k;
    }
    EXPECT_NEAR(t.velocity_m_s.x(), v, 0.2 * v);
    EXPECT_NEAR(t.velocity_m_s.y(), 0.0, 0.2 * v);
    EXPECT_LT(t.velocity_sigma_m_s.x(), 0.2 * v);
    EXPECT_NEAR(t.centre_m.x(), h.centre_m.x(), 0.05);
    EXPECT_EQ(tracker.counters().started_first, 1U);
    EXPECT_EQ(tracker.counters().rejected, 0U);
}

TEST(Tracker, StepIsARigidMoveRestartedAtOnce) {
    HatchTracker tracker{TrackerConfig{}};
    TruthHatch h;
    std::mt19937 rng(3);
    WarmUp(tracker, h, rng, 12);
    h.centre_m.x() += 0.5;  // the paper's §6.4 move, as one step
    const TrackedHatch t = tracker.Update(MakeCycle(h, rng, 0.02), 30.0 * 12);
    ASSERT_TRUE(t.valid);
    EXPECT_EQ(t.status, TrackStatus::kStarted);
    EXPECT_NE(t.note.find("a rigid move: x_min 0.4"), std::string::npos) << t.note;
    // The gate rejected both x walls (by far), then the track restarted on them.
    EXPECT_GT(EdgeOf(t, Side::kXMin).mahalanobis_sq, 10 * tracker.config().gate_chi2);
    EXPECT_NEAR(EdgeOf(t, Side::kXMax).innovation_m, 0.5, 0.1);
    EXPECT_EQ(tracker.counters().rejected, 1U);
    EXPECT_EQ(tracker.counters().started_moved, 1U);
    EXPECT_EQ(tracker.counters().edges_gated[static_cast<std::size_t>(Side::kXMin)], 1U);
    EXPECT_NEAR(t.centre_m.x(), h.centre_m.x(), 0.05);
    EXPECT_NEAR(t.size_m.x(), h.size_m.x(), 0.05);
    const TrackedHatch next = tracker.Update(MakeCycle(h, rng, 0.02), 30.0 * 13);
    EXPECT_EQ(next.status, TrackStatus::kUpdated);
    EXPECT_EQ(next.edges_observed, 4U);
}

TEST(Tracker, NonRigidTwoWallOutlierIsGatedNotRestarted) {
    HatchTracker tracker{TrackerConfig{}};
    const TruthHatch h;
    std::mt19937 rng(31);
    WarmUp(tracker, h, rng, 10);
    TruthHatch wide = h;  // both x walls 0.4 m outward: the outer coaming faces, not a move
    wide.size_m.x() += 0.8;
    const TrackedHatch t = tracker.Update(MakeCycle(wide, rng, 0.02), 300.0);
    EXPECT_EQ(t.status, TrackStatus::kUpdated);
    EXPECT_EQ(EdgeOf(t, Side::kXMin).use, EdgeUse::kGated);
    EXPECT_EQ(EdgeOf(t, Side::kXMax).use, EdgeUse::kGated);
    EXPECT_NEAR(t.size_m.x(), h.size_m.x(), 0.03);
    EXPECT_EQ(tracker.counters().rejected, 1U);
    const TrackedHatch back = tracker.Update(MakeCycle(h, rng, 0.02), 330.0);
    EXPECT_EQ(back.status, TrackStatus::kUpdated);
    EXPECT_EQ(back.edges_observed, 4U);
    EXPECT_EQ(tracker.counters().started_moved + tracker.counters().started_persistent, 0U);
}

TEST(Tracker, StepIsGatedThenReinitialised) {
    TrackerConfig cfg;
    cfg.restart_on_rigid_move = false;  // the confirmation path: two agreeing rejected cycles
    HatchTracker tracker{cfg};
    TruthHatch h;
    std::mt19937 rng(37);
    const int step_at = 12;
    int restarted_at = -1;
    double previous_confidence = 0.0;
    for (int k = 0; k < 20; ++k) {
        if (k == step_at) {
            h.centre_m.x() += 0.5;  // the paper's §6.4 move, as one step
        }
        const TrackedHatch t = tracker.Update(MakeCycle(h, rng, 0.02), 30.0 * k);
        ASSERT_TRUE(t.valid);
        if (k == step_at) {
            // Both x walls are off the track: gated, carried, never shown as seen; the
            // y walls agree and are used.
            EXPECT_EQ(EdgeOf(t, Side::kXMin).use, EdgeUse::kGated);
            EXPECT_EQ(EdgeOf(t, Side::kXMax).use, EdgeUse::kGated);
            EXPECT_FALSE(EdgeOf(t, Side::kXMin).observed);
            EXPECT_TRUE(EdgeOf(t, Side::kYMin).observed);
            EXPECT_TRUE(EdgeOf(t, Side::kYMax).observed);
            EXPECT_NEAR(EdgeOf(t, Side::kXMin).innovation_m, 0.5, 0.1);
            EXPECT_NE(EdgeOf(t, Side::kXMin).note.find("gated out"), std::string::npos);
            EXPECT_NE(t.status, TrackStatus::kStarted);
            EXPECT_LT(t.confidence, 0.85 * previous_confidence);
        }
        previous_confidence = t.confidence;
        if (t.status == TrackStatus::kStarted && k > 0 && restarted_at < 0) {
            restarted_at = k;
            EXPECT_NE(t.note.find("moved by [0.5"), std::string::npos) << t.note;
        }
        if (restarted_at >= 0) {
            EXPECT_NEAR(t.centre_m.x(), h.centre_m.x(), 0.05) << "cycle " << k;
        }
    }
    ASSERT_GE(restarted_at, step_at + 1);
    EXPECT_LE(restarted_at, step_at + cfg.move_confirm_cycles - 1);
    EXPECT_EQ(tracker.counters().started_moved, 1U);
    EXPECT_EQ(tracker.counters().rejected, static_cast<uint64_t>(cfg.move_confirm_cycles));
}

TEST(Tracker, OneOutlierEdgeIsGatedOthersUsed) {
    HatchTracker tracker{TrackerConfig{}};
    const TruthHatch h;
    std::mt19937 rng(11);
    WarmUp(tracker, h, rng, 10);
    CycleResult bad = MakeCycle(h, rng, 0.02);
    auto& xmax = bad.edges[static_cast<std::size_t>(Side::kXMax)];
    for (LineCandidate& c : bad.candidates) {
        if (c.family == Family::kAlongY && c.line.rho_m == xmax.line.rho_m) {
            c.line.rho_m += 0.4;  // a cargo heap's face, 0.4 m off the wall
            c.segment_start_m.x() += 0.4;
            c.segment_end_m.x() += 0.4;
        }
    }
    xmax.line.rho_m += 0.4;
    const TrackedHatch t = tracker.Update(bad, 300.0);
    ASSERT_TRUE(t.valid);
    EXPECT_EQ(t.status, TrackStatus::kUpdated);
    EXPECT_EQ(EdgeOf(t, Side::kXMax).use, EdgeUse::kGated);
    EXPECT_FALSE(EdgeOf(t, Side::kXMax).observed);
    EXPECT_GT(EdgeOf(t, Side::kXMax).mahalanobis_sq, tracker.config().gate_chi2);
    EXPECT_NEAR(EdgeOf(t, Side::kXMax).innovation_m, 0.4, 0.08);
    for (const Side s : {Side::kXMin, Side::kYMin, Side::kYMax}) {
        EXPECT_EQ(EdgeOf(t, s).use, EdgeUse::kObserved) << SideName(s);
    }
    EXPECT_EQ(t.edges_observed, 3U);
    EXPECT_EQ(t.cycles_since_full_observation, 1U);
    // The gated wall stays where the track had it, not where the outlier was.
    EXPECT_NEAR(EdgeOf(t, Side::kXMax).line.rho_m, h.EdgeLine(Side::kXMax).rho_m, 0.03);
    EXPECT_NE(EdgeOf(t, Side::kXMax).note.find("x_max gated out (0.4"), std::string::npos)
        << EdgeOf(t, Side::kXMax).note;
    EXPECT_EQ(tracker.counters().rejected, 0U);
    EXPECT_EQ(tracker.counters().edges_gated[static_cast<std::size_t>(Side::kXMax)], 1U);
}

TEST(Tracker, MissingWallIsCarriedAndNotObserved) {
    HatchTracker tracker{TrackerConfig{}};
    const TruthHatch h;
    std::mt19937 rng(5);
    WarmUp(tracker, h, rng, 8);
    TrackedHatch t;
    for (int k = 8; k < 11; ++k) {
        CycleResult cycle = MakeCycle(h, rng, 0.02);
        cycle.edges[static_cast<std::size_t>(Side::kYMax)] = Edge{};  // hidden by cargo
        cycle.found = false;
        cycle.reason_code = NotFound::kMissingEdge;
        t = tracker.Update(cycle, 30.0 * k);
        EXPECT_FALSE(cycle.edges[static_cast<std::size_t>(Side::kYMax)].valid);  // raw untouched
    }
    ASSERT_TRUE(t.valid);
    const TrackedEdge& e = EdgeOf(t, Side::kYMax);
    EXPECT_FALSE(e.observed);
    EXPECT_FALSE(e.measured);
    EXPECT_EQ(e.use, EdgeUse::kMissing);
    EXPECT_EQ(e.cycles_since_observed, 3U);
    EXPECT_EQ(e.note, "y_max carried from the track (size 15.30 m, 3 cycles old)");
    EXPECT_NEAR(e.line.rho_m, h.EdgeLine(Side::kYMax).rho_m, 0.03);
    EXPECT_TRUE(EdgeOf(t, Side::kYMin).observed);
    EXPECT_EQ(t.edges_observed, 3U);
    EXPECT_EQ(t.cycles_since_full_observation, 3U);
    ASSERT_TRUE(tracker.Size().has_value());
    EXPECT_EQ(tracker.Size()->cycles_old[1], 3U);
    EXPECT_EQ(tracker.Size()->cycles_old[0], 0U);
}

TEST(Tracker, KnownSizeStartsFromThreeWalls) {
    TrackerConfig cfg;
    cfg.known_size_m = Eigen::Vector2d(23.75, 15.3);
    HatchTracker tracker{cfg};
    const TruthHatch h;
    std::mt19937 rng(9);
    CycleResult cycle = MakeCycle(h, rng, 0.0, 0.0);
    cycle.edges[static_cast<std::size_t>(Side::kXMin)] = Edge{};
    const TrackedHatch t = tracker.Update(cycle, 0.0);
    ASSERT_TRUE(t.valid);
    EXPECT_EQ(t.status, TrackStatus::kStarted);
    EXPECT_FALSE(EdgeOf(t, Side::kXMin).observed);
    EXPECT_EQ(EdgeOf(t, Side::kXMin).note, "x_min carried from the configured size (23.75 m)");
    EXPECT_NEAR(EdgeOf(t, Side::kXMin).line.rho_m, h.EdgeLine(Side::kXMin).rho_m, 1e-3);
    // Without the known size, three walls do not start a track.
    HatchTracker plain{TrackerConfig{}};
    EXPECT_FALSE(plain.Update(cycle, 0.0).valid);
}

TEST(Tracker, NothingSeenCoastsThenLosesTrack) {
    TrackerConfig cfg;
    cfg.max_coast_cycles = 2;
    HatchTracker tracker{cfg};
    const TruthHatch h;
    std::mt19937 rng(13);
    tracker.Update(MakeCycle(h, rng, 0.02), 0.0);
    tracker.Update(MakeCycle(h, rng, 0.02), 30.0);
    TrackedHatch t = tracker.Update(CycleResult{}, 60.0);
    EXPECT_EQ(t.status, TrackStatus::kCoasting);
    EXPECT_EQ(t.edges_observed, 0U);
    EXPECT_NE(EdgeOf(t, Side::kXMin).note.find("prediction"), std::string::npos);
    tracker.Update(CycleResult{}, 90.0);
    tracker.Update(CycleResult{}, 120.0);
    t = tracker.Update(MakeCycle(h, rng, 0.02), 150.0);
    EXPECT_EQ(t.status, TrackStatus::kStarted);
    EXPECT_NE(t.note.find("track lost"), std::string::npos) << t.note;
    EXPECT_EQ(tracker.counters().started_lost, 1U);
    EXPECT_EQ(tracker.counters().coasted, 3U);
}

TEST(Tracker, TimeBackwardsAndLongGapRestart) {
    HatchTracker tracker{TrackerConfig{}};
    const TruthHatch h;
    std::mt19937 rng(17);
    tracker.Update(MakeCycle(h, rng, 0.02), 1000.0);
    EXPECT_EQ(tracker.Update(MakeCycle(h, rng, 0.02), 10.0).status, TrackStatus::kStarted);
    EXPECT_EQ(tracker.counters().started_time_backwards, 1U);
    EXPECT_EQ(tracker.Update(MakeCycle(h, rng, 0.02), 5000.0).status, TrackStatus::kStarted);
    EXPECT_EQ(tracker.counters().started_gap, 1U);
    EXPECT_FALSE(
        tracker.Update(MakeCycle(h, rng, 0.02), std::numeric_limits<double>::quiet_NaN()).valid);
}

TEST(Tracker, NonFiniteEdgeIsTreatedAsMissing) {
    HatchTracker tracker{TrackerConfig{}};
    const TruthHatch h;
    std::mt19937 rng(19);
    tracker.Update(MakeCycle(h, rng, 0.02), 0.0);
    EdgeObservations obs = ObservationsFromCycle(MakeCycle(h, rng, 0.02));
    obs.edges[0].line.rho_m = std::numeric_limits<double>::quiet_NaN();
    obs.edges[1].sigma_m = std::numeric_limits<double>::infinity();
    const TrackedHatch t = tracker.Update(obs, 30.0);
    ASSERT_TRUE(t.valid);
    EXPECT_EQ(EdgeOf(t, Side::kXMin).use, EdgeUse::kMissing);
    EXPECT_EQ(EdgeOf(t, Side::kXMax).use, EdgeUse::kMissing);
    EXPECT_TRUE(std::isfinite(t.centre_m.x()));
    EXPECT_EQ(t.edges_observed, 2U);
}

TEST(Tracker, PersistentOutlierWallRestartsTrack) {
    TrackerConfig cfg;
    HatchTracker tracker{cfg};
    TruthHatch h;
    std::mt19937 rng(23);
    for (int k = -5; k <= 0; ++k) {
        tracker.Update(MakeCycle(h, rng, 0.01), 30.0 * k);
    }
    // A new rail car: same centre line, but 0.6 m longer at x_max only.
    TruthHatch longer = h;
    longer.size_m.x() += 0.6;
    longer.centre_m.x() += 0.3;
    int started = -1;
    for (int k = 1; k <= cfg.max_rejected_cycles + 1; ++k) {
        const TrackedHatch t = tracker.Update(MakeCycle(longer, rng, 0.01), 30.0 * k);
        if (t.status == TrackStatus::kStarted) {
            started = k;
            EXPECT_NEAR(t.size_m.x(), longer.size_m.x(), 0.03);
            break;
        }
        EXPECT_EQ(EdgeOf(t, Side::kXMax).use, EdgeUse::kGated) << "cycle " << k;
    }
    EXPECT_EQ(started, cfg.max_rejected_cycles);
    EXPECT_EQ(tracker.counters().started_persistent, 1U);
}

TEST(Tracker, RefinedSigmaIsUsedWithAFloor) {
    const TruthHatch h;
    std::mt19937 rng(41);
    CycleResult cycle = MakeCycle(h, rng, 0.0, 0.0);
    for (const Side s : kSides) {
        EdgeFit& f = cycle.edge_fits[static_cast<std::size_t>(s)];
        f.status = RefineStatus::kOk;
        f.refined = true;
        f.hough_line = cycle.edges[static_cast<std::size_t>(s)].line;
        f.sigma_rho_m = 0.012;
        f.sigma_theta_rad = 0.0004;
    }
    const EdgeObservations obs = ObservationsFromCycle(cycle);
    EXPECT_DOUBLE_EQ(obs.edges[0].sigma_m, 0.012);
    EXPECT_DOUBLE_EQ(obs.edges[0].sigma_theta_rad, 0.0004);
    EXPECT_TRUE(obs.edges[0].has_midpoint);
    HatchTracker refined{TrackerConfig{}}, plain{TrackerConfig{}};
    const TrackedHatch a = refined.Update(cycle, 0.0);
    CycleResult unrefined = cycle;
    unrefined.edge_fits = {};
    const TrackedHatch b = plain.Update(unrefined, 0.0);
    // One cycle: each wall's σ is about the measurement's (0.012 m against the default 0.03).
    EXPECT_NEAR(EdgeOf(a, Side::kXMin).sigma_m, 0.012, 0.003);
    EXPECT_NEAR(EdgeOf(b, Side::kXMin).sigma_m, 0.03, 0.006);
    // A σ below the floor is raised to it: the track is never surer than edge_sigma_floor_m.
    for (EdgeFit& f : cycle.edge_fits) {
        f.sigma_rho_m = 1e-5;
    }
    HatchTracker tiny{TrackerConfig{}};
    EXPECT_NEAR(EdgeOf(tiny.Update(cycle, 0.0), Side::kXMin).sigma_m,
                tiny.config().edge_sigma_floor_m, 0.003);
}

TEST(Tracker, ObservationsFromCycleFindMidpoints) {
    const TruthHatch h;
    std::mt19937 rng(29);
    CycleResult cycle = MakeCycle(h, rng, 0.0, 0.0);
    cycle.edges[static_cast<std::size_t>(Side::kYMin)] = Edge{};
    const EdgeObservations obs = ObservationsFromCycle(cycle);
    EXPECT_EQ(obs.Count(), 3);
    const EdgeObservation& o = obs.edges[static_cast<std::size_t>(Side::kXMax)];
    ASSERT_TRUE(o.has_midpoint);
    EXPECT_NEAR(Offset(h.EdgeLine(Side::kXMax), o.midpoint_m), 0.0, 1e-9);
    EXPECT_NEAR(o.length_m, 15.3 - 1.0, 1e-9);
}

// The prediction for the next scan's Hough window. At the track's own time it is the
// tracked edges; later the centre moves by v·Δt and the σ's grow; without a track there is none.
TEST(Tracker, PredictWallsIsTheTrackMovedOnByItsVelocity) {
    HatchTracker tracker{TrackerConfig{}};
    EXPECT_FALSE(tracker.PredictWalls(0.0));
    TruthHatch h;
    std::mt19937 rng(7);
    const Eigen::Vector2d v(0.002, -0.001);  // m/s: a drifting ship
    TrackedHatch last;
    for (int k = 0; k < 12; ++k) {
        TruthHatch moved = h;
        moved.centre_m += v * (30.0 * k);
        last = tracker.Update(MakeCycle(moved, rng, 0.005), 30.0 * k);
    }
    const auto now = tracker.PredictWalls(last.time_s);
    ASSERT_TRUE(now);
    for (const Side s : kSides) {
        const std::size_t i = static_cast<std::size_t>(s);
        EXPECT_NEAR(now->lines[i].rho_m, last.edges[i].line.rho_m, 1e-12) << SideName(s);
        EXPECT_NEAR(now->lines[i].theta_rad, last.edges[i].line.theta_rad, 1e-12);
        EXPECT_NEAR(now->sigma_rho_m[i], last.edges[i].sigma_m, 1e-12);
    }
    EXPECT_NEAR(now->confidence, last.confidence, 1e-12);
    EXPECT_GT(now->confidence, 0.5);
    // 30 s on: each wall where the moved truth is (the velocity was learned), wider σ.
    const auto next = tracker.PredictWalls(last.time_s + 30.0);
    ASSERT_TRUE(next);
    TruthHatch truth = h;
    truth.centre_m += v * (30.0 * 12);
    for (const Side s : kSides) {
        const std::size_t i = static_cast<std::size_t>(s);
        EXPECT_NEAR(next->lines[i].rho_m, truth.EdgeLine(s).rho_m, 0.01) << SideName(s);
        EXPECT_GE(next->sigma_rho_m[i], now->sigma_rho_m[i]);
        EXPECT_GT(next->sigma_theta_rad[i], 0.0);
    }
    EXPECT_NEAR(next->size_m.x(), h.size_m.x(), 0.01);
    EXPECT_NEAR(next->size_m.y(), h.size_m.y(), 0.01);
    // ∂ρ/∂θ of x_min is the centre's coordinate along the wall (d_y of the model).
    EXPECT_NEAR(
        next->along_m[0],
        -truth.centre_m.x() * std::sin(h.yaw_rad) + truth.centre_m.y() * std::cos(h.yaw_rad), 0.05);
}

}  // namespace
}  // namespace hatch
