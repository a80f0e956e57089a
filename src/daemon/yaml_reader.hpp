// Strict YAML reading for the one config file (config/hatchd.yaml): every key a section reads
// is marked; a key nobody read is an error; a wrong type or an impossible value is an error that
// names the key path and its line. What each value must look like (a number, an integer, a
// boolean, text) and the duplicate-key walk are src/yaml/strict_yaml.hpp's rules, the ones
// hatch-sim's scenes are read by too; this file adds the config's keys, lines and messages.
#pragma once

#include "hatch/enum_table.hpp"
#include "strict_yaml.hpp"

#include <yaml-cpp/yaml.h>

#include <Eigen/Core>

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace hatch::daemon {

/// A config error, with the key path and source line in its message.
class ConfigError : public std::runtime_error {
  public:
    using std::runtime_error::runtime_error;
};

/// yaml-cpp 0.7 keeps the first of two equal keys in a mapping and drops the second without a
/// word, so a second `server:` block (or a key repeated inside one) would be silently ignored.
/// Walks every mapping of the document (yaml::RejectDuplicateKeys) and throws a ConfigError
/// naming the source, the key path and both lines.
void RejectDuplicateKeys(const YAML::Node& root, const std::string& source);

/// An IPv4 or IPv6 literal (inet_pton), the form every bind address must have.
bool IsIpLiteral(const std::string& text);
/// A host name as RFC 1123 allows it (labels of letters, digits and '-', dot-separated).
bool IsHostName(const std::string& text);

class YamlSection {
  public:
    /// `node` may be undefined or null (an absent or empty section: every key keeps its default).
    YamlSection(YAML::Node node, std::string path, std::string source);

    bool Has(const char* key) const;
    YamlSection Child(const char* key);

    void Get(const char* key, double& out);
    void Get(const char* key, float& out);
    void Get(const char* key, int& out);
    void Get(const char* key, int64_t& out);
    void Get(const char* key, uint16_t& out);
    void Get(const char* key, uint32_t& out);
    void Get(const char* key, std::size_t& out);
    void Get(const char* key, bool& out);
    void Get(const char* key, std::string& out);
    void Get(const char* key, char& out);
    void Get(const char* key, Eigen::Vector3d& out);
    template <std::size_t N>
    void Get(const char* key, std::array<double, N>& out) {
        const YAML::Node n = Take(key);
        if (!n) {
            return;
        }
        if (!n.IsSequence() || n.size() != N) {
            Fail(key, n, "expected a list of " + std::to_string(N) + " numbers");
        }
        for (std::size_t i = 0; i < N; ++i) {
            out[i] = Number(key, n[i]);
        }
    }
    /// A [min, max] pair with min < max.
    void GetRange(const char* key, double& lo, double& hi);
    /// Durations in config are seconds (or milliseconds where the key says so); inside, ns.
    void GetSeconds(const char* key, int64_t& out_ns);
    void GetMillis(const char* key, int64_t& out_ns);
    /// An IPv4 or IPv6 address literal (what a socket binds: a name would be resolved at run
    /// time, to whatever the resolver says then).
    void GetAddress(const char* key, std::string& out);
    /// A peer to connect to: an IP literal or a host name that is well formed (RFC 1123).
    void GetHost(const char* key, std::string& out);
    /// A list of at most `max_items` host names (RFC 1123), e.g. what a request's Host may name.
    void GetHostNames(const char* key, std::vector<std::string>& out, std::size_t max_items);
    /// An integer in [lo, hi]: every count that sizes a buffer or a table has an upper bound.
    void GetBounded(const char* key, std::size_t& out, std::size_t lo, std::size_t hi);
    void GetBounded(const char* key, int& out, int lo, int hi);
    /// A number in [lo, hi].
    void GetBounded(const char* key, double& out, double lo, double hi);
    /// A text that must be one of `words` (listed in their order when it is none of them).
    void GetWord(const char* key, std::string& out, std::span<const char* const> words);
    /// One of an enum's words (its table, hatch/enum_table.hpp), listed in table order when the
    /// value is none of them.
    template <class E, std::size_t N>
    void GetEnum(const char* key, E& out, const EnumTable<E, N>& table) {
        const YAML::Node n = Take(key);
        if (!n) {
            return;
        }
        const std::string s = Scalar(key, n);
        if (const std::optional<E> v = ValueOf(table, s)) {
            out = *v;
            return;
        }
        Fail(key, n, "expected one of " + NamesOf(table) + ", got '" + s + "'");
    }

    /// Throws for every key of this section that no Get or Child read.
    void Finish() const;

    /// "lidar.port (line 7)" for messages about a value that passed the type check.
    std::string Where(const char* key) const;
    const std::string& path() const { return path_; }
    [[noreturn]] void Fail(const char* key, const YAML::Node& n, const std::string& why) const;
    /// A value that parsed but cannot work: "file: section.key (line N): why".
    [[noreturn]] void Invalid(const char* key, const std::string& why) const;

  private:
    YAML::Node Take(const char* key);
    std::string Scalar(const char* key, const YAML::Node& n) const;
    double Number(const char* key, const YAML::Node& n) const;
    long long Integer(const char* key, const YAML::Node& n, long long lo, long long hi) const;

    YAML::Node node_;
    std::string path_;
    std::string source_;
    yaml::MapKeys keys_;  // an empty value is an absent one: the key keeps its default
};

}  // namespace hatch::daemon
