// libFuzzer target for the pure PT path: a register map built from the input's first
// bytes (invalid maps must throw std::invalid_argument, nothing else), then every register block
// in the rest decoded with a fuzzed table and start address, and the decoded readings fed to the
// angle track as samples and queries. Nothing may crash, read out of bounds or return a
// non-finite angle with status Ok.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <limits>
#include <optional>
#include <span>
#include <stdexcept>
#include <vector>

#include "hatch/pt/angle_track.hpp"
#include "hatch/pt/register_map.hpp"

namespace {

class Reader {
  public:
    Reader(const std::uint8_t* d, std::size_t n) : d_(d), n_(n) {}
    std::uint8_t U8() { return i_ < n_ ? d_[i_++] : 0; }
    std::uint16_t U16() { return static_cast<std::uint16_t>((U8() << 8) | U8()); }
    std::int64_t I32() {
        const std::uint32_t v = (static_cast<std::uint32_t>(U16()) << 16) | U16();
        return static_cast<std::int32_t>(v);
    }
    std::uint64_t I64() {
        return (static_cast<std::uint64_t>(static_cast<std::uint32_t>(I32())) << 32) |
               static_cast<std::uint32_t>(I32());
    }
    bool more() const { return i_ < n_; }

  private:
    const std::uint8_t* d_;
    std::size_t n_;
    std::size_t i_ = 0;
};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    using namespace hatch::pt;
    Reader in(data, size);
    RegisterMapConfig cfg = DefaultRegisterMapConfig();
    // Perturb a few signals' layout from the input.
    for (int k = 0; k < 3; ++k) {
        SignalSpec& s = cfg.signals[in.U8() % kSignalCount];
        const std::uint8_t b = in.U8();
        s.enabled = (b & 1) != 0;
        s.table = static_cast<Table>((b >> 1) & 3);
        s.type = static_cast<ValueType>(((b >> 3) & 7) % 5);
        s.word_order = (b & 0x40) != 0 ? Order::kLittle : Order::kBig;
        s.byte_order = (b & 0x80) != 0 ? Order::kLittle : Order::kBig;
        s.address = static_cast<std::uint16_t>(in.U8() % 64);
        s.bit = static_cast<int>(in.U8() % 20) - 2;
    }
    std::optional<RegisterMap> map;
    try {
        map.emplace(cfg);
    } catch (const std::invalid_argument&) {
        return 0;  // a config error is the documented outcome for a bad map
    }
    AngleTrack track;
    std::int64_t t = 0;
    PtReading reading;
    while (in.more()) {
        const auto table = static_cast<Table>(in.U8() & 3);
        const std::uint16_t start = in.U16();
        const std::size_t count = in.U8() % 130;
        std::vector<std::uint16_t> regs(count);
        for (auto& r : regs)
            r = in.U16();
        map->Decode(table, start, regs, reading);
        t += in.I32();
        const PtSample s{t, reading.pan_rad, reading.tilt_rad, in.U16(), in.U8()};
        track.Insert(s);
        // Mostly near the stream's time, sometimes anywhere in the int64 range.
        const bool wild = (in.U8() & 7) == 0;
        const std::int64_t qt = wild ? static_cast<std::int64_t>(in.I64()) : t + in.I32();
        const std::int64_t now = wild ? static_cast<std::int64_t>(in.I64()) : t + in.I32();
        const AngleQuery q = track.Query(qt, now);
        track.IsStale(now);
        if (q.status == QueryStatus::kOk &&
            (!std::isfinite(q.pan_rad) || !std::isfinite(q.tilt_rad))) {
            __builtin_trap();
        }
    }
    return 0;
}
