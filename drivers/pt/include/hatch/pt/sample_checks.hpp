// Sample checks that need the reading history, and the assembly of a poll's reads into its
// sample, kept pure so that live (the poller) and replay (the capture path) make and flag the
// same samples the same way (design.md "Replay is the same graph").
#pragma once

#include <cstdint>
#include <optional>
#include <span>

#include "hatch/pt/angle_track.hpp"
#include "hatch/pt/register_map.hpp"

namespace hatch::pt {

/// Frozen values (pt-modbus.md §4 "Stale-data detection"): the raw pan and tilt registers
/// unchanged for `polls` readings in a row while the device says it moves (its moving bit, or,
/// without one, `motion_expected` from the commander), or a mapped heartbeat unchanged as long.
class FrozenDetector {
  public:
    explicit FrozenDetector(std::uint32_t polls = 10) : polls_(polls == 0 ? 1 : polls) {}

    /// One successful reading with pan and tilt; true while it counts as frozen.
    bool Update(const PtReading& reading, bool motion_expected);
    /// After a reconnect: the next reading starts a fresh comparison.
    void Reset() {
        have_prev_ = false;
        unchanged_ = 0;
    }
    bool frozen() const { return unchanged_ >= polls_; }

  private:
    std::uint32_t polls_;
    bool have_prev_ = false;
    std::uint32_t pan_raw_ = 0;
    std::uint32_t tilt_raw_ = 0;
    double heartbeat_ = 0.0;
    std::uint32_t unchanged_ = 0;
};

/// One poll's read responses → the PtSample made of them: the registers decoded through the
/// map, the sample stamped at the request/response midpoint of the read that holds pan and tilt
/// with half its round trip as uncertainty, the status bits as flags, and the frozen check
/// (pt-modbus.md §4). The poller runs one per link; replay runs one per stream, each captured
/// exchange a poll of its own. The round-trip check (kFlagSlowRtt) stays with the poller: it
/// judges the link, not the reading.
class SampleAssembler {
  public:
    /// `map` must outlive the assembler.
    SampleAssembler(const RegisterMap& map, std::uint32_t frozen_polls)
        : map_(&map), frozen_(frozen_polls) {}

    /// A new poll: the previous reading is forgotten.
    void Begin() {
        reading_ = {};
        non_finite_ = false;
        t_ns_ = 0;
        uncertainty_ns_ = 0;
    }
    /// One read response of the poll: `regs` from `start` of `table` (one 0/1 word per bit for
    /// coils and discrete inputs), requested at `request_ns` and answered at `response_ns`. The
    /// sample is stamped from the read marked `timed` (the read plan's essential group); the
    /// platform signals from the read that first holds them.
    void AddRead(Table table,
                 std::uint16_t start,
                 std::span<const std::uint16_t> regs,
                 std::int64_t request_ns,
                 std::int64_t response_ns,
                 bool timed);
    /// The poll's sample, frozen check included (`motion_expected`: the commander's view, used
    /// when the map has no moving bit). Empty when a value decoded to NaN/Inf or pan or tilt is
    /// missing; the frozen check then sees nothing.
    std::optional<PtSample> Finish(bool motion_expected);

    /// The poll's decoded values so far (the platform position rides with them).
    const PtReading& reading() const { return reading_; }
    /// After a reconnect: the frozen check starts afresh.
    void Reset() { frozen_.Reset(); }

  private:
    const RegisterMap* map_;
    FrozenDetector frozen_;
    PtReading reading_;
    bool non_finite_ = false;
    std::int64_t t_ns_ = 0;
    std::int64_t uncertainty_ns_ = 0;
};

}  // namespace hatch::pt
