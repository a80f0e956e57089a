#include "hatch/edges.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

namespace hatch {
namespace {

constexpr double kC = 0.05;
const ImageFrame kFrame{-5.0, -5.0, kC};  // 200 × 200 pixels over [−5, 5]²

void SetRow(BitImage& img, uint32_t n, uint32_t m0, uint32_t m1) {
    for (uint32_t m = m0; m <= m1; ++m) {
        img.Set(static_cast<std::size_t>(m) * img.ny() + n);
    }
}
void SetCol(BitImage& img, uint32_t m, uint32_t n0, uint32_t n1) {
    for (uint32_t n = n0; n <= n1; ++n) {
        img.Set(static_cast<std::size_t>(m) * img.ny() + n);
    }
}
double RowY(uint32_t n) {
    return kFrame.origin_y_m + (n + 0.5) * kC;
}
double ColX(uint32_t m) {
    return kFrame.origin_x_m + (m + 0.5) * kC;
}

TEST(TraceLine, SegmentLengthAndEnds) {
    BitImage img(200, 200);
    SetRow(img, 150, 20, 139);  // 120 pixels = 6.0 m
    const Line l{RowY(150), std::numbers::pi / 2};
    const LineCandidate c = TraceLine(img.Transposed(), kFrame, Family::kAlongX, l, {5.0, 0.5});
    EXPECT_TRUE(c.accepted);
    EXPECT_NEAR(c.segment_length_m, 6.0, 1e-9);
    EXPECT_EQ(c.segment_hits, 120U);
    EXPECT_NEAR(c.segment_start_m.x(), ColX(20), 1e-9);
    EXPECT_NEAR(c.segment_end_m.x(), ColX(139), 1e-9);
    EXPECT_NEAR(c.segment_start_m.y(), RowY(150), 1e-9);
}

TEST(TraceLine, GapsAreBridgedOnlyUpToTheBound) {
    BitImage img(200, 200);
    SetRow(img, 100, 0, 59);    // 3 m
    SetRow(img, 100, 66, 125);  // gap of 6 pixels = 0.3 m, then 3 m
    const Line l{RowY(100), std::numbers::pi / 2};
    const LineCandidate wide = TraceLine(img.Transposed(), kFrame, Family::kAlongX, l, {5.0, 0.5});
    EXPECT_TRUE(wide.accepted);
    EXPECT_NEAR(wide.segment_length_m, 126 * kC, 1e-9);
    const LineCandidate narrow =
        TraceLine(img.Transposed(), kFrame, Family::kAlongX, l, {5.0, 0.25});
    EXPECT_FALSE(narrow.accepted);
    EXPECT_NEAR(narrow.segment_length_m, 60 * kC, 1e-9);
}

// A line across a narrow hatch (2.9 m) that touches the two long walls only at its ends, with a
// cargo heap between: with the gap bounded it is no edge, even though its end points are 2.9 m
// apart and the minimum length is 2 m.
TEST(TraceLine, LineAcrossANarrowHatchThroughAHeapIsNoEdge) {
    BitImage img(200, 200);
    for (uint32_t m = 0; m < 200; ++m) {  // the long walls along x, 3 pixels wide after blur
        for (uint32_t n : {60U, 61U, 62U, 118U, 119U, 120U}) {
            img.Set(static_cast<std::size_t>(m) * 200 + n);
        }
    }
    SetCol(img, 80, 85, 95);  // a steep heap flank in the middle
    const Line across{ColX(80), 0.0};
    const LineCandidate c = TraceLine(img, kFrame, Family::kAlongY, across, {2.0, 0.5});
    EXPECT_FALSE(c.accepted) << c.segment_length_m;
    // A real short wall (a rail car's end) over the full width is accepted.
    SetCol(img, 30, 60, 120);
    const LineCandidate end_wall =
        TraceLine(img, kFrame, Family::kAlongY, {ColX(30), 0.0}, {2.0, 0.5});
    EXPECT_TRUE(end_wall.accepted);
    EXPECT_NEAR(end_wall.segment_length_m, 61 * kC, 1e-9);
}

TEST(TraceLine, FollowsAYawedLineAndReportsItsTrueLength) {
    BitImage img(200, 200);
    const double yaw = 2.0 * std::numbers::pi / 180.0;
    for (uint32_t m = 20; m < 180; ++m) {  // y = 1 + x tan(yaw)
        const double y = 1.0 + ColX(m) * std::tan(yaw);
        img.Set(static_cast<std::size_t>(m) * 200 +
                static_cast<uint32_t>(std::floor((y - kFrame.origin_y_m) / kC)));
    }
    const Line l{1.0 * std::cos(yaw), std::numbers::pi / 2 + yaw};
    const LineCandidate c = TraceLine(img.Transposed(), kFrame, Family::kAlongX, l, {5.0, 0.1});
    EXPECT_TRUE(c.accepted);
    EXPECT_NEAR(c.segment_length_m, 160 * kC / std::cos(yaw), 1e-9);
}

TEST(TraceLine, EmptyImage) {
    const BitImage img(200, 200);
    const LineCandidate c = TraceLine(img.Transposed(), kFrame, Family::kAlongX,
                                      {0.0, std::numbers::pi / 2}, {5.0, 0.5});
    EXPECT_FALSE(c.accepted);
    EXPECT_EQ(c.segment_hits, 0U);
}

// The word-at-a-time tracer against the definition, one step at a time, on random images.
TEST(TraceLine, MatchesAStepByStepWalkOnRandomImages) {
    std::mt19937 rng(2024);
    std::uniform_real_distribution<double> unit(0.0, 1.0);
    for (int trial = 0; trial < 300; ++trial) {
        const uint32_t across = 50 + static_cast<uint32_t>(unit(rng) * 150);
        const uint32_t walk = 50 + static_cast<uint32_t>(unit(rng) * 250);
        BitImage img(across, walk);  // across-major
        const double density = unit(rng) * 0.5;
        for (std::size_t i = 0; i < static_cast<std::size_t>(across) * walk; ++i) {
            if (unit(rng) < density) {
                img.Set(i);
            }
        }
        const Family fam = unit(rng) < 0.5 ? Family::kAlongX : Family::kAlongY;
        const double dtheta = (unit(rng) - 0.5) * 0.17;
        const double theta = (fam == Family::kAlongX ? std::numbers::pi / 2 : 0.0) + dtheta;
        const double rho = kFrame.origin_x_m + unit(rng) * across * kC;
        const SegmentCheck check{1.0, unit(rng) * 0.3};
        const LineCandidate c = TraceLine(img, kFrame, fam, {rho, theta}, check);

        // Reference: every step, the two pixels bracketing the line, gaps ≤ max_gap.
        const bool ax = fam == Family::kAlongX;
        const double denom = ax ? std::sin(theta) : std::cos(theta);
        const double coef = ax ? std::cos(theta) : std::sin(theta);
        const double wo = ax ? kFrame.origin_x_m : kFrame.origin_y_m;
        const double ao = ax ? kFrame.origin_y_m : kFrame.origin_x_m;
        const double af0 = ((rho - (wo + 0.5 * kC) * coef) / denom - ao) / kC - 0.5;
        const double daf = -coef / denom;
        const auto gap = static_cast<uint32_t>(std::floor(check.max_gap_m / kC + 1e-9));
        bool open = false;
        uint32_t first = 0, last = 0, best = 0;
        for (uint32_t i = 0; i < walk; ++i) {
            const auto lo = static_cast<int64_t>(std::floor(af0 + i * daf));
            bool hit = false;
            for (int64_t r = lo; r <= lo + 1; ++r) {
                hit = hit || (r >= 0 && r < across && img.Test(static_cast<uint32_t>(r), i));
            }
            if (!hit) {
                continue;
            }
            if (!open || i - last - 1 > gap) {
                open = true;
                first = i;
            }
            last = i;
            best = std::max(best, last - first + 1);
        }
        ASSERT_NEAR(c.segment_length_m, best * kC / std::abs(denom), 1e-9) << "trial " << trial;
    }
}

TEST(SelectNearest, NearestOnEachSidePerEquationSeven) {
    std::vector<LineCandidate> cands;
    auto add = [&](Family f, double rho, bool accepted) {
        LineCandidate c;
        c.family = f;
        c.line.rho_m = rho;
        c.accepted = accepted;
        cands.push_back(c);
    };
    add(Family::kAlongX, -7.0, true);
    add(Family::kAlongX, -5.4, true);   // nearest negative
    add(Family::kAlongX, -5.3, false);  // nearer but rejected
    add(Family::kAlongX, 9.9, true);    // nearest positive
    add(Family::kAlongX, 10.0, true);
    add(Family::kAlongY, 1.0, true);  // other family
    const NearestPair p = SelectNearest(cands, Family::kAlongX);
    ASSERT_TRUE(p.negative && p.positive);
    EXPECT_EQ(*p.negative, 1U);
    EXPECT_EQ(*p.positive, 3U);
    const NearestPair q = SelectNearest(cands, Family::kAlongY);
    EXPECT_FALSE(q.negative);
    EXPECT_EQ(*q.positive, 5U);
    EXPECT_FALSE(SelectNearest({}, Family::kAlongX).negative);
}

TEST(Intersect, HandComputed) {
    // x = 3 (θ = 0, ρ = 3) and y = −2 (θ = 90°, ρ = −2) meet at (3, −2).
    const auto p = Intersect({3.0, 0.0}, {-2.0, std::numbers::pi / 2});
    ASSERT_TRUE(p);
    EXPECT_NEAR(p->x(), 3.0, 1e-12);
    EXPECT_NEAR(p->y(), -2.0, 1e-12);
    EXPECT_FALSE(Intersect({1.0, 0.1}, {2.0, 0.1}));
}

std::array<Edge, 4> Box(double x0, double x1, double y0, double y1) {
    std::array<Edge, 4> e;
    e[0] = {true, {x0, 0.0}, 0, 0};
    e[1] = {true, {x1, 0.0}, 0, 0};
    e[2] = {true, {y0, std::numbers::pi / 2}, 0, 0};
    e[3] = {true, {y1, std::numbers::pi / 2}, 0, 0};
    return e;
}

TEST(CornersFromEdges, OrderedFromNearestThenIncreasingAngle) {
    // Distances to the origin: (−5,−3) 5.83 is nearest; about the centre (2.5, 2.5) the polar
    // angles are −143.7°, −36.3°, 36.3°, 143.7° for (−5,−3), (10,−3), (10,8), (−5,8).
    const auto c = CornersFromEdges(Box(-5, 10, -3, 8));
    ASSERT_TRUE(c);
    EXPECT_TRUE((*c)[0].p_m.isApprox(Eigen::Vector2d(-5, -3), 1e-12));
    EXPECT_TRUE((*c)[1].p_m.isApprox(Eigen::Vector2d(10, -3), 1e-12));
    EXPECT_TRUE((*c)[2].p_m.isApprox(Eigen::Vector2d(10, 8), 1e-12));
    EXPECT_TRUE((*c)[3].p_m.isApprox(Eigen::Vector2d(-5, 8), 1e-12));
    EXPECT_EQ((*c)[0].a, Side::kXMin);
    EXPECT_EQ((*c)[0].b, Side::kYMin);
    // Nearest is (3, 2): the sequence starts there and wraps.
    const auto d = CornersFromEdges(Box(-12, 3, -9, 2));
    ASSERT_TRUE(d);
    EXPECT_NEAR((*d)[0].p_m.x(), 3, 1e-12);
    EXPECT_NEAR((*d)[0].p_m.y(), 2, 1e-12);
    EXPECT_NEAR((*d)[1].p_m.x(), -12, 1e-12);
    EXPECT_NEAR((*d)[2].p_m.y(), -9, 1e-12);
    EXPECT_EQ((*d)[3].a, Side::kXMax);
    EXPECT_EQ((*d)[3].b, Side::kYMin);
}

TEST(CornersFromEdges, SwappedSidesAreDegenerate) {
    EXPECT_FALSE(CornersFromEdges(Box(10, -5, -3, 8)));
}

// A 17 × 3 m outline turned by 3.4° (seed 12's scene 16): the box around its corners is
// 17·cos + 3·sin = 17.15 m by 17·sin + 3·cos = 4.00 m; its sides are 17 and 3 m.
TEST(OutlineSize, IsTheSidesNotTheBoxAroundTheCorners) {
    const double psi = 3.4 * std::numbers::pi / 180.0;
    const Eigen::Vector2d centre(-1.3, 0.4);
    std::array<Edge, 4> edges;
    auto wall = [&](Side s, double theta, double offset) {
        const double rho = centre.x() * std::cos(theta) + centre.y() * std::sin(theta) + offset;
        edges[static_cast<std::size_t>(s)] = {true, {rho, theta}, 0U, 0.0};
    };
    wall(Side::kXMin, psi, -8.5);
    wall(Side::kXMax, psi, 8.5);
    wall(Side::kYMin, psi + std::numbers::pi / 2, -1.5);
    wall(Side::kYMax, psi + std::numbers::pi / 2, 1.5);
    const auto c = CornersFromEdges(edges);
    ASSERT_TRUE(c);
    const Eigen::Vector2d size = OutlineSize(*c);
    EXPECT_NEAR(size.x(), 17.0, 1e-9);
    EXPECT_NEAR(size.y(), 3.0, 1e-9);
    Eigen::Vector2d lo = (*c)[0].p_m, hi = lo;
    for (const Corner& k : *c) {
        lo = lo.cwiseMin(k.p_m);
        hi = hi.cwiseMax(k.p_m);
    }
    EXPECT_NEAR((hi - lo).y(), 17.0 * std::sin(psi) + 3.0 * std::cos(psi), 1e-9);
}

}  // namespace
}  // namespace hatch
