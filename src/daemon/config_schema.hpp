// Every key of hatchd.yaml as one row of a table: its path, the field it sets (a typed accessor
// into DaemonConfig), its unit, its default as the documented file writes it, its range and a
// doc line. The table drives the reader (ParseConfig), what check-config prints
// (DescribeConfig) and the writer hatch-sim makes its hatchd.yaml with, so a key is declared
// once. Rules between keys (a token the page borrows from the server, poses the PT refuses) stay
// in config.cpp beside ParseConfig.
#pragma once

#include "config.hpp"
#include "yaml_reader.hpp"

#include <yaml-cpp/yaml.h>

#include <functional>
#include <limits>
#include <set>
#include <span>
#include <string>
#include <string_view>
#include <typeinfo>
#include <utility>

namespace hatch::daemon {

/// How a key's range is enforced.
enum class RangeCheck : uint8_t {
    kNone,
    /// While reading: "out of range [lo, hi]: value" (or the integer's own message), at the
    /// value's line; for a list of host names, hi is the most names.
    kRead,
    /// After reading, on the value as read or defaulted: "must be in [lo, hi]" (or "> lo",
    /// ">= lo" without an upper bound), followed by the key's note.
    kAfter,
};

struct KeyRange {
    double lo = -std::numeric_limits<double>::infinity();
    double hi = std::numeric_limits<double>::infinity();
    bool lo_open = false;
    bool hi_open = false;
    RangeCheck check = RangeCheck::kNone;
    const char* note = "";  ///< appended to a kAfter message (" degrees")

    bool Contains(double v) const;
    /// "[0, 5]", "(0, 4096]", "> 0", ">= 0"; empty without a check.
    std::string Text() const;
};

/// One key. The function pointers are made by the table's factory from the key's codec and its
/// accessor; nothing else fills them in.
struct ConfigKey {
    const char* path;  ///< "lidar.udp.port"
    /// The unit of the value as written ("m", "deg", "deg/s", "ms", "s", "Hz", "bytes", "MiB");
    /// "" for a count, a word or a flag. The key's name carries it too.
    const char* unit;
    /// The default as the documented config/hatchd.yaml writes it; nullptr when there is none
    /// to write: a required key, or one whose default follows other keys (see doc).
    const char* default_yaml;
    const char* doc;
    KeyRange range;
    bool required = false;  ///< the file must set it (the geofence)

    void (*read)(YamlSection& section, const ConfigKey& key, DaemonConfig& c) = nullptr;
    void (*describe)(YAML::Node parent, const ConfigKey& key, const DaemonConfig& c) = nullptr;
    /// The value as YAML text on one line; precision 0: the shortest text that reads back
    /// exactly, else that many significant digits.
    std::string (*write)(const DaemonConfig& c, int precision) = nullptr;
    /// Whether the (first) field the key sets in `c` is the object at `at` of type `type`: how
    /// ConfigYamlWriter finds a key by its field.
    bool (*binds)(const DaemonConfig& c, const void* at, const std::type_info& type) = nullptr;
    /// Whether two configs hold the same value for this key (as resolved).
    bool (*same)(const DaemonConfig& a, const DaemonConfig& b) = nullptr;

    /// The last part of the path ("port"), NUL-terminated.
    const char* Leaf() const;
};

/// The table, in the order check-config prints the keys.
std::span<const ConfigKey> ConfigKeys();
/// The key of `path`, or nullptr.
const ConfigKey* FindConfigKey(std::string_view path);

/// Reads every key under `top` (the document's root) in table order, section by section: the
/// required keys of a section first, then its keys and subsections, then `rules(path, section)`
/// (the section's cross-key rules, config.cpp), then the check for keys no row reads.
void ReadConfigKeys(YamlSection& top,
                    DaemonConfig& c,
                    const std::function<void(const std::string&, YamlSection&)>& rules);

/// The resolved value of every key, as check-config prints it.
YAML::Node DescribeConfigKeys(const DaemonConfig& c);

/// Writes a hatchd.yaml of chosen keys, taken from `values`: the caller names each key by its
/// field in `values` (so a key is chosen by a field the compiler checks, not by a string); the
/// schema gives the keys' names, their order and their formatting.
class ConfigYamlWriter {
  public:
    explicit ConfigYamlWriter(const DaemonConfig& values) : values_(values) {}
    /// Chooses the key that sets `field`, which must be a member of the values given.
    template <class T>
    ConfigYamlWriter& Add(const T& field) {
        fields_.emplace(static_cast<const void*>(&field), &typeid(T));
        return *this;
    }
    /// Chooses a row of the table itself (ConfigKeys()).
    ConfigYamlWriter& Add(const ConfigKey& key) {
        keys_.insert(&key);
        return *this;
    }
    /// The chosen keys in table order, nested by section; precision as ConfigKey::write.
    /// @throw std::logic_error for a field that no key sets.
    std::string Yaml(int precision = 0) const;

  private:
    const DaemonConfig& values_;
    std::set<std::pair<const void*, const std::type_info*>> fields_;
    std::set<const ConfigKey*> keys_;
};

}  // namespace hatch::daemon
