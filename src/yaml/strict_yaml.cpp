#include "strict_yaml.hpp"

#include <charconv>
#include <cmath>
#include <limits>
#include <map>
#include <string_view>
#include <system_error>
#include <utility>

namespace hatch::yaml {

namespace {

void WalkForDuplicates(const YAML::Node& n, const std::string& path) {
    if (n.IsSequence()) {
        for (std::size_t i = 0; i < n.size(); ++i) {
            WalkForDuplicates(n[i], path + "[" + std::to_string(i) + "]");
        }
        return;
    }
    if (!n.IsMap()) {
        return;
    }
    // Iterating a mapping yields every pair the parser saw, the dropped duplicates included.
    std::map<std::string, int> first_line;
    for (const auto& kv : n) {
        const std::string key = kv.first.IsScalar() ? kv.first.Scalar() : std::string("?");
        const std::string where = path.empty() ? key : path + "." + key;
        const int line = LineOf(kv.first);
        const auto [it, inserted] = first_line.emplace(key, line);
        if (!inserted) {
            throw DuplicateKeyError(where, line, it->second);
        }
        WalkForDuplicates(kv.second, where);
    }
}

/// The text of a scalar that the number and boolean rules may read: a quoted value is text
/// whatever it looks like (YAML's core schema), and a tag is a type these rules do not read.
std::string PlainText(const YAML::Node& n, const char* expected) {
    const std::string s = Text(n);
    const std::string& tag = n.Tag();
    if (tag == "!") {
        throw ValueError(std::string("expected ") + expected + ", got the quoted text '" + s + "'");
    }
    // "?" is what the parser gives a plain scalar; "" a node built in code.
    if (!tag.empty() && tag != "?") {
        throw ValueError(std::string("expected ") + expected + ", got '" + s + "' tagged " + tag);
    }
    return s;
}

/// An integer as written: its sign and magnitude, and whether the magnitude passes 64 bits (still
/// an integer, only out of every range).
struct Written {
    bool negative = false;
    std::uint64_t magnitude = 0;
    bool overflow = false;
};

/// An optional '-', then decimal digits without a leading zero, or 0x and hex digits. Anything
/// else is refused as not `expected`.
Written ParseInteger(const std::string& s, const std::string& expected) {
    Written w;
    std::string_view digits(s);
    if (digits.starts_with('-')) {
        w.negative = true;
        digits.remove_prefix(1);
    }
    int base = 10;
    if (digits.starts_with("0x") || digits.starts_with("0X")) {
        base = 16;
        digits.remove_prefix(2);
    } else if (digits.size() > 1 && digits[0] == '0' && digits[1] >= '0' && digits[1] <= '9') {
        throw ValueError("expected " + expected + ", got '" + s +
                         "': a leading zero is octal to some YAML readers and decimal to others; "
                         "write the number without it");
    }
    const char* end = digits.data() + digits.size();
    const auto [p, ec] = std::from_chars(digits.data(), end, w.magnitude, base);
    if (digits.empty() || p != end || (ec != std::errc{} && ec != std::errc::result_out_of_range)) {
        throw ValueError("expected " + expected + ", got '" + s + "'");
    }
    w.overflow = ec == std::errc::result_out_of_range;
    return w;
}

}  // namespace

DuplicateKeyError::DuplicateKeyError(std::string path, int line, int first_line)
    : std::invalid_argument("duplicate key '" + path + "' at line " + std::to_string(line) +
                            " (first at line " + std::to_string(first_line) +
                            "): YAML keeps only one of them; merge the two"),
      path_(std::move(path)),
      line_(line),
      first_line_(first_line) {}

void RejectDuplicateKeys(const YAML::Node& root) {
    WalkForDuplicates(root, "");
}

int LineOf(const YAML::Node& n) {
    const int line = n.Mark().line;  // yaml-cpp counts from 0, and -1 for no line
    return line >= 0 ? line + 1 : 0;
}

std::string Text(const YAML::Node& n) {
    if (n.IsScalar()) {
        return n.Scalar();
    }
    if (n.IsSequence() || n.IsMap()) {
        throw ValueError("expected a single value, got a list or mapping");
    }
    throw ValueError("expected a single value, got none");
}

double Number(const YAML::Node& n) {
    const std::string s = PlainText(n, "a number");
    double v = 0.0;
    const auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
    if (ec != std::errc{} || p != s.data() + s.size() || !std::isfinite(v)) {
        throw ValueError("expected a number, got '" + s + "'");
    }
    return v;
}

long long Integer(const YAML::Node& n, long long lo, long long hi) {
    const std::string s = PlainText(n, "an integer");
    const Written w = ParseInteger(s, "an integer");
    // The magnitude of the most negative long long is one more than the largest one.
    constexpr auto kMax = static_cast<std::uint64_t>(std::numeric_limits<long long>::max());
    const bool fits = !w.overflow && (w.negative ? w.magnitude <= kMax + 1 : w.magnitude <= kMax);
    long long v = 0;
    if (fits) {
        v = w.negative ? (w.magnitude == kMax + 1 ? std::numeric_limits<long long>::min()
                                                  : -static_cast<long long>(w.magnitude))
                       : static_cast<long long>(w.magnitude);
    }
    if (!fits || v < lo || v > hi) {
        throw ValueError("out of range [" + std::to_string(lo) + ", " + std::to_string(hi) +
                         "]: " + s);
    }
    return v;
}

std::uint64_t Unsigned64(const YAML::Node& n) {
    const std::string s = PlainText(n, "a non-negative integer");
    const Written w = ParseInteger(s, "a non-negative integer");
    if (w.negative || w.overflow) {
        throw ValueError("expected a non-negative integer, got '" + s + "'");
    }
    return w.magnitude;
}

bool Bool(const YAML::Node& n) {
    const std::string s = PlainText(n, "true or false");
    if (s == "true") {
        return true;
    }
    if (s == "false") {
        return false;
    }
    throw ValueError("expected true or false, got '" + s + "'");
}

YAML::Node MapKeys::Take(const std::string& key) {
    read_.insert(key);
    if (!node_ || !node_.IsMap()) {
        return YAML::Node(YAML::NodeType::Undefined);
    }
    YAML::Node n = node_[key];
    if (!n.IsDefined() || (empty_ == Empty::kAbsent && n.IsNull())) {
        return YAML::Node(YAML::NodeType::Undefined);
    }
    return n;
}

std::optional<YAML::Node> MapKeys::FirstUnread() const {
    if (!node_ || !node_.IsMap()) {
        return std::nullopt;
    }
    for (const auto& kv : node_) {
        if (read_.count(kv.first.Scalar()) == 0) {
            return kv.first;
        }
    }
    return std::nullopt;
}

}  // namespace hatch::yaml
