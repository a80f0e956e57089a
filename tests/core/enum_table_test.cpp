#include "hatch/enum_table.hpp"

#include "enum_table_check.hpp"
#include "hatch/estimator.hpp"
#include "hatch/full_hatch.hpp"
#include "hatch/result.hpp"
#include "hatch/track_window.hpp"
#include "hatch/tracker.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest-spi.h>
#include <gtest/gtest.h>

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <string_view>

namespace hatch {
namespace {

enum class Colour : uint8_t { kRed, kGreen, kBlue };
constexpr auto kColourNames = std::to_array<EnumName<Colour>>(
    {{Colour::kRed, "red"}, {Colour::kGreen, "green"}, {Colour::kBlue, "blue"}});

TEST(EnumTable, NameOfEachValue) {
    EXPECT_STREQ(NameOf(kColourNames, Colour::kRed), "red");
    EXPECT_STREQ(NameOf(kColourNames, Colour::kBlue), "blue");
}

TEST(EnumTable, ValueOfEachName) {
    EXPECT_EQ(ValueOf(kColourNames, "green"), Colour::kGreen);
    EXPECT_EQ(ValueOf(kColourNames, std::string("blue")), Colour::kBlue);
}

TEST(EnumTable, UnknownWordsAreNotValues) {
    // Exact words only: no case folding, no prefixes, no trimming.
    EXPECT_EQ(ValueOf(kColourNames, "Red"), std::nullopt);
    EXPECT_EQ(ValueOf(kColourNames, "re"), std::nullopt);
    EXPECT_EQ(ValueOf(kColourNames, "red "), std::nullopt);
    EXPECT_EQ(ValueOf(kColourNames, ""), std::nullopt);
}

TEST(EnumTable, ValueOutsideTheTableGetsTheFallback) {
    const auto stray = static_cast<Colour>(200);
    EXPECT_STREQ(NameOf(kColourNames, stray), "?");
    EXPECT_STREQ(NameOf(kColourNames, stray, "unknown"), "unknown");
}

TEST(EnumTable, LookupsAreConstantExpressions) {
    static_assert(std::string_view(NameOf(kColourNames, Colour::kGreen)) == "green");
    static_assert(ValueOf(kColourNames, "blue") == Colour::kBlue);
    static_assert(!ValueOf(kColourNames, "purple").has_value());
}

TEST(EnumTable, NamesListedInTableOrder) {
    EXPECT_EQ(NamesOf(kColourNames), "red, green, blue");
    EXPECT_EQ(NamesOf(kColourNames, "|"), "red|green|blue");
}

// The failures `check` reports, joined, without failing this test.
std::string FailuresOf(const std::function<void()>& check) {
    ::testing::TestPartResultArray results;
    {
        const ::testing::ScopedFakeTestPartResultReporter intercept(
            ::testing::ScopedFakeTestPartResultReporter::INTERCEPT_ONLY_CURRENT_THREAD, &results);
        check();
    }
    std::string all;
    for (int i = 0; i < results.size(); ++i) {
        all += results.GetTestPartResult(i).message();
        all += "\n";
    }
    return all;
}

TEST(EnumTable, TheCheckCatchesGapsAndDuplicates) {
    // The shared check must fail on a table that misses an enumerator and on one that gives two
    // the same word, or it proves nothing about the real tables.
    constexpr auto missing =
        std::to_array<EnumName<Colour>>({{Colour::kRed, "red"}, {Colour::kBlue, "blue"}});
    constexpr auto twice = std::to_array<EnumName<Colour>>(
        {{Colour::kRed, "red"}, {Colour::kGreen, "red"}, {Colour::kBlue, "blue"}});
    using ::testing::HasSubstr;
    EXPECT_THAT(FailuresOf([&] { test::ExpectCompleteTable(missing, 3); }),
                HasSubstr("enumerator 1 has no word"));
    EXPECT_THAT(FailuresOf([&] { test::ExpectCompleteTable(twice, 3); }),
                HasSubstr("'red' names two enumerators"));
    EXPECT_EQ(FailuresOf([&] { test::ExpectCompleteTable(kColourNames, 3); }), "");
}

// Core enums have no count enumerator: the counts below are their enumerators, by hand.
TEST(EnumTable, CoreTablesAreComplete) {
    test::ExpectCompleteTable(kSideNames, 4);
    test::ExpectCompleteTable(kWallTierNames, 2);
    test::ExpectCompleteTable(kEdgeMethodNames, 2);
    test::ExpectCompleteTable(kRefineStatusNames, 5);
    test::ExpectCompleteTable(kAcceptanceNames, 4);
    test::ExpectCompleteTable(kTrackStatusNames, 4);
    test::ExpectCompleteTable(kEdgeUseNames, 3);
    test::ExpectCompleteTable(kWallSourceNames, 4);
    test::ExpectCompleteTable(kHoughWindowUseNames, 3);
    test::ExpectCompleteTable(kResultSourceNames, 3);
    test::ExpectCompleteTable(kWallStateNames, 3);
}

TEST(EnumTable, CoreNameFunctionsReadTheTables) {
    EXPECT_STREQ(SideName(Side::kYMax), "y_max");
    EXPECT_STREQ(WallTierName(WallTier::kShallow), "shallow");
    EXPECT_STREQ(EdgeMethodName(EdgeMethod::kRefined), "refined");
    EXPECT_STREQ(RefineStatusName(RefineStatus::kTooFewPixels), "too_few_pixels");
    EXPECT_STREQ(AcceptanceName(Acceptance::kOtherWalls), "other_walls");
    EXPECT_STREQ(TrackStatusName(TrackStatus::kNoTrack), "no_track");
    EXPECT_STREQ(EdgeUseName(EdgeUse::kGated), "gated");
    EXPECT_STREQ(WallSourceName(WallSource::kPartial), "partial");
    EXPECT_STREQ(HoughWindowUseName(HoughWindowUse::kTrackFallback), "track_fallback");
    EXPECT_STREQ(ResultSourceName(ResultSource::kMeasurement), "measurement");
    EXPECT_STREQ(WallStateName(WallState::kCarried), "carried");
    // What the switches these replace returned for a value no enumerator has.
    EXPECT_STREQ(SideName(static_cast<Side>(4)), "?");
    EXPECT_STREQ(WallStateName(static_cast<WallState>(255)), "?");
}

}  // namespace
}  // namespace hatch
