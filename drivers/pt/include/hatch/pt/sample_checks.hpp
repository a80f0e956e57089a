// Sample checks that need the reading history, kept pure so that live (the poller) and replay
// (the capture path) flag the same samples the same way (design.md "Replay is the same graph").
#pragma once

#include <cstdint>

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

}  // namespace hatch::pt
