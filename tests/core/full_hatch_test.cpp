// The exactly full hatch (full_hatch.hpp): hand-made candidate lists with known truth, and the
// real pipeline on a synthetic hatch whose x_max wall is buried under a ragged ore heap.
#include "hatch/full_hatch.hpp"
#include "hatch/pipeline.hpp"

#include "synthetic_hatch.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

namespace hatch {
namespace {

constexpr double kCell = 0.05;
constexpr double kHalfPi = std::numbers::pi / 2;
const Eigen::Vector2d kSize(23.75, 15.3);
// The paper's §6.2 hatch, axis-aligned, centre (4.1, 2.2): walls at x = −7.775 and 15.975,
// y = −5.45 and 9.85.
constexpr double kXMin = -7.775, kXMax = 15.975, kYMin = -5.45, kYMax = 9.85;

// A candidate line parallel to its family's axis, `length_m` long, centred at `mid_along` along
// it, with `fill` of its steps hit.
LineCandidate Cand(
    Family fam, double rho, double length_m, double fill, bool accepted, double mid_along = 0.0) {
    LineCandidate c;
    c.family = fam;
    const bool along_x = fam == Family::kAlongX;
    c.line = {rho, along_x ? kHalfPi : 0.0};
    c.segment_length_m = length_m;
    c.segment_hits = static_cast<uint32_t>(std::lround(fill * length_m / kCell));
    c.votes = c.segment_hits;
    const double a0 = mid_along - length_m / 2, a1 = mid_along + length_m / 2;
    c.segment_start_m = along_x ? Eigen::Vector2d(a0, rho) : Eigen::Vector2d(rho, a0);
    c.segment_end_m = along_x ? Eigen::Vector2d(a1, rho) : Eigen::Vector2d(rho, a1);
    c.accepted = accepted;
    return c;
}

// A cycle with the y walls and x_min as plain accepted steel lines.
CycleResult BaseCycle() {
    CycleResult r;
    r.candidates.push_back(Cand(Family::kAlongY, kXMin, 15.0, 0.95, true, 2.2));
    r.candidates.push_back(Cand(Family::kAlongX, kYMin, 23.0, 0.95, true, 4.1));
    r.candidates.push_back(Cand(Family::kAlongX, kYMax, 23.0, 0.95, true, 4.1));
    return r;
}

// Heaped ore against x_max: a ladder of ragged parallel peaks, 15.30 … 15.60 m.
void AddOreLadder(CycleResult& r) {
    for (double rho = 15.30; rho <= 15.601; rho += kCell) {
        r.candidates.push_back(Cand(Family::kAlongY, rho, 8.0, 0.45, true, 2.0));
    }
}

const FullHatchWall& Wall(const FullHatchFit& f, Side s) {
    return f.walls[static_cast<std::size_t>(s)];
}

TEST(FullHatch, EmptyCycleIsNotFound) {
    const FullHatchFit f = FitFullHatch(CycleResult{}, KnownSizeFromConfig(kSize), {});
    EXPECT_FALSE(f.found);
    EXPECT_NE(f.reason.find("no x wall"), std::string::npos) << f.reason;
    EXPECT_NE(f.reason.find("no y wall"), std::string::npos) << f.reason;
    EXPECT_EQ(f.walls_observed, 0U);
}

TEST(FullHatch, ConfigIsValidated) {
    FullHatchConfig c;
    c.min_fill = 1.5;
    EXPECT_THROW(c.Validate(), std::invalid_argument);
    FullHatchConfig d;
    d.size_tolerance_m = 0.0;
    try {
        d.Validate();
        FAIL();
    } catch (const std::invalid_argument& e) {
        EXPECT_NE(std::string(e.what()).find("size_tolerance_m"), std::string::npos);
    }
}

TEST(FullHatch, PartWallAtTheKnownSizeBeatsCargoLines) {
    CycleResult r = BaseCycle();
    AddOreLadder(r);
    // The true x_max: only 3 m of it above the ore, rejected by the pipeline as too short.
    r.candidates.push_back(Cand(Family::kAlongY, kXMax, 3.0, 1.0, false, 8.0));
    // The pipeline's Eq. (7) took the ore's nearest line as x_max.
    r.edges[static_cast<std::size_t>(Side::kXMax)] = {true, r.candidates[3].line, 100, 8.0};
    const FullHatchFit f = FitFullHatch(r, KnownSizeFromConfig(kSize), {});
    ASSERT_TRUE(f.found) << f.reason;
    const FullHatchWall& x_max = Wall(f, Side::kXMax);
    EXPECT_EQ(x_max.source, WallSource::kPartial);
    EXPECT_TRUE(x_max.observed);
    EXPECT_NEAR(x_max.line.rho_m, kXMax, 1e-9);
    EXPECT_TRUE(x_max.shape.steel);
    EXPECT_NE(x_max.note.find("observed in part (3.0 m"), std::string::npos) << x_max.note;
    EXPECT_EQ(Wall(f, Side::kXMin).source, WallSource::kAccepted);
    EXPECT_NEAR(f.size_m.x(), 23.75, 1e-6);
    EXPECT_NEAR(f.size_m.y(), 15.3, 1e-6);
    EXPECT_EQ(f.walls_observed, 4U);
    EXPECT_TRUE(f.differs_from_cycle);
    EXPECT_EQ(f.candidates_rejected_as_cargo, 7);  // the whole ladder
    // The ore's lines are thick bands: 7 peaks, 0.30 m from first to last.
    const LineShape ore = MeasureLineShape(r, 3, {}, nullptr);
    EXPECT_FALSE(ore.steel);
    EXPECT_NEAR(ore.band_m, 0.35, 1e-6);
    EXPECT_NEAR(ore.fill, 0.45, 0.01);
}

TEST(FullHatch, HiddenWallIsInferredAndNotObserved) {
    CycleResult r = BaseCycle();
    AddOreLadder(r);  // x_max is buried: only ore on that side
    SizePrior prior;
    prior.size_m = kSize;
    prior.cycles_old = {2, 0};
    const FullHatchFit f = FitFullHatch(r, KnownSizeFromTrack(prior), {});
    ASSERT_TRUE(f.found) << f.reason;
    const FullHatchWall& x_max = Wall(f, Side::kXMax);
    EXPECT_EQ(x_max.source, WallSource::kInferred);
    EXPECT_FALSE(x_max.observed);
    EXPECT_EQ(x_max.candidate, -1);
    EXPECT_NEAR(x_max.line.rho_m, kXMax, 1e-9);
    EXPECT_EQ(x_max.note,
              "x_max not seen: placed 23.75 m from x_min, size from the track (23.75 m, 2 "
              "cycles old)");
    EXPECT_EQ(f.walls_observed, 3U);
    // The tracker gets only what was seen.
    const EdgeObservations obs = ObservationsFromFit(f, r);
    EXPECT_EQ(obs.Count(), 3);
    EXPECT_FALSE(obs.edges[static_cast<std::size_t>(Side::kXMax)].present);
}

TEST(FullHatch, PairAtTheSizeBeatsNearerPairAndSingles) {
    CycleResult r = BaseCycle();
    r.candidates.push_back(Cand(Family::kAlongY, 14.9, 15.0, 0.95, true, 2.2));  // too near
    r.candidates.push_back(Cand(Family::kAlongY, kXMax + 0.04, 15.0, 0.9, true, 2.2));
    const FullHatchFit f = FitFullHatch(r, KnownSizeFromConfig(kSize), {});
    ASSERT_TRUE(f.found) << f.reason;
    EXPECT_NEAR(Wall(f, Side::kXMax).line.rho_m, kXMax + 0.04, 1e-9);
    EXPECT_EQ(Wall(f, Side::kXMax).source, WallSource::kAccepted);
    EXPECT_EQ(f.walls_observed, 4U);
}

TEST(FullHatch, NoWallOnAnAxisIsNotFound) {
    CycleResult r;
    r.candidates.push_back(Cand(Family::kAlongX, kYMin, 23.0, 0.95, true, 4.1));
    AddOreLadder(r);
    const FullHatchFit f = FitFullHatch(r, KnownSizeFromConfig(kSize), {});
    EXPECT_FALSE(f.found);
    EXPECT_EQ(f.reason, "no x wall that looks like steel");
    // y is still fitted (y_min seen, y_max inferred) and says so.
    EXPECT_EQ(Wall(f, Side::kYMax).source, WallSource::kInferred);
}

TEST(FullHatch, NonFiniteCandidatesAreIgnored) {
    CycleResult r = BaseCycle();
    r.candidates.push_back(Cand(Family::kAlongY, kXMax, 15.0, 0.95, true, 2.2));
    LineCandidate bad = Cand(Family::kAlongY, 3.0, 15.0, 0.95, true);
    bad.line.rho_m = std::nan("");
    r.candidates.push_back(bad);
    const FullHatchFit f = FitFullHatch(r, KnownSizeFromConfig(kSize), {});
    ASSERT_TRUE(f.found) << f.reason;
    EXPECT_NEAR(Wall(f, Side::kXMax).line.rho_m, kXMax, 1e-9);
    EXPECT_EQ(Wall(f, Side::kXMax).source, WallSource::kAccepted);
}

// The real pipeline: x_max has only 3 m of wall above an ore heap, and the heap's steep face
// (a ragged band of tall pillars) lies 0.4 m inside it. Eq. (7) takes the heap; the fit with the
// images and the known size takes the wall.
TEST(FullHatch, PipelineOreHeapAgainstWall) {
    test::SyntheticHatch h;
    h.wall_extent_m[1] = 3.0;
    std::vector<Eigen::Vector3f> pts = h.Points(3);
    std::mt19937 rng(42);
    std::uniform_real_distribution<double> u01(0.0, 1.0);
    const double hl = h.length_x_m / 2, hw = h.width_y_m / 2;
    for (double u = hl - 1.0; u < hl - 0.4; u += 0.025) {
        for (double v = -hw + 0.5; v < hw - 0.5; v += 0.025) {
            if (u01(rng) < 0.35) {
                continue;  // ragged: holes in the heap's face
            }
            const double top = h.cargo_m - 0.6 - 0.8 * u01(rng);
            for (double z = top; z <= h.cargo_m; z += 0.03) {
                pts.push_back(h.ToP(u, v, z));
            }
        }
    }
    PipelineConfig pc;
    pc.max_candidates = 128;
    HatchPipeline p(pc);
    p.AddPoints(pts);
    const CycleResult raw = p.Finish();
    const Edge& raw_x_max = raw.edges[static_cast<std::size_t>(Side::kXMax)];
    ASSERT_TRUE(raw_x_max.valid) << raw.reason;
    EXPECT_LT(raw_x_max.line.rho_m, kXMax - 0.3) << "the nearest rule should take the heap";

    const FullHatchImages images{&p.image_x(), &p.image_y(), p.image_frame()};
    const FullHatchFit f = FitFullHatch(raw, KnownSizeFromConfig(kSize), {}, &images);
    ASSERT_TRUE(f.found) << f.reason;
    const FullHatchWall& x_max = Wall(f, Side::kXMax);
    EXPECT_TRUE(x_max.observed);
    EXPECT_EQ(x_max.source, WallSource::kPartial) << x_max.note;
    EXPECT_NEAR(x_max.line.rho_m, kXMax, 0.06) << x_max.note;
    EXPECT_TRUE(x_max.shape.steel);
    EXPECT_GT(f.candidates_rejected_as_cargo, 0);
    for (const Side s : {Side::kXMin, Side::kYMin, Side::kYMax}) {
        EXPECT_EQ(Wall(f, s).source, WallSource::kAccepted) << SideName(s);
    }
    EXPECT_NEAR(f.size_m.x(), h.length_x_m, 0.1);
    EXPECT_NEAR(f.size_m.y(), h.width_y_m, 0.1);
    // The heap's line the pipeline took (its candidate: the nearest, in case it was refined)
    // is a thick band in PM^y.
    std::size_t taken = raw.candidates.size();
    double nearest = 0.15;
    for (std::size_t i = 0; i < raw.candidates.size(); ++i) {
        const LineCandidate& c = raw.candidates[i];
        const double d = std::abs(c.line.rho_m - raw_x_max.line.rho_m);
        if (c.family == Family::kAlongY && c.accepted && d < nearest) {
            nearest = d;
            taken = i;
        }
    }
    ASSERT_LT(taken, raw.candidates.size());
    const LineShape heap = MeasureLineShape(raw, taken, {}, &images);
    EXPECT_FALSE(heap.steel);
    EXPECT_GT(heap.band_m, 0.2);
}

}  // namespace
}  // namespace hatch
