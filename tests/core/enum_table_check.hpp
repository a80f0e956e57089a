// One check for every enum's word table (hatch/enum_table.hpp), used by each room's tests.
#pragma once

#include "hatch/enum_table.hpp"

#include <gtest/gtest.h>

#include <cstddef>
#include <set>
#include <string>
#include <string_view>

namespace hatch::test {

/// `count` is the number of enumerators, numbered 0..count-1 (every enum here is). The table
/// names each exactly once with a word of its own that reads back to it; the first value past
/// them gets the fallback.
template <typename E, std::size_t N>
void ExpectCompleteTable(const EnumTable<E, N>& table, std::size_t count) {
    SCOPED_TRACE(std::string("table starting '") + (N > 0 ? table[0].name : "") + "'");
    EXPECT_EQ(N, count) << "one entry per enumerator";
    std::set<std::string_view> seen;
    for (std::size_t i = 0; i < count; ++i) {
        const E value = static_cast<E>(i);
        const char* name = NameOf(table, value, nullptr);
        ASSERT_NE(name, nullptr) << "enumerator " << i << " has no word";
        EXPECT_FALSE(std::string_view(name).empty()) << "enumerator " << i;
        EXPECT_TRUE(seen.insert(name).second) << "'" << name << "' names two enumerators";
        EXPECT_EQ(ValueOf(table, name), value) << "'" << name << "' does not read back";
    }
    // Fixed underlying types hold every integer of their range, so these casts are defined.
    EXPECT_STREQ(NameOf(table, static_cast<E>(count)), "?");
}

}  // namespace hatch::test
