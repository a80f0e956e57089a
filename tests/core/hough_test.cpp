#include "hatch/hough.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <random>
#include <utility>
#include <vector>

namespace hatch {
namespace {

HoughConfig AlongX() {
    HoughConfig c;
    c.theta_center_rad = std::numbers::pi / 2;
    c.half_range_rad = 0.0873;
    c.theta_step_rad = 0.002;
    c.rho_step_m = 0.05;
    c.rho_min_m = -10;
    c.rho_max_m = 10;
    c.candidate_votes = 50;
    return c;
}

TEST(Hough, WindowIsOpenAndContainsTheAxis) {
    const HoughAccumulator h(AlongX());
    EXPECT_EQ(h.theta_bins() % 2, 1U);
    const uint32_t mid = h.theta_bins() / 2;
    EXPECT_DOUBLE_EQ(h.Theta(mid), std::numbers::pi / 2);
    EXPECT_GT(h.Theta(0), std::numbers::pi / 2 - 0.0873);
    EXPECT_LT(h.Theta(h.theta_bins() - 1), std::numbers::pi / 2 + 0.0873);
    // …and is as wide as it can be: one more bin would leave it.
    EXPECT_LE(h.Theta(0) - 0.002, std::numbers::pi / 2 - 0.0873 + 1e-12);
}

TEST(Hough, OnePixelVotesOncePerThetaAtEquationTwo) {
    HoughAccumulator h(AlongX());
    h.Vote(3.0F, 2.0F);
    EXPECT_EQ(h.total_votes(), h.theta_bins());
    for (uint32_t k = 0; k < h.theta_bins(); ++k) {
        const double rho = 3.0 * std::cos(h.Theta(k)) + 2.0 * std::sin(h.Theta(k));
        const auto r = static_cast<uint32_t>(std::lround((rho + 10.0) / 0.05));
        EXPECT_EQ(h.Votes(k, r), 1U) << k;
    }
}

TEST(Hough, LineOfPixelsPeaksAtItsRhoTheta) {
    HoughAccumulator h(AlongX());
    // 200 pixels on y = 2.0 + x·tan(1°): θ = 90° + 1°, ρ = 2.0·cos(1°).
    const double a = std::numbers::pi / 180.0;
    for (int i = 0; i < 200; ++i) {
        const double x = -5.0 + 0.05 * i;
        h.Vote(static_cast<float>(x), static_cast<float>(2.0 + x * std::tan(a)));
    }
    const auto peaks = h.FindPeaks(3, 1, 10);
    ASSERT_FALSE(peaks.empty());
    EXPECT_NEAR(peaks[0].theta_rad, std::numbers::pi / 2 + a, 0.002);
    EXPECT_NEAR(peaks[0].rho_m, 2.0 * std::cos(a), 0.05);
    EXPECT_GE(peaks[0].votes, 150U);
    EXPECT_GT(h.candidate_count(), 0U);
}

TEST(Hough, TwoParallelLinesGiveTwoPeaksAndClearForgetsThem) {
    HoughAccumulator h(AlongX());
    for (int i = 0; i < 200; ++i) {
        const auto x = static_cast<float>(-5.0 + 0.05 * i);
        h.Vote(x, -4.0F);
        h.Vote(x, 6.0F);
    }
    const auto peaks = h.FindPeaks(3, 1, 10);
    ASSERT_GE(peaks.size(), 2U);
    EXPECT_NEAR(std::min(peaks[0].rho_m, peaks[1].rho_m), -4.0, 0.051);
    EXPECT_NEAR(std::max(peaks[0].rho_m, peaks[1].rho_m), 6.0, 0.051);
    h.Clear();
    EXPECT_TRUE(h.FindPeaks(3, 1, 10).empty());
    EXPECT_EQ(h.total_votes(), 0U);
}

TEST(Hough, NoVotesNoPeaks) {
    const HoughAccumulator h(AlongX());
    EXPECT_TRUE(h.FindPeaks(3, 1, 10).empty());
}

// With a window only the candidates inside it are peaks; a stronger line outside is
// neither returned nor allowed to take a place among max_peaks.
TEST(Hough, AWindowKeepsOnlyThePeaksInsideIt) {
    HoughAccumulator h(AlongX());
    for (int i = 0; i < 200; ++i) {  // strong: y = 2.0, 200 pixels
        h.Vote(static_cast<float>(-5.0 + 0.05 * i), 2.0F);
    }
    for (int i = 0; i < 120; ++i) {  // weaker: y = −3.0, 120 pixels
        h.Vote(static_cast<float>(-3.0 + 0.05 * i), -3.0F);
    }
    const uint32_t mid = h.theta_bins() / 2;
    const auto r_of = [](double rho) {
        return static_cast<uint32_t>(std::lround((rho + 10.0) / 0.05));
    };
    const auto all = h.FindPeaks(3, 1, 1);
    ASSERT_EQ(all.size(), 1U);
    EXPECT_NEAR(all[0].rho_m, 2.0, 1e-9);  // without a window the strong line takes the one place
    const HoughCellWindow box{mid - 5, mid + 5, r_of(-3.0) - 6, r_of(-3.0) + 6};
    const auto in = h.FindPeaks(3, 1, 1, {&box, 1});
    ASSERT_EQ(in.size(), 1U);
    EXPECT_NEAR(in[0].rho_m, -3.0, 1e-9);
    EXPECT_EQ(in[0].votes, 120U);
    EXPECT_GE(in[0].theta_index, mid - 5);  // a 6 m line is only known to c / 6 m in θ
    EXPECT_NEAR(in[0].theta_rad, std::numbers::pi / 2, 0.003);
    // A box holding neither line gives no peaks.
    const HoughCellWindow empty{mid - 5, mid + 5, r_of(0.0) - 6, r_of(0.0) + 6};
    EXPECT_TRUE(h.FindPeaks(3, 1, 8, {&empty, 1}).empty());
}

// A short line collects the same votes over many θ bins: its peak is the plateau's lowest cell,
// at the plateau's middle in θ. A box is judged on that middle, so it keeps the peak when the
// lowest cell lies below its θ range, and not when the middle does.
TEST(Hough, AWindowJudgesAShortLineByTheMiddleOfItsPlateau) {
    HoughConfig c = AlongX();
    c.candidate_votes = 5;
    HoughAccumulator h(c);
    for (int i = 0; i < 8; ++i) {  // 0.4 m along y = 1.0: the same 8 votes over many θ bins
        h.Vote(static_cast<float>(0.05 * i), 1.0F);
    }
    const auto all = h.FindPeaks(3, 1, 10);
    ASSERT_EQ(all.size(), 1U);
    const uint32_t lo = all[0].theta_index;
    const auto k_mid = static_cast<uint32_t>(
        std::lround((all[0].theta_rad - h.Theta(0)) / c.theta_step_rad - 1e-9));
    ASSERT_GT(k_mid, lo + 4U) << "the plateau spans many bins";
    const uint32_t r = all[0].rho_index;
    const HoughCellWindow holds_middle{k_mid, k_mid + 2, r, r};
    const auto in = h.FindPeaks(3, 1, 10, {&holds_middle, 1});
    ASSERT_EQ(in.size(), 1U);
    EXPECT_EQ(in[0].theta_index, lo);
    const HoughCellWindow past_middle{k_mid + 1, k_mid + 3, r, r};
    EXPECT_TRUE(h.FindPeaks(3, 1, 10, {&past_middle, 1}).empty());
}

// Windowed peaks are exactly the unwindowed ones whose cell (ρ bin, plateau middle in θ) lies in
// a box, over many short and long lines and boxes (the quick test before a cell's maxima test
// must never drop one of them).
TEST(Hough, WindowedPeaksAreTheWholeSearchsPeaksInsideTheBoxes) {
    HoughConfig c = AlongX();
    c.candidate_votes = 4;
    HoughAccumulator h(c);
    std::mt19937 rng(20261225);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    for (int line = 0; line < 40; ++line) {
        const double theta = c.theta_center_rad + (u(rng) - 0.5) * 0.15;
        const double rho = -8.0 + 16.0 * u(rng);
        const double length = 0.3 + 6.0 * u(rng) * u(rng);
        const double x0 = -8.0 + 10.0 * u(rng);
        for (double s = 0.0; s < length; s += 0.05) {
            const double x = x0 + s;
            const double y = (rho - x * std::cos(theta)) / std::sin(theta);
            h.Vote(static_cast<float>(x), static_cast<float>(y));
        }
    }
    const auto all = h.FindPeaks(3, 1, 100000);
    ASSERT_GT(all.size(), 40U);
    const auto middle = [&](const HoughPeak& p) {
        return static_cast<uint32_t>(
            std::lround((p.theta_rad - h.Theta(0)) / c.theta_step_rad - 1e-9));
    };
    std::size_t kept_by_some_box = 0;
    for (int trial = 0; trial < 60; ++trial) {
        std::array<HoughCellWindow, 2> boxes{};
        for (HoughCellWindow& b : boxes) {
            const auto t0 = static_cast<uint32_t>(u(rng) * h.theta_bins());
            const auto r0 = static_cast<uint32_t>(u(rng) * h.rho_bins());
            b = {t0, std::min(h.theta_bins() - 1, t0 + static_cast<uint32_t>(u(rng) * 30)), r0,
                 std::min(h.rho_bins() - 1, r0 + static_cast<uint32_t>(u(rng) * 200))};
        }
        std::vector<std::pair<uint32_t, uint32_t>> expected, got;
        for (const HoughPeak& p : all) {
            const uint32_t k = middle(p);
            if (std::any_of(boxes.begin(), boxes.end(), [&](const HoughCellWindow& b) {
                    return p.rho_index >= b.rho_lo && p.rho_index <= b.rho_hi && k >= b.theta_lo &&
                           k <= b.theta_hi;
                })) {
                expected.emplace_back(p.theta_index, p.rho_index);
            }
        }
        for (const HoughPeak& p : h.FindPeaks(3, 1, 100000, boxes)) {
            got.emplace_back(p.theta_index, p.rho_index);
        }
        std::sort(expected.begin(), expected.end());
        std::sort(got.begin(), got.end());
        EXPECT_EQ(got, expected) << "trial " << trial;
        kept_by_some_box += expected.size();
    }
    EXPECT_GT(kept_by_some_box, 20U) << "the boxes held peaks";
}

}  // namespace
}  // namespace hatch
