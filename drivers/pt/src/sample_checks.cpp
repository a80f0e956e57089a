// Frozen-value detection and sample assembly (pt-modbus.md §4).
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

void SampleAssembler::AddRead(Table table,
                              std::uint16_t start,
                              std::span<const std::uint16_t> regs,
                              std::int64_t request_ns,
                              std::int64_t response_ns,
                              bool timed) {
    const std::uint32_t before = reading_.present;
    if (map_->Decode(table, start, regs, reading_) == DecodeStatus::kNonFinite) {
        non_finite_ = true;
    }
    // Midpoints without overflow: the capture's times are UNIX nanoseconds.
    const std::int64_t mid_ns = request_ns + (response_ns - request_ns) / 2;
    if ((reading_.present & ~before & kHasPlatform) != 0 && reading_.platform_t_ns == 0) {
        reading_.platform_t_ns = mid_ns;
    }
    if (timed) {
        t_ns_ = mid_ns;
        uncertainty_ns_ = (response_ns - request_ns) / 2;
    }
}

std::optional<PtSample> SampleAssembler::Finish(bool motion_expected) {
    std::optional<PtSample> sample = SampleFromReading(reading_, t_ns_, uncertainty_ns_);
    if (non_finite_ || !sample) {
        return std::nullopt;
    }
    if (frozen_.Update(reading_, motion_expected)) {
        sample->flags |= kFlagFrozen;
    }
    return sample;
}

}  // namespace hatch::pt
