#include "hatch/bit_grid.hpp"

#include <gtest/gtest.h>

#include <random>
#include <vector>

namespace hatch {
namespace {

std::vector<uint64_t> Pack(const std::vector<int>& bits) {
    std::vector<uint64_t> w((bits.size() + 63) / 64, 0);
    for (std::size_t i = 0; i < bits.size(); ++i) {
        if (bits[i]) {
            w[i / 64] |= uint64_t{1} << (i % 64);
        }
    }
    return w;
}

// The block containing q, by the definition of §5.2 spelled out cell by cell.
uint32_t ReferenceBlock(const std::vector<int>& v, uint32_t q, uint32_t gap) {
    auto lo = static_cast<int>(q), hi = static_cast<int>(q);
    for (bool grew = true; grew;) {
        grew = false;
        for (int g = 1; g <= static_cast<int>(gap) + 1; ++g) {
            if (lo - g >= 0 && v[static_cast<std::size_t>(lo - g)]) {
                lo -= g;
                grew = true;
                break;
            }
        }
        for (int g = 1; g <= static_cast<int>(gap) + 1; ++g) {
            if (hi + g < static_cast<int>(v.size()) && v[static_cast<std::size_t>(hi + g)]) {
                hi += g;
                grew = true;
                break;
            }
        }
    }
    return static_cast<uint32_t>(hi - lo + 1);
}

// The paper's worked example (§5.2): V = [0,1,1,0,1,0,0,1], one-gap tolerance → l = 4.
TEST(LongestRun, PaperWorkedExample) {
    const std::vector<int> v = {0, 1, 1, 0, 1, 0, 0, 1};
    const auto w = Pack(v);
    EXPECT_EQ(LongestRun(w.data(), 8, 1), 4U);
    EXPECT_EQ(RunThrough(w.data(), 8, 1, 1, 100), 4U);
    EXPECT_EQ(RunThrough(w.data(), 8, 4, 1, 100), 4U);
    EXPECT_EQ(RunThrough(w.data(), 8, 7, 1, 100), 1U);
    // Without gap tolerance the blocks are [1,2], [4], [7].
    EXPECT_EQ(LongestRun(w.data(), 8, 0), 2U);
    // With two the whole vector from index 1 is one block of 7.
    EXPECT_EQ(LongestRun(w.data(), 8, 2), 7U);
}

TEST(RunThrough, CrossesWordBoundariesAndStopsEarly) {
    std::vector<int> v(320, 0);
    for (int i = 60; i <= 70; ++i) {
        v[static_cast<std::size_t>(i)] = 1;
    }
    v[125] = 1;  // 2-cell gap after 122..123
    v[122] = 1;
    v[123] = 1;
    const auto w = Pack(v);
    EXPECT_EQ(RunThrough(w.data(), 320, 64, 0, 1000), 11U);
    EXPECT_EQ(RunThrough(w.data(), 320, 122, 1, 1000), 4U);  // 122..125
    EXPECT_EQ(RunThrough(w.data(), 320, 64, 0, 5), 5U);      // early stop at the threshold
}

TEST(RunThrough, MatchesTheDefinitionOnRandomPillars) {
    std::mt19937 rng(0xC0FFEE);  // fixed seed: the same pillars every run
    std::uniform_int_distribution<uint32_t> size(1, 320), gaps(0, 7);
    std::uniform_real_distribution<double> unit(0.0, 1.0);
    for (int trial = 0; trial < 2000; ++trial) {
        const uint32_t nz = size(rng);
        const double density = unit(rng);
        std::vector<int> v(nz);
        for (auto& b : v) {
            b = unit(rng) < density ? 1 : 0;
        }
        const auto w = Pack(v);
        const uint32_t gap = gaps(rng);
        uint32_t longest = 0;
        for (uint32_t q = 0; q < nz; ++q) {
            if (!v[q]) {
                continue;
            }
            const uint32_t ref = ReferenceBlock(v, q, gap);
            ASSERT_EQ(RunThrough(w.data(), nz, q, gap, 10000), ref) << "trial " << trial;
            longest = std::max(longest, ref);
        }
        ASSERT_EQ(LongestRun(w.data(), nz, gap), longest) << "trial " << trial;
    }
}

TEST(PillarBitGrid, PillarsAreContiguousAndIndependent) {
    PillarBitGrid g(3, 4, 130);
    EXPECT_EQ(g.words_per_pillar(), 3U);
    const std::size_t p = g.PillarIndex(2, 1);
    EXPECT_TRUE(g.TestAndSet(p, 129));
    EXPECT_FALSE(g.TestAndSet(p, 129));
    EXPECT_TRUE(g.Test(p, 129));
    EXPECT_FALSE(g.Test(g.PillarIndex(2, 2), 129));
    EXPECT_EQ(g.Pillar(p)[2], uint64_t{1} << 1);
    g.ClearPillar(p);
    EXPECT_FALSE(g.Test(p, 129));
}

TEST(PillarBitGrid, EmptyGrid) {
    PillarBitGrid g;
    EXPECT_EQ(g.pillar_count(), 0U);
    EXPECT_EQ(PillarBitGrid::BytesFor(0, 0, 0), 0U);
}

TEST(PillarBitGrid, TopCellAndCellsSetAgainstTheCellsThatWereSet) {
    PillarBitGrid g(2, 3, 200);  // 4 words per pillar
    const std::size_t p = g.PillarIndex(1, 2);
    EXPECT_EQ(g.TopCell(p), UINT32_MAX);  // empty: no top
    EXPECT_EQ(g.CellsSet(p), 0U);
    for (const uint32_t q : {199U, 130U, 64U, 71U}) {
        g.TestAndSet(p, q);
    }
    EXPECT_EQ(g.TopCell(p), 64U);  // the first word is empty: the top lies in the second
    EXPECT_EQ(g.CellsSet(p), 4U);
    g.TestAndSet(p, 3U);
    EXPECT_EQ(g.TopCell(p), 3U);
    EXPECT_EQ(g.CellsSet(p), 5U);
    EXPECT_EQ(g.CellsSet(g.PillarIndex(1, 1)), 0U);  // the neighbour is untouched
}

TEST(CountBits, MatchesACountBitByBitOnRandomWords) {
    std::mt19937_64 rng(7);
    for (int trial = 0; trial < 200; ++trial) {
        std::vector<uint64_t> w(static_cast<std::size_t>(trial % 12));
        uint32_t expected = 0;
        for (uint64_t& x : w) {
            x = rng() & rng();  // sparse and dense words both
            for (int b = 0; b < 64; ++b) {
                expected += static_cast<uint32_t>((x >> b) & 1U);
            }
        }
        EXPECT_EQ(CountBits(w.data(), static_cast<uint32_t>(w.size())), expected);
    }
    const std::vector<uint64_t> full(3, ~uint64_t{0});
    EXPECT_EQ(CountBits(full.data(), 3U), 192U);
}

}  // namespace
}  // namespace hatch
