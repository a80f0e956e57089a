// The estimator (estimator.hpp): one answer per scan with an honest `valid`, on the analytic
// hatch of synthetic_hatch.hpp (its corners are the truth).
#include "hatch/estimator.hpp"

#include "synthetic_hatch.hpp"
#include "truth_corners.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <string>

namespace hatch {
namespace {

using test::SyntheticHatch;
using test::WorstCornerError;

// An open rail car, 14 × 2.9 m: its ends are short walls.
SyntheticHatch RailCar() {
    SyntheticHatch h;
    h.length_x_m = 14.0;
    h.width_y_m = 2.9;
    h.centre_m = {1.012, 0.318};  // walls off the 5 cm cell boundaries
    return h;
}

PipelineConfig RailCarPipeline() {
    PipelineConfig c;
    c.min_edge_length_x_m = 5.0;
    c.min_edge_length_y_m = 2.0;  // config/hatchd.yaml's advice for a rail car's 2.9 m ends
    return c;
}

// A surround's vertical face 2 m beyond x_min, from a metre above the coaming top down to the
// deck (hatch covers, a quay: §4.1 scenarios 3 and 4).
void AddSurroundFaceBeyondXMin(const SyntheticHatch& h, std::vector<Eigen::Vector3f>& pts) {
    const double u = -h.length_x_m / 2 - 2.0;
    for (double z = h.coaming_top_m - 1.0; z <= h.outer_m; z += 0.03) {
        for (double v = -h.width_y_m / 2 - 2.0; v <= h.width_y_m / 2 + 2.0; v += 0.03) {
            pts.push_back(h.ToP(u, v, z));
        }
    }
}

// A surround's faces 1.5 m outside the coaming on all four sides, from a metre above its top
// down to the deck.
void AddSurroundAround(const SyntheticHatch& h, std::vector<Eigen::Vector3f>& pts) {
    const double ox = h.length_x_m / 2 + 1.5, oy = h.width_y_m / 2 + 1.5;
    for (double z = h.coaming_top_m - 1.0; z <= h.outer_m; z += 0.03) {
        for (double v = -oy; v <= oy; v += 0.03) {
            pts.push_back(h.ToP(-ox, v, z));
            pts.push_back(h.ToP(ox, v, z));
        }
        for (double u = -ox; u <= ox; u += 0.03) {
            pts.push_back(h.ToP(u, -oy, z));
            pts.push_back(h.ToP(u, oy, z));
        }
    }
}

class EstimatorTest : public ::testing::Test {
  protected:
    void Make(const PipelineConfig& pc = RailCarPipeline(), const EstimatorConfig& ec = {}) {
        pipeline_ = std::make_unique<HatchPipeline>(pc);
        estimator_ = std::make_unique<HatchEstimator>(ec, pc);
    }
    HatchEstimate Scan(const SyntheticHatch& h, double t_s, bool evaluated = true) {
        pipeline_->Reset();
        pipeline_->AddPoints(h.Points());
        ScanEvidence ev;
        ev.time_s = t_s;
        ev.evaluated = evaluated;
        ev.not_evaluated_reason = evaluated ? "" : "a hole of 3 deg";
        return estimator_->Estimate(*pipeline_, ev);
    }
    std::unique_ptr<HatchPipeline> pipeline_;
    std::unique_ptr<HatchEstimator> estimator_;
};

TEST_F(EstimatorTest, EveryFullScanGivesAValidAnswerNearTruth) {
    Make();
    const SyntheticHatch h = RailCar();
    for (int k = 0; k < 3; ++k) {
        const HatchEstimate e = Scan(h, 30.0 * k);
        ASSERT_TRUE(e.measurement.found) << e.measurement.reason;
        EXPECT_TRUE(e.measurement.rectangle_fitted);
        const HatchResult& r = e.result;
        EXPECT_TRUE(r.valid) << r.reason;
        EXPECT_EQ(r.source, ResultSource::kTrack);
        EXPECT_EQ(r.walls_seen, 4U);
        EXPECT_EQ(r.age_cycles, 0U);
        EXPECT_LT(WorstCornerError(r.corners, h), 0.03) << k;
        for (const double s : r.corner_sigma_m) {
            EXPECT_GT(s, 0.0);
            EXPECT_LE(s, 0.05);
        }
        EXPECT_TRUE(r.safe_valid);
    }
}

TEST_F(EstimatorTest, AShortEndWallIsAcceptedWhereTheTrackExpectsIt) {
    // The wall-top check would take the 1.0 m piece from the other three walls as well
    // (AFirstCycleAcceptsAShortWallWhereTheOtherThreeExpectIt); off, only the track can.
    EstimatorConfig ec;
    ec.acceptance.check_tops = false;
    Make(RailCarPipeline(), ec);
    SyntheticHatch h = RailCar();
    ASSERT_TRUE(Scan(h, 0.0).result.valid);
    ASSERT_TRUE(Scan(h, 30.0).result.valid);
    h.wall_extent_m[1] = 1.0;  // cargo over x_max but for 1.0 m: the minimum is 2 m
    for (int k = 2; k < 8; ++k) {
        const HatchEstimate e = Scan(h, 30.0 * k);
        ASSERT_TRUE(e.measurement.found) << k << ": " << e.measurement.reason;
        EXPECT_EQ(e.measurement.edge_fits[1].acceptance, Acceptance::kExpected);
        EXPECT_EQ(e.measurement.edge_fits[0].acceptance, Acceptance::kAbsolute);
        EXPECT_TRUE(e.result.valid) << e.result.reason;
        EXPECT_EQ(e.result.walls[1].state, WallState::kSeen);
        EXPECT_LT(WorstCornerError(e.result.corners, h), 0.03) << k;
        EXPECT_LT(WorstCornerError(e.measurement.corners, h), 0.03) << k;
    }
}

TEST_F(EstimatorTest, WithoutAcceptanceTheWallIsCarriedAndGoesStale) {
    EstimatorConfig ec;
    ec.acceptance.enabled = false;
    Make(RailCarPipeline(), ec);
    SyntheticHatch h = RailCar();
    ASSERT_TRUE(Scan(h, 0.0).result.valid);
    h.wall_extent_m[1] = 1.0;
    for (int k = 1; k <= 4; ++k) {
        const HatchEstimate e = Scan(h, 30.0 * k);
        EXPECT_FALSE(e.measurement.found);
        EXPECT_EQ(e.result.walls[1].state, WallState::kCarried);
        EXPECT_EQ(e.result.walls[1].cycles_since_seen, static_cast<uint32_t>(k));
        EXPECT_LT(WorstCornerError(e.result.corners, h), 0.03);
        // Carried for at most result.max_carried_cycles (3): never valid on a staler wall.
        EXPECT_EQ(e.result.valid, k <= 3) << k << ": " << e.result.reason;
        if (k > 3) {
            EXPECT_NE(e.result.reason.find("x_max not seen for 4 cycles"), std::string::npos)
                << e.result.reason;
        }
        EXPECT_EQ(e.result.age_cycles, static_cast<uint32_t>(k));
        EXPECT_NEAR(e.result.age_s, 30.0 * k, 1e-9);
    }
}

TEST_F(EstimatorTest, AFirstCycleAcceptsAShortWallWhereTheOtherThreeExpectIt) {
    SyntheticHatch h = RailCar();
    h.wall_extent_m[1] = 1.0;  // x_max seen over 1.0 m: the minimum is 2 m, and no track yet
    Make();
    HatchEstimate e = Scan(h, 0.0);
    ASSERT_TRUE(e.measurement.found) << e.measurement.reason;
    // The other three walls top out at one depth and bound its span (2.9 m): 1.0 m of a line
    // there, parallel to x_min and at their depth, is the end wall.
    EXPECT_EQ(e.measurement.edge_fits[1].acceptance, Acceptance::kOtherWalls);
    ASSERT_TRUE(e.measurement.edge_fits[1].top_depth_m);
    EXPECT_NEAR(*e.measurement.edge_fits[1].top_depth_m, h.coaming_top_m, 0.06);
    EXPECT_TRUE(e.result.valid) << e.result.reason;
    EXPECT_LT(WorstCornerError(e.result.corners, h), 0.03);
    // Without the wall-top check the paper's absolute minimum stays: not found, no answer.
    EstimatorConfig ec;
    ec.acceptance.check_tops = false;
    Make(RailCarPipeline(), ec);
    e = Scan(h, 0.0);
    EXPECT_FALSE(e.measurement.found);
    EXPECT_FALSE(e.result.valid);
    EXPECT_EQ(e.result.source, ResultSource::kNone);
    EXPECT_FALSE(e.result.reason.empty());
    // The drawings' size gives the same wall without the check.
    PipelineConfig pc = RailCarPipeline();
    pc.known_length_x_m = 14.0;
    pc.known_width_y_m = 2.9;
    Make(pc, ec);
    e = Scan(h, 0.0);
    ASSERT_TRUE(e.measurement.found) << e.measurement.reason;
    EXPECT_EQ(e.measurement.edge_fits[1].acceptance, Acceptance::kExpected);
    EXPECT_TRUE(e.result.valid) << e.result.reason;
    EXPECT_LT(WorstCornerError(e.result.corners, h), 0.03);
}

// A rail car with both ends heaped over but for 0.9-1.3 m of their 2.9 m, the pieces at one
// corner each, its walls 0.7 m above the cargo (seed 12's scenes 16 and 18, first cycles). A
// piece that short leaves Hough peaks over several degrees: every line that stays in the band
// of pixels (1 + 2·b_b cells wide) crosses all of it and ties. Two such pieces must be judged
// parallel within both their doubts, or the level frame drops one and the first cycle has
// only three walls (5 of these 6 scans with the gate of c / one length; the scan turned 3.4°
// fails, too, with the frame's size bound on the box around its corners).
TEST_F(EstimatorTest, TwoShortEndsAreParallelWithinTheDoubtOfBothPiecesDirections) {
    // The size bound a commissioning engineer sets for 2.9 m cars. The frame is held to it by
    // its sides: the box around its corners at 3.4° is 3.73 m wide (scene 16 lost its frame so).
    PipelineConfig pc = RailCarPipeline();
    pc.max_width_y_m = 3.6;
    uint32_t seed = 0;
    for (const double yaw_deg : {-2.3, 1.2, 3.4}) {
        for (const double piece_m : {0.9, 1.2}) {
            SyntheticHatch h = RailCar();
            h.yaw_rad = yaw_deg * std::numbers::pi / 180.0;
            h.noise_m = 0.02;
            h.cargo_m = h.coaming_top_m + 0.7;
            h.outer_m = h.coaming_top_m + 0.2;  // no face outside the ends to stand in for them
            h.wall_extent_m[0] = piece_m;
            h.wall_extent_m[1] = 1.3;
            h.wall_piece_at_m[0] = -(h.width_y_m - piece_m) / 2 + 0.05;
            h.wall_piece_at_m[1] = (h.width_y_m - 1.3) / 2 - 0.05;
            Make(pc);
            pipeline_->Reset();
            pipeline_->AddPoints(h.Points(++seed));
            const HatchEstimate e = estimator_->Estimate(*pipeline_, ScanEvidence{});
            const std::string at =
                "yaw " + std::to_string(yaw_deg) + "°, x_min piece " + std::to_string(piece_m);
            ASSERT_TRUE(e.measurement.found) << at << ": " << e.measurement.reason;
            for (std::size_t s = 0; s < 2; ++s) {
                EXPECT_EQ(e.measurement.edge_fits[s].acceptance, Acceptance::kOtherWalls) << at;
            }
            EXPECT_TRUE(e.result.valid) << at << ": " << e.result.reason;
            EXPECT_LT(WorstCornerError(e.result.corners, h), 0.03) << at;
        }
    }
}

// A ship hatch whose surround stands above the coaming top (hatch covers, a quay: §4.1
// scenarios 3 and 4), its face 2 m beyond x_min, while cargo hides all but 4.5 m of x_min.
// Eq. (7) takes the surround's long face for the wall (the opening 2 m too wide); the wall-top
// check refuses it (it tops out 1 m above the other walls) and takes the coaming's 4.5 m.
TEST_F(EstimatorTest, ASurroundFaceBeyondAPartlyHiddenWallIsRefusedByItsTop) {
    SyntheticHatch h;  // the paper's 23.75 × 15.3 m hatch, coaming top at 25 m
    h.centre_m = {4.12, 2.21};
    h.wall_extent_m[0] = 4.5;  // under the 5 m minimum, over a quarter of the 15.3 m span
    std::vector<Eigen::Vector3f> pts = h.Points();
    AddSurroundFaceBeyondXMin(h, pts);
    auto scan = [&](double t_s) {
        pipeline_->Reset();
        pipeline_->AddPoints(pts);
        ScanEvidence ev;
        ev.time_s = t_s;
        return estimator_->Estimate(*pipeline_, ev);
    };
    EstimatorConfig off;
    off.acceptance.check_tops = false;
    Make(PipelineConfig{}, off);
    HatchEstimate e = scan(0.0);
    ASSERT_TRUE(e.measurement.found) << e.measurement.reason;
    EXPECT_GT(WorstCornerError(e.measurement.corners, h), 1.5);  // the surround, taken for x_min
    Make(PipelineConfig{});
    e = scan(0.0);
    ASSERT_TRUE(e.measurement.found) << e.measurement.reason;
    EXPECT_EQ(e.measurement.edge_fits[0].acceptance, Acceptance::kOtherWalls);
    EXPECT_LT(WorstCornerError(e.measurement.corners, h), 0.03);
    EXPECT_TRUE(e.result.valid) << e.result.reason;
    EXPECT_LT(WorstCornerError(e.result.corners, h), 0.03);
    // x_min is the coaming's, at the coaming's depth, not the surround's a metre higher.
    ASSERT_TRUE(e.measurement.edge_fits[0].top_depth_m);
    EXPECT_NEAR(*e.measurement.edge_fits[0].top_depth_m, h.coaming_top_m, 0.06);
}

// Cargo hides x_max whole; the surround's face 2 m beyond it stands a metre above the coaming
// top; and y_max tops out 0.5 m below the coaming (its top plate gone), so no side across x_max
// is level to give a span to look for x_max's wall in. The surround's face is still no wall of
// this coaming: it tops out a metre from the common depth. Kept, it made the hatch 2 m longer,
// valid (seed 9's r9-0127 did this in its shallow images, 1.86 m wrong). Refused, and y_max with
// it, the scan finds no hatch.
TEST_F(EstimatorTest, AChoiceFarFromTheCommonTopIsRefusedEvenWithoutASpanToReplaceIt) {
    SyntheticHatch h;  // the paper's hatch, coaming top at 25 m
    h.centre_m = {4.12, 2.21};
    h.walls[1] = false;  // x_max under cargo
    std::vector<Eigen::Vector3f> all = h.Points();
    // y_max's top plate gone: its face and the coaming top beside it start 0.5 m down.
    std::vector<Eigen::Vector3f> pts;
    for (const Eigen::Vector3f& p : all) {
        const double v = static_cast<double>(p.y()) - h.centre_m.y();
        const bool y_max_top =
            v > h.width_y_m / 2 - 0.01 && static_cast<double>(p.z()) < h.coaming_top_m + 0.5;
        if (!y_max_top) {
            pts.push_back(p);
        }
    }
    const double u = h.length_x_m / 2 + 2.0;
    for (double z = h.coaming_top_m - 1.0; z <= h.outer_m; z += 0.03) {
        for (double v = -h.width_y_m / 2 - 2.0; v <= h.width_y_m / 2 + 2.0; v += 0.03) {
            pts.push_back(h.ToP(u, v, z));
        }
    }
    Make(PipelineConfig{});
    pipeline_->Reset();
    pipeline_->AddPoints(pts);
    const HatchEstimate e = estimator_->Estimate(*pipeline_, ScanEvidence{});
    if (e.measurement.found) {
        EXPECT_LT(WorstCornerError(e.measurement.corners, h), 0.10) << e.measurement.reason;
    }
    EXPECT_FALSE(e.result.valid && WorstCornerError(e.result.corners, h) > 0.10);
    EXPECT_NE(e.measurement.reason.find("x_max: the nearest long line"), std::string::npos)
        << e.measurement.reason;
}

// All four sides' long lines are a surround's face 1.5 m outside the coaming and a metre above
// it, and cargo leaves the coaming itself seen in broken pieces: the nearest long lines make a
// complete frame, which is the surround's. The coaming's pieces still make a frame at its own
// depth, inside: that is the opening.
TEST_F(EstimatorTest, TheInnermostLevelFrameIsTheCoamingEvenWhenAllLongLinesAreTheSurround) {
    SyntheticHatch h;
    h.centre_m = {4.12, 2.21};
    // Each coaming wall seen over less than the 5 m minimum, and over more than a fifth of
    // its span: the x walls 4 m of 15.3, the y walls 4.9 m of 23.75.
    h.wall_extent_m[0] = h.wall_extent_m[1] = 4.0;
    h.wall_extent_m[2] = h.wall_extent_m[3] = 4.9;
    std::vector<Eigen::Vector3f> pts = h.Points();
    AddSurroundAround(h, pts);
    Make(PipelineConfig{});
    pipeline_->Reset();
    pipeline_->AddPoints(pts);
    const HatchEstimate e = estimator_->Estimate(*pipeline_, ScanEvidence{});
    ASSERT_TRUE(e.measurement.found) << e.measurement.reason;
    EXPECT_LT(WorstCornerError(e.measurement.corners, h), 0.03);
    for (const EdgeFit& f : e.measurement.edge_fits) {
        ASSERT_TRUE(f.top_depth_m);
        EXPECT_NEAR(*f.top_depth_m, h.coaming_top_m, 0.06);
    }
    // Walls this short give first-cycle corners of several centimetres' σ: the answer may be
    // withheld for that, and for nothing else; given, it is the coaming's.
    if (e.result.valid) {
        EXPECT_LT(WorstCornerError(e.result.corners, h), 0.03);
    } else {
        EXPECT_NE(e.result.reason.find(" σ "), std::string::npos) << e.result.reason;
    }
}

// Cargo heaped against x_min leaves 2 m of its 15.3 m in view (0.13 of the span), and the
// surround's face 2 m beyond it stands a metre above the coaming. Three walls top out at one
// depth, so the fourth may be a tenth of the span at that depth (last_wall_fraction); the usual
// fifth (min_expected_fraction) finds no wall there.
TEST_F(EstimatorTest, ALastWallHeapedOverAllButATenthIsTakenAtTheOtherWallsDepth) {
    SyntheticHatch h;
    h.centre_m = {4.12, 2.21};
    h.wall_extent_m[0] = 2.0;
    std::vector<Eigen::Vector3f> pts = h.Points();
    AddSurroundFaceBeyondXMin(h, pts);
    auto scan = [&] {
        pipeline_->Reset();
        pipeline_->AddPoints(pts);
        return estimator_->Estimate(*pipeline_, ScanEvidence{});
    };
    EstimatorConfig fifth;
    fifth.acceptance.last_wall_fraction = fifth.acceptance.min_expected_fraction;
    Make(PipelineConfig{}, fifth);
    HatchEstimate e = scan();
    EXPECT_FALSE(e.measurement.found);
    EXPECT_NE(e.measurement.reason.find("not the coaming"), std::string::npos)
        << e.measurement.reason;
    EXPECT_FALSE(e.result.valid);
    Make(PipelineConfig{});
    e = scan();
    ASSERT_TRUE(e.measurement.found) << e.measurement.reason;
    EXPECT_EQ(e.measurement.edge_fits[0].acceptance, Acceptance::kOtherWalls);
    ASSERT_TRUE(e.measurement.edge_fits[0].top_depth_m);
    EXPECT_NEAR(*e.measurement.edge_fits[0].top_depth_m, h.coaming_top_m, 0.06);
    EXPECT_LT(WorstCornerError(e.measurement.corners, h), 0.03);
    if (e.result.valid) {
        EXPECT_LT(WorstCornerError(e.result.corners, h), 0.03);
    }
}

// The same piece when the long lines on every side are a surround's: the coaming's frame at its
// own depth has three sides of the usual length, and its fourth is the 2 m piece.
TEST_F(EstimatorTest, TheLastSideOfTheInnermostLevelFrameMayBeATenthOfTheSpan) {
    SyntheticHatch h;
    h.centre_m = {4.12, 2.21};
    h.wall_extent_m[0] = 2.0;
    h.wall_extent_m[1] = 4.0;
    h.wall_extent_m[2] = h.wall_extent_m[3] = 4.9;
    std::vector<Eigen::Vector3f> pts = h.Points();
    AddSurroundAround(h, pts);
    auto scan = [&] {
        pipeline_->Reset();
        pipeline_->AddPoints(pts);
        return estimator_->Estimate(*pipeline_, ScanEvidence{});
    };
    EstimatorConfig fifth;
    fifth.acceptance.last_wall_fraction = fifth.acceptance.min_expected_fraction;
    Make(PipelineConfig{}, fifth);
    HatchEstimate e = scan();
    EXPECT_FALSE(e.measurement.found && WorstCornerError(e.measurement.corners, h) < 0.1)
        << "the coaming's frame has three sides without the last-wall rule";
    EXPECT_FALSE(e.result.valid);
    Make(PipelineConfig{});
    e = scan();
    ASSERT_TRUE(e.measurement.found) << e.measurement.reason;
    EXPECT_LT(WorstCornerError(e.measurement.corners, h), 0.03);
    for (const EdgeFit& f : e.measurement.edge_fits) {
        ASSERT_TRUE(f.top_depth_m);
        EXPECT_NEAR(*f.top_depth_m, h.coaming_top_m, 0.06);
    }
}

// Both x walls heaped over down to 2 m: no three walls agree on that axis' span and direction,
// so the tenth is not enough, and nothing is found.
TEST_F(EstimatorTest, TwoHeapedWallsOfOneAxisAreNotTakenFromATenthEach) {
    SyntheticHatch h;
    h.centre_m = {4.12, 2.21};
    h.wall_extent_m[0] = h.wall_extent_m[1] = 2.0;
    Make(PipelineConfig{});
    pipeline_->Reset();
    pipeline_->AddPoints(h.Points());
    const HatchEstimate e = estimator_->Estimate(*pipeline_, ScanEvidence{});
    EXPECT_FALSE(e.measurement.found);
    EXPECT_FALSE(e.result.valid);
    EXPECT_FALSE(e.result.reason.empty());
}

// A plate 1 m inside x_min from 28 m (3 m below the coaming top) down to the cargo: the nearest
// long line, which Eq. (7) takes; it tops out 3 m below the other walls and is refused.
TEST_F(EstimatorTest, ALineInsideThatTopsOutBelowTheCoamingIsRefused) {
    SyntheticHatch h;
    h.centre_m = {4.12, 2.21};
    std::vector<Eigen::Vector3f> pts = h.Points();
    const double u = -h.length_x_m / 2 + 1.0;
    for (double z = 28.0; z <= h.cargo_m; z += 0.03) {
        for (double v = -4.0; v <= 4.0; v += 0.03) {
            pts.push_back(h.ToP(u, v, z));
        }
    }
    Make(PipelineConfig{});
    pipeline_->Reset();
    pipeline_->AddPoints(pts);
    const HatchEstimate e = estimator_->Estimate(*pipeline_, ScanEvidence{});
    ASSERT_TRUE(e.measurement.found) << e.measurement.reason;
    EXPECT_LT(WorstCornerError(e.measurement.corners, h), 0.03);
    EXPECT_TRUE(e.result.valid) << e.result.reason;
}

// A rail car's x_max end heaped over but for 1.0 m, and 5 m inside it a ridge of cargo whose
// 0.8 m face tops out at the coaming's level: both pieces are long enough for the level frame's
// x_max, and Eq. (7) takes the nearer. The side walls run on 5 m past the ridge but end at the
// true end wall (max_overrun_m), so the ridge is refused and the hatch keeps its length.
TEST_F(EstimatorTest, ALevelRidgeThatTheSideWallsRunPastIsNotTheEndWall) {
    SyntheticHatch h = RailCar();
    h.wall_extent_m[1] = 1.0;
    std::vector<Eigen::Vector3f> pts = h.Points();
    const double u = h.length_x_m / 2 - 5.0;
    for (double z = h.coaming_top_m; z <= h.coaming_top_m + 1.5; z += 0.03) {
        for (double v = -0.4; v <= 0.4; v += 0.03) {
            pts.push_back(h.ToP(u, v, z));
        }
    }
    auto scan = [&] {
        pipeline_->Reset();
        pipeline_->AddPoints(pts);
        return estimator_->Estimate(*pipeline_, ScanEvidence{});
    };
    EstimatorConfig no_overrun;
    no_overrun.acceptance.max_overrun_m = 100.0;
    Make(RailCarPipeline(), no_overrun);
    HatchEstimate e = scan();
    ASSERT_TRUE(e.measurement.found) << e.measurement.reason;
    EXPECT_NEAR(e.measurement.edges[1].line.rho_m, h.centre_m.x() + u, 0.1)
        << "without the rule the ridge is x_max";
    Make(RailCarPipeline());
    e = scan();
    ASSERT_TRUE(e.measurement.found) << e.measurement.reason;
    EXPECT_EQ(e.measurement.edge_fits[1].acceptance, Acceptance::kOtherWalls);
    EXPECT_LT(WorstCornerError(e.measurement.corners, h), 0.03);
}

TEST_F(EstimatorTest, AnAxisWithNeitherWallSeenIsNotValid) {
    Make();
    SyntheticHatch h = RailCar();
    ASSERT_TRUE(Scan(h, 0.0).result.valid);
    h.walls[0] = h.walls[1] = false;
    const HatchEstimate e = Scan(h, 30.0);
    EXPECT_FALSE(e.result.valid);
    EXPECT_NE(e.result.reason.find("neither x wall seen"), std::string::npos) << e.result.reason;
    EXPECT_EQ(e.result.walls[0].state, WallState::kCarried);
    EXPECT_EQ(e.result.walls[2].state, WallState::kSeen);
}

TEST_F(EstimatorTest, AScanNotEvaluatedIsNoEvidenceAndNoValidAnswer) {
    Make();
    const SyntheticHatch h = RailCar();
    ASSERT_TRUE(Scan(h, 0.0).result.valid);
    const HatchEstimate e = Scan(h, 30.0, false);
    EXPECT_FALSE(e.measurement.found);
    EXPECT_EQ(e.measurement.reason.rfind("scan not evaluated: a hole of 3 deg", 0), 0U)
        << e.measurement.reason;
    EXPECT_FALSE(e.result.valid);
    EXPECT_EQ(e.result.reason.rfind("scan not evaluated", 0), 0U) << e.result.reason;
    ASSERT_TRUE(e.tracked);
    EXPECT_EQ(e.tracked->status, TrackStatus::kCoasting);
    EXPECT_EQ(e.result.walls_seen, 0U);
    // The next good scan is valid again.
    EXPECT_TRUE(Scan(h, 60.0).result.valid);
}

TEST_F(EstimatorTest, AHatchSmallerThanTheLowerBoundIsNotFound) {
    PipelineConfig pc = RailCarPipeline();
    pc.min_length_x_m = 20.0;
    pc.max_length_x_m = 30.0;
    Make(pc);
    const HatchEstimate e = Scan(RailCar(), 0.0);
    EXPECT_FALSE(e.measurement.found);
    EXPECT_EQ(e.measurement.reason_code, NotFound::kSizeOutOfBounds);
    EXPECT_NE(e.measurement.reason.find("smaller than the lower bound"), std::string::npos)
        << e.measurement.reason;
    EXPECT_FALSE(e.result.valid);
}

TEST_F(EstimatorTest, AScanThatDisagreesWithTheTrackIsNotValid) {
    Make();
    SyntheticHatch h = RailCar();
    for (int k = 0; k < 3; ++k) {
        ASSERT_TRUE(Scan(h, 30.0 * k).result.valid);
    }
    // Two walls 0.8 m and 0.5 m off in different directions: not the same hatch moved rigidly.
    SyntheticHatch other = h;
    other.length_x_m += 0.8;
    other.width_y_m -= 0.5;
    const HatchEstimate e = Scan(other, 90.0);
    ASSERT_TRUE(e.measurement.found) << e.measurement.reason;
    ASSERT_TRUE(e.tracked);
    EXPECT_TRUE(e.tracked->rejected);
    EXPECT_FALSE(e.result.valid);
    EXPECT_NE(e.result.reason.find("disagrees with the track"), std::string::npos)
        << e.result.reason;
}

TEST_F(EstimatorTest, ANewCarrierOfAnotherSizeIsValidOnlyOnceItsTrackIsConfirmed) {
    Make();
    const SyntheticHatch a = RailCar();
    for (int k = 0; k < 4; ++k) {
        ASSERT_TRUE(Scan(a, 30.0 * k).result.valid) << k;
    }
    // The next car: 1.5 m shorter, 3 m further along x. Its x walls move by different amounts
    // (no rigid move): the first scan disagrees, the second confirms a new track whose size
    // jumps against the confident old one, the third is valid.
    SyntheticHatch b = a;
    b.length_x_m = 12.5;
    b.centre_m.x() += 3.0;
    HatchEstimate e = Scan(b, 120.0);
    EXPECT_FALSE(e.result.valid);
    EXPECT_NE(e.result.reason.find("disagrees with the track"), std::string::npos)
        << e.result.reason;
    e = Scan(b, 150.0);
    ASSERT_TRUE(e.tracked);
    EXPECT_EQ(e.tracked->status, TrackStatus::kStarted) << e.tracked->note;
    EXPECT_FALSE(e.result.valid);
    EXPECT_NE(e.result.reason.find("the size jumped by [1.50"), std::string::npos)
        << e.result.reason;
    e = Scan(b, 180.0);
    EXPECT_TRUE(e.result.valid) << e.result.reason;
    EXPECT_LT(WorstCornerError(e.result.corners, b), 0.03);
}

TEST_F(EstimatorTest, WithoutTrackingTheAnswerIsTheScanAlone) {
    EstimatorConfig ec;
    ec.track_cycles = false;
    Make(RailCarPipeline(), ec);
    SyntheticHatch h = RailCar();
    HatchEstimate e = Scan(h, 0.0);
    EXPECT_FALSE(e.tracked);
    EXPECT_TRUE(e.result.valid) << e.result.reason;
    EXPECT_EQ(e.result.source, ResultSource::kMeasurement);
    EXPECT_EQ(e.result.corners[0].p_m, e.measurement.corners[0].p_m);
    h.walls[3] = false;
    e = Scan(h, 30.0);
    EXPECT_FALSE(e.result.valid);
    EXPECT_EQ(e.result.source, ResultSource::kNone);
    EXPECT_NE(e.result.reason.find("y_max"), std::string::npos) << e.result.reason;
}

TEST(CalibrationSigma, IsTheTiltsAtDepthAndTheYawAtTheCornersDistance) {
    ResultConfig c;
    c.mount_sigma_rad = 0.001;
    c.scan_angle_sigma_rad = 0.002;
    // 25² · (2 · 0.001² + 0.002²) + (3² + 4²) · 0.001² = 3.75e-3 + 2.5e-5 = 3.775e-3
    EXPECT_NEAR(CalibrationSigma(c, {3.0, 4.0}, 25.0), 0.0614410, 1e-6);
    c.scan_angle_sigma_rad = 0.0;
    // Straight below the PT only the two tilts act: 10 · √2 · 0.001.
    EXPECT_NEAR(CalibrationSigma(c, {0.0, 0.0}, 10.0), 0.0141421, 1e-6);
    EXPECT_EQ(CalibrationSigma(ResultConfig{}, {3.0, 4.0}, 25.0), 0.0);
}

// The same scans with and without a stated mount σ: the corners are the same, their σ grows by
// the calibration's part at the coaming's depth (25 m), the safe outline moves inward, and a
// mount known only to 0.1° (6 cm at 25 m) makes no answer valid under the 5 cm limit.
TEST_F(EstimatorTest, TheCalibrationsDoubtIsInEveryCornersSigma) {
    EstimatorConfig exact;
    EstimatorConfig doubtful;
    doubtful.result.mount_sigma_rad = 0.1 * std::numbers::pi / 180.0;
    const SyntheticHatch h = RailCar();
    Make(RailCarPipeline(), exact);
    const HatchEstimate a = Scan(h, 0.0);
    Make(RailCarPipeline(), doubtful);
    const HatchEstimate b = Scan(h, 0.0);
    ASSERT_TRUE(a.result.valid) << a.result.reason;
    ASSERT_TRUE(b.result.has_corners);
    EXPECT_FALSE(b.result.valid);
    EXPECT_NE(b.result.reason.find("σ"), std::string::npos) << b.result.reason;
    EXPECT_NEAR(b.result.depth_m, h.coaming_top_m, 0.05);
    for (std::size_t i = 0; i < 4; ++i) {
        EXPECT_EQ(a.result.corners[i].p_m, b.result.corners[i].p_m) << i;
        EXPECT_EQ(a.result.calibration_sigma_m[i], 0.0);
        const double cal = b.result.calibration_sigma_m[i];
        EXPECT_NEAR(cal,
                    CalibrationSigma(doubtful.result, b.result.corners[i].p_m, b.result.depth_m),
                    1e-12);
        EXPECT_GT(cal, 0.0617);  // at least 25 m · √2 · 0.1°
        EXPECT_NEAR(b.result.corner_sigma_m[i], std::hypot(a.result.corner_sigma_m[i], cal), 1e-9);
        // Each safe corner lies further inside: its two walls moved by 2 σ more.
        const Eigen::Vector2d centre = 0.25 * (a.result.corners[0].p_m + a.result.corners[1].p_m +
                                               a.result.corners[2].p_m + a.result.corners[3].p_m);
        EXPECT_LT((b.result.corners_safe[i].p_m - centre).norm(),
                  (a.result.corners_safe[i].p_m - centre).norm() - 0.1)
            << i;
    }
}

TEST(EstimatorConfig, IsValidated) {
    EstimatorConfig c;
    c.result.max_corner_sigma_m = 0.0;
    EXPECT_THROW(HatchEstimator(c, PipelineConfig{}), std::invalid_argument);
    c = {};
    c.result.max_carried_cycles = -1;
    EXPECT_THROW(HatchEstimator(c, PipelineConfig{}), std::invalid_argument);
    c = {};
    c.acceptance.min_segment_m = 0.0;
    EXPECT_THROW(HatchEstimator(c, PipelineConfig{}), std::invalid_argument);
    c = {};
    c.result.mount_sigma_rad = -0.001;
    EXPECT_THROW(HatchEstimator(c, PipelineConfig{}), std::invalid_argument);
    c = {};
    c.result.scan_angle_sigma_rad = 0.1;  // 5.7°
    EXPECT_THROW(HatchEstimator(c, PipelineConfig{}), std::invalid_argument);
}

}  // namespace
}  // namespace hatch
