// YamlSection and its helpers (RejectDuplicateKeys, IsIpLiteral, IsHostName): the strict YAML
// layer under the daemon's config, read from in-memory documents. Each value is checked against
// the number or word written in the text, and each error against the key path and line it names.
#include "yaml_reader.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <array>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace hatch::daemon {
namespace {

using ::testing::HasSubstr;

// The top-level mapping of a document as the daemon reads it (path "", source "test.yaml").
YamlSection Root(const std::string& text) {
    return YamlSection(YAML::Load(text), "", "test.yaml");
}

// The message of the ConfigError `f` throws, or "" when it throws none (so every HasSubstr on
// the result fails when the error is missing).
std::string ErrorOf(const std::function<void()>& f) {
    try {
        f();
    } catch (const ConfigError& e) {
        return e.what();
    }
    return "";
}

enum class Transport { kTcp, kUdp };
constexpr auto kTransportWords =
    std::to_array<EnumName<Transport>>({{Transport::kTcp, "tcp"}, {Transport::kUdp, "udp"}});

TEST(YamlReader, ScalarsAreReadWithTheirTypes) {
    YamlSection s = Root(
        "d: -12.5\n"
        "e: 1e-3\n"
        "f: 0.25\n"
        "i: -42\n"
        "i64: -9000000000\n"
        "u16: 65535\n"
        "u32: 4294967295\n"
        "sz: 123456789012\n"
        "yes_: true\n"
        "no_: false\n"
        "str: hello world\n"
        "quoted: '007'\n"
        "c: ';'\n");
    double d = 0.0, e = 0.0;
    float f = 0.0F;
    int i = 0;
    int64_t i64 = 0;
    uint16_t u16 = 0;
    uint32_t u32 = 0;
    std::size_t sz = 0;
    bool yes = false, no = true;
    std::string str, quoted;
    char c = 'x';
    s.Get("d", d);
    s.Get("e", e);
    s.Get("f", f);
    s.Get("i", i);
    s.Get("i64", i64);
    s.Get("u16", u16);
    s.Get("u32", u32);
    s.Get("sz", sz);
    s.Get("yes_", yes);
    s.Get("no_", no);
    s.Get("str", str);
    s.Get("quoted", quoted);
    s.Get("c", c);
    EXPECT_DOUBLE_EQ(d, -12.5);
    EXPECT_DOUBLE_EQ(e, 0.001);
    EXPECT_EQ(f, 0.25F);
    EXPECT_EQ(i, -42);
    EXPECT_EQ(i64, -9'000'000'000LL);
    EXPECT_EQ(u16, 65535U);
    EXPECT_EQ(u32, 4'294'967'295U);
    EXPECT_EQ(sz, 123'456'789'012U);
    EXPECT_TRUE(yes);
    EXPECT_FALSE(no);
    EXPECT_EQ(str, "hello world");
    EXPECT_EQ(quoted, "007");  // a string stays text: no leading zeros dropped
    EXPECT_EQ(c, ';');
    EXPECT_NO_THROW(s.Finish());  // every key was read
}

TEST(YamlReader, DurationsBecomeNanoseconds) {
    YamlSection s = Root(
        "timeout_ms: 12.5\n"
        "latency_ms: -2.5\n"
        "round_ms: 1.0000007\n"
        "age_s: 1.5\n"
        "one_ns_s: 0.000000001\n");
    int64_t timeout = 0, latency = 0, rounded = 0, age = 0, one = 0;
    s.GetMillis("timeout_ms", timeout);
    s.GetMillis("latency_ms", latency);
    s.GetMillis("round_ms", rounded);
    s.GetSeconds("age_s", age);
    s.GetSeconds("one_ns_s", one);
    EXPECT_EQ(timeout, 12'500'000);
    // Milliseconds take a sign: pt.latency_ms is an offset between two clocks, not a wait.
    EXPECT_EQ(latency, -2'500'000);
    EXPECT_EQ(rounded, 1'000'001);  // 1000000.7 ns: rounded to the nearest ns, not truncated
    EXPECT_EQ(age, 1'500'000'000);
    EXPECT_EQ(one, 1);
    EXPECT_NO_THROW(s.Finish());
}

TEST(YamlReader, ImpossibleDurationsAreRefusedNamingTheKey) {
    int64_t ns = 7;
    const std::string neg_s = ErrorOf([&] {
        YamlSection p = Root("platform:\n  max_age_s: -1\n").Child("platform");
        p.GetSeconds("max_age_s", ns);
    });
    EXPECT_THAT(neg_s, HasSubstr("test.yaml: platform.max_age_s (line 2): expected a duration in "
                                 "seconds in [0, 1e6]"));
    const std::string huge_s = ErrorOf([&] { Root("age_s: 1000001\n").GetSeconds("age_s", ns); });
    EXPECT_THAT(huge_s, HasSubstr("age_s (line 1): expected a duration in seconds"));
    const std::string huge_ms =
        ErrorOf([&] { Root("a: 1\ngap_ms: 2e9\n").GetMillis("gap_ms", ns); });
    EXPECT_THAT(huge_ms, HasSubstr("gap_ms (line 2): expected a duration in milliseconds"));
    const std::string text_ms = ErrorOf([&] { Root("gap_ms: soon\n").GetMillis("gap_ms", ns); });
    EXPECT_THAT(text_ms, HasSubstr("gap_ms (line 1): expected a number, got 'soon'"));
    EXPECT_EQ(ns, 7);  // a refused value is never half-applied
}

TEST(YamlReader, AbsentAndNullKeysLeaveTheDefault) {
    YamlSection s = Root(
        "tilde: ~\n"
        "empty:\n"
        "other: 1\n");
    EXPECT_FALSE(s.Has("missing"));
    EXPECT_FALSE(s.Has("tilde"));
    EXPECT_FALSE(s.Has("empty"));
    EXPECT_TRUE(s.Has("other"));

    double d = 3.5;
    int i = 9;
    bool b = true;
    std::string str = "keep";
    int64_t ns = 77;
    double lo = -1.0, hi = 2.0;
    Transport t = Transport::kUdp;
    Eigen::Vector3d v(1.0, 2.0, 3.0);
    std::array<double, 2> a{4.0, 5.0};
    std::vector<std::string> names{"a.example"};
    s.Get("missing", d);
    s.Get("tilde", d);
    s.Get("empty", i);
    s.Get("missing", b);
    s.Get("tilde", str);
    s.GetMillis("empty", ns);
    s.GetSeconds("missing", ns);
    s.GetRange("tilde", lo, hi);
    s.GetEnum("empty", t, kTransportWords);
    s.Get("missing", v);
    s.Get("tilde", a);
    s.GetHostNames("empty", names, 4);
    EXPECT_EQ(d, 3.5);
    EXPECT_EQ(i, 9);
    EXPECT_TRUE(b);
    EXPECT_EQ(str, "keep");
    EXPECT_EQ(ns, 77);
    EXPECT_EQ(lo, -1.0);
    EXPECT_EQ(hi, 2.0);
    EXPECT_EQ(t, Transport::kUdp);
    EXPECT_EQ(v, Eigen::Vector3d(1.0, 2.0, 3.0));
    EXPECT_EQ(a, (std::array<double, 2>{4.0, 5.0}));
    EXPECT_EQ(names, std::vector<std::string>{"a.example"});

    // The null keys were asked for, so they are not unknown; "other" never was.
    const std::string e = ErrorOf([&] { s.Finish(); });
    EXPECT_THAT(e, HasSubstr("test.yaml: unknown key 'other' (line 3)"));
    EXPECT_THAT(e, ::testing::Not(HasSubstr("tilde")));
    EXPECT_THAT(e, ::testing::Not(HasSubstr("empty")));
}

TEST(YamlReader, FinishNamesAnUnknownKeyByItsFullPathAndLine) {
    const std::string text =
        "lidar:\n"
        "  port: 7502\n"
        "  udp:\n"
        "    port: 7502\n"
        "    bnid: 0.0.0.0\n"
        "  prot: 7503\n";
    {
        YamlSection root = Root(text);
        YamlSection lidar = root.Child("lidar");
        YamlSection udp = lidar.Child("udp");
        uint16_t port = 0;
        udp.Get("port", port);
        EXPECT_EQ(port, 7502);
        const std::string e = ErrorOf([&] { udp.Finish(); });
        EXPECT_EQ(e, "test.yaml: unknown key 'lidar.udp.bnid' (line 5)");
    }
    {
        YamlSection root = Root(text);
        YamlSection lidar = root.Child("lidar");
        uint16_t port = 0;
        lidar.Get("port", port);
        (void)lidar.Child("udp");  // reading the child marks its key, whatever the child holds
        const std::string e = ErrorOf([&] { lidar.Finish(); });
        EXPECT_EQ(e, "test.yaml: unknown key 'lidar.prot' (line 6)");
        EXPECT_NO_THROW(root.Finish());  // "lidar" was read through Child
    }
    {
        // Has looks without reading: a key only looked at is still unknown.
        YamlSection root = Root("lidar: {}\nextra: 1\n");
        EXPECT_TRUE(root.Has("extra"));
        (void)root.Child("lidar");
        EXPECT_EQ(ErrorOf([&] { root.Finish(); }), "test.yaml: unknown key 'extra' (line 2)");
    }
}

TEST(YamlReader, WrongTypesNameTheKeyAndItsLine) {
    // Each value sits on line 2 of its section "s".
    const auto error_of = [](const std::string& value, const std::function<void(YamlSection&)>& f) {
        return ErrorOf([&] {
            YamlSection s = Root("s:\n  k: " + value + "\n").Child("s");
            f(s);
        });
    };
    double d = 0.0;
    int i = 0;
    uint16_t u16 = 0;
    uint32_t u32 = 0;
    std::size_t sz = 0;
    bool b = false;
    char c = ' ';
    std::string str;
    std::array<double, 3> a{};
    EXPECT_THAT(error_of("abc", [&](YamlSection& s) { s.Get("k", d); }),
                HasSubstr("test.yaml: s.k (line 2): expected a number, got 'abc'"));
    EXPECT_THAT(error_of("12m", [&](YamlSection& s) { s.Get("k", d); }),
                HasSubstr("s.k (line 2): expected a number, got '12m'"));
    // Not finite: a NaN or infinite value would pass every later range check.
    EXPECT_THAT(error_of("nan", [&](YamlSection& s) { s.Get("k", d); }),
                HasSubstr("s.k (line 2): expected a number, got 'nan'"));
    EXPECT_THAT(error_of(".inf", [&](YamlSection& s) { s.Get("k", d); }),
                HasSubstr("s.k (line 2): expected a number, got '.inf'"));
    EXPECT_THAT(error_of("1.5", [&](YamlSection& s) { s.Get("k", i); }),
                HasSubstr("s.k (line 2): expected an integer, got '1.5'"));
    EXPECT_THAT(error_of("3000000000", [&](YamlSection& s) { s.Get("k", i); }),
                HasSubstr("s.k (line 2): out of range [-2147483648, 2147483647]: 3000000000"));
    EXPECT_THAT(error_of("70000", [&](YamlSection& s) { s.Get("k", u16); }),
                HasSubstr("s.k (line 2): out of range [0, 65535]: 70000"));
    EXPECT_THAT(error_of("-1", [&](YamlSection& s) { s.Get("k", u32); }),
                HasSubstr("s.k (line 2): out of range [0, 4294967295]: -1"));
    EXPECT_THAT(error_of("-1", [&](YamlSection& s) { s.Get("k", sz); }),
                HasSubstr("s.k (line 2): out of range [0, "));
    // YAML 1.1's yes/no/on/off are not booleans here: only the two words are.
    EXPECT_THAT(error_of("yes", [&](YamlSection& s) { s.Get("k", b); }),
                HasSubstr("s.k (line 2): expected true or false, got 'yes'"));
    EXPECT_THAT(error_of("ab", [&](YamlSection& s) { s.Get("k", c); }),
                HasSubstr("s.k (line 2): expected one character, got 'ab'"));
    EXPECT_THAT(error_of("[a, b]", [&](YamlSection& s) { s.Get("k", str); }),
                HasSubstr("s.k (line 2): expected a single value, got a list or mapping"));
    EXPECT_THAT(error_of("{x: 1}", [&](YamlSection& s) { s.Get("k", d); }),
                HasSubstr("s.k (line 2): expected a single value, got a list or mapping"));
    EXPECT_THAT(error_of("[1, 2]", [&](YamlSection& s) { s.Get("k", a); }),
                HasSubstr("s.k (line 2): expected a list of 3 numbers"));
    EXPECT_THAT(error_of("7", [&](YamlSection& s) { s.Get("k", a); }),
                HasSubstr("s.k (line 2): expected a list of 3 numbers"));
    EXPECT_THAT(error_of("[1, x, 3]", [&](YamlSection& s) { s.Get("k", a); }),
                HasSubstr("s.k (line 2): expected a number, got 'x'"));
    // A section that is a value, not a mapping.
    EXPECT_THAT(error_of("5", [&](YamlSection& s) { (void)s.Child("k"); }),
                HasSubstr("test.yaml: s.k (line 2): expected a mapping of keys"));
    // Nothing was assigned by any of the refusals.
    EXPECT_EQ(d, 0.0);
    EXPECT_EQ(i, 0);
    EXPECT_EQ(u16, 0);
    EXPECT_FALSE(b);
    EXPECT_EQ(c, ' ');
    EXPECT_EQ(str, "");
}

// The value rules are strict_yaml.hpp's, the ones hatch-sim's scenes are read by too: a quoted
// value is text (a string or a word of an enum, never a number or a boolean), and an integer is
// decimal without a leading zero or 0x hex.
TEST(YamlReader, QuotedValuesAreTextAndIntegersDecimalOrHex) {
    YamlSection s = Root(
                        "s:\n"
                        "  port: '7502'\n"
                        "  ratio: \"0.5\"\n"
                        "  enabled: 'true'\n"
                        "  name: '7502'\n"
                        "  mode: 'udp'\n"
                        "  id: 0x10\n"
                        "  n: 010\n")
                        .Child("s");
    uint16_t port = 1;
    double ratio = 2.0;
    bool enabled = false;
    std::string name;
    Transport t = Transport::kTcp;
    int id = 0;
    int n = 3;
    EXPECT_EQ(ErrorOf([&] { s.Get("port", port); }),
              "test.yaml: s.port (line 2): expected an integer, got the quoted text '7502'");
    EXPECT_EQ(ErrorOf([&] { s.Get("ratio", ratio); }),
              "test.yaml: s.ratio (line 3): expected a number, got the quoted text '0.5'");
    EXPECT_EQ(ErrorOf([&] { s.Get("enabled", enabled); }),
              "test.yaml: s.enabled (line 4): expected true or false, got the quoted text 'true'");
    s.Get("name", name);
    s.GetEnum("mode", t, kTransportWords);
    s.Get("id", id);
    EXPECT_EQ(ErrorOf([&] { s.Get("n", n); }),
              "test.yaml: s.n (line 8): expected an integer, got '010': a leading zero is octal "
              "to some YAML readers and decimal to others; write the number without it");
    EXPECT_EQ(port, 1);
    EXPECT_EQ(ratio, 2.0);
    EXPECT_FALSE(enabled);
    EXPECT_EQ(name, "7502");
    EXPECT_EQ(t, Transport::kUdp);
    EXPECT_EQ(id, 16);
    EXPECT_EQ(n, 3);
}

TEST(YamlReader, DuplicateKeysAreRefusedNamingThePathAndBothLines) {
    const std::string nested = ErrorOf([] {
        RejectDuplicateKeys(YAML::Load("server:\n"
                                       "  port: 1\n"
                                       "  host: a\n"
                                       "  port: 2\n"),
                            "test.yaml");
    });
    EXPECT_EQ(nested,
              "test.yaml: duplicate key 'server.port' at line 4 (first at line 2): YAML keeps only "
              "one of them; merge the two");
    // Inside a list the path carries the index.
    const std::string listed = ErrorOf([] {
        RejectDuplicateKeys(YAML::Load("zones:\n"
                                       "  - name: a\n"
                                       "  - name: b\n"
                                       "    name: c\n"),
                            "other.yaml");
    });
    EXPECT_THAT(listed, HasSubstr("other.yaml: duplicate key 'zones[1].name' at line 4 (first at "
                                  "line 3)"));
    // The same key in two mappings, or in two list items, is no duplicate.
    EXPECT_NO_THROW(RejectDuplicateKeys(YAML::Load("a:\n  port: 1\nb:\n  port: 2\n"
                                                   "zones:\n  - name: a\n  - name: b\n"),
                                        "test.yaml"));
}

TEST(YamlReader, RangesNeedMinBelowMax) {
    YamlSection s = Root(
        "x_m: [-20, 20.5]\n"
        "y_m: [5, 2]\n"
        "z_m: [3, 3]\n"
        "w_m: [1, 2, 3]\n");
    double lo = 0.0, hi = 0.0;
    s.GetRange("x_m", lo, hi);
    EXPECT_EQ(lo, -20.0);
    EXPECT_EQ(hi, 20.5);

    double lo2 = -1.0, hi2 = 1.0;
    EXPECT_EQ(ErrorOf([&] { s.GetRange("y_m", lo2, hi2); }),
              "test.yaml: y_m (line 2): expected [min, max] with min < max");
    EXPECT_EQ(ErrorOf([&] { s.GetRange("z_m", lo2, hi2); }),
              "test.yaml: z_m (line 3): expected [min, max] with min < max");
    EXPECT_THAT(ErrorOf([&] { s.GetRange("w_m", lo2, hi2); }),
                HasSubstr("w_m (line 4): expected a list of 2 numbers"));
    EXPECT_EQ(lo2, -1.0);  // the refused ranges left the defaults
    EXPECT_EQ(hi2, 1.0);
}

TEST(YamlReader, EnumsAcceptOnlyTheirWords) {
    const auto& words = kTransportWords;
    YamlSection s = Root(
        "lidar:\n"
        "  transport: udp\n"
        "  other: UDP\n"
        "  third: serial\n"
        "  list: [tcp]\n");
    YamlSection lidar = s.Child("lidar");
    Transport t = Transport::kTcp;
    lidar.GetEnum("transport", t, words);
    EXPECT_EQ(t, Transport::kUdp);

    Transport u = Transport::kTcp;
    // The words are exact: case matters.
    EXPECT_EQ(ErrorOf([&] { lidar.GetEnum("other", u, words); }),
              "test.yaml: lidar.other (line 3): expected one of tcp, udp, got 'UDP'");
    EXPECT_EQ(ErrorOf([&] { lidar.GetEnum("third", u, words); }),
              "test.yaml: lidar.third (line 4): expected one of tcp, udp, got 'serial'");
    EXPECT_THAT(ErrorOf([&] { lidar.GetEnum("list", u, words); }),
                HasSubstr("lidar.list (line 5): expected a single value"));
    EXPECT_EQ(u, Transport::kTcp);
}

TEST(YamlReader, WordsAreTextFromAFixedList) {
    const auto levels = std::to_array<const char*>({"debug", "info", "warn"});
    YamlSection s = Root("log: {level: warn, loud: Warn, other: 3, absent: ~}\n");
    YamlSection log = s.Child("log");
    std::string level = "info";
    log.GetWord("level", level, levels);
    EXPECT_EQ(level, "warn");
    log.GetWord("absent", level, levels);
    EXPECT_EQ(level, "warn");
    EXPECT_EQ(ErrorOf([&] { log.GetWord("loud", level, levels); }),
              "test.yaml: log.loud (line 1): expected one of debug, info, warn, got 'Warn'");
    EXPECT_EQ(ErrorOf([&] { log.GetWord("other", level, levels); }),
              "test.yaml: log.other (line 1): expected one of debug, info, warn, got '3'");
    EXPECT_EQ(level, "warn");
}

TEST(YamlReader, AChildOfAnAbsentOrEmptySectionIsEmpty) {
    YamlSection root = Root("other: 1\nempty:\n");
    for (const char* name : {"lidar", "empty"}) {
        YamlSection c = root.Child(name);
        EXPECT_EQ(c.path(), name);
        EXPECT_FALSE(c.Has("port"));
        uint16_t port = 7502;
        c.Get("port", port);
        EXPECT_EQ(port, 7502);
        YamlSection grand = c.Child("udp");
        EXPECT_EQ(grand.path(), std::string(name) + ".udp");
        EXPECT_FALSE(grand.Has("bind"));
        EXPECT_NO_THROW(grand.Finish());
        EXPECT_NO_THROW(c.Finish());
        // No line to name where there is no key.
        EXPECT_EQ(c.Where("port"), std::string(name) + ".port");
    }
}

TEST(YamlReader, WhereAndInvalidNameTheKeyAndItsLine) {
    YamlSection root = Root(
        "server:\n"
        "  host: ::1\n"
        "  port: 0\n");
    YamlSection server = root.Child("server");
    uint16_t port = 1;
    server.Get("port", port);
    EXPECT_EQ(port, 0);
    EXPECT_EQ(server.Where("port"), "server.port (line 3)");
    EXPECT_EQ(server.Where("missing"), "server.missing");
    EXPECT_EQ(ErrorOf([&] { server.Invalid("port", "must not be 0"); }),
              "test.yaml: server.port (line 3): must not be 0");
    EXPECT_EQ(root.Where("server"), "server (line 2)");  // a mapping value starts at its first key
}

TEST(YamlReader, BoundedValuesStayInsideTheirBounds) {
    YamlSection s = Root(
        "n: 10\n"
        "n_over: 11\n"
        "k: -5\n"
        "k_under: -6\n"
        "r: 0.5\n"
        "r_over: 1.5\n");
    std::size_t n = 0;
    int k = 0;
    double r = 0.0;
    s.GetBounded("n", n, std::size_t{0}, std::size_t{10});
    s.GetBounded("k", k, -5, 5);
    s.GetBounded("r", r, 0.0, 1.0);
    EXPECT_EQ(n, 10U);  // the bounds are inclusive
    EXPECT_EQ(k, -5);
    EXPECT_EQ(r, 0.5);
    EXPECT_EQ(ErrorOf([&] { s.GetBounded("n_over", n, std::size_t{0}, std::size_t{10}); }),
              "test.yaml: n_over (line 2): out of range [0, 10]: 11");
    EXPECT_EQ(ErrorOf([&] { s.GetBounded("k_under", k, -5, 5); }),
              "test.yaml: k_under (line 4): out of range [-5, 5]: -6");
    EXPECT_EQ(ErrorOf([&] { s.GetBounded("r_over", r, 0.0, 1.0); }),
              "test.yaml: r_over (line 6): out of range [0, 1]: 1.5");
    EXPECT_EQ(n, 10U);
    EXPECT_EQ(k, -5);
    EXPECT_EQ(r, 0.5);
}

TEST(YamlReader, VectorsAndArraysReadEveryElement) {
    YamlSection s = Root(
        "mount: [1, -2.5, 3e2]\n"
        "quad: [0.125, 2, -4, 8]\n");
    Eigen::Vector3d v = Eigen::Vector3d::Zero();
    std::array<double, 4> q{};
    s.Get("mount", v);
    s.Get("quad", q);
    EXPECT_EQ(v, Eigen::Vector3d(1.0, -2.5, 300.0));
    EXPECT_EQ(q, (std::array<double, 4>{0.125, 2.0, -4.0, 8.0}));
}

TEST(YamlReader, AddressesAndHostsAreChecked) {
    YamlSection s = Root(
        "v4: 127.0.0.1\n"
        "v6: '::1'\n"
        "name: localhost\n"
        "peer_name: lidar-1.local\n"
        "peer_ip: 10.0.0.2\n"
        "peer_bad: bad_host\n"
        "hosts: [hatch.example, 10-0-0-2]\n"
        "hosts_bad: [ok.example, 'no way']\n"
        "hosts_one: hatch.example\n");
    std::string v4, v6, name = "unchanged", peer_name, peer_ip, peer_bad = "unchanged";
    s.GetAddress("v4", v4);
    s.GetAddress("v6", v6);
    EXPECT_EQ(v4, "127.0.0.1");
    EXPECT_EQ(v6, "::1");
    // A bind address is never a name: it would be resolved at run time.
    EXPECT_THAT(ErrorOf([&] { s.GetAddress("name", name); }),
                HasSubstr("test.yaml: name (line 3): expected an IPv4 or IPv6 address literal"));
    EXPECT_EQ(name, "unchanged");

    s.GetHost("peer_name", peer_name);
    s.GetHost("peer_ip", peer_ip);
    EXPECT_EQ(peer_name, "lidar-1.local");
    EXPECT_EQ(peer_ip, "10.0.0.2");
    EXPECT_EQ(ErrorOf([&] { s.GetHost("peer_bad", peer_bad); }),
              "test.yaml: peer_bad (line 6): expected an IP address literal or a host name, got "
              "'bad_host'");
    EXPECT_EQ(peer_bad, "unchanged");

    std::vector<std::string> hosts;
    s.GetHostNames("hosts", hosts, 2);
    EXPECT_EQ(hosts, (std::vector<std::string>{"hatch.example", "10-0-0-2"}));
    std::vector<std::string> keep{"kept.example"};
    EXPECT_EQ(ErrorOf([&] { s.GetHostNames("hosts", keep, 1); }),
              "test.yaml: hosts (line 7): at most 1 host names");
    EXPECT_EQ(ErrorOf([&] { s.GetHostNames("hosts_bad", keep, 4); }),
              "test.yaml: hosts_bad (line 8): expected a host name, got 'no way'");
    EXPECT_EQ(ErrorOf([&] { s.GetHostNames("hosts_one", keep, 4); }),
              "test.yaml: hosts_one (line 9): expected a list of host names");
    EXPECT_EQ(keep, std::vector<std::string>{"kept.example"});
}

TEST(YamlReader, HostNamesFollowRfc1123AndAddressesInetPton) {
    EXPECT_TRUE(IsHostName("a"));
    EXPECT_TRUE(IsHostName("hatch-1.example.org"));
    EXPECT_TRUE(IsHostName("9lives"));
    EXPECT_TRUE(IsHostName(std::string(63, 'a')));
    EXPECT_FALSE(IsHostName(std::string(64, 'a')));  // a label is at most 63 characters
    std::string long_name;
    for (int i = 0; i < 4; ++i) {
        long_name += std::string(62, 'a') + ".";
    }
    long_name += "ab";  // 4 * 63 + 2 = 254 characters
    EXPECT_FALSE(IsHostName(long_name));
    long_name.pop_back();  // 253 is the limit
    EXPECT_TRUE(IsHostName(long_name));
    EXPECT_FALSE(IsHostName(""));
    EXPECT_FALSE(IsHostName("-a"));
    EXPECT_FALSE(IsHostName("a-"));
    EXPECT_FALSE(IsHostName("a-.b"));
    EXPECT_FALSE(IsHostName(".a"));
    EXPECT_FALSE(IsHostName("a."));
    EXPECT_FALSE(IsHostName("a..b"));
    EXPECT_FALSE(IsHostName("under_score"));
    EXPECT_FALSE(IsHostName("sp ace"));

    EXPECT_TRUE(IsIpLiteral("0.0.0.0"));
    EXPECT_TRUE(IsIpLiteral("192.168.1.20"));
    EXPECT_TRUE(IsIpLiteral("::"));
    EXPECT_TRUE(IsIpLiteral("fe80::1"));
    EXPECT_FALSE(IsIpLiteral("256.0.0.1"));
    EXPECT_FALSE(IsIpLiteral("10.0.0"));
    EXPECT_FALSE(IsIpLiteral("localhost"));
    EXPECT_FALSE(IsIpLiteral(""));
}

}  // namespace
}  // namespace hatch::daemon
