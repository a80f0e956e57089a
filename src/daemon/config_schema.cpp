#include "config_schema.hpp"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstring>
#include <numbers>
#include <sstream>
#include <stdexcept>
#include <tuple>
#include <type_traits>
#include <typeinfo>
#include <vector>

namespace hatch::daemon {

namespace {

constexpr double kDegToRad = std::numbers::pi / 180.0;
constexpr double kBytesPerMib = 1 << 20;
constexpr double kInf = std::numeric_limits<double>::infinity();
// Upper bounds of what costs memory (every count that sizes a buffer or a table has one).
constexpr double kMaxSocketBufferBytes = 256 << 20;
constexpr double kMaxMemoryBudgetMib = 4096.0;  // the unit's MemoryMax is 512M
constexpr auto kLogLevels = std::to_array<const char*>({"trace", "debug", "info", "warn", "error"});

// ------------------------------------------------------------------ text of one value

std::string Number(double v, int precision) {
    if (precision > 0) {
        std::ostringstream os;
        os.precision(precision);
        os << v;
        return os.str();
    }
    char buf[32];
    const auto r = std::to_chars(buf, buf + sizeof buf, v);
    return std::string(buf, r.ptr);
}

bool IsSpecialWord(std::string_view s) {
    // What a YAML 1.1 reader would take for a boolean or a null when written plain.
    for (const char* w : {"true", "false", "null", "yes", "no", "on", "off", "y", "n", "~"}) {
        if (s.size() == std::strlen(w) && std::equal(s.begin(), s.end(), w, [](char a, char b) {
                return std::tolower(static_cast<unsigned char>(a)) == b;
            })) {
            return true;
        }
    }
    return false;
}

// Plain when YAML reads it back as the same text and nothing else: a word or a path, or a
// dotted IPv4 literal; quoted otherwise (an empty text, a number-like word such as "0").
std::string Text(const std::string& s) {
    const auto word_char = [](char c) {
        return std::isalnum(static_cast<unsigned char>(c)) != 0 || c == '_' || c == '.' ||
               c == '/' || c == '-';
    };
    const bool words = !s.empty() && std::all_of(s.begin(), s.end(), word_char);
    const bool starts_word = !s.empty() && (std::isalpha(static_cast<unsigned char>(s[0])) != 0 ||
                                            s[0] == '/' || s[0] == '_');
    const bool dotted_ip = !s.empty() && std::count(s.begin(), s.end(), '.') == 3 &&
                           std::all_of(s.begin(), s.end(), [](char c) {
                               return c == '.' || std::isdigit(static_cast<unsigned char>(c));
                           });
    if (words && ((starts_word && !IsSpecialWord(s)) || dotted_ip)) {
        return s;
    }
    std::string q = "\"";
    for (const char c : s) {
        if (c == '"' || c == '\\') {
            q += '\\';
        }
        q += c;
    }
    return q + "\"";
}

template <class T>
std::string Value(const T& v, int precision) {
    if constexpr (std::is_same_v<T, bool>) {
        return v ? "true" : "false";
    } else if constexpr (std::is_same_v<T, char>) {
        return Text(std::string(1, v));
    } else if constexpr (std::is_floating_point_v<T>) {
        return Number(v, precision);
    } else if constexpr (std::is_integral_v<T>) {
        return std::to_string(v);
    } else if constexpr (std::is_same_v<T, std::string>) {
        return Text(v);
    } else {
        // A list: Eigen::Vector3d, std::array, std::vector<std::string>.
        std::string out = "[";
        bool first = true;
        for (const auto& e : v) {
            out += (first ? "" : ", ") + Value(e, precision);
            first = false;
        }
        return out + "]";
    }
}

YAML::Node FlowSeq(std::initializer_list<double> v) {
    YAML::Node n(YAML::NodeType::Sequence);
    for (const double d : v) {
        n.push_back(d);
    }
    n.SetStyle(YAML::EmitterStyle::Flow);
    return n;
}

// A value as check-config prints it (lists in flow style).
template <class T>
YAML::Node Described(const T& v) {
    if constexpr (std::is_same_v<T, char>) {
        return YAML::Node(std::string(1, v));
    } else if constexpr (std::is_same_v<T, Eigen::Vector3d>) {
        return FlowSeq({v.x(), v.y(), v.z()});
    } else if constexpr (std::is_same_v<T, std::vector<std::string>>) {
        YAML::Node n(YAML::NodeType::Sequence);
        for (const std::string& s : v) {
            n.push_back(s);
        }
        n.SetStyle(YAML::EmitterStyle::Flow);
        return n;
    } else {
        return YAML::Node(v);
    }
}

void CheckAfter(YamlSection& s, const ConfigKey& k, double v) {
    if (k.range.check == RangeCheck::kAfter && !k.range.Contains(v)) {
        s.Invalid(k.Leaf(), "must be " + k.range.Text() + k.range.note);
    }
}

// ------------------------------------------------------------------ codecs
// A codec reads, prints and writes one kind of field; the accessor (a generic lambda from the
// table) gives it the field of a config, const or not.

struct Plain {
    template <class F>
    static void Read(YamlSection& s, const ConfigKey& k, F& f) {
        if constexpr (std::is_same_v<F, int> || std::is_same_v<F, std::size_t> ||
                      std::is_same_v<F, double>) {
            if (k.range.check == RangeCheck::kRead) {
                s.GetBounded(k.Leaf(), f, static_cast<F>(k.range.lo), static_cast<F>(k.range.hi));
                return;
            }
        }
        s.Get(k.Leaf(), f);
        if constexpr (std::is_arithmetic_v<F>) {
            CheckAfter(s, k, static_cast<double>(f));
        }
    }
    template <class F>
    static YAML::Node Describe(const F& f) {
        return Described(f);
    }
    template <class F>
    static std::string Write(const F& f, int precision) {
        return Value(f, precision);
    }
};

/// A bind address: an IP literal.
struct Address : Plain {
    static void Read(YamlSection& s, const ConfigKey& k, std::string& f) {
        s.GetAddress(k.Leaf(), f);
    }
};

/// A peer: an IP literal or a host name.
struct Host : Plain {
    static void Read(YamlSection& s, const ConfigKey& k, std::string& f) { s.GetHost(k.Leaf(), f); }
};

struct HostNames : Plain {
    static void Read(YamlSection& s, const ConfigKey& k, std::vector<std::string>& f) {
        s.GetHostNames(k.Leaf(), f, static_cast<std::size_t>(k.range.hi));
    }
};

/// A token: check-config shows only whether it is set.
struct Secret : Plain {
    static YAML::Node Describe(const std::string& f) {
        return YAML::Node(f.empty() ? "" : "(set)");
    }
};

template <const auto& Table>
struct Enum {
    template <class F>
    static void Read(YamlSection& s, const ConfigKey& k, F& f) {
        s.GetEnum(k.Leaf(), f, Table);
    }
    template <class F>
    static YAML::Node Describe(const F& f) {
        return YAML::Node(NameOf(Table, f));
    }
    template <class F>
    static std::string Write(const F& f, int /*precision*/) {
        return Text(NameOf(Table, f));
    }
};

/// A text that must be one of a list of words.
template <const auto& Words>
struct Word : Plain {
    static void Read(YamlSection& s, const ConfigKey& k, std::string& f) {
        s.GetWord(k.Leaf(), f, Words);
    }
};

/// The factor a field holds its key's value in, as a type: clang 14 (the sanitizer and fuzz
/// trees' compiler) takes no double as a template argument.
struct SameUnit {
    static constexpr double kFactor = 1.0;
};
struct DegreesToRadians {
    static constexpr double kFactor = kDegToRad;
};

/// A number (or a list of numbers) the file gives in one unit and the field holds in another:
/// field = value · Unit::kFactor. The field goes through value and back even when the key is
/// absent, as the reader always did.
template <class Unit>
struct Scaled {
    static constexpr double Factor = Unit::kFactor;
    static double ToKey(double f) { return f / Factor; }
    template <std::size_t N>
    static std::array<double, N> ToKey(const std::array<double, N>& f) {
        std::array<double, N> v{};
        for (std::size_t i = 0; i < N; ++i) {
            v[i] = f[i] / Factor;
        }
        return v;
    }
    template <class F>
    static void Read(YamlSection& s, const ConfigKey& k, F& f) {
        auto v = ToKey(f);
        s.Get(k.Leaf(), v);
        if constexpr (std::is_same_v<F, double>) {
            f = v * Factor;
        } else {
            for (std::size_t i = 0; i < f.size(); ++i) {
                f[i] = v[i] * Factor;
            }
        }
    }
    template <class F>
    static YAML::Node Describe(const F& f) {
        if constexpr (std::is_same_v<F, double>) {
            return YAML::Node(ToKey(f));
        } else {
            YAML::Node n(YAML::NodeType::Sequence);
            for (const double v : ToKey(f)) {
                n.push_back(v);
            }
            n.SetStyle(YAML::EmitterStyle::Flow);
            return n;
        }
    }
    template <class F>
    static std::string Write(const F& f, int precision) {
        return Value(ToKey(f), precision);
    }
};

/// [min, max] into two fields (min < max), each field = value · Unit::kFactor.
template <class Unit = SameUnit>
struct MinMax {
    static constexpr double Factor = Unit::kFactor;
    static void Read(YamlSection& s, const ConfigKey& k, std::tuple<double&, double&> f) {
        double lo = std::get<0>(f) / Factor, hi = std::get<1>(f) / Factor;
        s.GetRange(k.Leaf(), lo, hi);
        std::get<0>(f) = lo * Factor;
        std::get<1>(f) = hi * Factor;
    }
    static YAML::Node Describe(std::tuple<const double&, const double&> f) {
        return FlowSeq({std::get<0>(f) / Factor, std::get<1>(f) / Factor});
    }
    static std::string Write(std::tuple<const double&, const double&> f, int precision) {
        return "[" + Number(std::get<0>(f) / Factor, precision) + ", " +
               Number(std::get<1>(f) / Factor, precision) + "]";
    }
};

/// A duration the file gives in milliseconds (may be negative: a latency) and the field holds
/// in nanoseconds.
struct Millis {
    static void Read(YamlSection& s, const ConfigKey& k, int64_t& f) { s.GetMillis(k.Leaf(), f); }
    static YAML::Node Describe(const int64_t& f) {
        return YAML::Node(static_cast<double>(f) * 1e-6);
    }
    static std::string Write(const int64_t& f, int precision) {
        return Number(static_cast<double>(f) * 1e-6, precision);
    }
};

/// A duration the file gives in seconds and the field holds in nanoseconds.
struct Seconds {
    static double ToKey(int64_t f) { return static_cast<double>(f) * 1e-9; }
    static void Read(YamlSection& s, const ConfigKey& k, int64_t& f) {
        s.GetSeconds(k.Leaf(), f);
        CheckAfter(s, k, ToKey(f));
    }
    static YAML::Node Describe(const int64_t& f) { return YAML::Node(ToKey(f)); }
    static std::string Write(const int64_t& f, int precision) {
        return Number(ToKey(f), precision);
    }
};

/// A size the file gives in MiB and the field holds in bytes.
struct Mib {
    static double ToKey(std::size_t f) { return static_cast<double>(f) / kBytesPerMib; }
    static void Read(YamlSection& s, const ConfigKey& k, std::size_t& f) {
        double mib = ToKey(f);
        s.Get(k.Leaf(), mib);
        CheckAfter(s, k, mib);
        f = static_cast<std::size_t>(mib * kBytesPerMib);
    }
    static YAML::Node Describe(const std::size_t& f) { return YAML::Node(ToKey(f)); }
    static std::string Write(const std::size_t& f, int precision) {
        return Number(ToKey(f), precision);
    }
};

/// One key that sets several fields (the first as read, the others copied from it): the
/// accessor gives them as a tuple.
template <class Inner>
struct Tied {
    template <class... F>
    static void Read(YamlSection& s, const ConfigKey& k, std::tuple<F&...> f) {
        Inner::Read(s, k, std::get<0>(f));
        std::apply([](auto& first, auto&... rest) { ((rest = first), ...); }, f);
    }
    template <class T>
    static YAML::Node Describe(const T& f) {
        return Inner::Describe(std::get<0>(f));
    }
    template <class T>
    static std::string Write(const T& f, int precision) {
        return Inner::Write(std::get<0>(f), precision);
    }
};

/// scan.park_deg: [pan, tilt], or unset (the sweep's start), printed as resolved so that it
/// loads back the same.
struct Park {
    static std::array<double, 2> Resolved(const ScanSection& sc) {
        if (sc.has_park) {
            return {sc.park_pan_deg, sc.park_tilt_deg};
        }
        const bool swipe = sc.mode == ScanMode::kSwipe;
        return {swipe ? sc.hold_pan_deg : sc.from_deg, swipe ? sc.from_deg : sc.hold_pan_deg};
    }
    static void Read(YamlSection& s, const ConfigKey& k, ScanSection& sc) {
        sc.has_park = s.Has(k.Leaf());
        std::array<double, 2> park{sc.park_pan_deg, sc.park_tilt_deg};
        s.Get(k.Leaf(), park);
        sc.park_pan_deg = park[0];
        sc.park_tilt_deg = park[1];
    }
    static YAML::Node Describe(const ScanSection& sc) {
        const std::array<double, 2> p = Resolved(sc);
        return FlowSeq({p[0], p[1]});
    }
    static std::string Write(const ScanSection& sc, int precision) {
        return Value(Resolved(sc), precision);
    }
};

/// A [min, max] the file may give or leave out (a pan wrap, a target's limits): the accessor's
/// first field says whether it was given.
struct OptionalMinMax {
    static void Read(YamlSection& s, const ConfigKey& k, std::tuple<bool&, double&, double&> f) {
        std::get<0>(f) = s.Has(k.Leaf());
        s.GetRange(k.Leaf(), std::get<1>(f), std::get<2>(f));
    }
    static YAML::Node Describe(std::tuple<const bool&, const double&, const double&> f) {
        return FlowSeq({std::get<1>(f), std::get<2>(f)});
    }
    static std::string Write(std::tuple<const bool&, const double&, const double&> f,
                             int precision) {
        return "[" + Number(std::get<1>(f), precision) + ", " + Number(std::get<2>(f), precision) +
               "]";
    }
};

// Accessors: a generic lambda gives the field of a config (or a signal's spec), const or not.
#define HATCH_FIELD(expr)  \
    [](auto& c) -> auto& { \
        return expr;       \
    }
#define HATCH_FIELDS(...) [](auto& c) { return std::tie(__VA_ARGS__); }

/// Which signals of the register map read a key.
enum class SignalKind : uint8_t { kAny, kAngle, kPlatform };
/// When check-config prints it for an enabled signal.
enum class Shown : uint8_t { kAlways, kBitSignals, kWhenGiven };

/// One key of a signal (pt.registers.signals.<name>.<key>): the row's `key` holds its name, unit
/// and doc, and the codec's functions on a SignalSpec.
struct SignalKey {
    ConfigKey key;
    SignalKind kind;
    Shown shown;
    void (*read)(YamlSection& s, const ConfigKey& key, pt::SignalSpec& spec) = nullptr;
    YAML::Node (*describe)(const pt::SignalSpec& spec) = nullptr;
    std::string (*write)(const pt::SignalSpec& spec, int precision) = nullptr;
    bool (*given)(const pt::SignalSpec& spec) = nullptr;
    bool (*same)(const pt::SignalSpec& a, const pt::SignalSpec& b) = nullptr;

