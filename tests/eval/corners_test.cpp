// hatch-eval's edge-pair matcher (corners.cpp): a corner is the pair of edges that meet there
// (docs/frames.md "Corners"). Every expected value is worked out in the comment beside it.
#include <gtest/gtest.h>

#include <optional>
#include <string>
#include <vector>

#include "hatch/eval/eval.hpp"

namespace hatch::eval {
namespace {

constexpr double kTol = 1e-12;

CornerKey KeyOf(const std::string& name) {
    const auto key = CornerKeyOf(name);
    EXPECT_TRUE(key.has_value()) << name;
    return key.value_or(0U);
}

// An axis-aligned outline with x_min at x0, x_max at x1, y_min at y0 and y_max at y1
// (θ = 0° and 90°, so each corner is a pair of ρ values), listed as truth.json lists them.
std::vector<TruthCorner> Rectangle(double x0, double x1, double y0, double y1) {
    return {{KeyOf("x_min/y_min"), {x0, y0}},
            {KeyOf("x_max/y_min"), {x1, y0}},
            {KeyOf("x_max/y_max"), {x1, y1}},
            {KeyOf("x_min/y_max"), {x0, y1}}};
}

// A 10 × 6 m hatch centred on the P origin.
std::vector<TruthCorner> Truth() {
    return Rectangle(-5.0, 5.0, -3.0, 3.0);
}

TEST(EvalCornersTest, AKeyIsTheEdgePairInEitherOrder) {
    const std::vector<std::string> names = {"x_min/y_min", "x_max/y_min", "x_max/y_max",
                                            "x_min/y_max"};
    for (std::size_t i = 0; i < names.size(); ++i) {
        const std::string swapped =
            names[i].substr(names[i].find('/') + 1) + "/" + names[i].substr(0, names[i].find('/'));
        EXPECT_EQ(KeyOf(names[i]), KeyOf(swapped)) << names[i];
        EXPECT_EQ(CornerName(KeyOf(swapped)), names[i]);  // written x edge first
        for (std::size_t k = 0; k < i; ++k) {
            EXPECT_NE(KeyOf(names[i]), KeyOf(names[k])) << names[i] << " vs " << names[k];
        }
    }
}

TEST(EvalCornersTest, OnlyAnXEdgeWithAYEdgeIsACorner) {
    // Parallel edges never meet; anything else is not an edge name as hatchd writes it.
    for (const char* bad :
         {"x_min/x_max", "y_max/y_min", "x_min/x_min", "x_min", "x_min/", "/y_min",
          "x_min/y_min/x_max", "X_MIN/y_min", "x_min /y_min", "x_min-y_min", ""}) {
        EXPECT_FALSE(CornerKeyOf(bad).has_value()) << "'" << bad << "'";
    }
}

TEST(EvalCornersTest, MatchedByEdgePairWhenC0Flips) {
    // The same outline listed from x_max/y_min on (c0 moved to the next corner): truth corner i
    // is found at index (i + 3) % 4.
    const std::vector<KeyedCorner> found = {{KeyOf("x_max/y_min"), {5.0, -3.0}},
                                            {KeyOf("x_max/y_max"), {5.0, 3.0}},
                                            {KeyOf("y_max/x_min"), {-5.0, 3.0}},
                                            {KeyOf("y_min/x_min"), {-5.0, -3.0}}};
    const auto match = MatchCorners(Truth(), found);
    ASSERT_EQ(match.size(), 4U);
    for (std::size_t i = 0; i < 4; ++i) {
        ASSERT_TRUE(match[i].has_value()) << i;
        EXPECT_EQ(*match[i], (i + 3) % 4) << i;
    }
    for (const auto& e : CornerErrors(Truth(), found)) {
        ASSERT_TRUE(e.has_value());
        EXPECT_NEAR(*e, 0.0, kTol);
    }
}

TEST(EvalCornersTest, TheErrorIsTheDistanceToTheNamesake) {
    // x_max/y_max found at (5.3, 3.4): a 3-4-5 triangle scaled by 0.1, 0.5 m. x_min/y_min found
    // at (−5, −2.9): 0.1 m. The others where truth has them.
    std::vector<KeyedCorner> found = {{KeyOf("x_min/y_min"), {-5.0, -2.9}},
                                      {KeyOf("x_max/y_min"), {5.0, -3.0}},
                                      {KeyOf("x_max/y_max"), {5.3, 3.4}},
                                      {KeyOf("x_min/y_max"), {-5.0, 3.0}}};
    const auto e = CornerErrors(Truth(), found);
    ASSERT_EQ(e.size(), 4U);
    EXPECT_NEAR(e[0].value_or(-1.0), 0.1, kTol);
    EXPECT_NEAR(e[1].value_or(-1.0), 0.0, kTol);
    EXPECT_NEAR(e[2].value_or(-1.0), 0.5, kTol);
    EXPECT_NEAR(e[3].value_or(-1.0), 0.0, kTol);
}

TEST(EvalCornersTest, NeverMatchedByPositionOrIndex) {
    // Three corners found, the fourth slot holding x_min/y_max's point under a name no truth
    // corner has (key 0): x_min/y_max stays unmatched although a found point lies on it, and
    // nothing is matched to the slot by index.
    const std::vector<KeyedCorner> found = {{KeyOf("x_min/y_min"), {-5.0, -3.0}},
                                            {KeyOf("x_max/y_min"), {5.0, -3.0}},
                                            {KeyOf("x_max/y_max"), {5.0, 3.0}},
                                            {0U, {-5.0, 3.0}}};
    const auto match = MatchCorners(Truth(), found);
    EXPECT_FALSE(match[3].has_value());
    EXPECT_FALSE(CornerErrors(Truth(), found)[3].has_value());
    // Two found corners named alike: the first one listed is the match.
    const std::vector<KeyedCorner> twice = {{KeyOf("x_max/y_max"), {5.1, 3.0}},
                                            {KeyOf("x_max/y_max"), {5.0, 3.0}}};
    EXPECT_EQ(MatchCorners(Truth(), twice)[2].value_or(9U), 0U);
    EXPECT_NEAR(CornerErrors(Truth(), twice)[2].value_or(-1.0), 0.1, kTol);
    // Nothing found: every truth corner unmatched; no truth: nothing to report.
    for (const auto& m : MatchCorners(Truth(), {})) {
        EXPECT_FALSE(m.has_value());
    }
    EXPECT_TRUE(CornerErrors({}, found).empty());
}

// A hatch off the P origin, 11.75 × 7.25 m: x_min at x = −3.5, x_max at x = 8.25, y_min at
// y = −1.75, y_max at y = 5.5; its corners (−3.5, −1.75), (8.25, −1.75), (8.25, 5.5), (−3.5, 5.5).
std::vector<TruthCorner> OffCentre() {
    return Rectangle(-3.5, 8.25, -1.75, 5.5);
}

TEST(EvalCornersTest, ARectanglesCornersAreWhereItsEdgesMeet) {
    // The scan put x_max 0.03 m too far out (x = 8.28) and y_max 0.04 m too far in (y = 5.46);
    // x_min and y_min are exact. The corners move with their edges: x_min/y_min 0, x_max/y_min
    // 0.03 (along x), x_min/y_max 0.04 (along y), x_max/y_max √(0.03² + 0.04²) = 0.05. hatchd
    // lists them from x_max/y_max on here, and two names come y edge first.
    const std::vector<KeyedCorner> found = {{KeyOf("y_max/x_max"), {8.28, 5.46}},
                                            {KeyOf("x_min/y_max"), {-3.5, 5.46}},
                                            {KeyOf("x_min/y_min"), {-3.5, -1.75}},
                                            {KeyOf("y_min/x_max"), {8.28, -1.75}}};
    const auto match = MatchCorners(OffCentre(), found);
    const std::size_t where[4] = {2, 3, 0, 1};
    const double error[4] = {0.0, 0.03, 0.05, 0.04};
    const auto e = CornerErrors(OffCentre(), found);
    ASSERT_EQ(e.size(), 4U);
    for (std::size_t i = 0; i < 4; ++i) {
        EXPECT_EQ(match[i].value_or(9U), where[i]) << i;
        EXPECT_NEAR(e[i].value_or(-1.0), error[i], kTol) << i;
    }
    // The errors from a match already made are the same numbers.
    const auto again = CornerErrors(OffCentre(), found, match);
    for (std::size_t i = 0; i < 4; ++i) {
        EXPECT_EQ(again[i], e[i]) << i;
    }
}

TEST(EvalCornersTest, AWallNotSeenLeavesItsTwoCornersUnmatched) {
    // Only x_min's two corners were reported (x_max was not seen): x_min/y_min found 0.02 m
    // inside along x (−3.48), x_min/y_max exact. The two x_max corners have no namesake, so no
    // error: never the distance to the nearest reported point.
    const std::vector<KeyedCorner> found = {{KeyOf("x_min/y_max"), {-3.5, 5.5}},
                                            {KeyOf("x_min/y_min"), {-3.48, -1.75}}};
    const auto match = MatchCorners(OffCentre(), found);
    EXPECT_EQ(match[0].value_or(9U), 1U);
    EXPECT_FALSE(match[1].has_value());
    EXPECT_FALSE(match[2].has_value());
    EXPECT_EQ(match[3].value_or(9U), 0U);
    const auto e = CornerErrors(OffCentre(), found);
    EXPECT_NEAR(e[0].value_or(-1.0), 0.02, kTol);
    EXPECT_FALSE(e[1].has_value());
    EXPECT_FALSE(e[2].has_value());
    EXPECT_NEAR(e[3].value_or(-1.0), 0.0, kTol);
    // A match that names no index, or one past the end of `found`, gives no error either.
    const std::vector<std::optional<std::size_t>> short_match = {0U, 5U};
    const auto partial = CornerErrors(OffCentre(), found, short_match);
    ASSERT_EQ(partial.size(), 4U);
    // The match is taken as given: truth x_min/y_min against found[0], x_min/y_max, 7.25 m away.
    EXPECT_NEAR(partial[0].value_or(-1.0), 7.25, kTol);
    EXPECT_FALSE(partial[1].has_value());
    EXPECT_FALSE(partial[2].has_value());
    EXPECT_FALSE(partial[3].has_value());
}

// A run against another run of the same scene, cycle by cycle: the reference's corners in its
// order, each against its namesake. Cycle 0 moved x_max by 0.03 m (two corners 0.03 m off, the
// others 0); cycle 1 lost its corners (not found); cycle 2 exists only in the reference.
TEST(EvalCornersTest, ARunAgainstAReferenceRunCycleByCycle) {
    const auto cycle = [](bool found, std::vector<KeyedCorner> corners) {
        ResultCycle c;
        c.found = found;
        c.corners = std::move(corners);
        return c;
    };
    const std::vector<ResultCycle> reference = {cycle(true, Rectangle(0, 10, 0, 5)),
                                                cycle(true, Rectangle(0, 10, 0, 5)),
                                                cycle(true, Rectangle(0, 10, 0, 5))};
    std::vector<KeyedCorner> moved = Rectangle(0, 10.03, 0, 5);
    std::swap(moved[0], moved[2]);  // another order, the same corners
    const std::vector<ResultCycle> run = {cycle(true, moved), cycle(false, {})};
    const std::vector<CycleShift> s = CornerShifts(run, reference);
    ASSERT_EQ(s.size(), 3U);
    ASSERT_TRUE(s[0].found && s[0].reference_found);
    ASSERT_TRUE(s[0].max_shift_m.has_value());
    EXPECT_NEAR(*s[0].max_shift_m, 0.03, kTol);
    ASSERT_EQ(s[0].corners.size(), 4U);
    EXPECT_EQ(CornerName(s[0].corners[0].first), "x_min/y_min");  // the reference's order
    EXPECT_NEAR(s[0].corners[0].second.value_or(-1), 0.0, kTol);
    EXPECT_NEAR(s[0].corners[1].second.value_or(-1), 0.03, kTol);  // x_max/y_min
    EXPECT_FALSE(s[1].found);
    EXPECT_TRUE(s[1].reference_found);
    EXPECT_FALSE(s[1].max_shift_m.has_value());
    EXPECT_FALSE(s[1].corners.at(0).second.has_value());
    EXPECT_EQ(s[2].index, 2U);
    EXPECT_FALSE(s[2].found);
    EXPECT_FALSE(s[2].max_shift_m.has_value());
}

}  // namespace
}  // namespace hatch::eval
