// The shared strict YAML rules (strict_yaml.cpp) on single values and whole documents: what each
// conversion accepts and reads, what it refuses where yaml-cpp's own `as<T>()` would accept, and
// the reason it gives (the readers above it add the file, key path and line).
#include "strict_yaml.hpp"

#include <gtest/gtest.h>

#include <cstdint>
#include <functional>
#include <limits>
#include <string>

namespace hatch::yaml {
namespace {

/// The value of `v:` in a one-line document, as the parser marks and tags it.
YAML::Node Value(const std::string& text) {
    return YAML::Load("v: " + text)["v"];
}

/// The reason of the ValueError `f` throws, or "" when it throws none.
std::string ReasonOf(const std::function<void()>& f) {
    try {
        f();
    } catch (const ValueError& e) {
        return e.what();
    }
    return "";
}

TEST(StrictYaml, TextIsAnySingleValueAsWritten) {
    EXPECT_EQ(Text(Value("hello world")), "hello world");
    EXPECT_EQ(Text(Value("'007'")), "007");  // quoted or not, text keeps every character
    EXPECT_EQ(Text(Value("007")), "007");
    EXPECT_EQ(Text(Value("\"a: b\"")), "a: b");
    EXPECT_EQ(Text(Value("yes")), "yes");
    EXPECT_EQ(ReasonOf([] { Text(Value("[a, b]")); }),
              "expected a single value, got a list or mapping");
    EXPECT_EQ(ReasonOf([] { Text(Value("{a: 1}")); }),
              "expected a single value, got a list or mapping");
    EXPECT_EQ(ReasonOf([] { Text(Value("~")); }), "expected a single value, got none");
    EXPECT_EQ(ReasonOf([] { Text(Value("")); }), "expected a single value, got none");
}

TEST(StrictYaml, NumbersAreFinitePlainDecimals) {
    EXPECT_DOUBLE_EQ(Number(Value("-12.5")), -12.5);
    EXPECT_DOUBLE_EQ(Number(Value("1e-3")), 0.001);
    EXPECT_DOUBLE_EQ(Number(Value("1.6E9")), 1.6e9);
    EXPECT_DOUBLE_EQ(Number(Value("42")), 42.0);
    EXPECT_DOUBLE_EQ(Number(Value("020.5")), 20.5);  // decimal to every reader: no octal floats
    for (const char* text : {"abc", "12m", "nan", ".nan", "inf", ".inf", "-.inf", "+5", "1_000",
                             "0x10", "1e999", "true"}) {
        SCOPED_TRACE(text);
        EXPECT_EQ(ReasonOf([&] { Number(Value(text)); }),
                  std::string("expected a number, got '") + text + "'");
    }
    EXPECT_EQ(ReasonOf([] { Number(Value("[1]")); }),
              "expected a single value, got a list or mapping");
}

// A quoted value is text (YAML's core schema), and a tag is a type these rules do not read:
// neither is a number, an integer or a boolean, whatever its characters.
TEST(StrictYaml, QuotedAndTaggedValuesAreNotNumbersOrBooleans) {
    EXPECT_EQ(ReasonOf([] { Number(Value("'20'")); }),
              "expected a number, got the quoted text '20'");
    EXPECT_EQ(ReasonOf([] { Number(Value("\"20\"")); }),
              "expected a number, got the quoted text '20'");
    EXPECT_EQ(ReasonOf([] { Integer(Value("'20'"), 0, 100); }),
              "expected an integer, got the quoted text '20'");
    EXPECT_EQ(ReasonOf([] { Unsigned64(Value("'20'")); }),
              "expected a non-negative integer, got the quoted text '20'");
    EXPECT_EQ(ReasonOf([] { Bool(Value("'true'")); }),
              "expected true or false, got the quoted text 'true'");
    EXPECT_EQ(ReasonOf([] { Number(Value("!!str 20")); }),
              "expected a number, got '20' tagged tag:yaml.org,2002:str");
    EXPECT_EQ(ReasonOf([] { Integer(Value("!!int 20"), 0, 100); }),
              "expected an integer, got '20' tagged tag:yaml.org,2002:int");
    // A node built in code has no tag at all: its value is read as plain.
    EXPECT_DOUBLE_EQ(Number(YAML::Node(2.5)), 2.5);
    EXPECT_EQ(Integer(YAML::Node(7), 0, 10), 7);
    EXPECT_TRUE(Bool(YAML::Node(true)));
}

TEST(StrictYaml, IntegersAreDecimalOrHexInTheirRange) {
    EXPECT_EQ(Integer(Value("-42"), -100, 100), -42);
    EXPECT_EQ(Integer(Value("0"), -1, 1), 0);
    EXPECT_EQ(Integer(Value("-0"), -1, 1), 0);
    EXPECT_EQ(Integer(Value("0x04"), 0, 255), 4);
    EXPECT_EQ(Integer(Value("0XfF"), 0, 255), 255);
    EXPECT_EQ(Integer(Value("-0x10"), -100, 100), -16);
    constexpr long long kMin = std::numeric_limits<long long>::min();
    constexpr long long kMax = std::numeric_limits<long long>::max();
    EXPECT_EQ(Integer(Value("-9223372036854775808"), kMin, kMax), kMin);
    EXPECT_EQ(Integer(Value("9223372036854775807"), kMin, kMax), kMax);
    // The bounds are inclusive; past them, and past 64 bits, the value is out of range.
    EXPECT_EQ(Integer(Value("10"), 0, 10), 10);
    EXPECT_EQ(ReasonOf([] { Integer(Value("11"), 0, 10); }), "out of range [0, 10]: 11");
    EXPECT_EQ(ReasonOf([] { Integer(Value("-1"), 0, 10); }), "out of range [0, 10]: -1");
    EXPECT_EQ(ReasonOf([&] { Integer(Value("9223372036854775808"), kMin, kMax); }),
              "out of range [-9223372036854775808, 9223372036854775807]: 9223372036854775808");
    EXPECT_EQ(ReasonOf([&] { Integer(Value("-9223372036854775809"), kMin, kMax); }),
              "out of range [-9223372036854775808, 9223372036854775807]: -9223372036854775809");
    EXPECT_EQ(ReasonOf([] { Integer(Value("99999999999999999999"), 0, 10); }),
              "out of range [0, 10]: 99999999999999999999");
    for (const char* text : {"1.5", "1e3", "true", "+5", "0x", "--5", "0x-5", "5 m", "0o17"}) {
        SCOPED_TRACE(text);
        EXPECT_EQ(ReasonOf([&] { Integer(Value(text), -100, 100); }),
                  std::string("expected an integer, got '") + text + "'");
    }
}

// yaml-cpp reads 010 as octal 8, a YAML 1.2 reader as 10: neither meaning is safe to pick.
TEST(StrictYaml, DecimalIntegersWithALeadingZeroAreRefused) {
    for (const char* text : {"010", "-010", "00", "007"}) {
        SCOPED_TRACE(text);
        EXPECT_EQ(ReasonOf([&] { Integer(Value(text), -100, 100); }),
                  std::string("expected an integer, got '") + text +
                      "': a leading zero is octal to some YAML readers and decimal to others; "
                      "write the number without it");
    }
    EXPECT_EQ(ReasonOf([] { Unsigned64(Value("010")); }),
              "expected a non-negative integer, got '010': a leading zero is octal to some YAML "
              "readers and decimal to others; write the number without it");
    EXPECT_EQ(Integer(Value("0x010"), 0, 100), 16);  // hex says its base
}

TEST(StrictYaml, Unsigned64TakesTheWholeRangeAndNoSign) {
    EXPECT_EQ(Unsigned64(Value("0")), 0U);
    EXPECT_EQ(Unsigned64(Value("0x10")), 16U);
    EXPECT_EQ(Unsigned64(Value("18446744073709551615")), std::numeric_limits<std::uint64_t>::max());
    EXPECT_EQ(Unsigned64(Value("0xFFFFFFFFFFFFFFFF")), std::numeric_limits<std::uint64_t>::max());
    for (const char* text : {"18446744073709551616", "-3", "-0", "1.5", "abc"}) {
        SCOPED_TRACE(text);
        EXPECT_EQ(ReasonOf([&] { Unsigned64(Value(text)); }),
                  std::string("expected a non-negative integer, got '") + text + "'");
    }
}

TEST(StrictYaml, BooleansAreTheTwoWordsOnly) {
    EXPECT_TRUE(Bool(Value("true")));
    EXPECT_FALSE(Bool(Value("false")));
    // Each of these is a boolean to yaml-cpp's as<bool>().
    for (const char* text : {"yes", "no", "on", "off", "y", "n", "True", "FALSE", "Yes"}) {
        SCOPED_TRACE(text);
        EXPECT_EQ(ReasonOf([&] { Bool(Value(text)); }),
                  std::string("expected true or false, got '") + text + "'");
    }
    EXPECT_EQ(ReasonOf([] { Bool(Value("1")); }), "expected true or false, got '1'");
    EXPECT_EQ(ReasonOf([] { Bool(Value("[true]")); }),
              "expected a single value, got a list or mapping");
}

TEST(StrictYaml, LinesCountFromOne) {
    const YAML::Node doc = YAML::Load("a: 1\nb:\n  c: 2\n");
    EXPECT_EQ(LineOf(doc["a"]), 1);
    EXPECT_EQ(LineOf(doc["b"]["c"]), 3);
    EXPECT_EQ(LineOf(YAML::Node(5)), 0);  // built in code: no line
}

TEST(StrictYaml, DuplicateKeysAreFoundInEveryMappingWithBothLines) {
    const auto duplicate_of = [](const std::string& text) -> std::string {
        try {
            RejectDuplicateKeys(YAML::Load(text));
        } catch (const DuplicateKeyError& e) {
            return e.path() + " " + std::to_string(e.line()) + " " + std::to_string(e.first_line());
        }
        return "";
    };
    EXPECT_EQ(duplicate_of("a: 1\nb: 2\na: 3\n"), "a 3 1");
    EXPECT_EQ(duplicate_of("server:\n  port: 1\n  host: a\n  port: 2\n"), "server.port 4 2");
    EXPECT_EQ(duplicate_of("zones:\n  - name: a\n  - name: b\n    name: c\n"), "zones[1].name 4 3");
    EXPECT_EQ(duplicate_of("a: [{x: 1}, [{y: 1, y: 2}]]\n"), "a[1][0].y 1 1");
    // A whole section twice: the first duplicate in document order is the one named.
    EXPECT_EQ(duplicate_of("s:\n  k: 1\n  k: 2\ns: {}\n"), "s.k 3 2");
    try {
        RejectDuplicateKeys(YAML::Load("server:\n  port: 1\n  port: 2\n"));
        ADD_FAILURE() << "no error";
    } catch (const DuplicateKeyError& e) {
        EXPECT_STREQ(e.what(),
                     "duplicate key 'server.port' at line 3 (first at line 2): YAML keeps only one "
                     "of them; merge the two");
    }
    // The same key in two mappings, or in two items of a list, is no duplicate; nor is a scalar
    // or an empty document.
    EXPECT_EQ(duplicate_of("a:\n  port: 1\nb:\n  port: 2\nzones: [{name: a}, {name: b}]\n"), "");
    EXPECT_EQ(duplicate_of("just text"), "");
    EXPECT_EQ(duplicate_of(""), "");
}

TEST(MapKeys, TheKeysNobodyTookAreLeftInDocumentOrderWithTheirLines) {
    const YAML::Node doc = YAML::Load("port: 1\nhots: a\nempty:\nhost: b\nextra: 2\n");
    MapKeys config(doc, MapKeys::Empty::kAbsent);
    EXPECT_EQ(config.Take("port").as<int>(), 1);
    EXPECT_FALSE(config.Take("empty")) << "the config's reader takes an empty value as absent";
    EXPECT_FALSE(config.Take("missing"));
    EXPECT_EQ(config.Take("host").Scalar(), "b");
    std::optional<YAML::Node> left = config.FirstUnread();
    ASSERT_TRUE(left.has_value());
    EXPECT_EQ(left->Scalar(), "hots");  // the misspelt key, before `extra`
    EXPECT_EQ(LineOf(*left), 2);
    (void)config.Take("hots");
    left = config.FirstUnread();
    ASSERT_TRUE(left.has_value());
    EXPECT_EQ(left->Scalar(), "extra");
    (void)config.Take("extra");
    EXPECT_FALSE(config.FirstUnread().has_value());

    // A scene's reader gets the empty value as it is, for the value's rule to refuse.
    MapKeys scene(doc, MapKeys::Empty::kValue);
    const YAML::Node empty = scene.Take("empty");
    ASSERT_TRUE(empty.IsDefined());
    EXPECT_TRUE(empty.IsNull());
    EXPECT_THROW((void)Number(empty), ValueError);
}

TEST(MapKeys, AnAbsentOrEmptySectionHasNoKeysAndAListIsNoMap) {
    for (const YAML::Node& n : {YAML::Node(), YAML::Load("~"), YAML::Load("a: ")["a"]}) {
        MapKeys keys(n, MapKeys::Empty::kValue);
        EXPECT_TRUE(keys.IsMapOrNone());
        EXPECT_FALSE(keys.Take("port"));
        EXPECT_FALSE(keys.FirstUnread().has_value());
    }
    MapKeys list(YAML::Load("[1, 2]"), MapKeys::Empty::kAbsent);
    EXPECT_FALSE(list.IsMapOrNone());
    EXPECT_FALSE(list.Take("port"));
    EXPECT_FALSE(list.FirstUnread().has_value());
}

}  // namespace
}  // namespace hatch::yaml
