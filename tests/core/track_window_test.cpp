// The track narrows the next scan's Hough window (track_window.hpp). Truth: the analytic
// hatch of synthetic_hatch.hpp, and a plate inside it that the full search's nearest-line rule
// (Eq. (7)) takes for x_min.
#include "hatch/track_window.hpp"

#include "synthetic_hatch.hpp"
#include "truth_corners.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

namespace hatch {
namespace {

using test::SyntheticHatch;

// The walls of `h` as a confident track would predict them (yaw 0).
PredictedWalls PredictionOf(const SyntheticHatch& h, Eigen::Vector2d shift_m = {0, 0}) {
    PredictedWalls p;
    const Eigen::Vector2d c = h.centre_m + shift_m;
    const double hl = h.length_x_m / 2, hw = h.width_y_m / 2;
    p.lines[0] = {c.x() - hl, 0.0};
    p.lines[1] = {c.x() + hl, 0.0};
    p.lines[2] = {c.y() - hw, std::numbers::pi / 2};
    p.lines[3] = {c.y() + hw, std::numbers::pi / 2};
    p.sigma_rho_m.fill(0.003);
    p.sigma_theta_rad.fill(0.0003);
    p.along_m = {c.y(), c.y(), -c.x(), -c.x()};
    p.size_m = {h.length_x_m, h.width_y_m};
    p.confidence = 0.9;
    return p;
}

// A vertical plate 1 m inside x_min, 8 m long, from 28 m to the cargo: an accepted line nearer
// the origin than the wall (the grab's side, a ladder shaft, a heap's steep face).
std::vector<Eigen::Vector3f> WithPlate(const SyntheticHatch& h) {
    std::vector<Eigen::Vector3f> pts = h.Points();
    const double u = -h.length_x_m / 2 + 1.0;
    for (double z = 28.0; z <= h.cargo_m; z += 0.03) {
        for (double v = -4.0; v <= 4.0; v += 0.03) {
            pts.push_back(h.ToP(u, v, z));
        }
    }
    return pts;
}

class TrackWindowTest : public ::testing::Test {
  protected:
    void Run(const std::vector<Eigen::Vector3f>& pts) {
        pipeline_.Reset();
        pipeline_.AddPoints(pts);
    }
    double CornerError(const CycleResult& r) const {
        return test::WorstCornerError(r.corners, hatch_);
    }
    SyntheticHatch hatch_;
    HatchPipeline pipeline_{PipelineConfig{}};
};

TEST_F(TrackWindowTest, WindowIsSizedFromSigmaWithAFloorInCells) {
    const TrackWindowConfig cfg;
    PredictedWalls p = PredictionOf(hatch_);
    auto w = WindowFromPrediction(p, cfg, 0.05, 0.002);
    ASSERT_TRUE(w);
    // x_min: θ half-width = floor 0.01 + one step; ρ = 6 cells + one cell + |along|·θ half-width.
    const LineWindow& x0 = w->sides[0];
    EXPECT_NEAR(x0.theta_hi_rad - x0.theta_lo_rad, 2 * 0.012, 1e-12);
    EXPECT_NEAR(0.5 * (x0.rho_hi_m - x0.rho_lo_m), 0.30 + 0.05 + 2.2 * 0.012, 1e-12);
    EXPECT_NEAR(0.5 * (x0.rho_hi_m + x0.rho_lo_m), p.lines[0].rho_m, 1e-12);
    // A short wall (a rail car's 2.9 m end) is only known to c / 2.9 m in θ: wider than the floor.
    p.size_m.y() = 2.9;
    w = WindowFromPrediction(p, cfg, 0.05, 0.002);
    ASSERT_TRUE(w);
    EXPECT_NEAR(0.5 * (w->sides[0].theta_hi_rad - w->sides[0].theta_lo_rad), 0.05 / 2.9 + 0.002,
                1e-12);
    EXPECT_NEAR(0.5 * (w->sides[2].theta_hi_rad - w->sides[2].theta_lo_rad), 0.012, 1e-12);
    p.size_m.y() = hatch_.width_y_m;
    // A large σ widens it: 4 σ = 0.8 m.
    p.sigma_rho_m[0] = 0.2;
    w = WindowFromPrediction(p, cfg, 0.05, 0.002);
    ASSERT_TRUE(w);
    EXPECT_NEAR(0.5 * (w->sides[0].rho_hi_m - w->sides[0].rho_lo_m), 0.8 + 0.05 + 2.2 * 0.012,
                1e-12);
}

TEST_F(TrackWindowTest, NoWindowWithoutConfidenceWhenOffOrNotFinite) {
    TrackWindowConfig cfg;
    PredictedWalls p = PredictionOf(hatch_);
    p.confidence = 0.49;
    EXPECT_FALSE(WindowFromPrediction(p, cfg, 0.05, 0.002));
    p.confidence = 0.9;
    cfg.enabled = false;
    EXPECT_FALSE(WindowFromPrediction(p, cfg, 0.05, 0.002));
    cfg.enabled = true;
    p.lines[2].rho_m = std::nan("");
    EXPECT_FALSE(WindowFromPrediction(p, cfg, 0.05, 0.002));
}

TEST_F(TrackWindowTest, WithoutAPredictionItIsTheFullSearch) {
    Run(hatch_.Points());
    const WindowedCycle w = FinishWithTrack(pipeline_, std::nullopt);
    EXPECT_EQ(w.use, HoughWindowUse::kFull);
    EXPECT_FALSE(w.window);
    ASSERT_TRUE(w.result.found) << w.result.reason;
    EXPECT_LT(CornerError(w.result), 0.03);
}

// Where nothing spurious is near, the narrowed search gives the full search's result bit for
// bit (the same peaks win inside the boxes), from fewer candidate lines.
TEST_F(TrackWindowTest, NarrowedSearchGivesTheSameHatchFromFewerLines) {
    Run(hatch_.Points());
    const CycleResult full = pipeline_.Finish();
    ASSERT_TRUE(full.found) << full.reason;
    const WindowedCycle w = FinishWithTrack(pipeline_, PredictionOf(hatch_));
    EXPECT_EQ(w.use, HoughWindowUse::kTrack);
    ASSERT_TRUE(w.result.found) << w.result.reason;
    for (std::size_t i = 0; i < 4; ++i) {
        EXPECT_EQ(w.result.corners[i].p_m, full.corners[i].p_m) << i;
        EXPECT_EQ(w.result.edges[i].line.rho_m, full.edges[i].line.rho_m) << i;
    }
    EXPECT_LE(w.result.candidates.size(), full.candidates.size());
    EXPECT_GT(w.result.candidates.size(), 0U);
}

// The point of the window: a line outside it cannot be chosen.
TEST_F(TrackWindowTest, APlateOutsideTheWindowCannotBeChosen) {
    Run(WithPlate(hatch_));
    const CycleResult full = pipeline_.Finish();
    // The full search takes the plate for x_min (nearest accepted line, Eq. (7)): 1 m short.
    ASSERT_TRUE(full.found) << full.reason;
    EXPECT_NEAR(full.edges[0].line.rho_m, hatch_.centre_m.x() - hatch_.length_x_m / 2 + 1.0, 0.06);
    EXPECT_GT(CornerError(full), 0.9);
    const WindowedCycle w = FinishWithTrack(pipeline_, PredictionOf(hatch_));
    EXPECT_EQ(w.use, HoughWindowUse::kTrack);
    ASSERT_TRUE(w.result.found) << w.result.reason;
    EXPECT_LT(CornerError(w.result), 0.03);
}

// A rigid move larger than the window (a ship's step on its moorings, §6.4): the narrowed search
// finds no hatch, the full search runs in the same cycle and finds the moved hatch.
TEST_F(TrackWindowTest, AMoveLargerThanTheWindowFallsBackToTheFullSearch) {
    Run(hatch_.Points());
    const WindowedCycle w = FinishWithTrack(pipeline_, PredictionOf(hatch_, {0.6, 0.0}));
    EXPECT_EQ(w.use, HoughWindowUse::kTrackFallback);
    EXPECT_NE(w.fallback_reason.find("narrowed search: no edge found for x_"), std::string::npos)
        << w.fallback_reason;
    ASSERT_TRUE(w.result.found) << w.result.reason;
    EXPECT_LT(CornerError(w.result), 0.03);
}

// A narrowed result of another size than the track's is not trusted either.
TEST_F(TrackWindowTest, ANarrowedHatchOfTheWrongSizeFallsBack) {
    Run(hatch_.Points());
    PredictedWalls p = PredictionOf(hatch_);
    p.size_m.x() += 0.5;  // the track believes in a longer hatch
    const WindowedCycle w = FinishWithTrack(pipeline_, p);
    EXPECT_EQ(w.use, HoughWindowUse::kTrackFallback);
    EXPECT_NE(w.fallback_reason.find("the track's"), std::string::npos) << w.fallback_reason;
    ASSERT_TRUE(w.result.found);
    EXPECT_LT(CornerError(w.result), 0.03);
}

// Cargo 0.4 m below the coaming: no wall reaches b_e (0.5 m). The full search in the deep
// images finds none; the shallow images give the hatch, and the cycle says why they were used.
TEST_F(TrackWindowTest, NoHatchFromTheDeepImagesIsLookedForInTheShallowOnes) {
    hatch_.cargo_m = hatch_.coaming_top_m + 0.4;
    Run(hatch_.Points());
    ExpectedAcceptance acceptance;  // the defaults, with the wall-top check
    const WindowedCycle w = FinishWithTrack(pipeline_, std::nullopt, &acceptance);
    ASSERT_TRUE(w.result.found) << w.result.reason;
    EXPECT_EQ(w.result.wall_tier, WallTier::kShallow);
    EXPECT_LT(CornerError(w.result), 0.05);
    EXPECT_NE(w.shallow_reason.find("b_e = 0.5 m"), std::string::npos) << w.shallow_reason;
    EXPECT_NE(w.shallow_reason.find("no edge found"), std::string::npos) << w.shallow_reason;

    // With a confident track the narrowed search runs in the shallow images too.
    const WindowedCycle t = FinishWithTrack(pipeline_, PredictionOf(hatch_), &acceptance);

    // Without the wall-top check nothing makes a wall of a line in the shallow images.
    const WindowedCycle unchecked = FinishWithTrack(pipeline_, std::nullopt);
    EXPECT_FALSE(unchecked.result.found);
    EXPECT_TRUE(unchecked.shallow_reason.empty());
    ASSERT_TRUE(t.result.found) << t.result.reason;
    EXPECT_EQ(t.result.wall_tier, WallTier::kShallow);
    EXPECT_EQ(t.use, HoughWindowUse::kTrack);
    EXPECT_LT(CornerError(t.result), 0.05);
}

// Hatch covers standing 1 m above the coaming, 2.5 m outside it (§4.1 scenario 4), with tall
// faces down to the deck between them and the coaming: a level frame of four long walls.
std::vector<Eigen::Vector3f> WithCovers(const SyntheticHatch& h) {
    std::vector<Eigen::Vector3f> pts = h.Points();
    const double d = 0.03, top = h.coaming_top_m - 1.0;
    const double hl = h.length_x_m / 2 + 2.5, hw = h.width_y_m / 2 + 2.5;
    for (double z = top; z <= h.outer_m; z += d) {  // the covers' inner faces
        for (double u = -hl; u <= hl; u += d) {
            pts.push_back(h.ToP(u, -hw, z));
            pts.push_back(h.ToP(u, hw, z));
        }
        for (double v = -hw; v <= hw; v += d) {
            pts.push_back(h.ToP(-hl, v, z));
            pts.push_back(h.ToP(hl, v, z));
        }
    }
    for (double u = -hl - 1.0; u <= hl + 1.0; u += 2 * d) {  // their top, 1 m wide
        for (double v = -hw - 1.0; v <= hw + 1.0; v += 2 * d) {
            if (std::abs(u) > hl || std::abs(v) > hw) {
                pts.push_back(h.ToP(u, v, top));
            }
        }
    }
    return pts;
}

// A hold filled to 0.35 m below its coaming under those covers: the deep images hold only the
// covers' frame. The coaming is the level frame inside it in the shallow images, lower than the
// covers by more than the wall-top tolerance, and it is the answer.
TEST_F(TrackWindowTest, AFullHoldUnderCoversIsTheFrameInsideTheCovers) {
    hatch_.cargo_m = hatch_.coaming_top_m + 0.35;
    Run(WithCovers(hatch_));
    ExpectedAcceptance acceptance;  // the defaults, with the wall-top check
    const WindowedCycle w = FinishWithTrack(pipeline_, std::nullopt, &acceptance);
    ASSERT_TRUE(w.result.found) << w.result.reason;
    EXPECT_EQ(w.result.wall_tier, WallTier::kShallow);
    EXPECT_LT(CornerError(w.result), 0.05);
    EXPECT_NE(w.shallow_reason.find("surround above the coaming"), std::string::npos)
        << w.shallow_reason;

    // Without the shallow images the covers' frame is all there is: 2.5 m too far out on every
    // side (this is what the cross-check exists for).
    PipelineConfig c;
    c.shallow_wall_depth_m = 0.0;
    HatchPipeline deep_only(c);
    deep_only.AddPoints(WithCovers(hatch_));
    const WindowedCycle d = FinishWithTrack(deep_only, std::nullopt, &acceptance);
    ASSERT_TRUE(d.result.found) << d.result.reason;
    EXPECT_GT(CornerError(d.result), 3.0);
}

// The same covers over a hold with 8 m of wall: the deep images hold both frames and the
// wall-top check takes the inner one; nothing level lies inside the coaming, so it stays.
TEST_F(TrackWindowTest, AnEmptyHoldUnderCoversKeepsTheDeepCoaming) {
    Run(WithCovers(hatch_));
    ExpectedAcceptance acceptance;
    const WindowedCycle w = FinishWithTrack(pipeline_, std::nullopt, &acceptance);
    ASSERT_TRUE(w.result.found) << w.result.reason;
    EXPECT_EQ(w.result.wall_tier, WallTier::kDeep);
    EXPECT_LT(CornerError(w.result), 0.05);
    EXPECT_TRUE(w.shallow_reason.empty()) << w.shallow_reason;
}

TEST_F(TrackWindowTest, WithoutTheShallowImagesTheWallsBelowBeAreNotFound) {
    PipelineConfig c;
    c.shallow_wall_depth_m = 0.0;
    HatchPipeline p(c);
    hatch_.cargo_m = hatch_.coaming_top_m + 0.4;
    p.AddPoints(hatch_.Points());
    ExpectedAcceptance acceptance;
    const WindowedCycle w = FinishWithTrack(p, std::nullopt, &acceptance);
    EXPECT_FALSE(w.result.found);
    EXPECT_EQ(w.result.wall_tier, WallTier::kDeep);
    EXPECT_TRUE(w.shallow_reason.empty());
}

TEST_F(TrackWindowTest, AHatchTheDeepImagesFindIsNotSearchedAgain) {
    Run(hatch_.Points());
    ExpectedAcceptance acceptance;
    const WindowedCycle w = FinishWithTrack(pipeline_, std::nullopt, &acceptance);
    ASSERT_TRUE(w.result.found) << w.result.reason;
    EXPECT_EQ(w.result.wall_tier, WallTier::kDeep);
    EXPECT_TRUE(w.shallow_reason.empty());
}

TEST(TrackWindowConfig, ImpossibleValuesNameTheField) {
    auto expect_throw = [](TrackWindowConfig c, const std::string& field) {
        try {
            c.Validate();
            ADD_FAILURE() << field << " accepted";
        } catch (const std::invalid_argument& e) {
            EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
        }
    };
    TrackWindowConfig c;
    c.min_confidence = 1.5;
    expect_throw(c, "track_window.min_confidence");
    c = {};
    c.floor_rho_cells = 0;
    expect_throw(c, "track_window.floor_rho_cells");
    c = {};
    c.floor_theta_rad = 0.0;
    expect_throw(c, "track_window.floor_theta_rad");
    c = {};
    c.size_tolerance_m = -1.0;
    expect_throw(c, "track_window.size_tolerance_m");
    c = {};
    c.sigma_factor = std::nan("");
    expect_throw(c, "track_window.sigma_factor");
    EXPECT_NO_THROW(TrackWindowConfig{}.Validate());
}

}  // namespace
}  // namespace hatch
