// Sample checks that need the reading history, the assembly of a poll's reads into its sample,
// and the grouping of recorded reads back into polls, kept pure so that live (the poller) and
// replay (the capture path) make and flag the same samples the same way (replay runs the live
// graph with other sources).
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <optional>
#include <span>
#include <utility>

#include "hatch/pt/angle_track.hpp"
#include "hatch/pt/register_map.hpp"

namespace hatch::pt {

/// Frozen values (drivers/pt/README.md "Timestamps and sample checks"): the raw pan and tilt
/// registers unchanged for `polls` readings in a row while the device says it moves (its moving
/// bit, or, without one, `motion_expected` from the commander), or a mapped heartbeat unchanged as
/// long.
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
/// (drivers/pt/README.md "Timestamps and sample checks"). The poller runs one per link; replay runs
/// one per stream, inside a RecordedPolls. The round-trip check (kFlagSlowRtt) stays with the
/// poller: it judges the link, not the reading.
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

/// Read responses as a recording holds them (a capture of the Modbus/TCP link, one exchange at a
/// time), gathered back into the polls the poller made of them, each poll then a sample as the
/// poller's is. A poll is the map's read plan: one read, or several when pan and tilt sit in
/// different tables or a signal lies too far from them. A read at or before the previous one's
/// place in the plan starts the next poll, and the plan's last register read ends one (a
/// recording holds no coil or discrete-input reads). A poll whose read the recording lost ends
/// with what it has, and makes no sample when that lacks pan or tilt. A read that is none of the
/// plan's (another client's, an older map's) is a poll of its own, stamped by itself.
class RecordedPolls {
  public:
    /// A finished poll: its decoded values (the platform position rides with them, stamped from
    /// its own read) and its sample, empty as SampleAssembler::Finish says. Valid during the call.
    using OnPoll = std::function<void(const PtReading& reading, const std::optional<PtSample>&)>;

    /// `map` must outlive this.
    RecordedPolls(const RegisterMap& map, std::uint32_t frozen_polls, OnPoll on_poll)
        : map_(&map), assembler_(map, frozen_polls), on_poll_(std::move(on_poll)) {}

    /// One recorded read response of holding or input registers: `regs` from `start`, requested
    /// at `request_ns` and answered at `response_ns`. Calls on_poll for every poll it ends
    /// (none, one, or two when a read outside the plan follows an unfinished poll).
    void AddRead(Table table,
                 std::uint16_t start,
                 std::span<const std::uint16_t> regs,
                 std::int64_t request_ns,
                 std::int64_t response_ns);
    /// The end of the recording: the poll gathered so far, if any, goes to on_poll.
    void Flush();

  private:
    /// Whether the plan holds a holding or input read after read k.
    bool LaterRegisterRead(std::size_t k) const;

    const RegisterMap* map_;
    SampleAssembler assembler_;
    OnPoll on_poll_;
    bool open_ = false;     // reads of a poll gathered, its sample not made yet
    std::size_t last_ = 0;  // the plan's index of the open poll's latest read
};

}  // namespace hatch::pt
