#include "hatch/refine.hpp"

#include "hatch/pipeline.hpp"
#include "synthetic_hatch.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

namespace hatch {
namespace {

using test::SyntheticHatch;
constexpr double kCell = 0.05;
constexpr double kDeg = std::numbers::pi / 180.0;
constexpr std::array<Side, 4> kSides = {Side::kXMin, Side::kXMax, Side::kYMin, Side::kYMax};

CycleResult RunCycle(const PipelineConfig& config,
                     const std::vector<Eigen::Vector3f>& pts,
                     EdgeMethod method) {
    PipelineConfig c = config;
    c.edge_method = method;
    HatchPipeline p(c);
    p.Reset();
    p.AddPoints(pts);
    return p.Finish();
}

// Signed distance of the edge's line from the truth side's mid-point along the edge normal
// (the ρ error where it matters), for a hatch-local side of `h` at `inset_m` inside the wall.
double EdgeError(const Edge& e, Side side, const SyntheticHatch& h, double inset_m = 0.0) {
    // Hatch-local signs of each side's mid-point, indexed by Side.
    constexpr int kSu[4] = {-1, 1, 0, 0}, kSv[4] = {0, 0, -1, 1};
    const auto i = static_cast<std::size_t>(side);
    const Eigen::Vector3f mid =
        h.ToP(kSu[i] * (h.length_x_m / 2 - inset_m), kSv[i] * (h.width_y_m / 2 - inset_m), 0);
    const double mx = static_cast<double>(mid.x()), my = static_cast<double>(mid.y());
    return e.line.rho_m - (mx * std::cos(e.line.theta_rad) + my * std::sin(e.line.theta_rad));
}

double TruthTheta(Side side, const SyntheticHatch& h) {
    const bool along_y = side == Side::kXMin || side == Side::kXMax;
    return (along_y ? 0.0 : std::numbers::pi / 2) + h.yaw_rad;
}

// Walls 0.37 and 0.71 of a cell off the pixel grid (the grid starts at the geofence's corner,
// −20 m / −15 m, so the default hatch's walls sit 0.25 / 0.5 cells off; the offsets are added).
SyntheticHatch OffGridHatch(double yaw_rad, double noise_m) {
    SyntheticHatch h;
    h.centre_m = {4.1 + 0.37 * kCell, 2.2 + 0.71 * kCell};
    h.length_x_m = 23.75 + 0.37 * kCell;
    h.width_y_m = 15.3 - 0.29 * kCell;
    h.yaw_rad = yaw_rad;
    h.noise_m = noise_m;
    h.spacing_m = 0.04;
    return h;
}

TEST(RefineTest, SubCellEdgesOffTheGridWhereTheNearestRuleIsOffByUpToACell) {
    for (const double yaw_deg : {0.0, 0.7, -1.9}) {
        const SyntheticHatch h = OffGridHatch(yaw_deg * kDeg, 0.02);
        const auto pts = h.Points(11);
        const CycleResult nearest = RunCycle({}, pts, EdgeMethod::kNearest);
        const CycleResult refined = RunCycle({}, pts, EdgeMethod::kRefined);
        ASSERT_TRUE(nearest.found) << nearest.reason;
        ASSERT_TRUE(refined.found) << refined.reason;
        EXPECT_EQ(refined.counters.edges_refined, 4U);
        double worst_nearest = 0.0, worst_refined = 0.0;
        for (const Side s : kSides) {
            const auto i = static_cast<std::size_t>(s);
            const double en = EdgeError(nearest.edges[i], s, h);
            const double er = EdgeError(refined.edges[i], s, h);
            worst_nearest = std::max(worst_nearest, std::abs(en));
            worst_refined = std::max(worst_refined, std::abs(er));
            EXPECT_LT(std::abs(er), 0.25 * kCell)
                << SideName(s) << " yaw " << yaw_deg << " nearest error " << en;
            EXPECT_LT(std::abs(refined.edges[i].line.theta_rad - TruthTheta(s, h)), 0.001)
                << SideName(s) << " yaw " << yaw_deg;
            EXPECT_TRUE(refined.edge_fits[i].refined);
            EXPECT_GT(refined.edge_fits[i].pixels, 200U);
            // The Eq. (7) line is kept beside the refined one.
            EXPECT_EQ(refined.edge_fits[i].hough_line.rho_m, nearest.edges[i].line.rho_m);
        }
        // The nearest rule's worst edge is a good part of a cell off; the fit's is not.
        EXPECT_GT(worst_nearest, 0.25 * kCell) << "yaw " << yaw_deg;
        EXPECT_LT(worst_refined, 0.5 * worst_nearest) << "yaw " << yaw_deg;
        // The size is no longer short by construction (§7.3).
        EXPECT_NEAR(refined.size_m.x(), h.length_x_m, 0.3 * kCell) << "yaw " << yaw_deg;
        EXPECT_NEAR(refined.size_m.y(), h.width_y_m, 0.3 * kCell) << "yaw " << yaw_deg;
    }
}

// σ_ρ is honest: over many noisy hatches at random sub-cell positions and yaws, the error of
// every refined edge is within 3σ_ρ at least 99 % of the time, and σ is not uselessly large.
TEST(RefineTest, SigmaRhoCoversTheErrorOverManySeeds) {
    std::mt19937 rng(20261213);
    std::uniform_real_distribution<double> frac(0.0, 1.0), yaw(-2.5, 2.5), noise(0.005, 0.04);
    int samples = 0, covered = 0;
    double sum_sigma = 0.0, sum_sq_err = 0.0;
    std::string misses;
    for (int trial = 0; trial < 30; ++trial) {
        SyntheticHatch h;
        h.centre_m = {4.1 + frac(rng) * kCell, 2.2 + frac(rng) * kCell};
        h.length_x_m = 23.75 + frac(rng) * kCell;
        h.width_y_m = 15.3 + frac(rng) * kCell;
        h.yaw_rad = yaw(rng) * kDeg;
        h.noise_m = noise(rng);
        h.spacing_m = 0.05;
        const CycleResult r =
            RunCycle({}, h.Points(static_cast<uint32_t>(trial + 1)), EdgeMethod::kRefined);
        ASSERT_TRUE(r.found) << "trial " << trial << ": " << r.reason;
        for (const Side s : kSides) {
            const auto i = static_cast<std::size_t>(s);
            ASSERT_TRUE(r.edge_fits[i].refined) << "trial " << trial << " " << SideName(s);
            const double err = EdgeError(r.edges[i], s, h);
            const double sigma = r.edge_fits[i].sigma_rho_m;
            ASSERT_GT(sigma, 0.0);
            ++samples;
            covered += std::abs(err) <= 3.0 * sigma ? 1 : 0;
            if (std::abs(err) > 3.0 * sigma) {
                misses += " trial " + std::to_string(trial) + " " + SideName(s) + " error " +
                          std::to_string(err) + " σ " + std::to_string(sigma) + ";";
            }
            sum_sigma += sigma;
            sum_sq_err += err * err;
        }
    }
    EXPECT_GE(covered, static_cast<int>(std::ceil(0.99 * samples)))
        << covered << " of " << samples << " within 3σ:" << misses;
    // Not honest by being huge: the mean σ stays under a tenth of a cell. (It is larger than
    // the RMS error: a low-noise wall puts one pixel per step and keeps the c²/12 floor.)
    const double mean_sigma = sum_sigma / samples;
    const double rms = std::sqrt(sum_sq_err / samples);
    EXPECT_LT(mean_sigma, 0.1 * kCell) << "rms error " << rms;
    RecordProperty("mean_sigma_rho_m", std::to_string(mean_sigma));
    RecordProperty("rms_error_m", std::to_string(rms));
}

// A hand-made image: two faces three cells apart in the band, the Hough line on the outer one
// (the stronger, as a plate's outer face can be when the inner is partly hidden). The inner face
// (towards the interior) is kept: it is the opening the crane must clear (docs/frames.md "Edges").
TEST(RefineTest, TwoFacesInTheBandKeepsTheOneTowardsTheInterior) {
    const uint32_t across = 40, steps = 200;
    BitImage img(across, steps);
    for (uint32_t i = 0; i < steps; ++i) {
        img.Set(static_cast<std::size_t>(20) * steps + i);  // outer face: across pixel 20
        if (i % 4 != 0) {
            img.Set(static_cast<std::size_t>(23) * steps + i);  // inner face: 23, 3/4 of steps
        }
    }
    const ImageFrame frame{0.0, 0.0, kCell};
    // Family kAlongY: across = x (pixel centres at (k + ½)·c), walk = y; line x = ρ at θ = 0.
    LineCandidate chosen;
    chosen.family = Family::kAlongY;
    chosen.line = {20.5 * kCell, 0.0};
    chosen.segment_start_m = {20.5 * kCell, 0.5 * kCell};
    chosen.segment_end_m = {20.5 * kCell, (steps - 0.5) * kCell};
    EdgeRefiner refiner(RefineConfig{}, steps);

    // Interior towards larger x (an x_min edge): the face at pixel 23.
    const RefinedLine in = refiner.Refine(img, frame, Family::kAlongY, chosen, +1);
    ASSERT_EQ(in.status, RefineStatus::kOk) << RefineStatusName(in.status);
    EXPECT_EQ(in.faces, 2U);
    EXPECT_EQ(in.face_offset_lo, 3);
    EXPECT_NEAR(in.line.rho_m, 23.5 * kCell, 1e-9);
    EXPECT_NEAR(in.line.theta_rad, 0.0, 1e-9);
    // Steps 3..196 (3 trimmed at each end), less the 49 multiples of 4 among them.
    EXPECT_EQ(in.pixels, 145U);

    // Interior towards smaller x (an x_max edge): the face at pixel 20 is the inner one.
    const RefinedLine out = refiner.Refine(img, frame, Family::kAlongY, chosen, -1);
    ASSERT_EQ(out.status, RefineStatus::kOk);
    EXPECT_NEAR(out.line.rho_m, 20.5 * kCell, 1e-9);
    // Pixels on one column, parallel to the grid: only the quantisation floor is left.
    EXPECT_NEAR(out.sigma_rho_m, kCell / std::sqrt(12.0), 1e-9);
}

// A stiffener (a short plate 0.1 m inside the x_max wall, a quarter of its length) is in the
// band but not taken for the wall: the edge stays on the coaming's inner face.
TEST(RefineTest, ShortStiffenerInsideTheBandIsNotTheWall) {
    SyntheticHatch h = OffGridHatch(0.4 * kDeg, 0.01);
    auto pts = h.Points(3);
    const double hl = h.length_x_m / 2, hw = h.width_y_m / 2;
    for (double z = h.coaming_top_m; z < h.coaming_top_m + 2.0; z += 0.04) {
        for (double v = -hw / 4; v < hw / 4; v += 0.04) {
            pts.push_back(h.ToP(hl - 0.1, v, z));
        }
    }
    const CycleResult r = RunCycle({}, pts, EdgeMethod::kRefined);
    ASSERT_TRUE(r.found) << r.reason;
    const auto i = static_cast<std::size_t>(Side::kXMax);
    ASSERT_TRUE(r.edge_fits[i].refined);
    EXPECT_LT(std::abs(EdgeError(r.edges[i], Side::kXMax, h)), 0.25 * kCell);
}

// Hand computation: the default axis-aligned hatch under kNearest (σ not estimated, so the safe
// lines are moved by the margin alone): its x_min wall at x = −7.775 is a pixel centre (the grid
// starts at −20 m), its y_min wall at y = −5.45 lies on a pixel boundary and the nearest rule
// takes the inner centre, −5.425. The safe corner is 0.25 m further in on both axes.
TEST(RefineTest, SafeCornersAreTheEstimateShrunkByTheMarginOnAnAxisAlignedHatch) {
    PipelineConfig c;
    c.safety_margin_m = 0.25;
    const CycleResult r = RunCycle(c, SyntheticHatch{}.Points(), EdgeMethod::kNearest);
    ASSERT_TRUE(r.found) << r.reason;
    ASSERT_TRUE(r.safe_valid);
    EXPECT_EQ(r.safety_margin_m, 0.25);
    EXPECT_EQ(r.corners[0].a, Side::kXMin);
    EXPECT_EQ(r.corners[0].b, Side::kYMin);
    EXPECT_NEAR(r.corners[0].p_m.x(), -7.775, 1e-9);
    EXPECT_NEAR(r.corners[0].p_m.y(), -5.425, 1e-9);
    EXPECT_NEAR(r.corners_safe[0].p_m.x(), -7.525, 1e-9);
    EXPECT_NEAR(r.corners_safe[0].p_m.y(), -5.175, 1e-9);
    for (std::size_t k = 0; k < 4; ++k) {
        const Corner& e = r.corners[k];
        const Corner& s = r.corners_safe[k];
        EXPECT_EQ(s.a, e.a);
        EXPECT_EQ(s.b, e.b);
        const double sx = e.a == Side::kXMin ? 1.0 : -1.0;  // inward along x at this corner
        const double sy = e.b == Side::kYMin ? 1.0 : -1.0;
        EXPECT_NEAR(s.p_m.x(), e.p_m.x() + sx * 0.25, 1e-9) << k;
        EXPECT_NEAR(s.p_m.y(), e.p_m.y() + sy * 0.25, 1e-9) << k;
    }
}

// With kRefined the safe lines are moved by margin + k·σ_ρ of their own edge: each safe corner
// lies exactly that far inside both estimate edges that meet there.
TEST(RefineTest, SafeCornersLieMarginPlusKSigmaInsideEachEdge) {
    PipelineConfig c;
    c.safety_margin_m = 0.10;
    c.margin_sigma_factor = 3.0;
    const SyntheticHatch h = OffGridHatch(1.1 * kDeg, 0.02);
    const CycleResult r = RunCycle(c, h.Points(9), EdgeMethod::kRefined);
    ASSERT_TRUE(r.found) << r.reason;
    ASSERT_TRUE(r.safe_valid);
    EXPECT_EQ(r.margin_sigma_factor, 3.0);
    for (std::size_t k = 0; k < 4; ++k) {
        for (const Side side : {r.corners[k].a, r.corners[k].b}) {
            const auto i = static_cast<std::size_t>(side);
            const Line& l = r.edges[i].line;
            const double inward = (side == Side::kXMin || side == Side::kYMin) ? 1.0 : -1.0;
            const Eigen::Vector2d p = r.corners_safe[k].p_m;
            const double d =
                inward * (p.x() * std::cos(l.theta_rad) + p.y() * std::sin(l.theta_rad) - l.rho_m);
            const double want = 0.10 + 3.0 * r.edge_fits[i].sigma_rho_m;
            EXPECT_NEAR(d, want, 1e-9) << k << " " << SideName(side);
            EXPECT_DOUBLE_EQ(r.edge_fits[i].safe_offset_m, want);
            EXPECT_GT(r.edge_fits[i].sigma_rho_m, 0.0);
        }
    }
}

TEST(RefineTest, MarginLargerThanTheHatchLeavesNoSafeOutlineButTheEstimate) {
    PipelineConfig c;
    c.safety_margin_m = 5.0;
    c.max_width_y_m = 12.0;
    c.max_length_x_m = 12.0;
    SyntheticHatch h;
    h.length_x_m = 9.0;
    h.width_y_m = 8.0;
    h.centre_m = {0.3, -0.2};
    const CycleResult r = RunCycle(c, h.Points(), EdgeMethod::kRefined);
    ASSERT_TRUE(r.found) << r.reason;
    EXPECT_FALSE(r.safe_valid);
    EXPECT_EQ(r.counters.safe_degenerate, 1U);
}

// kNearest is the paper's method bit for bit: the values below were printed (%a) by the pipeline
// before the track (commit 22bca68) for this exact hatch and seed, built by GCC. Clang (the
// sanitizer trees') rounds some intermediate differently, which moves a Hough vote across a tie:
// the comparison is exact, so it holds for GCC's code only.
TEST(RefineTest, NearestReproducesThePaperResultBitForBit) {
#if defined(__clang__)
    GTEST_SKIP() << "reference values are GCC's bits; the normal (GCC) build checks them";
#endif
    SyntheticHatch h;
    h.yaw_rad = 1.3 * std::numbers::pi / 180.0;
    h.centre_m = {4.1 + 0.37 * 0.05, 2.2 - 0.21 * 0.05};
    h.noise_m = 0.03;
    const CycleResult r = RunCycle({}, h.Points(7), EdgeMethod::kNearest);
    ASSERT_TRUE(r.found) << r.reason;
    const double rho[4] = {-0x1.ee66666666668p+2, 0x1.0066666666667p+4, -0x1.64ccccccccccep+2,
                           0x1.3733333333334p+3};
    const double theta[4] = {0x1.6872b020c49b8p-6, 0x1.5810624dd2f18p-6, 0x1.97c18004c5e3fp+0,
                             0x1.984492735d714p+0};
    const uint32_t votes[4] = {310, 310, 477, 478};
    const double length[4] = {0x1.f01ebc00fcddcp+3, 0x1.f01c00dbc7f69p+3, 0x1.7f4af1de1449fp+4,
                              0x1.7f4f759814758p+4};
    for (std::size_t i = 0; i < 4; ++i) {
        EXPECT_EQ(r.edges[i].line.rho_m, rho[i]) << i;
        EXPECT_EQ(r.edges[i].line.theta_rad, theta[i]) << i;
        EXPECT_EQ(r.edges[i].votes, votes[i]) << i;
        EXPECT_EQ(r.edges[i].length_m, length[i]) << i;
        EXPECT_FALSE(r.edge_fits[i].refined);
        EXPECT_EQ(r.edge_fits[i].status, RefineStatus::kNotRun);
        EXPECT_EQ(r.edge_fits[i].sigma_rho_m, 0.0);
    }
    const double corners[4][2] = {{-0x1.e66e6fc9166b1p+2, -0x1.6f96eebf8ab88p+2},
                                  {0x1.02360d9b78524p+4, -0x1.4e28fd566e8e6p+2},
                                  {0x1.fa1eb05c61561p+3, 0x1.437058eda5b9dp+3},
                                  {-0x1.fbf348e49beb7p+2, 0x1.31316d33f8f4ep+3}};
    const Side pair_a[4] = {Side::kXMin, Side::kXMax, Side::kXMax, Side::kXMin};
    const Side pair_b[4] = {Side::kYMin, Side::kYMin, Side::kYMax, Side::kYMax};
    for (std::size_t k = 0; k < 4; ++k) {
        EXPECT_EQ(r.corners[k].p_m.x(), corners[k][0]) << k;
        EXPECT_EQ(r.corners[k].p_m.y(), corners[k][1]) << k;
        EXPECT_EQ(r.corners[k].a, pair_a[k]);
        EXPECT_EQ(r.corners[k].b, pair_b[k]);
    }
    EXPECT_EQ(r.size_m.x(), 0x1.7c08b1ef7cf1cp+4);
    EXPECT_EQ(r.size_m.y(), 0x1.e9dddd4ab6deap+3);
    EXPECT_EQ(r.counters.edges_refined, 0U);
}

TEST(RefineTest, EmptyOrMissedBandIsRejectedWithAStatusNotACrash) {
    EdgeRefiner refiner(RefineConfig{}, 100);
    const ImageFrame frame{0.0, 0.0, kCell};
    LineCandidate chosen;
    chosen.family = Family::kAlongX;
    chosen.line = {1.0, std::numbers::pi / 2};
    chosen.segment_start_m = {0.0, 1.0};
    chosen.segment_end_m = {4.0, 1.0};
    // An empty image of no size, an empty image, and a segment far outside the image.
    EXPECT_EQ(refiner.Refine(BitImage{}, frame, Family::kAlongX, chosen, 1).status,
              RefineStatus::kTooFewPixels);
    BitImage img(60, 100);
    EXPECT_EQ(refiner.Refine(img, frame, Family::kAlongX, chosen, 1).status,
              RefineStatus::kTooFewPixels);
    chosen.segment_start_m = {-1e9, 1.0};
    chosen.segment_end_m = {1e300, 1.0};
    EXPECT_EQ(refiner.Refine(img, frame, Family::kAlongX, chosen, 1).status,
              RefineStatus::kTooFewPixels);
    chosen.line = {1e9, std::numbers::pi / 2};  // the band lies outside the image
    chosen.segment_start_m = {0.0, 1e9};
    chosen.segment_end_m = {4.0, 1e9};
    EXPECT_EQ(refiner.Refine(img, frame, Family::kAlongX, chosen, -1).status,
              RefineStatus::kTooFewPixels);
    // Scattered pixels, no face: nothing is on at least 40 % of the steps at one offset.
    chosen.line = {1.025, std::numbers::pi / 2};  // through the centres of across row 20
    chosen.segment_start_m = {0.025, 1.025};
    chosen.segment_end_m = {4.975, 1.025};
    std::mt19937 rng(5);
    for (uint32_t i = 0; i < 100; ++i) {
        img.Set(static_cast<std::size_t>(17U + rng() % 7U) * 100U + i);
    }
    const RefinedLine r = refiner.Refine(img, frame, Family::kAlongX, chosen, 1);
    EXPECT_EQ(r.status, RefineStatus::kNoFace) << RefineStatusName(r.status);
    // Whatever the status, the input line is returned untouched.
    EXPECT_EQ(r.line.rho_m, 1.025);
}

TEST(RefineTest, ImpossibleParametersNameTheField) {
    auto expect_names = [](PipelineConfig c, const std::string& field) {
        try {
            c.Validate();
            ADD_FAILURE() << field << " accepted";
        } catch (const std::invalid_argument& e) {
            EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
        }
    };
    struct Case {
        void (*spoil)(PipelineConfig&);
        const char* field;
    };
    const Case cases[] = {
        {[](PipelineConfig& c) { c.safety_margin_m = -0.1; }, "safety_margin_m"},
        {[](PipelineConfig& c) { c.safety_margin_m = std::nan(""); }, "safety_margin_m"},
        {[](PipelineConfig& c) { c.margin_sigma_factor = 11.0; }, "margin_sigma_factor"},
        {[](PipelineConfig& c) { c.refine_band_cells = 0; }, "refine_band_cells"},
        {[](PipelineConfig& c) { c.refine_band_cells = 17; }, "refine_band_cells"},
        {[](PipelineConfig& c) { c.edge_method = static_cast<EdgeMethod>(7); }, "edge_method"},
    };
    for (const Case& k : cases) {
        PipelineConfig c;
        k.spoil(c);
        expect_names(c, k.field);
    }
    RefineConfig rc;
    rc.min_face_fraction = 0.0;
    EXPECT_THROW(EdgeRefiner(rc, 10), std::invalid_argument);
    EXPECT_STREQ(EdgeMethodName(EdgeMethod::kRefined), "refined");
    EXPECT_STREQ(EdgeMethodName(EdgeMethod::kNearest), "nearest");
}

}  // namespace
}  // namespace hatch
