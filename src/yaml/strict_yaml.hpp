// The strict YAML rules that hatchd's config (src/daemon/yaml_reader.hpp) and hatch-sim's scenes
// (tools/hatch-sim/src/scene_yaml.cpp) are both read by, so that a value one file accepts means
// the same in the other and a value one refuses the other refuses too. yaml-cpp 0.7 on its own
// is looser than a config should be: `as<bool>()` takes yes/on/y/True, `as<double>()` takes a
// quoted '20', `as<int>()` reads 010 as octal 8, and a key written twice keeps its first value
// without a word.
//
// Each conversion throws ValueError with the reason alone; the reader that asked adds the file,
// the key path and the line in its own message style.
#pragma once

#include <yaml-cpp/yaml.h>

#include <cstdint>
#include <optional>
#include <set>
#include <stdexcept>
#include <string>
#include <utility>

namespace hatch::yaml {

/// Why a value breaks a rule ("expected a number, got 'x'"), without where it is.
class ValueError : public std::invalid_argument {
  public:
    using std::invalid_argument::invalid_argument;
};

/// A key that one mapping holds twice. what(): "duplicate key 'server.port' at line 4 (first at
/// line 2): YAML keeps only one of them; merge the two"; the reader prefixes its file name.
class DuplicateKeyError : public std::invalid_argument {
  public:
    DuplicateKeyError(std::string path, int line, int first_line);
    const std::string& path() const { return path_; }
    int line() const { return line_; }
    int first_line() const { return first_line_; }

  private:
    std::string path_;
    int line_;
    int first_line_;
};

/// Walks every mapping of the document (inside lists too) and throws DuplicateKeyError for the
/// first key a mapping holds twice; the path carries list indices ("zones[1].name").
void RejectDuplicateKeys(const YAML::Node& root);

/// The node's line counted from 1, or 0 when it has none (a node built in code).
int LineOf(const YAML::Node& n);

/// A single value as text: any scalar, quoted or not. Not a list, a mapping or an empty value.
std::string Text(const YAML::Node& n);

/// A finite number written plain (not quoted, no tag), as std::from_chars reads it: no '+',
/// no .inf or .nan, no digit separators.
double Number(const YAML::Node& n);

/// An integer in [lo, hi] written plain, in decimal ("-42") or hex ("0x04"). A decimal with a
/// leading zero ("010") is refused: YAML 1.1 readers take it as octal, 1.2 ones as decimal.
long long Integer(const YAML::Node& n, long long lo, long long hi);

/// The same forms without a sign, over the whole unsigned 64-bit range (a seed).
std::uint64_t Unsigned64(const YAML::Node& n);

/// Exactly `true` or `false`, written plain: YAML 1.1's yes/no/on/off/y/n and other spellings
/// are not booleans here.
bool Bool(const YAML::Node& n);

/// One mapping read key by key, the walk both readers share: every key asked for is marked, so
/// that what is left is the keys nobody reads (a misspelt key, or one of another version), which
/// both refuse. What an empty value means is the reader's: the config takes its default, a scene
/// refuses it.
class MapKeys {
  public:
    enum class Empty : uint8_t { kAbsent, kValue };
    /// `node` may be undefined or null: an absent or empty section, every key absent.
    MapKeys(YAML::Node node, Empty empty) : node_(std::move(node)), empty_(empty) {}

    /// False for a node that is neither a mapping nor empty: the reader says what it expected.
    bool IsMapOrNone() const { return !node_ || node_.IsNull() || node_.IsMap(); }
    /// The value of `key`, marked read; undefined when absent (or empty, under Empty::kAbsent).
    YAML::Node Take(const std::string& key);
    /// The first key of the mapping that no Take asked for: its key node (for its line).
    std::optional<YAML::Node> FirstUnread() const;
    const YAML::Node& node() const { return node_; }

  private:
    YAML::Node node_;
    Empty empty_;
    std::set<std::string> read_;
};

}  // namespace hatch::yaml
