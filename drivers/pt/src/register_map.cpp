// Register map codec and read planner (drivers/pt/README.md "Register map", "Rules the code
// keeps").
#include "hatch/pt/register_map.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>

namespace hatch::pt {
namespace {

constexpr double kDegToRad = std::numbers::pi / 180.0;

Signal SignalAt(std::size_t i) {
    return static_cast<Signal>(i);
}

[[noreturn]] void Fail(Signal s, const std::string& what) {
    throw std::invalid_argument("pt.register_map." + std::string(SignalName(s)) + ": " + what);
}

bool IsRegisterTable(Table t) {
    return t == Table::kHolding || t == Table::kInput;
}

double WrapInto(double v, double lo, double hi) {
    const double period = hi - lo;
    double w = v - std::floor((v - lo) / period) * period;
    if (w >= hi)
        w = lo;  // floating round-off right at the upper edge
    return w;
}

struct Span {
    std::uint32_t begin;  // first register (or bit)
    std::uint32_t end;    // one past the last
};

Span SpanOf(const SignalSpec& spec) {
    return {spec.address, static_cast<std::uint32_t>(spec.address) + RegisterMap::Width(spec)};
}

}  // namespace

bool OrdersFromLayout(std::string_view layout, Order& word_order, Order& byte_order) {
    // drivers/pt/README.md "Register map": ABCD = big/big, CDAB = little words, BADC = little
    // bytes, DCBA = both.
    const bool abcd = layout == "ABCD";
    const bool cdab = layout == "CDAB";
    const bool badc = layout == "BADC";
    const bool dcba = layout == "DCBA";
    if (!(abcd || cdab || badc || dcba))
        return false;
    word_order = (cdab || dcba) ? Order::kLittle : Order::kBig;
    byte_order = (badc || dcba) ? Order::kLittle : Order::kBig;
    return true;
}

bool IsWritable(Signal s) {
    return s == Signal::kPanTarget || s == Signal::kTiltTarget || s == Signal::kPanSpeed ||
           s == Signal::kTiltSpeed;
}

bool IsBitSignal(Signal s) {
    return s == Signal::kMoving || s == Signal::kInPosition || s == Signal::kFault;
}

bool IsPlatformSignal(Signal s) {
    return s == Signal::kPlatformX || s == Signal::kPlatformY || s == Signal::kPlatformZ;
}

std::uint16_t SwapBytesIf(std::uint16_t w, Order byte_order) {
    if (byte_order == Order::kBig)
        return w;
    return static_cast<std::uint16_t>(((w & 0x00FFu) << 8) | ((w & 0xFF00u) >> 8));
}

std::array<std::uint16_t, 2> WordsFromU32(std::uint32_t v, Order word_order, Order byte_order) {
    const auto hi = SwapBytesIf(static_cast<std::uint16_t>(v >> 16), byte_order);
    const auto lo = SwapBytesIf(static_cast<std::uint16_t>(v & 0xFFFFu), byte_order);
    if (word_order == Order::kBig)
        return {hi, lo};
    return {lo, hi};
}

std::uint32_t U32FromWords(std::uint16_t w0, std::uint16_t w1, Order word_order, Order byte_order) {
    const std::uint16_t a = SwapBytesIf(w0, byte_order);
    const std::uint16_t b = SwapBytesIf(w1, byte_order);
    const std::uint16_t hi = word_order == Order::kBig ? a : b;
    const std::uint16_t lo = word_order == Order::kBig ? b : a;
    return (static_cast<std::uint32_t>(hi) << 16) | lo;
}

RegisterMapConfig DefaultRegisterMapConfig() {
    RegisterMapConfig c;
    auto position = [](std::uint16_t address) {
        SignalSpec s;
        s.enabled = true;
        s.address = address;
        s.type = ValueType::kInt32;
        s.scale = 0.01;
        return s;
    };
    c[Signal::kPanPos] = position(0);
    c[Signal::kPanPos].wrap = true;
    c[Signal::kTiltPos] = position(2);
    const std::array<Signal, 3> bits = {Signal::kMoving, Signal::kInPosition, Signal::kFault};
    for (std::size_t i = 0; i < bits.size(); ++i) {
        SignalSpec& b = c[bits[i]];
        b.enabled = true;
        b.address = 4;
        b.type = ValueType::kUint16;
        b.bit = static_cast<int>(i);
    }
    c[Signal::kPanTarget] = position(10);
    c[Signal::kPanTarget].has_limits = true;
    c[Signal::kPanTarget].min_deg = 0.0;
    c[Signal::kPanTarget].max_deg = 359.99;
    c[Signal::kTiltTarget] = position(12);
    c[Signal::kTiltTarget].has_limits = true;
    c[Signal::kTiltTarget].min_deg = -60.0;
    c[Signal::kTiltTarget].max_deg = 60.0;
    for (const auto& [sig, addr] : {std::pair{Signal::kPanSpeed, std::uint16_t{14}},
                                    std::pair{Signal::kTiltSpeed, std::uint16_t{15}}}) {
        SignalSpec& s = c[sig];
        s.enabled = true;
        s.address = addr;
        s.type = ValueType::kUint16;
        s.scale = 0.01;
        s.has_limits = true;
        s.min_deg = 0.1;
        s.max_deg = 30.0;
    }
    return c;
}

std::uint16_t RegisterMap::Width(const SignalSpec& spec) {
    if (!IsRegisterTable(spec.table))
        return 1;
    if (spec.bit >= 0)
        return 1;
    return (spec.type == ValueType::kInt32 || spec.type == ValueType::kUint32 ||
            spec.type == ValueType::kFloat32)
               ? 2
               : 1;
}

RegisterMap::RegisterMap(RegisterMapConfig config) : config_(config) {
    Validate();
    Plan();
}

void RegisterMap::Validate() const {
    if (config_.max_read_registers < 1 || config_.max_read_registers > 125) {
        throw std::invalid_argument("pt.register_map.max_read_registers: must be in 1..125");
    }
    if (config_.max_read_bits < 1 || config_.max_read_bits > 2000) {
        throw std::invalid_argument("pt.register_map.max_read_bits: must be in 1..2000");
    }
    if (!config_[Signal::kPanPos].enabled)
        Fail(Signal::kPanPos, "is required");
    if (!config_[Signal::kTiltPos].enabled)
        Fail(Signal::kTiltPos, "is required");

    for (std::size_t i = 0; i < kSignalCount; ++i) {
        const Signal sig = SignalAt(i);
        const SignalSpec& s = config_.signals[i];
        if (!s.enabled)
            continue;
        if (IsBitSignal(sig)) {
            if (IsRegisterTable(s.table) && (s.bit < 0 || s.bit > 15)) {
                Fail(sig, "a status bit in a register needs bit in 0..15");
            }
        } else {
            if (!IsRegisterTable(s.table))
                Fail(sig, "a value signal must be holding or input");
            if (!std::isfinite(s.scale) || s.scale == 0.0)
                Fail(sig, "scale must be finite, non-zero");
            if (!std::isfinite(s.offset))
                Fail(sig, IsPlatformSignal(sig) ? "offset_m must be finite"
                                                : "offset_deg must be finite");
        }
        if (IsPlatformSignal(sig) && (s.wrap || s.has_limits))
            Fail(sig, "a platform position (metres) takes no wrap and no limits");
        if (SpanOf(s).end > 65536u)
            Fail(sig, "address + width exceeds 65535");
        if (IsWritable(sig)) {
            if (s.table != Table::kHolding)
                Fail(sig, "a write target must be a holding register");
            if (!s.has_limits)
                Fail(sig, "a write target needs limits (min_deg, max_deg)");
        }
        if (s.has_limits &&
            !(std::isfinite(s.min_deg) && std::isfinite(s.max_deg) && s.min_deg <= s.max_deg)) {
            Fail(sig, "limits need finite min_deg <= max_deg");
        }
        if (s.wrap && !(std::isfinite(s.wrap_min_deg) && std::isfinite(s.wrap_max_deg) &&
                        s.wrap_max_deg > s.wrap_min_deg)) {
            Fail(sig, "wrap range needs finite wrap_max_deg > wrap_min_deg");
        }
    }

    // Overlap: two signals may share a register only as distinct bits of it.
    for (std::size_t i = 0; i < kSignalCount; ++i) {
        const SignalSpec& a = config_.signals[i];
        if (!a.enabled)
            continue;
        for (std::size_t j = i + 1; j < kSignalCount; ++j) {
            const SignalSpec& b = config_.signals[j];
            if (!b.enabled || a.table != b.table)
                continue;
            const Span sa = SpanOf(a);
            const Span sb = SpanOf(b);
            if (sa.begin >= sb.end || sb.begin >= sa.end)
                continue;
            const bool both_bits = IsRegisterTable(a.table) && a.bit >= 0 && b.bit >= 0;
            if (both_bits && a.bit != b.bit)
                continue;
            Fail(SignalAt(j), "overlaps " + std::string(SignalName(SignalAt(i))) + " in the " +
                                  std::string(TableName(a.table)) + " table");
        }
    }

    // Pan and tilt must come from one read when they share a table, or the sample mixes two
    // instants (drivers/pt/README.md "Register map": one read for pan, tilt and status).
    const SignalSpec& pan = config_[Signal::kPanPos];
    const SignalSpec& tilt = config_[Signal::kTiltPos];
    if (pan.table == tilt.table) {
        const std::uint32_t begin = std::min(SpanOf(pan).begin, SpanOf(tilt).begin);
        const std::uint32_t end = std::max(SpanOf(pan).end, SpanOf(tilt).end);
        if (end - begin > config_.max_read_registers) {
            Fail(Signal::kTiltPos, "pan_pos and tilt_pos span " + std::to_string(end - begin) +
                                       " registers, more than one read of " +
                                       std::to_string(config_.max_read_registers));
        }
    }
}

void RegisterMap::Plan() {
    struct Item {
        Signal sig;
        Span span;
    };
    std::vector<Item> pending;
    for (std::size_t i = 0; i < kSignalCount; ++i) {
        const Signal sig = SignalAt(i);
        const SignalSpec& s = config_.signals[i];
        if (s.enabled && !IsWritable(sig))
            pending.push_back({sig, SpanOf(s)});
    }
    std::sort(pending.begin(), pending.end(),
              [](const Item& a, const Item& b) { return a.span.begin < b.span.begin; });

    auto limit_for = [this](Table t) -> std::uint32_t {
        return IsRegisterTable(t) ? config_.max_read_registers : config_.max_read_bits;
    };

    // The essential group: pan (+ tilt when in the same table), then status bits and other
    // readable signals of that table that keep the read within the limit.
    const SignalSpec& pan = config_[Signal::kPanPos];
    const SignalSpec& tilt = config_[Signal::kTiltPos];
    Span ess = SpanOf(pan);
    if (tilt.table == pan.table) {
        ess = {std::min(ess.begin, SpanOf(tilt).begin), std::max(ess.end, SpanOf(tilt).end)};
    } else {
        warnings_.push_back("pan_pos and tilt_pos are in different tables: two reads per sample");
    }
    const std::uint32_t limit = limit_for(pan.table);
    std::vector<Item> rest;
    for (const Item& it : pending) {
        if (it.sig == Signal::kPanPos || (it.sig == Signal::kTiltPos && tilt.table == pan.table)) {
            continue;
        }
        const SignalSpec& s = config_[it.sig];
        const Span merged{std::min(ess.begin, it.span.begin), std::max(ess.end, it.span.end)};
        const bool near = it.span.begin <= ess.end + config_.max_gap_registers &&
                          ess.begin <= it.span.end + config_.max_gap_registers;
        const bool status = IsBitSignal(it.sig);
        if (s.table == pan.table && merged.end - merged.begin <= limit && (near || status)) {
            ess = merged;
        } else {
            if (status) {
                warnings_.push_back(std::string(SignalName(it.sig)) +
                                    " cannot join the pan/tilt read: read separately");
            }
            rest.push_back(it);
        }
    }
    plan_.push_back({pan.table, static_cast<std::uint16_t>(ess.begin),
                     static_cast<std::uint16_t>(ess.end - ess.begin), true});

    // Everything else: greedy merge per table in address order.
    for (Table t : {Table::kHolding, Table::kInput, Table::kCoil, Table::kDiscrete}) {
        bool open = false;
        Span cur{0, 0};
        const std::uint32_t lim = limit_for(t);
        for (const Item& it : rest) {
            if (config_[it.sig].table != t)
                continue;
            if (open && it.span.begin <= cur.end + config_.max_gap_registers &&
                std::max(cur.end, it.span.end) - cur.begin <= lim) {
                cur.end = std::max(cur.end, it.span.end);
                continue;
            }
            if (open) {
                plan_.push_back({t, static_cast<std::uint16_t>(cur.begin),
                                 static_cast<std::uint16_t>(cur.end - cur.begin), false});
            }
            cur = it.span;
            open = true;
        }
        if (open) {
            plan_.push_back({t, static_cast<std::uint16_t>(cur.begin),
                             static_cast<std::uint16_t>(cur.end - cur.begin), false});
        }
    }
}

double RegisterMap::DecodeValue(Signal s, std::span<const std::uint16_t> words) const {
    const SignalSpec& spec = config_[s];
    if (words.empty())
        return std::numeric_limits<double>::quiet_NaN();
    double raw = 0.0;
    switch (spec.type) {
        case ValueType::kInt16:
            raw = static_cast<std::int16_t>(SwapBytesIf(words[0], spec.byte_order));
            break;
        case ValueType::kUint16:
            raw = SwapBytesIf(words[0], spec.byte_order);
            break;
        case ValueType::kInt32:
        case ValueType::kUint32:
        case ValueType::kFloat32: {
            if (words.size() < 2)
                return std::numeric_limits<double>::quiet_NaN();
            const std::uint32_t u =
                U32FromWords(words[0], words[1], spec.word_order, spec.byte_order);
            if (spec.type == ValueType::kInt32) {
                raw = static_cast<std::int32_t>(u);
            } else if (spec.type == ValueType::kUint32) {
                raw = u;
            } else {
                raw = static_cast<double>(std::bit_cast<float>(u));
            }
            break;
        }
    }
    double v = spec.scale * raw + spec.offset;
    if (spec.invert)
        v = -v;
    if (spec.wrap && std::isfinite(v))
        v = WrapInto(v, spec.wrap_min_deg, spec.wrap_max_deg);
    return v;
}

std::size_t RegisterMap::EncodeValue(Signal s,
                                     double value_deg,
                                     std::array<std::uint16_t, 2>& words) const {
    const SignalSpec& spec = config_[s];
    if (!spec.enabled || !IsRegisterTable(spec.table) || spec.bit >= 0)
        return 0;
    if (!std::isfinite(value_deg))
        return 0;
    double v = value_deg;
    if (spec.wrap)
        v = WrapInto(v, spec.wrap_min_deg, spec.wrap_max_deg);
    if (spec.invert)
        v = -v;
    const double raw = (v - spec.offset) / spec.scale;
    auto fits = [raw](double lo, double hi) {
        return std::isfinite(raw) && raw >= lo && raw <= hi;
    };
    switch (spec.type) {
        case ValueType::kInt16: {
            const double r = std::round(raw);
            if (!fits(-32768.5, 32767.5))
                return 0;
            const auto i = static_cast<std::int16_t>(std::clamp(r, -32768.0, 32767.0));
            words[0] = SwapBytesIf(static_cast<std::uint16_t>(i), spec.byte_order);
            return 1;
        }
        case ValueType::kUint16: {
            if (!fits(-0.5, 65535.5))
                return 0;
            const auto u = static_cast<std::uint16_t>(std::clamp(std::round(raw), 0.0, 65535.0));
            words[0] = SwapBytesIf(u, spec.byte_order);
            return 1;
        }
        case ValueType::kInt32: {
            if (!fits(-2147483648.5, 2147483647.5))
                return 0;
            const auto i =
                static_cast<std::int32_t>(std::clamp(std::round(raw), -2147483648.0, 2147483647.0));
            words = WordsFromU32(static_cast<std::uint32_t>(i), spec.word_order, spec.byte_order);
            return 2;
        }
        case ValueType::kUint32: {
            if (!fits(-0.5, 4294967295.5))
                return 0;
            const auto u =
                static_cast<std::uint32_t>(std::clamp(std::round(raw), 0.0, 4294967295.0));
            words = WordsFromU32(u, spec.word_order, spec.byte_order);
            return 2;
        }
        case ValueType::kFloat32: {
            if (std::fabs(raw) > static_cast<double>(std::numeric_limits<float>::max()))
                return 0;
            const auto u = std::bit_cast<std::uint32_t>(static_cast<float>(raw));
            words = WordsFromU32(u, spec.word_order, spec.byte_order);
            return 2;
        }
    }
    return 0;
}

EncodeStatus RegisterMap::EncodeWrite(Signal s,
                                      double value_deg,
                                      double clamp_tolerance_deg,
                                      RegisterWrite& out,
                                      double* sent_value_deg) const {
    const SignalSpec& spec = config_[s];
    if (!IsWritable(s) || !spec.enabled)
        return EncodeStatus::kNotWritable;
    if (!std::isfinite(value_deg))
        return EncodeStatus::kNonFinite;
    EncodeStatus status = EncodeStatus::kOk;
    double v = value_deg;
    if (v < spec.min_deg || v > spec.max_deg) {
        const double excess = v < spec.min_deg ? spec.min_deg - v : v - spec.max_deg;
        if (!(excess <= clamp_tolerance_deg))
            return EncodeStatus::kOutOfLimits;
        v = std::clamp(v, spec.min_deg, spec.max_deg);
        status = EncodeStatus::kClamped;
    }
    std::array<std::uint16_t, 2> words{};
    const std::size_t n = EncodeValue(s, v, words);
    if (n == 0)
        return EncodeStatus::kOutOfRange;
    out.address = spec.address;
    out.words.assign(words.begin(), words.begin() + static_cast<std::ptrdiff_t>(n));
    if (sent_value_deg != nullptr)
        *sent_value_deg = v;
    return status;
}

DecodeStatus RegisterMap::Decode(Table table,
                                 std::uint16_t start,
                                 std::span<const std::uint16_t> regs,
                                 PtReading& out) const {
    const std::size_t block_end = static_cast<std::size_t>(start) + regs.size();
    bool any = false;
    bool non_finite = false;
    for (std::size_t i = 0; i < kSignalCount; ++i) {
        const Signal sig = SignalAt(i);
        const SignalSpec& s = config_.signals[i];
        if (!s.enabled || IsWritable(sig) || s.table != table)
            continue;
        const Span sp = SpanOf(s);
        if (sp.begin < start || sp.end > block_end)
            continue;
        const std::span<const std::uint16_t> words =
            regs.subspan(sp.begin - start, sp.end - sp.begin);
        if (IsBitSignal(sig)) {
            bool bit = IsRegisterTable(table)
                           ? ((static_cast<unsigned>(SwapBytesIf(words[0], s.byte_order)) >>
                               static_cast<unsigned>(s.bit)) &
                              1u) != 0
                           : words[0] != 0;
            if (!s.active_high)
                bit = !bit;
            if (sig == Signal::kMoving) {
                out.moving = bit;
                out.present |= kHasMoving;
            } else if (sig == Signal::kInPosition) {
                out.in_position = bit;
                out.present |= kHasInPosition;
            } else {
                out.fault = bit;
                out.present |= kHasFault;
            }
            any = true;
            continue;
        }
        const double v = DecodeValue(sig, words);
        if (!std::isfinite(v)) {
            non_finite = true;
            continue;
        }
        const std::uint32_t raw =
            words.size() == 2 ? (static_cast<std::uint32_t>(words[0]) << 16) | words[1] : words[0];
        any = true;
        switch (sig) {
            case Signal::kPanPos:
                out.pan_rad = v * kDegToRad;
                out.pan_raw = raw;
                out.present |= kHasPan;
                break;
            case Signal::kTiltPos:
                out.tilt_rad = v * kDegToRad;
                out.tilt_raw = raw;
                out.present |= kHasTilt;
                break;
            case Signal::kPanVel:
                out.pan_vel_rad_s = v * kDegToRad;
                out.present |= kHasPanVel;
                break;
            case Signal::kTiltVel:
                out.tilt_vel_rad_s = v * kDegToRad;
                out.present |= kHasTiltVel;
                break;
            case Signal::kHeartbeat:
                out.heartbeat = v;
                out.present |= kHasHeartbeat;
                break;
            case Signal::kPlatformX:
                out.platform_m[0] = v;
                out.present |= kHasPlatformX;
                break;
            case Signal::kPlatformY:
                out.platform_m[1] = v;
                out.present |= kHasPlatformY;
                break;
            case Signal::kPlatformZ:
                out.platform_m[2] = v;
                out.present |= kHasPlatformZ;
                break;
            default:
                break;
        }
    }
    if (non_finite)
        return DecodeStatus::kNonFinite;
    return any ? DecodeStatus::kOk : DecodeStatus::kNoSignal;
}

std::vector<RegisterWrite> MergeWrites(std::vector<RegisterWrite> writes) {
    std::sort(writes.begin(), writes.end(),
              [](const RegisterWrite& a, const RegisterWrite& b) { return a.address < b.address; });
    std::vector<RegisterWrite> merged;
    for (RegisterWrite& w : writes) {
        if (w.words.empty())
            continue;
        if (!merged.empty() &&
            static_cast<std::uint32_t>(merged.back().address) + merged.back().words.size() ==
                w.address &&
            merged.back().words.size() + w.words.size() <= 123) {  // FC16 limit: 123 registers
            merged.back().words.insert(merged.back().words.end(), w.words.begin(), w.words.end());
        } else {
            merged.push_back(std::move(w));
        }
    }
    return merged;
}

}  // namespace hatch::pt
