#include "plc_registers.hpp"

#include "hatch/estimator.hpp"
#include "hatch/result.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>
#include <optional>
#include <string>

namespace hatch::daemon::plc {

using nlohmann::json;

namespace {

constexpr float kMissingFloat = std::numeric_limits<float>::quiet_NaN();

// The fixed slots of the map, by the corner's two edges (names of docs/frames.md "Edges").
constexpr std::array<std::array<const char*, 2>, 4> kCornerSlots = {{
    {SideName(Side::kXMin), SideName(Side::kYMin)},
    {SideName(Side::kXMax), SideName(Side::kYMin)},
    {SideName(Side::kXMax), SideName(Side::kYMax)},
    {SideName(Side::kXMin), SideName(Side::kYMax)},
}};
constexpr std::array<const char*, 4> kWallOrder = {SideName(Side::kXMin), SideName(Side::kXMax),
                                                   SideName(Side::kYMin), SideName(Side::kYMax)};

std::optional<double> Number(const json& j) {
    if (j.is_number()) {
        const double v = j.get<double>();
        if (std::isfinite(v)) {
            return v;
        }
    }
    return std::nullopt;
}

std::optional<double> Member(const json& obj, const char* key) {
    if (!obj.is_object()) {
        return std::nullopt;
    }
    const auto it = obj.find(key);
    return it == obj.end() ? std::nullopt : Number(*it);
}

const json& Child(const json& obj, const char* key) {
    static const json kNull;
    if (!obj.is_object()) {
        return kNull;
    }
    const auto it = obj.find(key);
    return it == obj.end() ? kNull : *it;
}

bool Flag(const json& obj, const char* key) {
    const json& v = Child(obj, key);
    return v.is_boolean() && v.get<bool>();
}

// A length in metres as int32 in units of `unit_m`, rounded; out of range or missing is the
// missing value (never a wrapped number).
int32_t Scaled(std::optional<double> v, double unit_m) {
    if (!v) {
        return kMissingInt;
    }
    const double s = std::round(*v / unit_m);
    if (!(s > static_cast<double>(INT32_MIN) && s <= static_cast<double>(INT32_MAX))) {
        return kMissingInt;
    }
    return static_cast<int32_t>(s);
}

void PutInt(RegisterImage& image, uint16_t address, int32_t v, WordOrder order) {
    Put32(image, address, static_cast<uint32_t>(v), order);
}

void PutMaybeFloat(RegisterImage& image, uint16_t address, std::optional<double> v, WordOrder o) {
    PutFloat(image, address, v ? static_cast<float>(*v) : kMissingFloat, o);
}

// The four corners of `list` (4 × [x, y]) placed in their slots by `edges` (4 × "a/b").
// Returns false (and writes the missing value) when the list is absent or malformed.
bool Corners(const json& list,
             const json& edges,
             uint16_t int_address,
             uint16_t float_address,
             WordOrder order,
             RegisterImage& image) {
    std::array<std::optional<std::array<double, 2>>, 4> slots;
    bool ok = list.is_array() && list.size() == 4 && edges.is_array() && edges.size() == 4;
    for (std::size_t i = 0; ok && i < 4; ++i) {
        const json& c = list[i];
        const json& e = edges[i];
        if (!c.is_array() || c.size() != 2 || !e.is_string()) {
            ok = false;
            break;
        }
        const auto x = Number(c[0]);
        const auto y = Number(c[1]);
        const std::string name = e.get<std::string>();
        const auto slash = name.find('/');
        if (!x || !y || slash == std::string::npos) {
            ok = false;
            break;
        }
        const std::string a = name.substr(0, slash), b = name.substr(slash + 1);
        bool placed = false;
        for (std::size_t s = 0; s < 4; ++s) {
            const bool match = (a == kCornerSlots[s][0] && b == kCornerSlots[s][1]) ||
                               (a == kCornerSlots[s][1] && b == kCornerSlots[s][0]);
            if (match && !slots[s]) {
                slots[s] = std::array<double, 2>{*x, *y};
                placed = true;
            }
        }
        ok = placed;
    }
    for (std::size_t s = 0; s < 4; ++s) {
        const auto& v = ok ? slots[s] : std::nullopt;
        for (std::size_t k = 0; k < 2; ++k) {
            const auto off = static_cast<uint16_t>(4 * s + 2 * k);
            const std::optional<double> m = v ? std::optional<double>((*v)[k]) : std::nullopt;
            PutInt(image, static_cast<uint16_t>(int_address + off), Scaled(m, 1e-3), order);
            PutMaybeFloat(image, static_cast<uint16_t>(float_address + off), m, order);
        }
    }
    return ok;
}

void Pair(const json& xy,
          uint16_t int_address,
          double int_unit_m,
          uint16_t float_address,
          WordOrder order,
          RegisterImage& image) {
    for (std::size_t k = 0; k < 2; ++k) {
        const std::optional<double> v =
            xy.is_array() && xy.size() == 2 ? Number(xy[k]) : std::nullopt;
        const auto off = static_cast<uint16_t>(2 * k);
        PutInt(image, static_cast<uint16_t>(int_address + off), Scaled(v, int_unit_m), order);
        PutMaybeFloat(image, static_cast<uint16_t>(float_address + off), v, order);
    }
}

}  // namespace

void Put32(RegisterImage& image, uint16_t address, uint32_t value, WordOrder order) {
    const auto hi = static_cast<uint16_t>(value >> 16);
    const auto lo = static_cast<uint16_t>(value & 0xFFFFU);
    image.words.at(address) = order == WordOrder::kBig ? hi : lo;
    image.words.at(address + 1U) = order == WordOrder::kBig ? lo : hi;
}

uint32_t Get32(const RegisterImage& image, uint16_t address, WordOrder order) {
    const uint32_t a = image.words.at(address);
    const uint32_t b = image.words.at(address + 1U);
    return order == WordOrder::kBig ? (a << 16) | b : (b << 16) | a;
}

void PutFloat(RegisterImage& image, uint16_t address, float value, WordOrder order) {
    Put32(image, address, std::bit_cast<uint32_t>(value), order);
}

float GetFloat(const RegisterImage& image, uint16_t address, WordOrder order) {
    return std::bit_cast<float>(Get32(image, address, order));
}

// The register codes are the PLC's contract (docs/plc.md), spelled out rather than taken from
// the enums' order.
uint16_t WallStateCode(const json& state) {
    const std::optional<WallState> s =
        state.is_string() ? ValueOf(kWallStateNames, state.get_ref<const std::string&>())
                          : std::nullopt;
    if (!s) {
        return 0;
    }
    switch (*s) {
        case WallState::kSeen:
            return 1;
        case WallState::kCarried:
            return 2;
        case WallState::kInferred:
            return 3;
    }
    return 0;
}

uint16_t SourceCode(const json& source) {
    const std::optional<ResultSource> s =
        source.is_string() ? ValueOf(kResultSourceNames, source.get_ref<const std::string&>())
                           : std::nullopt;
    if (!s) {
        return 0;
    }
    switch (*s) {
        case ResultSource::kNone:
            return 0;
        case ResultSource::kTrack:
            return 1;
        case ResultSource::kMeasurement:
            return 2;
    }
    return 0;
}

void EncodeHeader(const HeaderState& h, WordOrder order, RegisterImage& image) {
    image.words[kVersion] = kMapVersion;
    image.words[kHeartbeat] = h.heartbeat;
    image.words[kStatus] = h.status_bits;
    image.words[kControllerState] = h.controller_state;
    Put32(image, kHeaderRunId, h.run_id, order);
    Put32(image, kUptime, h.uptime_s, order);
}

void EncodeCycle(const json& cycle, uint32_t run_id, WordOrder order, RegisterImage& image) {
    const json& result = Child(cycle, "result");
    const json& scan = Child(cycle, "scan");
    const json& loss = Child(cycle, "loss");
    const json& seq_j = Child(cycle, "seq");
    const uint32_t seq = seq_j.is_number_unsigned()
                             ? static_cast<uint32_t>(seq_j.get<uint64_t>() & 0xFFFFFFFFU)
                             : 0U;
    const bool valid = Flag(result, "valid");

    Put32(image, kIRunId, run_id, order);
    Put32(image, kISeq, seq, order);
    const std::optional<double> end = Member(scan, "end");
    uint32_t end_s = 0;
    uint16_t end_ms = 0;
    if (end && *end >= 0.0 && *end < 4294967296.0) {
        const double whole = std::floor(*end);
        end_s = static_cast<uint32_t>(whole);
        end_ms = static_cast<uint16_t>(std::min(999.0, std::floor((*end - whole) * 1000.0)));
    }
    Put32(image, kIScanEndS, end_s, order);
    image.words[kIScanEndMs] = end_ms;
    image.words[kIValid] = valid ? 1 : 0;
    image.words[kISource] = SourceCode(Child(result, "source"));
    const std::optional<double> walls_seen = Member(result, "walls_seen");
    image.words[kIWallsSeen] =
        walls_seen ? static_cast<uint16_t>(std::clamp(*walls_seen, 0.0, 4.0)) : 0;
    const json& walls = Child(result, "walls");
    for (std::size_t i = 0; i < kWallOrder.size(); ++i) {
        image.words[kIWallState + i] = WallStateCode(Child(Child(walls, kWallOrder[i]), "state"));
    }
    const std::optional<double> age_cycles = Member(result, "age_cycles");
    image.words[kIAgeCycles] =
        age_cycles ? static_cast<uint16_t>(std::clamp(*age_cycles, 0.0, 65535.0)) : 0xFFFF;
    const std::optional<double> age_s = Member(result, "age_s");
    PutInt(image, kIAgeMs, Scaled(age_s, 1e-3), order);
    const std::optional<double> track = Member(result, "track_id");
    Put32(image, kITrackId,
          track && *track >= 0.0 && *track < 4294967296.0 ? static_cast<uint32_t>(*track) : 0U,
          order);

    const json& edges = Child(result, "corner_edges");
    uint16_t flags = 0;
    if (Corners(Child(result, "corners_p"), edges, kICornersP, kFCornersP, order, image)) {
        flags |= kHasCornersP;
    }
    if (Corners(Child(result, "corners_w"), edges, kICornersW, kFCornersW, order, image)) {
        flags |= kHasCornersW;
    }
    if (Corners(Child(result, "corners_safe_p"), edges, kICornersSafeP, kFCornersSafeP, order,
                image)) {
        flags |= kHasSafeP;
    }
    if (Corners(Child(result, "corners_safe_w"), edges, kICornersSafeW, kFCornersSafeW, order,
                image)) {
        flags |= kHasSafeW;
    }
    if (Flag(cycle, "found")) {
        flags |= kScanFound;
    }
    if (Flag(loss, "evaluated")) {
        flags |= kScanEvaluated;
    }
    image.words[kIFlags] = flags;
    Pair(Child(result, "size_m"), kISize, 1e-3, kFSize, order, image);
    Pair(Child(result, "size_sigma_m"), kISizeSigma, 1e-6, kFSizeSigma, order, image);
    // σ per corner, in the corners' slots.
    const json& sigma = Child(result, "corner_sigma_m");
    std::array<std::optional<double>, 4> sig_slots;
    if (sigma.is_array() && sigma.size() == 4 && edges.is_array() && edges.size() == 4) {
        for (std::size_t i = 0; i < 4; ++i) {
            const std::string name = edges[i].is_string() ? edges[i].get<std::string>() : "";
            for (std::size_t s = 0; s < 4; ++s) {
                const std::string a = std::string(kCornerSlots[s][0]) + "/" + kCornerSlots[s][1];
                const std::string b = std::string(kCornerSlots[s][1]) + "/" + kCornerSlots[s][0];
                if (name == a || name == b) {
                    sig_slots[s] = Number(sigma[i]);
                }
            }
        }
    }
    for (std::size_t s = 0; s < 4; ++s) {
        const auto off = static_cast<uint16_t>(2 * s);
        PutInt(image, static_cast<uint16_t>(kICornerSigma + off), Scaled(sig_slots[s], 1e-6),
               order);
        PutMaybeFloat(image, static_cast<uint16_t>(kFCornerSigma + off), sig_slots[s], order);
    }
    const std::optional<double> yaw = Member(result, "yaw_deg");
    PutInt(image, kIYaw, Scaled(yaw, 1e-3), order);
    PutMaybeFloat(image, kFYaw, yaw, order);
    Put32(image, kISeqEnd, seq, order);

    Put32(image, kFRunId, run_id, order);
    Put32(image, kFSeq, seq, order);
    image.words[kFValid] = valid ? 1 : 0;
    image.words[kFFlags] = flags;
    PutMaybeFloat(image, kFAgeS, age_s, order);
    Put32(image, kFSeqEnd, seq, order);

    Put32(image, kHeaderRunId, run_id, order);
    Put32(image, kHeaderSeq, seq, order);
}

void EncodeCommandDone(uint16_t seq, CommandResult result, RegisterImage& image) {
    image.words[kCommandSeqEcho] = seq;
    image.words[kCommandResult] = static_cast<uint16_t>(result);
}

}  // namespace hatch::daemon::plc
