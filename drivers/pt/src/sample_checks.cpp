// Frozen-value detection (pt-modbus.md §4).
#include "hatch/pt/sample_checks.hpp"

namespace hatch::pt {

bool FrozenDetector::Update(const PtReading& reading, bool motion_expected) {
    const bool moving = (reading.present & kHasMoving) != 0 ? reading.moving : motion_expected;
    const bool has_hb = (reading.present & kHasHeartbeat) != 0;
    const bool same_angles =
        have_prev_ && reading.pan_raw == pan_raw_ && reading.tilt_raw == tilt_raw_;
    // A heartbeat that stops means a cached reply even when the axes are at rest.
    const bool same_heartbeat = has_hb && have_prev_ && reading.heartbeat == heartbeat_;
    if ((same_angles && moving) || same_heartbeat) {
        if (unchanged_ < polls_)
            ++unchanged_;
    } else {
        unchanged_ = 0;
    }
    have_prev_ = true;
    pan_raw_ = reading.pan_raw;
    tilt_raw_ = reading.tilt_raw;
    heartbeat_ = reading.heartbeat;
    return frozen();
}

}  // namespace hatch::pt
