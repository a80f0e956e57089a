// Frozen-value detection, sample assembly and recorded polls (drivers/pt/README.md "Timestamps and
// sample checks").
#include "hatch/pt/sample_checks.hpp"

#include <vector>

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

void RecordedPolls::AddRead(Table table,
                            std::uint16_t start,
                            std::span<const std::uint16_t> regs,
                            std::int64_t request_ns,
                            std::int64_t response_ns) {
    const std::vector<ReadGroup>& plan = map_->read_plan();
    std::size_t k = plan.size();
    for (std::size_t i = 0; i < plan.size(); ++i) {
        if (plan[i].table == table && plan[i].start == start && plan[i].count == regs.size()) {
            k = i;
            break;
        }
    }
    if (k == plan.size() || plan.size() == 1) {
        Flush();
        assembler_.Begin();
        assembler_.AddRead(table, start, regs, request_ns, response_ns, true);
        open_ = true;
        Flush();
        return;
    }
    if (open_ && k <= last_) {
        Flush();
    }
    if (!open_) {
        assembler_.Begin();
        open_ = true;
    }
    assembler_.AddRead(table, start, regs, request_ns, response_ns, plan[k].essential);
    last_ = k;
    if (!LaterRegisterRead(k)) {
        Flush();
    }
}

void RecordedPolls::Flush() {
    if (!open_) {
        return;
    }
    open_ = false;
    // A recording does not hold what the commander expected: without a moving bit the frozen
    // check sees only the heartbeat.
    const std::optional<PtSample> sample = assembler_.Finish(false);
    if (on_poll_) {
        on_poll_(assembler_.reading(), sample);
    }
}

bool RecordedPolls::LaterRegisterRead(std::size_t k) const {
    const std::vector<ReadGroup>& plan = map_->read_plan();
    for (std::size_t i = k + 1; i < plan.size(); ++i) {
        if (plan[i].table == Table::kHolding || plan[i].table == Table::kInput) {
            return true;
        }
    }
    return false;
}

}  // namespace hatch::pt
