#include "yaml_reader.hpp"

#include <arpa/inet.h>

#include <cmath>
#include <limits>
#include <sstream>

#include "strict_yaml.hpp"

namespace hatch::daemon {

namespace {

std::string Line(const YAML::Node& n) {
    const int line = yaml::LineOf(n);
    return line > 0 ? " (line " + std::to_string(line) + ")" : "";
}

/// One of the shared rules (strict_yaml.hpp) applied to the value of `key`: a value it refuses
/// becomes a ConfigError that names the key and its line.
template <class Convert>
auto Checked(const YamlSection& section, const char* key, const YAML::Node& n, Convert convert) {
    try {
        return convert(n);
    } catch (const yaml::ValueError& e) {
        section.Fail(key, n, e.what());
    }
}

}  // namespace

void RejectDuplicateKeys(const YAML::Node& root, const std::string& source) {
    try {
        yaml::RejectDuplicateKeys(root);
    } catch (const yaml::DuplicateKeyError& e) {
        throw ConfigError(source + ": " + e.what());
    }
}

bool IsIpLiteral(const std::string& text) {
    in6_addr buf{};
    return ::inet_pton(AF_INET, text.c_str(), &buf) == 1 ||
           ::inet_pton(AF_INET6, text.c_str(), &buf) == 1;
}

bool IsHostName(const std::string& text) {
    if (text.empty() || text.size() > 253) {
        return false;
    }
    std::size_t label = 0;
    char prev = '.';
    for (const char c : text) {
        if (c == '.') {
            if (label == 0 || prev == '-') {
                return false;
            }
            label = 0;
        } else {
            const bool alnum =
                (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9');
            if (!alnum && !(c == '-' && label > 0)) {
                return false;
            }
            if (++label > 63) {
                return false;
            }
        }
        prev = c;
    }
    return prev != '-' && prev != '.';
}

YamlSection::YamlSection(YAML::Node node, std::string path, std::string source)
    : node_(std::move(node)),
      path_(std::move(path)),
      source_(std::move(source)),
      keys_(node_, yaml::MapKeys::Empty::kAbsent) {
    if (!keys_.IsMapOrNone()) {
        throw ConfigError(source_ + ": " + path_ + Line(node_) + ": expected a mapping of keys");
    }
}

bool YamlSection::Has(const char* key) const {
    return node_ && node_.IsMap() && node_[key].IsDefined() && !node_[key].IsNull();
}

YAML::Node YamlSection::Take(const char* key) {
    return keys_.Take(key);
}

YamlSection YamlSection::Child(const char* key) {
    return YamlSection(Take(key), path_.empty() ? key : path_ + "." + key, source_);
}

void YamlSection::Fail(const char* key, const YAML::Node& n, const std::string& why) const {
    throw ConfigError(source_ + ": " + (path_.empty() ? "" : path_ + ".") + key + Line(n) + ": " +
                      why);
}

void YamlSection::Invalid(const char* key, const std::string& why) const {
    throw ConfigError(source_ + ": " + Where(key) + ": " + why);
}

std::string YamlSection::Where(const char* key) const {
    std::string where = (path_.empty() ? "" : path_ + ".") + key;
    if (node_ && node_.IsMap() && node_[key].IsDefined()) {
        where += Line(node_[key]);
    }
    return where;
}

std::string YamlSection::Scalar(const char* key, const YAML::Node& n) const {
    return Checked(*this, key, n, yaml::Text);
}

double YamlSection::Number(const char* key, const YAML::Node& n) const {
    return Checked(*this, key, n, yaml::Number);
}

long long YamlSection::Integer(const char* key,
                               const YAML::Node& n,
                               long long lo,
                               long long hi) const {
    return Checked(*this, key, n, [&](const YAML::Node& v) { return yaml::Integer(v, lo, hi); });
}

void YamlSection::Get(const char* key, double& out) {
    if (const YAML::Node n = Take(key)) {
        out = Number(key, n);
    }
}
void YamlSection::Get(const char* key, float& out) {
    if (const YAML::Node n = Take(key)) {
        out = static_cast<float>(Number(key, n));
    }
}
void YamlSection::Get(const char* key, int& out) {
    if (const YAML::Node n = Take(key)) {
        out = static_cast<int>(
            Integer(key, n, std::numeric_limits<int>::min(), std::numeric_limits<int>::max()));
    }
}
void YamlSection::Get(const char* key, int64_t& out) {
    if (const YAML::Node n = Take(key)) {
        out = Integer(key, n, std::numeric_limits<long long>::min(),
                      std::numeric_limits<long long>::max());
    }
}
void YamlSection::Get(const char* key, uint16_t& out) {
    if (const YAML::Node n = Take(key)) {
        out = static_cast<uint16_t>(Integer(key, n, 0, 65535));
    }
}
void YamlSection::Get(const char* key, uint32_t& out) {
    if (const YAML::Node n = Take(key)) {
        out = static_cast<uint32_t>(Integer(key, n, 0, 4294967295LL));
    }
}
void YamlSection::Get(const char* key, std::size_t& out) {
    if (const YAML::Node n = Take(key)) {
        out = static_cast<std::size_t>(Integer(key, n, 0, std::numeric_limits<long long>::max()));
    }
}
void YamlSection::Get(const char* key, bool& out) {
    if (const YAML::Node n = Take(key)) {
        out = Checked(*this, key, n, yaml::Bool);
    }
}
void YamlSection::Get(const char* key, std::string& out) {
    if (const YAML::Node n = Take(key)) {
        out = Scalar(key, n);
    }
}
void YamlSection::Get(const char* key, char& out) {
    if (const YAML::Node n = Take(key)) {
        const std::string s = Scalar(key, n);
        if (s.size() != 1) {
            Fail(key, n, "expected one character, got '" + s + "'");
        }
        out = s[0];
    }
}
void YamlSection::Get(const char* key, Eigen::Vector3d& out) {
    std::array<double, 3> a{out.x(), out.y(), out.z()};
    Get(key, a);
    out = {a[0], a[1], a[2]};
}

void YamlSection::GetWord(const char* key, std::string& out, std::span<const char* const> words) {
    const YAML::Node n = Take(key);
    if (!n) {
        return;
    }
    const std::string s = Scalar(key, n);
    std::string list;
    for (const char* w : words) {
        if (s == w) {
            out = s;
            return;
        }
        list += list.empty() ? w : std::string(", ") + w;
    }
    Fail(key, n, "expected one of " + list + ", got '" + s + "'");
}

void YamlSection::GetAddress(const char* key, std::string& out) {
    if (const YAML::Node n = Take(key)) {
        const std::string s = Scalar(key, n);
        if (!IsIpLiteral(s)) {
            Fail(key, n,
                 "expected an IPv4 or IPv6 address literal (e.g. 127.0.0.1, 0.0.0.0, ::1), got '" +
                     s + "'");
        }
        out = s;
    }
}

void YamlSection::GetHost(const char* key, std::string& out) {
    if (const YAML::Node n = Take(key)) {
        const std::string s = Scalar(key, n);
        if (!IsIpLiteral(s) && !IsHostName(s)) {
            Fail(key, n, "expected an IP address literal or a host name, got '" + s + "'");
        }
        out = s;
    }
}

void YamlSection::GetHostNames(const char* key,
                               std::vector<std::string>& out,
                               std::size_t max_items) {
    const YAML::Node n = Take(key);
    if (!n) {
        return;
    }
    if (!n.IsSequence()) {
        Fail(key, n, "expected a list of host names");
    }
    if (n.size() > max_items) {
        Fail(key, n, "at most " + std::to_string(max_items) + " host names");
    }
    std::vector<std::string> names;
    for (std::size_t i = 0; i < n.size(); ++i) {
        const std::string s = Scalar(key, n[i]);
        if (!IsHostName(s)) {
            Fail(key, n[i], "expected a host name, got '" + s + "'");
        }
        names.push_back(s);
    }
    out = std::move(names);
}

void YamlSection::GetBounded(const char* key, std::size_t& out, std::size_t lo, std::size_t hi) {
    if (const YAML::Node n = Take(key)) {
        out = static_cast<std::size_t>(
            Integer(key, n, static_cast<long long>(lo), static_cast<long long>(hi)));
    }
}

void YamlSection::GetBounded(const char* key, int& out, int lo, int hi) {
    if (const YAML::Node n = Take(key)) {
        out = static_cast<int>(Integer(key, n, lo, hi));
    }
}

void YamlSection::GetBounded(const char* key, double& out, double lo, double hi) {
    if (const YAML::Node n = Take(key)) {
        const double v = Number(key, n);
        if (v < lo || v > hi) {
            std::ostringstream os;
            os << "out of range [" << lo << ", " << hi << "]: " << n.Scalar();
            Fail(key, n, os.str());
        }
        out = v;
    }
}

void YamlSection::GetRange(const char* key, double& lo, double& hi) {
    std::array<double, 2> a{lo, hi};
    Get(key, a);
    if (Has(key) && !(a[0] < a[1])) {
        Fail(key, node_[key], "expected [min, max] with min < max");
    }
    lo = a[0];
    hi = a[1];
}

void YamlSection::GetSeconds(const char* key, int64_t& out_ns) {
    if (const YAML::Node n = Take(key)) {
        const double s = Number(key, n);
        if (s < 0.0 || s > 1e6) {
            Fail(key, n, "expected a duration in seconds in [0, 1e6]");
        }
        out_ns = static_cast<int64_t>(std::llround(s * 1e9));
    }
}

void YamlSection::GetMillis(const char* key, int64_t& out_ns) {
    if (const YAML::Node n = Take(key)) {
        const double ms = Number(key, n);
        if (ms < -1e6 || ms > 1e9) {
            Fail(key, n, "expected a duration in milliseconds");
        }
        out_ns = static_cast<int64_t>(std::llround(ms * 1e6));
    }
}

void YamlSection::Finish() const {
    if (const std::optional<YAML::Node> k = keys_.FirstUnread()) {
        throw ConfigError(source_ + ": unknown key '" + (path_.empty() ? "" : path_ + ".") +
                          k->Scalar() + "'" + Line(*k));
    }
}

}  // namespace hatch::daemon