    bool ReadBy(pt::Signal s) const {
        return kind == SignalKind::kAny ||
               (kind == SignalKind::kPlatform) == pt::IsPlatformSignal(s);
    }
    bool ShownFor(pt::Signal s, const pt::SignalSpec& spec) const {
        return ReadBy(s) &&
               (shown == Shown::kAlways || (shown == Shown::kBitSignals && pt::IsBitSignal(s)) ||
                (shown == Shown::kWhenGiven && given(spec)));
    }
};

template <class Codec, class Acc>
SignalKey Sig(const char* name,
              const char* unit,
              const char* doc,
              SignalKind kind,
              Shown shown,
              Codec /*codec*/,
              Acc /*accessor*/) {
    SignalKey k{ConfigKey{name, unit, nullptr, doc, {}}, kind, shown};
    k.read = [](YamlSection& s, const ConfigKey& key, pt::SignalSpec& spec) {
        auto&& f = Acc{}(spec);
        Codec::Read(s, key, f);
    };
    k.describe = [](const pt::SignalSpec& spec) { return Codec::Describe(Acc{}(spec)); };
    k.write = [](const pt::SignalSpec& spec, int precision) {
        return Codec::Write(Acc{}(spec), precision);
    };
    k.given = [](const pt::SignalSpec& spec) {
        if constexpr (std::is_same_v<Codec, OptionalMinMax>) {
            return std::get<0>(Acc{}(spec));
        } else {
            return true;
        }
    };
    k.same = [](const pt::SignalSpec& a, const pt::SignalSpec& b) { return Acc{}(a) == Acc{}(b); };
    return k;
}

// In the order check-config prints them.
const std::vector<SignalKey>& SignalKeys() {
    using K = SignalKind;
    static const std::vector<SignalKey> keys = {
        Sig("table", "", "holding, input, coil or discrete", K::kAny, Shown::kAlways,
            Enum<pt::kTableNames>{}, HATCH_FIELD(c.table)),
        Sig("address", "", "0-based PDU address", K::kAny, Shown::kAlways, Plain{},
            HATCH_FIELD(c.address)),
        Sig("bit", "", "status bits: the bit (0..15) in the register", K::kAny, Shown::kBitSignals,
            Plain{}, HATCH_FIELD(c.bit)),
        Sig("active_high", "", "status bits: set means true", K::kAny, Shown::kBitSignals, Plain{},
            HATCH_FIELD(c.active_high)),
        Sig("type", "", "int16, uint16, int32, uint32 or float32", K::kAny, Shown::kAlways,
            Enum<pt::kValueTypeNames>{}, HATCH_FIELD(c.type)),
        Sig("word_order", "", "big or little (32-bit values: CDAB = little words)", K::kAny,
            Shown::kAlways, Enum<pt::kOrderNames>{}, HATCH_FIELD(c.word_order)),
        Sig("byte_order", "", "big or little", K::kAny, Shown::kAlways, Enum<pt::kOrderNames>{},
            HATCH_FIELD(c.byte_order)),
        Sig("scale", "", "value = scale · raw + offset (deg or m per count)", K::kAny,
            Shown::kAlways, Plain{}, HATCH_FIELD(c.scale)),
        // Metres: an offset in metres, no wrap, no limits (an unknown key if given).
        Sig("offset_m", "m", "platform positions: the offset", K::kPlatform, Shown::kAlways,
            Plain{}, HATCH_FIELD(c.offset)),
        Sig("offset_deg", "deg", "angles: the offset", K::kAngle, Shown::kAlways, Plain{},
            HATCH_FIELD(c.offset)),
        Sig("invert", "", "negate the value", K::kAny, Shown::kAlways, Plain{},
            HATCH_FIELD(c.invert)),
        Sig("wrap_deg", "deg", "[min, max) of a continuous pan axis", K::kAngle, Shown::kWhenGiven,
            OptionalMinMax{}, HATCH_FIELDS(c.wrap, c.wrap_min_deg, c.wrap_max_deg)),
        Sig("limits_deg", "deg", "[min, max] a target or speed may be (deg/s for speeds)",
            K::kAngle, Shown::kWhenGiven, OptionalMinMax{},
            HATCH_FIELDS(c.has_limits, c.min_deg, c.max_deg)),
    };
    return keys;
}

/// pt.registers.signals: a map given in the file replaces the default one as a whole; each
/// signal reads the keys of its kind (SignalKeys()).
struct Signals {
    static void Read(YamlSection& regs, const ConfigKey& k, pt::RegisterMapConfig& map) {
        YamlSection sig = regs.Child(k.Leaf());
        if (!regs.Has(k.Leaf())) {
            return;
        }
        for (auto& spec : map.signals) {
            spec = pt::SignalSpec{};
        }
        for (std::size_t i = 0; i < pt::kSignalCount; ++i) {
            const auto signal = static_cast<pt::Signal>(i);
            const std::string name(pt::SignalName(signal));
            YamlSection one = sig.Child(name.c_str());
            if (!sig.Has(name.c_str())) {
                continue;
            }
            pt::SignalSpec& spec = map[signal];
            spec.enabled = true;
            for (const SignalKey& row : SignalKeys()) {
                if (row.ReadBy(signal)) {
                    row.read(one, row.key, spec);
                }
            }
            one.Finish();
        }
        sig.Finish();
    }
    static YAML::Node Describe(const pt::RegisterMapConfig& map) {
        YAML::Node out;
        for (std::size_t i = 0; i < pt::kSignalCount; ++i) {
            const auto sig = static_cast<pt::Signal>(i);
            if (!map[sig].enabled) {
                continue;
            }
            YAML::Node n = out[std::string(pt::SignalName(sig))];
            for (const SignalKey& row : SignalKeys()) {
                if (row.ShownFor(sig, map[sig])) {
                    n[row.key.path] = row.describe(map[sig]);
                }
            }
        }
        return out;
    }
    static std::string Write(const pt::RegisterMapConfig& map, int precision) {
        std::string out;
        for (std::size_t i = 0; i < pt::kSignalCount; ++i) {
            const auto sig = static_cast<pt::Signal>(i);
            if (!map[sig].enabled) {
                continue;
            }
            std::string one;
            for (const SignalKey& row : SignalKeys()) {
                if (row.ShownFor(sig, map[sig])) {
                    one += (one.empty() ? "" : ", ") + std::string(row.key.path) + ": " +
                           row.write(map[sig], precision);
                }
            }
            out += (out.empty() ? "" : ", ") + std::string(pt::SignalName(sig)) + ": {" + one + "}";
        }
        return "{" + out + "}";
    }
    static bool Same(const pt::SignalSpec& a, const pt::SignalSpec& b) {
        return a.enabled == b.enabled &&
               std::all_of(SignalKeys().begin(), SignalKeys().end(),
                           [&](const SignalKey& row) { return row.same(a, b); });
    }
};

template <class Codec>
struct IsTied : std::false_type {};
template <class I>
struct IsTied<Tied<I>> : std::true_type {
    using Inner = I;
};

// What `same` compares: the field as the key resolves it.
template <class Codec, class T>
auto Comparable(const T& f) {
    if constexpr (std::is_same_v<Codec, Park>) {
        return Park::Resolved(f);
    } else if constexpr (std::is_same_v<Codec, Signals>) {
        std::array<pt::SignalSpec, pt::kSignalCount> all;
        for (std::size_t i = 0; i < pt::kSignalCount; ++i) {
            all[i] = f[static_cast<pt::Signal>(i)];
        }
        return all;
    } else if constexpr (std::is_same_v<T, Eigen::Vector3d>) {
        return std::array<double, 3>{f.x(), f.y(), f.z()};
    } else if constexpr (IsTied<Codec>::value) {
        // The key's value; the fields it is copied into follow it (the PT track's staleness
        // has a default of its own that the key always replaces).
        return Comparable<typename IsTied<Codec>::Inner>(std::get<0>(f));
    } else {
        return f;
    }
}

template <class Codec, class T>
bool SameValue(const T& a, const T& b) {
    if constexpr (std::is_same_v<Codec, Signals>) {
        const auto x = Comparable<Codec>(a), y = Comparable<Codec>(b);
        for (std::size_t i = 0; i < x.size(); ++i) {
            if (!Signals::Same(x[i], y[i])) {
                return false;
            }
        }
        return true;
    } else {
        return Comparable<Codec>(a) == Comparable<Codec>(b);
    }
}

template <class T>
struct IsTuple : std::false_type {};
template <class... T>
struct IsTuple<std::tuple<T...>> : std::true_type {};

// Whether `f` (a key's field, or the first of its tied fields) is the object at `at` of type
// `type`: a struct and its first member share an address, so the type tells them apart.
template <class T>
bool IsField(const T& f, const void* at, const std::type_info& type) {
    if constexpr (IsTuple<T>::value) {
        return IsField(std::get<0>(f), at, type);
    } else {
        return static_cast<const void*>(&f) == at && typeid(T) == type;
    }
}

// One row: the codec and the accessor are types, turned into the row's function pointers here.
template <class Codec, class Acc>
ConfigKey Key(const char* path,
              const char* unit,
              const char* default_yaml,
              const char* doc,
              Codec /*codec*/,
              Acc /*accessor*/,
              KeyRange range = {}) {
    ConfigKey k{path, unit, default_yaml, doc, range};
    k.read = [](YamlSection& s, const ConfigKey& key, DaemonConfig& c) {
        auto&& f = Acc{}(c);
        Codec::Read(s, key, f);
    };
    k.describe = [](YAML::Node parent, const ConfigKey& key, const DaemonConfig& c) {
        // A map of no entries (no signal enabled) is left out, as no key of it was printed.
        const YAML::Node value = Codec::Describe(Acc{}(c));
        if (value.IsDefined() && !value.IsNull()) {
            parent[key.Leaf()] = value;
        }
    };
    k.write = [](const DaemonConfig& c, int precision) {
        return Codec::Write(Acc{}(c), precision);
    };
    k.binds = [](const DaemonConfig& c, const void* at, const std::type_info& type) {
        return IsField(Acc{}(c), at, type);
    };
    k.same = [](const DaemonConfig& a, const DaemonConfig& b) {
        return SameValue<Codec>(Acc{}(a), Acc{}(b));
    };
    return k;
}

ConfigKey Required(ConfigKey k) {
    k.required = true;
    return k;
}

constexpr KeyRange Bounded(double lo, double hi) {
    return {lo, hi, false, false, RangeCheck::kRead, ""};
}
constexpr KeyRange Within(double lo, double hi, const char* note = "") {
    return {lo, hi, false, false, RangeCheck::kAfter, note};
}
constexpr KeyRange Open(double lo, double hi) {
    return {lo, hi, true, true, RangeCheck::kAfter, ""};
}
constexpr KeyRange Above(double lo) {
    return {lo, kInf, true, false, RangeCheck::kAfter, ""};
}
constexpr KeyRange UpTo(double lo_open, double hi) {
    return {lo_open, hi, true, false, RangeCheck::kAfter, ""};
}
constexpr KeyRange AtLeast(double lo) {
    return {lo, kInf, false, false, RangeCheck::kAfter, ""};
}

// Accessors: a generic lambda gives the field of a config, const or not.
#define HATCH_FIELD(expr)  \
    [](auto& c) -> auto& { \
        return expr;       \
    }
#define HATCH_FIELDS(...) [](auto& c) { return std::tie(__VA_ARGS__); }

const std::vector<ConfigKey>& Table() {
    static const std::vector<ConfigKey> keys = {
        // ---------------------------------------------------------------- lidar
        Key("lidar.transport", "", "tcp",
            "tcp: connect to the M8 (it serves TCP 4141); udp: receive datagrams",
            Enum<kLidarTransportNames>{}, HATCH_FIELD(c.lidar.transport)),
        Key("lidar.host", "", "127.0.0.1", "the M8's address (tcp)", Host{},
            HATCH_FIELD(c.lidar.tcp.host)),
        Key("lidar.port", "", "4141",
            "the M8's data port (tcp), or the port to receive on (udp.port wins)", Tied<Plain>{},
            HATCH_FIELDS(c.lidar.tcp.port, c.lidar.udp.port)),
        Key("lidar.connect_timeout_ms", "ms", "2000", "resolve + connect must finish within this",
            Plain{}, HATCH_FIELD(c.lidar.tcp.connect_timeout_ms)),
        Key("lidar.silence_timeout_ms", "ms", "1000",
            "no byte for this long: drop the connection and reconnect", Plain{},
            HATCH_FIELD(c.lidar.tcp.silence_timeout_ms)),
        Key("lidar.backoff_initial_ms", "ms", "100",
            "first wait before reconnecting; doubles after each failure", Plain{},
            HATCH_FIELD(c.lidar.tcp.backoff_initial_ms)),
        Key("lidar.backoff_max_ms", "ms", "5000", "longest wait between reconnects", Plain{},
            HATCH_FIELD(c.lidar.tcp.backoff_max_ms)),
        Key("lidar.receive_buffer_bytes", "bytes", "0",
            "SO_RCVBUF of the TCP socket; 0 keeps the kernel default", Plain{},
            HATCH_FIELD(c.lidar.tcp.receive_buffer_bytes), Bounded(0, kMaxSocketBufferBytes)),
        Key("lidar.udp.bind", "", "0.0.0.0", "address to receive M8 datagrams on", Address{},
            HATCH_FIELD(c.lidar.udp.bind_address)),
        Key("lidar.udp.port", "", "4141", "the port to receive M8 datagrams on", Plain{},
            HATCH_FIELD(c.lidar.udp.port)),
        Key("lidar.udp.receive_buffer_bytes", "bytes", "4194304",
            "SO_RCVBUF wanted; a kernel clamp is logged at start-up", Plain{},
            HATCH_FIELD(c.lidar.udp.receive_buffer_bytes), Bounded(0, kMaxSocketBufferBytes)),
        Key("lidar.returns", "", "\"0\"",
            "\"0\" (strongest, the M8 default), \"1\" (first), \"2\" (last) or all",
            Tied<Enum<m8::kReturnSelectionNames>>{},
            HATCH_FIELDS(c.lidar.decoder.return_selection, c.lidar.points.return_selection)),
        Key("lidar.min_range_m", "m", "0.0", "returns outside [min, max] are dropped (inclusive)",
            Plain{}, HATCH_FIELD(c.lidar.points.min_range_m)),
        Key("lidar.max_range_m", "m", "500.0", "the upper end of the kept ranges", Plain{},
            HATCH_FIELD(c.lidar.points.max_range_m)),
        Key("lidar.vertical_angles_deg", "deg",
            "[-18.248992253814283, -15.424023844921761, -12.490995595867565, -9.464976296663634, "
            "-6.360003413290677, -3.1970013644268698, 0, 3.1970013644268698]",
            "the unit's own beam elevations in packet order (index 0 lowest); default: the "
            "vendor table (docs/m8-wire.md \"Geometry\")",
            Scaled<DegreesToRadians>{}, HATCH_FIELD(c.lidar.points.vertical_angles_rad)),
        Key("lidar.mount.xyz_m", "m", "[0.0, 0.0, 0.0]", "M8 measurement centre in T (t_TL)",
            Plain{}, HATCH_FIELD(c.lidar.mount_xyz_m)),
        Key("lidar.mount.rpy_deg", "deg", "[0.0, 90.0, 0.0]",
            "R_TL = Rz(yaw)·Ry(pitch)·Rx(roll); [0, 90, 0] = the swipe mount", Plain{},
            HATCH_FIELD(c.lidar.mount_rpy_deg)),
        Key("lidar.mount.sigma_deg", "deg", "0.0",
            "how well rpy_deg is known (1 σ, each angle), into each corner's σ; 0 = exact", Plain{},
            HATCH_FIELD(c.lidar.mount_sigma_deg), Within(0.0, 5.0, " degrees")),
        // ---------------------------------------------------------------- pt
        Key("pt.link", "", "tcp", "tcp (Modbus/TCP) or rtu (Modbus RTU on a serial line)",
            Enum<pt::kLinkKindNames>{}, HATCH_FIELD(c.pt.poller.link)),
        Key("pt.tcp.host", "", "127.0.0.1", "the PT's Modbus/TCP server", Host{},
            HATCH_FIELD(c.pt.poller.tcp.host)),
        Key("pt.tcp.port", "", "502", "its port", Plain{}, HATCH_FIELD(c.pt.poller.tcp.port)),
        Key("pt.rtu.device", "", "/dev/ttyUSB0", "the serial device", Plain{},
            HATCH_FIELD(c.pt.poller.rtu.device)),
        Key("pt.rtu.baud", "", "19200", "line speed, bit/s", Plain{},
            HATCH_FIELD(c.pt.poller.rtu.baud)),
        Key("pt.rtu.parity", "", "N", "N, E or O", Plain{}, HATCH_FIELD(c.pt.poller.rtu.parity)),
        Key("pt.rtu.data_bits", "", "8", "data bits per character", Plain{},
            HATCH_FIELD(c.pt.poller.rtu.data_bits)),
        Key("pt.rtu.stop_bits", "", "1", "stop bits per character", Plain{},
            HATCH_FIELD(c.pt.poller.rtu.stop_bits)),
        Key("pt.rtu.rs485", "", "false", "kernel RS-485 direction control (TIOCSRS485)", Plain{},
            HATCH_FIELD(c.pt.poller.rtu.rs485)),
        Key("pt.unit_id", "", "1", "Modbus unit (slave) id; RTU 1..247", Plain{},
            HATCH_FIELD(c.pt.poller.unit_id)),
        Key("pt.poll_rate_hz", "Hz", "50.0",
            "absolute-time pacing; an overrun skips a poll, never bursts", Plain{},
            HATCH_FIELD(c.pt.poller.poll_rate_hz)),
        Key("pt.response_timeout_ms", "ms", "100", "covers the whole reply", Millis{},
            HATCH_FIELD(c.pt.poller.response_timeout_ns)),
        Key("pt.max_consecutive_timeouts", "", "3", "then close and reconnect (with backoff)",
            Plain{}, HATCH_FIELD(c.pt.poller.max_consecutive_timeouts)),
        Key("pt.reconnect_min_ms", "ms", "50", "first wait before reconnecting", Millis{},
            HATCH_FIELD(c.pt.poller.reconnect_min_ns)),
        Key("pt.reconnect_max_ms", "ms", "500", "longest wait between reconnects", Millis{},
            HATCH_FIELD(c.pt.poller.reconnect_max_ns)),
        Key("pt.stale_after_ms", "ms", "200",
            "no sample for this long: the PT link is stale, firings wait then drop", Tied<Millis>{},
            HATCH_FIELDS(c.pt.poller.stale_after_ns, c.pt.track.stale_after_ns)),
        Key("pt.frozen_polls", "", "10",
            "angles unchanged for this many polls while moving: frozen", Plain{},
            HATCH_FIELD(c.pt.poller.frozen_polls)),
        Key("pt.latency_ms", "ms", "0.0",
            "L: the reported angle was true L before the sample time (docs/frames.md)", Millis{},
            HATCH_FIELD(c.pt.track.latency_ns)),
        Key("pt.latency_sigma_ms", "ms", "0.0",
            "how well L is known (1 σ; hatchd calibrate's ±); 0 = exact", Plain{},
            HATCH_FIELD(c.pt.latency_sigma_ms), Within(0.0, 1000.0, " ms")),
        Key("pt.max_gap_ms", "ms", "100", "never interpolate across a longer gap between samples",
            Millis{}, HATCH_FIELD(c.pt.track.max_gap_ns)),
        Key("pt.max_extrapolation_ms", "ms", "30",
            "at most this far past the newest sample, flagged", Millis{},
            HATCH_FIELD(c.pt.track.max_extrapolation_ns)),
        Key("pt.pan_max_speed_deg_s", "deg/s", "60.0",
            "faster jumps between samples are rejected as impossible", Scaled<DegreesToRadians>{},
            HATCH_FIELD(c.pt.track.pan_max_speed_rad_s)),
        Key("pt.tilt_max_speed_deg_s", "deg/s", "60.0", "likewise for tilt",
            Scaled<DegreesToRadians>{}, HATCH_FIELD(c.pt.track.tilt_max_speed_rad_s)),
        Key("pt.tilt_range_deg", "deg", "[-90.0, 90.0]", "tilt readings outside are rejected",
            MinMax<DegreesToRadians>{},
            HATCH_FIELDS(c.pt.track.tilt_min_rad, c.pt.track.tilt_max_rad)),
        Key("pt.tilt_axis_offset_m", "m", "[0.0, 0.0, 0.0]",
            "t_BT: tilt axis relative to the pan axis, in B", Plain{},
            HATCH_FIELD(c.pt.tilt_axis_offset_m)),
        Key("pt.position_tolerance_deg", "deg", "0.1",
            "a commanded pose counts as reached this close", Plain{},
            HATCH_FIELD(c.pt.commander.position_tolerance_deg)),
        Key("pt.travel_speed_deg_s", "deg/s", "20.0", "speed to move to the sweep start", Plain{},
            HATCH_FIELD(c.pt.commander.travel_speed_deg_s)),
        Key("pt.use_in_position_bit", "", "true", "the PT's in-position bit ends a move", Plain{},
            HATCH_FIELD(c.pt.commander.use_in_position_bit)),
        Key("pt.registers.max_read_registers", "", "125", "per FC03/FC04 request (Modbus limit)",
            Plain{}, HATCH_FIELD(c.pt.registers.max_read_registers)),
        Key("pt.registers.max_gap_registers", "", "16", "reads merge across holes up to this size",
            Plain{}, HATCH_FIELD(c.pt.registers.max_gap_registers)),
        Key("pt.registers.signals", "", nullptr,
            "replaces the whole default map when given (the map config/hatchd.yaml shows)",
            Signals{}, HATCH_FIELD(c.pt.registers)),
        // ---------------------------------------------------------------- scan
        Key("scan.mode", "", "swipe",
            "swipe: tilt sweeps (the paper's choice, §6.1.2); circular: pan sweeps",
            Enum<kScanModeNames>{}, HATCH_FIELD(c.scan.mode)),
        Key("scan.trigger", "", "auto",
            "auto: sweep continuously; command: sweep on a JSON \"scan\" request",
            Enum<kScanTriggerNames>{}, HATCH_FIELD(c.scan.trigger)),
        Key("scan.from_deg", "deg", "-5.0", "sweep start on the scan axis", Plain{},
            HATCH_FIELD(c.scan.from_deg)),
        Key("scan.to_deg", "deg", "40.0", "sweep end on the scan axis", Plain{},
            HATCH_FIELD(c.scan.to_deg)),
        Key("scan.speed_deg_s", "deg/s", "8.0",
            "the paper's tilt rate; sweeps much faster or slower are travel", Plain{},
            HATCH_FIELD(c.scan.speed_deg_s), Above(0.0)),
        Key("scan.hold_deg", "deg", "0.0", "the other axis during a sweep (pan for swipe)", Plain{},
            HATCH_FIELD(c.scan.hold_pan_deg)),
        Key("scan.pause_s", "s", "0.0", "wait between sweeps in auto mode", Plain{},
            HATCH_FIELD(c.scan.pause_s)),
        Key("scan.bidirectional", "", "false",
            "true: from→to then to→from, no return leg (shows PT latency)", Plain{},
            HATCH_FIELD(c.scan.bidirectional)),
        Key("scan.min_sweep_deg", "deg", "10.0",
            "a shorter monotonic sweep is reported, not evaluated", Plain{},
            HATCH_FIELD(c.scan.segmenter.min_sweep_deg)),
        Key("scan.start_speed_deg_s", "deg/s", "1.0",
            "faster (confirm_samples in a row) opens a scan", Plain{},
            HATCH_FIELD(c.scan.segmenter.start_speed_deg_s)),
        Key("scan.stop_speed_deg_s", "deg/s", "0.3",
            "slower (confirm_samples in a row), or a reversal, closes it", Plain{},
            HATCH_FIELD(c.scan.segmenter.stop_speed_deg_s)),
        Key("scan.confirm_samples", "", "2", "samples in a row that open or close a scan", Plain{},
            HATCH_FIELD(c.scan.segmenter.confirm_samples)),
        Key("scan.max_scan_s", "s", "120.0", "a longer scan is closed", Plain{},
            HATCH_FIELD(c.scan.segmenter.max_scan_s)),
        Key("scan.max_sample_gap_s", "s", "0.5",
            "PT silence this long closes an open scan as incomplete", Plain{},
            HATCH_FIELD(c.scan.segmenter.max_sample_gap_s)),
        Key("scan.speed_tolerance", "", "0.5", "a scan runs within (1 ± this) × speed_deg_s",
            Plain{}, HATCH_FIELD(c.scan.segmenter.speed_tolerance)),
        Key("scan.max_lost_fraction", "", "0.2",
            "lost / (received + lost) firings of the scan, [0, 1]", Plain{},
            HATCH_FIELD(c.scan.loss.max_lost_fraction)),
        Key("scan.max_hole_deg", "deg", "2.0",
            "widest stretch of the sweep with no firing, degrees of the scan axis", Plain{},
            HATCH_FIELD(c.scan.loss.max_hole_deg)),
        Key("scan.park_deg", "deg", nullptr,
            "[pan, tilt] where \"stop\" sends the PT; unset: the sweep's start (from_deg, with "
            "hold_deg on the other axis)",
            Park{}, HATCH_FIELD(c.scan)),
        // ---------------------------------------------------------------- geofence
        Required(Key("geofence.x_m", "m", nullptr, "[min, max] in metres, P frame", MinMax<>{},
                     HATCH_FIELDS(c.hatch.geofence.x_min_m, c.hatch.geofence.x_max_m))),
        Required(Key("geofence.y_m", "m", nullptr, "[min, max] in metres, P frame", MinMax<>{},
                     HATCH_FIELDS(c.hatch.geofence.y_min_m, c.hatch.geofence.y_max_m))),
        Required(Key("geofence.z_m", "m", nullptr, "[min, max] in metres, P frame", MinMax<>{},
                     HATCH_FIELDS(c.hatch.geofence.z_min_m, c.hatch.geofence.z_max_m))),
        // ---------------------------------------------------------------- hatch
        Key("hatch.cell_size_m", "m", "0.05", "c", Plain{}, HATCH_FIELD(c.hatch.cell_size_m)),
        Key("hatch.blur_cells", "", "1", "b_b: blur of B^x along x and B^y along y, ± cells",
            Plain{}, HATCH_FIELD(c.hatch.blur_cells)),
        Key("hatch.gap_cells", "", "3", "b_v: empty cells a pillar run may bridge", Plain{},
            HATCH_FIELD(c.hatch.gap_cells)),
        Key("hatch.wall_depth_m", "m", "0.5", "b_e: minimum vertical extent of a wall pillar",
            Plain{}, HATCH_FIELD(c.hatch.wall_depth_m)),
        Key("hatch.shallow_wall_depth_m", "m", "0.3",
            "the search again on pillars reaching this when b_e gives no hatch; 0: off", Plain{},
            HATCH_FIELD(c.hatch.shallow_wall_depth_m)),
        Key("hatch.hough_half_range_deg", "deg", "5.0",
            "δ: Hough θ window half-width around the axes, in (0, 45)", Plain{},
            HATCH_FIELD(c.hatch.hough_half_range_deg)),
        Key("hatch.theta_step_rad", "rad", "0.002", "Hough θ resolution", Plain{},
            HATCH_FIELD(c.hatch.theta_step_rad)),
        Key("hatch.min_edge_length_x_m", "m", "5.0",
            "shortest accepted segment of y_min / y_max (lines along x)", Plain{},
            HATCH_FIELD(c.hatch.min_edge_length_x_m)),
        Key("hatch.min_edge_length_y_m", "m", "5.0", "... of x_min / x_max", Plain{},
            HATCH_FIELD(c.hatch.min_edge_length_y_m)),
        Key("hatch.max_edge_gap_m", "m", "0.5", "longest gap a segment may bridge along its line",
            Plain{}, HATCH_FIELD(c.hatch.max_edge_gap_m)),
        Key("hatch.max_length_x_m", "m", "40.0", "upper bound of the hatch length (Assumption 5)",
            Plain{}, HATCH_FIELD(c.hatch.max_length_x_m)),
        Key("hatch.max_width_y_m", "m", "30.0", "upper bound of the hatch width", Plain{},
            HATCH_FIELD(c.hatch.max_width_y_m)),
        Key("hatch.min_length_x_m", "m", "1.0",
            "lower bound: a smaller outline is cargo or a stiffener", Plain{},
            HATCH_FIELD(c.hatch.min_length_x_m)),
        Key("hatch.min_width_y_m", "m", "1.0", "lower bound of the width", Plain{},
            HATCH_FIELD(c.hatch.min_width_y_m)),
        Key("hatch.hough_min_fill", "", "0.3",
            "a Hough cell becomes a candidate at fill · min length / c votes", Plain{},
            HATCH_FIELD(c.hatch.hough_min_fill)),
        Key("hatch.nms_theta_bins", "", "3", "non-maximum suppression half-window, θ bins", Plain{},
            HATCH_FIELD(c.hatch.nms_theta_bins)),
        Key("hatch.nms_rho_cells", "", "1", "... and ρ cells", Plain{},
            HATCH_FIELD(c.hatch.nms_rho_cells)),
        Key("hatch.max_candidates", "", "64", "peaks checked per family at scan end", Plain{},
            HATCH_FIELD(c.hatch.max_candidates), Bounded(1, 4096)),
        Key("hatch.suppress_duplicate_lines", "", "true",
            "false: the paper's plain nearest-line rule", Plain{},
            HATCH_FIELD(c.hatch.suppress_duplicate_lines)),
        Key("hatch.edge_method", "", "refined",
            "nearest: the paper's Eq. (7) line; refined: that line fitted to its own pixels",
            Enum<kEdgeMethodNames>{}, HATCH_FIELD(c.hatch.edge_method)),
        Key("hatch.refine_band_cells", "", "3",
            "± cells around the chosen line the refinement reads [1, 16]", Plain{},
            HATCH_FIELD(c.hatch.refine_band_cells)),
        Key("hatch.safety_margin_m", "m", "0.10",
            "corners_safe_p: every edge moved inward by this [0, 5] m ...", Plain{},
            HATCH_FIELD(c.hatch.safety_margin_m)),
        Key("hatch.margin_sigma_factor", "", "2.0", "... plus this many σ of the edge [0, 10]",
            Plain{}, HATCH_FIELD(c.hatch.margin_sigma_factor)),
        Key("hatch.track_window", "", "true",
            "a confident track narrows the next scan's line search to its walls", Plain{},
            HATCH_FIELD(c.hatch.track_window.enabled)),
        Key("hatch.known_length_x_m", "m", "0.0",
            "the hatch size from the drawings (0 × 0: not known)", Plain{},
            HATCH_FIELD(c.hatch.known_length_x_m)),
        Key("hatch.known_width_y_m", "m", "0.0", "... its width", Plain{},
            HATCH_FIELD(c.hatch.known_width_y_m)),
        Key("hatch.full_hatch_every_cycle", "", "false",
            "evaluation: run the exactly-full-hatch fit beside every cycle", Plain{},
            HATCH_FIELD(c.hatch.full_hatch_every_cycle)),
        Key("hatch.rectangle_fit", "", "true", "refined: the four walls share one orientation",
            Plain{}, HATCH_FIELD(c.hatch.rectangle_fit)),
        Key("hatch.wall_straightness_m", "m", "0.01",
            "how far a wall departs from a line over its segment [0, 1] m", Plain{},
            HATCH_FIELD(c.hatch.wall_straightness_m)),
        Key("hatch.track_cycles", "", "true",
            "track the hatch across cycles; false: every scan on its own", Plain{},
            HATCH_FIELD(c.estimator.track_cycles)),
        Key("hatch.acceptance.enabled", "", "true",
            "a wall partly hidden is accepted where a confident track expects it", Plain{},
            HATCH_FIELD(c.estimator.acceptance.enabled)),
        Key("hatch.acceptance.min_expected_fraction", "", "0.2",
            "the segment covers at least this part of the wall's length", Plain{},
            HATCH_FIELD(c.estimator.acceptance.min_expected_fraction)),
        Key("hatch.acceptance.min_segment_m", "m", "0.6", "... and is at least this long", Plain{},
            HATCH_FIELD(c.estimator.acceptance.min_segment_m)),
        Key("hatch.acceptance.min_confidence", "", "0.5",
            "the track's confidence needed to expect anything", Plain{},
            HATCH_FIELD(c.estimator.acceptance.min_confidence)),
        Key("hatch.acceptance.gate_sigmas", "", "4.0",
            "the segment within max(gate_floor_m, this × σ) of the expected wall", Plain{},
            HATCH_FIELD(c.estimator.acceptance.gate_sigmas)),
        Key("hatch.acceptance.gate_floor_m", "m", "0.10", "the gate's floor", Plain{},
            HATCH_FIELD(c.estimator.acceptance.gate_floor_m)),
        Key("hatch.acceptance.gate_floor_theta_deg", "deg", "0.5",
            "and turned from it by at most max(this, 4 σ_θ) + c / its length",
            Scaled<DegreesToRadians>{}, HATCH_FIELD(c.estimator.acceptance.gate_floor_theta_rad)),
        Key("hatch.acceptance.check_tops", "", "true", "the wall-top check: a coaming is level",
            Plain{}, HATCH_FIELD(c.estimator.acceptance.check_tops)),
        Key("hatch.acceptance.top_tolerance_m", "m", "0.3",
            "a wall topping out more than this from the other walls is refused", Plain{},
            HATCH_FIELD(c.estimator.acceptance.top_tolerance_m)),
        Key("hatch.acceptance.last_wall_fraction", "", "0.1",
            "... or over this much, when the other three walls are level there", Plain{},
            HATCH_FIELD(c.estimator.acceptance.last_wall_fraction)),
        Key("hatch.acceptance.max_overrun_m", "m", "1.0",
            "... but not when both walls across it run on past it by more than this", Plain{},
            HATCH_FIELD(c.estimator.acceptance.max_overrun_m)),
        // ---------------------------------------------------------------- result
        Key("result.max_corner_sigma_m", "m", "0.05", "any corner's σ above this: not valid",
            Plain{}, HATCH_FIELD(c.estimator.result.max_corner_sigma_m)),
        Key("result.max_carried_cycles", "", "3",
            "a wall not seen for more cycles than this: not valid", Plain{},
            HATCH_FIELD(c.estimator.result.max_carried_cycles)),
        Key("result.max_size_jump_m", "m", "0.3",
            "a new track this much off a confident one's size: not valid then", Plain{},
            HATCH_FIELD(c.estimator.result.max_size_jump_m)),
        Key("result.allow_inferred", "", "false",
            "true: a wall never seen, placed from the drawings' size, counts", Plain{},
            HATCH_FIELD(c.estimator.result.allow_inferred)),
        // check-config prints the budget last in the hatch section.
        Key("hatch.memory_budget_mib", "MiB", "64.0",
            "grids + images + accumulators; larger configs are refused", Mib{},
            HATCH_FIELD(c.hatch.memory_budget_bytes), UpTo(0.0, kMaxMemoryBudgetMib)),
        // ---------------------------------------------------------------- world
        Key("world.yaw_deg", "deg", "0.0", "ψ_W: W is P turned by this about z", Plain{},
            HATCH_FIELD(c.world.yaw_deg)),
        Key("world.platform.source", "", "static",
            "static (xyz_m), json (set_platform requests) or modbus (pt.registers platform_x/y)",
            Enum<kPlatformSourceNames>{}, HATCH_FIELD(c.world.platform_source)),
        Key("world.platform.xyz_m", "m", "[0.0, 0.0, 0.0]",
            "where the carrier has put the PT, in W (modbus: z when no platform_z)", Plain{},
            HATCH_FIELD(c.world.platform_xyz_m)),
        Key("world.platform.max_age_s", "s", "1.0",
            "modbus: newest reading older than this at a scan's end: corners_w null", Seconds{},
            HATCH_FIELD(c.world.platform_track.max_age_ns), Above(0.0)),
        Key("world.platform.max_motion_m", "m", "0.05",
            "modbus: the platform moved more during a scan: the cycle is not found", Plain{},
            HATCH_FIELD(c.world.platform_track.max_motion_m), Open(0.0, 1e3)),
        Key("world.platform.max_speed_m_s", "m/s", "10.0",
            "modbus: a reading implying a faster move is refused as a bad value", Plain{},
            HATCH_FIELD(c.world.platform_track.max_speed_m_s), Open(0.0, 1e3)),
        // ---------------------------------------------------------------- server
        Key("server.enabled", "", "true", "newline-delimited JSON over TCP for the PLC gateway",
            Plain{}, HATCH_FIELD(c.server.enabled)),
        Key("server.bind", "", "127.0.0.1", "an IP literal; loopback only by default", Address{},
            HATCH_FIELD(c.server.bind)),
        Key("server.port", "", "4242", "the JSON socket's port", Plain{},
            HATCH_FIELD(c.server.port)),
        Key("server.max_clients", "", "16", "anonymous clients", Plain{},
            HATCH_FIELD(c.server.max_clients), Bounded(1, 1024)),
        Key("server.max_line_bytes", "bytes", "65536",
            "a longer request line gets an error and is discarded", Plain{},
            HATCH_FIELD(c.server.max_line_bytes), Bounded(256, 16 << 20)),
        Key("server.client_queue_lines", "", "256",
            "a subscriber further behind than this is dropped", Plain{},
            HATCH_FIELD(c.server.client_queue_lines), Bounded(1, kMaxClientQueueLines)),
        Key("server.history_cycles", "", "100", "cycles kept for \"history\" and \"latest\"",
            Plain{}, HATCH_FIELD(c.server.history_cycles), Bounded(1, kMaxHistoryCycles)),
        Key("server.control_token", "", "\"\"",
            "when set, the control requests must carry it (and a client showing it gets a "
            "control slot)",
            Secret{}, HATCH_FIELD(c.server.control_token)),
        Key("server.max_requests_per_s", "1/s", "50.0",
            "per client; more are refused with an error", Plain{},
            HATCH_FIELD(c.server.max_requests_per_s), Bounded(0.1, 10000.0)),
        Key("server.max_control_clients", "", "2",
            "more slots, only for clients that showed the control token", Plain{},
            HATCH_FIELD(c.server.max_control_clients), Bounded(1, 16)),
        Key("server.first_request_timeout_s", "s", "10.0",
            "no complete request this long after connecting: closed", Plain{},
            HATCH_FIELD(c.server.first_request_timeout_s), Bounded(0.05, 3600.0)),
        Key("server.idle_timeout_s", "s", "300.0",
            "nothing received (and, subscribed, no cycle sent) this long: closed", Plain{},
            HATCH_FIELD(c.server.idle_timeout_s), Bounded(0.05, 86400.0)),
        Key("server.tcp_keepalive_s", "s", "30.0",
            "TCP keepalive probes after this much silence; 0 = off", Plain{},
            HATCH_FIELD(c.server.tcp_keepalive_s), Bounded(0.0, 7200.0)),
        Key("server.auth_log_interval_s", "s", "10.0",
            "refused tokens are logged at most once per interval", Plain{},
            HATCH_FIELD(c.server.auth_log_interval_s), Bounded(0.0, 86400.0)),
        // ---------------------------------------------------------------- plc
        Key("plc.modbus.enabled", "", "false", "true: serve the register map of docs/plc.md",
            Plain{}, HATCH_FIELD(c.plc.modbus.enabled)),
        Key("plc.modbus.bind", "", "127.0.0.1", "an IP literal; loopback unless exposed on purpose",
            Address{}, HATCH_FIELD(c.plc.modbus.bind)),
        Key("plc.modbus.port", "", "1502", "502 needs CAP_NET_BIND_SERVICE", Plain{},
            HATCH_FIELD(c.plc.modbus.port)),
        Key("plc.modbus.unit_id", "", "1", "requests for another unit get exception 0x0B", Plain{},
            HATCH_FIELD(c.plc.modbus.unit_id), Within(1, 255)),
        Key("plc.modbus.word_order", "", "big",
            "32-bit values: big = high word first (ABCD), little = CDAB",
            Enum<plc::kWordOrderNames>{}, HATCH_FIELD(c.plc.modbus.word_order)),
        Key("plc.modbus.allow_control", "", "false", "true: the PLC may write the control block",
            Plain{}, HATCH_FIELD(c.plc.modbus.allow_control)),
        Key("plc.modbus.max_clients", "", "8", "more connections are closed at once", Plain{},
            HATCH_FIELD(c.plc.modbus.max_clients), Bounded(1, 64)),
        Key("plc.modbus.idle_timeout_s", "s", "60.0", "a client silent this long is closed",
            Plain{}, HATCH_FIELD(c.plc.modbus.idle_timeout_s), Bounded(0.05, 86400.0)),
        Key("plc.modbus.frame_timeout_s", "s", "1.0",
            "a request begun must be complete within this", Plain{},
            HATCH_FIELD(c.plc.modbus.frame_timeout_s), Bounded(0.05, 60.0)),
        // ---------------------------------------------------------------- http
        Key("http.enabled", "", "false",
            "true: serve the commissioning page, its live events, /metrics and the actions",
            Plain{}, HATCH_FIELD(c.http.enabled)),
        Key("http.bind", "", "127.0.0.1", "an IP literal; loopback: reach it through an SSH tunnel",
            Address{}, HATCH_FIELD(c.http.bind)),
        Key("http.port", "", "8080", "0 = any free port (tests)", Plain{},
            HATCH_FIELD(c.http.port)),
        Key("http.static_dir", "", "\"\"",
            "the page's files; \"\" = <prefix>/share/hatchd/web beside hatchd", Plain{},
            HATCH_FIELD(c.http.static_dir)),
        Key("http.control_token", "", "\"\"",
            "the buttons need it; \"\" = the server's control_token (then at least 8 characters)",
            Secret{}, HATCH_FIELD(c.http.control_token)),
        Key("http.allowed_host_names", "", "[]",
            "Host headers accepted besides IP literals and localhost", HostNames{},
            HATCH_FIELD(c.http.allowed_host_names), Bounded(0, 64)),
        Key("http.max_connections", "", "32", "more are answered 503 and closed", Plain{},
            HATCH_FIELD(c.http.max_connections), Bounded(1, 4096)),
        Key("http.max_event_clients", "", "8", "of max_connections: live event streams", Plain{},
            HATCH_FIELD(c.http.max_event_clients), Bounded(1, 4096)),
        Key("http.max_header_bytes", "bytes", "8192", "a longer request head gets 431", Plain{},
            HATCH_FIELD(c.http.max_header_bytes), Bounded(512, 1 << 20)),
        Key("http.max_body_bytes", "bytes", "4096", "a longer action body gets 413", Plain{},
            HATCH_FIELD(c.http.max_body_bytes), Bounded(0, 1 << 20)),
        Key("http.request_timeout_s", "s", "10.0", "a request not complete in this time is closed",
            Plain{}, HATCH_FIELD(c.http.request_timeout_s), Bounded(0.001, 3600.0)),
        Key("http.write_timeout_s", "s", "10.0",
            "a response or event that cannot leave in this time: closed", Plain{},
            HATCH_FIELD(c.http.write_timeout_s), Bounded(0.001, 3600.0)),
        Key("http.event_queue_bytes", "bytes", "2097152",
            "queued for one event client; more and it is dropped", Plain{},
            HATCH_FIELD(c.http.event_queue_bytes), Bounded(4096, 256 << 20)),
        Key("http.event_keepalive_s", "s", "15.0", "a comment line on idle event streams", Plain{},
            HATCH_FIELD(c.http.event_keepalive_s), Bounded(0.001, 3600.0)),
        Key("http.max_static_bytes", "bytes", "4194304", "the static folder in total", Plain{},
            HATCH_FIELD(c.http.max_static_bytes), Bounded(1, 64 << 20)),
        Key("http.view.max_top_pixels", "", "40000",
            "the top view is decimated to at most this many pixels", Plain{},
            HATCH_FIELD(c.http_view.max_top_pixels), Bounded(100, 4 << 20)),
        Key("http.view.max_side_pixels", "", "16000", "each side view likewise", Plain{},
            HATCH_FIELD(c.http_view.max_side_pixels), Bounded(100, 4 << 20)),
        Key("http.view.max_image_pixels", "", "500000", "PM^x and PM^y, OR-decimated beyond this",
            Plain{}, HATCH_FIELD(c.http_view.max_image_pixels), Bounded(100, 16 << 20)),
        Key("http.view.max_bytes", "bytes", "102400",
            "the whole view stays under this (decimated further until it does)", Plain{},
            HATCH_FIELD(c.http_view.max_bytes), Bounded(16384, 16 << 20)),
        // ---------------------------------------------------------------- record
        Key("record.ring.enabled", "", "false",
            "true: keep the last minutes as hatchd record writes them", Plain{},
            HATCH_FIELD(c.record.ring.enabled)),
        Key("record.ring.dir", "", "/var/lib/hatchd/ring",
            "segments in <dir>/ring/, saved sets in <dir>/saved/<name>/", Plain{},
            HATCH_FIELD(c.record.ring.dir)),
        // Upper bounds: a day of minutes, a TiB of disk.
        Key("record.ring.max_minutes", "min", "10.0", "keep at most the last this many minutes",
            Plain{}, HATCH_FIELD(c.record.ring.max_minutes), Bounded(0.01, 1440.0)),
        Key("record.ring.max_mib", "MiB", "4096.0", "... in at most this much disk", Plain{},
            HATCH_FIELD(c.record.ring.max_mib), Bounded(2.0, 1048576.0)),
        Key("record.ring.segment_mib", "MiB", "16.0", "one pcapng segment at most this large",
            Plain{}, HATCH_FIELD(c.record.ring.segment_mib), Bounded(1.0, 1024.0)),
        Key("record.ring.saved_max_mib", "MiB", "8192.0", "all saved sets together", Plain{},
            HATCH_FIELD(c.record.ring.saved_max_mib), Bounded(0.0, 1048576.0)),
        Key("record.ring.save_on_not_found", "", "false",
            "a cycle not found saves the ring (trigger_after_s later)", Plain{},
            HATCH_FIELD(c.record.ring.save_on_not_found)),
        Key("record.ring.save_on_fault", "", "true",
            "a fault (a link lost, sweeps failing) saves the ring", Plain{},
            HATCH_FIELD(c.record.ring.save_on_fault)),
        Key("record.ring.trigger_after_s", "s", "10.0",
            "recording goes on this long after a trigger, then saves", Plain{},
            HATCH_FIELD(c.record.ring.trigger_after_s), Bounded(0.0, 600.0)),
        Key("record.ring.trigger_min_interval_s", "s", "300.0",
            "triggers closer than this are counted, not saved", Plain{},
            HATCH_FIELD(c.record.ring.trigger_min_interval_s), Bounded(0.0, 86400.0)),
        // ---------------------------------------------------------------- log
        Key("log.level", "", "info", "trace, debug, info, warn, error", Word<kLogLevels>{},
            HATCH_FIELD(c.log.level)),
        Key("log.sink", "", "stderr", "stderr, or journal (systemd)", Enum<kLogSinkNames>{},
            HATCH_FIELD(c.log.sink)),
        Key("log.warn_interval_s", "s", "10.0", "the same warning at most once per interval",
            Plain{}, HATCH_FIELD(c.log.warn_interval_s), AtLeast(0.0)),
        Key("log.debug_images", "", "false",
            "true: PM^x/PM^y/Hough PNGs and the PLY cloud of G every cycle", Plain{},
            HATCH_FIELD(c.log.debug_images)),
        Key("log.debug_dir", "", "\"\"", "where they go; \"\" = none", Plain{},
            HATCH_FIELD(c.log.debug_dir)),
    };
    return keys;
}

#undef HATCH_FIELD
#undef HATCH_FIELDS

// Calls leaf(key) for every key directly under `prefix` ("lidar.") and sub(name) once for each
// section under it, in table order.
template <class Leaf, class Sub>
void Walk(const std::string& prefix, Leaf&& leaf, Sub&& sub) {
    std::vector<std::string> seen;
    for (const ConfigKey& k : Table()) {
        const std::string_view path(k.path);
        if (path.substr(0, prefix.size()) != prefix) {
            continue;
        }
        const std::string_view rest = path.substr(prefix.size());
        const std::size_t dot = rest.find('.');
        if (dot == std::string_view::npos) {
            leaf(k);
            continue;
        }
        const std::string name(rest.substr(0, dot));
        if (std::find(seen.begin(), seen.end(), name) == seen.end()) {
            seen.push_back(name);
            sub(name);
        }
    }
}

void ReadSection(YamlSection& s,
                 const std::string& prefix,
                 DaemonConfig& c,
                 const std::function<void(const std::string&, YamlSection&)>& rules) {
    // The one thing no default can know comes first: a missing required key.
    Walk(
        prefix,
        [&](const ConfigKey& k) {
            if (k.required && !s.Has(k.Leaf())) {
                s.Invalid(k.Leaf(), std::string("required key missing (") + k.doc + ")");
            }
        },
        [](const std::string&) {});
    Walk(
        prefix, [&](const ConfigKey& k) { k.read(s, k, c); },
        [&](const std::string& name) {
            YamlSection child = s.Child(name.c_str());
            ReadSection(child, prefix + name + ".", c, rules);
        });
    if (!prefix.empty()) {
        rules(prefix.substr(0, prefix.size() - 1), s);
    }
    s.Finish();
}

// A section inside a section whose chosen keys are all plain values (no list, no map, no
// section of their own) goes on one line, "tcp: {host: 127.0.0.3, port: 502}", as hatch-sim
// always wrote its links; "" when the section is not like that.
std::string FlowSection(const std::string& sub,
                        const DaemonConfig& c,
                        const std::set<const ConfigKey*>& chosen,
                        int precision) {
    std::string items;
    for (const ConfigKey* k : chosen) {
        const std::string_view path(k->path);
        if (path.substr(0, sub.size()) != sub) {
            continue;
        }
        const std::string value = k->write(c, precision);
        if (path.substr(sub.size()).find('.') != std::string_view::npos || value.empty() ||
            value[0] == '[' || value[0] == '{') {
            return "";
        }
    }
    Walk(
        sub,
        [&](const ConfigKey& k) {
            if (chosen.count(&k) != 0) {
                items += (items.empty() ? "" : ", ") + std::string(k.Leaf()) + ": " +
                         k.write(c, precision);
            }
        },
        [](const std::string&) {});
    return "{" + items + "}";
}

void WriteSection(std::ostream& os,
                  const std::string& prefix,
                  const DaemonConfig& c,
                  const std::set<const ConfigKey*>& chosen,
                  int precision) {
    const std::string indent(
        2 * static_cast<std::size_t>(std::count(prefix.begin(), prefix.end(), '.')), ' ');
    Walk(
        prefix,
        [&](const ConfigKey& k) {
            if (chosen.count(&k) != 0) {
                os << indent << k.Leaf() << ": " << k.write(c, precision) << "\n";
            }
        },
        [&](const std::string& name) {
            const std::string sub = prefix + name + ".";
            const bool any = std::any_of(chosen.begin(), chosen.end(), [&](const ConfigKey* k) {
                return std::string_view(k->path).substr(0, sub.size()) == sub;
            });
            if (!any) {
                return;
            }
            const std::string flow = prefix.empty() ? "" : FlowSection(sub, c, chosen, precision);
            if (!flow.empty()) {
                os << indent << name << ": " << flow << "\n";
                return;
            }
            os << indent << name << ":\n";
            WriteSection(os, sub, c, chosen, precision);
        });
}

// Recursion, not `n = n[key]`: assigning a YAML::Node writes into the node it refers to.
void DescribeSection(YAML::Node node, const std::string& prefix, const DaemonConfig& c) {
    Walk(
        prefix, [&](const ConfigKey& k) { k.describe(node, k, c); },
        [&](const std::string& name) { DescribeSection(node[name], prefix + name + ".", c); });
}

}  // namespace

bool KeyRange::Contains(double v) const {
    const bool above = lo_open ? v > lo : v >= lo;
    const bool below = hi_open ? v < hi : v <= hi;
    return above && below;
}

std::string KeyRange::Text() const {
    if (check == RangeCheck::kNone) {
        return "";
    }
    std::ostringstream os;
    if (hi == kInf) {
        os << (lo_open ? "> " : ">= ") << lo;
    } else {
        os << "in " << (lo_open ? "(" : "[") << lo << ", " << hi << (hi_open ? ")" : "]");
    }
    return os.str();
}

const char* ConfigKey::Leaf() const {
    const char* dot = std::strrchr(path, '.');
    return dot != nullptr ? dot + 1 : path;
}

std::span<const ConfigKey> ConfigKeys() {
    return Table();
}

const ConfigKey* FindConfigKey(std::string_view path) {
    for (const ConfigKey& k : Table()) {
        if (path == k.path) {
            return &k;
        }
    }
    return nullptr;
}

void ReadConfigKeys(YamlSection& top,
                    DaemonConfig& c,
                    const std::function<void(const std::string&, YamlSection&)>& rules) {
    ReadSection(top, "", c, rules);
}

YAML::Node DescribeConfigKeys(const DaemonConfig& c) {
    // A map from the start: a default-constructed node is empty, and its copies (what
    // DescribeSection is handed) would not share what is put into them.
    YAML::Node root(YAML::NodeType::Map);
    DescribeSection(root, "", c);
    return root;
}

std::string ConfigYamlWriter::Yaml(int precision) const {
    std::set<const ConfigKey*> chosen = keys_;
    for (const auto& f : fields_) {
        const ConfigKey* found = nullptr;
        for (const ConfigKey& k : Table()) {
            if (k.binds(values_, f.first, *f.second)) {
                found = &k;
                break;
            }
        }
        if (found == nullptr) {
            throw std::logic_error("ConfigYamlWriter: a field that no config key sets");
        }
        chosen.insert(found);
    }
    std::ostringstream os;
    WriteSection(os, "", values_, chosen, precision);
    return os.str();
}

}  // namespace hatch::daemon
