// The JSON socket's request parsing (json_request.hpp) on hand-made lines: every refusal with its
// documented code and the request's id, the argument readers, and UTF-8 against RFC 3629's
// examples. The server's own behaviour over TCP is in json_server_test.cpp.
#include "json_request.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <string>

namespace hatch::daemon {
namespace {

using nlohmann::json;

ParsedRequest Parse(std::string_view line, bool allowed = true) {
    const std::optional<std::string_view> text = RequestText(line);
    EXPECT_TRUE(text.has_value()) << line;
    return ParseRequest(text.value_or(""), allowed, 50.0);
}

TEST(JsonRequest, BlankLinesAreKeepAlivesAndCrlfIsFine) {
    EXPECT_FALSE(RequestText(""));
    EXPECT_FALSE(RequestText("  \t "));
    EXPECT_FALSE(RequestText("\r"));
    EXPECT_EQ(RequestText("{\"cmd\":\"status\"}\r").value(), "{\"cmd\":\"status\"}");
    EXPECT_EQ(RequestText(" {} ").value(), " {} ");
}

TEST(JsonRequest, AGoodRequestKeepsItsCmdAndId) {
    ParsedRequest r = Parse(R"({"cmd":"history","id":7,"n":3})");
    ASSERT_TRUE(r.ok) << r.error_message;
    EXPECT_EQ(r.cmd, "history");
    EXPECT_EQ(r.id, 7);
    EXPECT_EQ(r.request["n"], 3);
    r = Parse(R"({"cmd":"status","id":"plc-1"})");
    ASSERT_TRUE(r.ok);
    EXPECT_EQ(r.id, "plc-1");
    r = Parse(R"({"cmd":"status"})");
    ASSERT_TRUE(r.ok);
    EXPECT_TRUE(r.id.is_null());
}

TEST(JsonRequest, RefusalsCarryTheirCodeAndTheIdWhenThereIsOne) {
    struct Case {
        std::string line, code;
        json id;
    };
    const Case cases[] = {
        {"not json", "bad_json", nullptr},
        {R"({"cmd":"status")", "bad_json", nullptr},
        {"[1,2]", "bad_request", nullptr},
        {R"("status")", "bad_request", nullptr},
        {R"({"id":3})", "bad_request", 3},
        {R"({"cmd":5,"id":4})", "bad_request", 4},
        {R"({"cmd":"status","id":{"a":1}})", "bad_request", nullptr},
        {R"({"cmd":"status","id":[1]})", "bad_request", nullptr},
        {"{\"cmd\":\"st\xC3\x28tus\"}", "bad_utf8", nullptr},
    };
    for (const Case& c : cases) {
        const ParsedRequest r = Parse(c.line);
        EXPECT_FALSE(r.ok) << c.line;
        EXPECT_EQ(r.error_code, c.code) << c.line << ": " << r.error_message;
        EXPECT_EQ(r.id, c.id) << c.line;
        EXPECT_FALSE(r.error_message.empty()) << c.line;
    }
}

// nlohmann's parser stops at a NUL byte; a request is its JSON value and nothing after it.
TEST(JsonRequest, BytesAfterTheJsonValueAreRefused) {
    const std::string with_nul = std::string(R"({"cmd":"status"})") + '\0' + "garbage";
    EXPECT_EQ(Parse(with_nul).error_code, "bad_json") << Parse(with_nul).error_message;
    EXPECT_EQ(Parse(std::string(R"({"cmd":"status"})") + '\0').error_code, "bad_json");
    EXPECT_EQ(Parse(R"({"cmd":"status"} {"cmd":"latest"})").error_code, "bad_json");
    EXPECT_EQ(Parse(R"({"cmd":"status"}])").error_code, "bad_json");
    EXPECT_TRUE(Parse(R"({"cmd":"status"}   )").ok);  // trailing white space is no value
}

TEST(JsonRequest, TooDeepIsRefusedBeforeAnythingDumpsIt) {
    std::string deep = R"({"cmd":"status","x":)";
    for (int i = 0; i < kMaxRequestDepth + 4; ++i) {
        deep += "[";
    }
    for (int i = 0; i < kMaxRequestDepth + 4; ++i) {
        deep += "]";
    }
    deep += "}";
    const ParsedRequest r = Parse(deep);
    EXPECT_FALSE(r.ok);
    EXPECT_EQ(r.error_code, "bad_json") << r.error_message;
    // Within the limit it is a request like any other.
    const ParsedRequest ok = Parse(R"({"cmd":"status","x":[[[1]]]})");
    EXPECT_TRUE(ok.ok) << ok.error_message;
}

TEST(JsonRequest, RateLimitedKeepsTheId) {
    const ParsedRequest r = Parse(R"({"cmd":"status","id":9})", false);
    EXPECT_FALSE(r.ok);
    EXPECT_EQ(r.error_code, "rate_limited");
    EXPECT_EQ(r.id, 9);
    EXPECT_NE(r.error_message.find("50"), std::string::npos) << r.error_message;
}

TEST(JsonRequest, NumberAndCountMembers) {
    std::string error;
    const json req = json::parse(R"({"a":1.5,"b":"x","c":-2,"d":4})");
    EXPECT_EQ(NumberMember(req, "a", error), 1.5);
    EXPECT_TRUE(error.empty());
    EXPECT_FALSE(NumberMember(req, "missing", error));
    EXPECT_TRUE(error.empty());
    EXPECT_FALSE(NumberMember(req, "b", error));
    EXPECT_NE(error.find("b"), std::string::npos) << error;
    error.clear();
    EXPECT_EQ(CountMember(req, "d", error), 4u);
    EXPECT_FALSE(CountMember(req, "c", error));
    EXPECT_NE(error.find("c"), std::string::npos) << error;
    error.clear();
    EXPECT_FALSE(CountMember(req, "a", error));  // not an integer
    EXPECT_FALSE(error.empty());
}

TEST(JsonRequest, PlatformUpdateNeedsFiniteXAndY) {
    PlatformUpdate u;
    std::string error;
    ASSERT_TRUE(ParsePlatformUpdate(json::parse(R"({"x_m":12.5,"y_m":-3})"), u, error)) << error;
    EXPECT_EQ(u.x_m, 12.5);
    EXPECT_EQ(u.y_m, -3.0);
    EXPECT_FALSE(u.z_m);
    EXPECT_FALSE(u.yaw_deg);
    ASSERT_TRUE(
        ParsePlatformUpdate(json::parse(R"({"x_m":1,"y_m":2,"z_m":3,"yaw_deg":90})"), u, error));
    EXPECT_EQ(u.z_m, 3.0);
    EXPECT_EQ(u.yaw_deg, 90.0);
    for (const char* bad :
         {R"({"y_m":2})", R"({"x_m":"1","y_m":2})", R"({"x_m":1,"y_m":2,"z_m":null})"}) {
        error.clear();
        EXPECT_FALSE(ParsePlatformUpdate(json::parse(bad), u, error)) << bad;
        EXPECT_FALSE(error.empty()) << bad;
    }
    // A number too large for a double never gets this far: the line is bad JSON.
    EXPECT_EQ(Parse(R"({"cmd":"set_platform","x_m":1e400,"y_m":2})").error_code, "bad_json");
    // An infinity built in code (nothing a socket can send) is refused all the same.
    error.clear();
    EXPECT_FALSE(ParsePlatformUpdate(json{{"x_m", INFINITY}, {"y_m", 2.0}}, u, error));
    EXPECT_FALSE(error.empty());
}

TEST(JsonRequest, Utf8PerRfc3629) {
    EXPECT_TRUE(IsValidUtf8("plain ascii"));
    EXPECT_TRUE(IsValidUtf8("\xC3\xA9"));           // é
    EXPECT_TRUE(IsValidUtf8("\xE2\x82\xAC"));       // €
    EXPECT_TRUE(IsValidUtf8("\xF0\x9D\x84\x9E"));   // U+1D11E
    EXPECT_FALSE(IsValidUtf8("\xC0\xAF"));          // overlong '/'
    EXPECT_FALSE(IsValidUtf8("\xE0\x80\xAF"));      // overlong
    EXPECT_FALSE(IsValidUtf8("\xED\xA0\x80"));      // surrogate U+D800
    EXPECT_FALSE(IsValidUtf8("\xF4\x90\x80\x80"));  // above U+10FFFF
    EXPECT_FALSE(IsValidUtf8("\xE2\x82"));          // truncated
    EXPECT_FALSE(IsValidUtf8("\x80"));              // lone continuation
    EXPECT_FALSE(IsValidUtf8(std::string_view("\xFF", 1)));
}

}  // namespace
}  // namespace hatch::daemon
