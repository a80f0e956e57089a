// Angle track: host time → (pan, tilt) from timed PT samples (docs/frames.md "Time";
// drivers/pt/README.md "Timestamps and sample checks"). Pure; fixed-size ring allocated at
// construction; Insert and Query never throw and never allocate.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <numbers>
#include <optional>
#include <string_view>
#include <vector>

#include "hatch/enum_table.hpp"
#include "hatch/pt/register_map.hpp"

namespace hatch::pt {

/// Flags carried by a sample and by a query answer (OR of the two bracketing samples).
enum SampleFlag : std::uint32_t {
    kFlagMoving = 1u << 0,        ///< status: the PT reports motion
    kFlagInPosition = 1u << 1,    ///< status: the PT reports it reached its target
    kFlagFault = 1u << 2,         ///< status: the PT reports a fault
    kFlagSlowRtt = 1u << 3,       ///< round trip well above the running median (poller)
    kFlagFrozen = 1u << 4,        ///< values unchanged for many polls while moving (poller)
    kFlagExtrapolated = 1u << 5,  ///< query: beyond the newest sample, within the horizon
    kFlagResync = 1u << 6,        ///< accepted after a run of rejected jumps: no interpolation
                                  ///< across it
};

/// One timed PT reading. `t_ns` is the host CLOCK_MONOTONIC midpoint of the Modbus request and
/// response (or the capture time in replay); the track applies the latency L itself.
struct PtSample {
    std::int64_t t_ns = 0;
    double pan_rad = 0.0;
    double tilt_rad = 0.0;
    std::int64_t uncertainty_ns = 0;  ///< half the round trip
    std::uint32_t flags = 0;
};

/// A reading (one or more decoded responses) → a sample stamped at `t_ns`, with the status bits
/// as flags. Empty when the reading lacks pan or tilt. The capture reader calls this with the
/// capture time of a Modbus/TCP exchange; the poller with its request/response midpoint.
std::optional<PtSample> SampleFromReading(const PtReading& reading,
                                          std::int64_t t_ns,
                                          std::int64_t uncertainty_ns);

struct AngleTrackConfig {
    std::size_t capacity = 1024;  ///< samples kept (20 s at 50 Hz)
    std::int64_t latency_ns = 0;  ///< L: a sample's angle was true at t − L (docs/frames.md "Time")
    std::int64_t max_gap_ns = 100'000'000;           ///< never interpolate across a longer gap
    std::int64_t max_extrapolation_ns = 30'000'000;  ///< horizon beyond the newest sample
    /// How long after (t + L) a query may answer Wait before it gives up (extrapolates within the
    /// horizon, or answers Never/stale).
    std::int64_t stale_after_ns = 100'000'000;
    bool pan_wrap = true;  ///< pan is a continuous axis: unwrap across the wrap range
    double pan_wrap_min_rad = 0.0;
    double pan_wrap_period_rad = 2.0 * std::numbers::pi;
    double pan_min_rad = -2.0 * std::numbers::pi;  ///< physical range checks
    double pan_max_rad = 2.0 * std::numbers::pi;
    double tilt_min_rad = -std::numbers::pi / 2.0;
    double tilt_max_rad = std::numbers::pi / 2.0;
    double pan_max_speed_rad_s = 60.0 * std::numbers::pi / 180.0;  ///< faster jumps rejected
    double tilt_max_speed_rad_s = 60.0 * std::numbers::pi / 180.0;
    double jump_tolerance_rad = 0.2 * std::numbers::pi / 180.0;  ///< resolution allowance
    std::uint32_t resync_after_rejects = 5;  ///< accept (flagged) after this many jumps in a row
    bool reject_frozen = true;               ///< samples flagged frozen never enter the track
};

enum class InsertStatus : std::uint8_t {
    kAccepted,
    kAcceptedResync,  ///< accepted after a run of rejected jumps; a break before it
    kNonFinite,
    kOutOfRange,
    kTooFast,
    kNotIncreasing,
    kFrozen,
};
inline constexpr std::size_t kInsertStatusCount = 7;
/// snake_case names for status output.
inline constexpr auto kInsertStatusNames = std::to_array<EnumName<InsertStatus>>({
    {InsertStatus::kAccepted, "accepted"},
    {InsertStatus::kAcceptedResync, "accepted_resync"},
    {InsertStatus::kNonFinite, "non_finite"},
    {InsertStatus::kOutOfRange, "out_of_range"},
    {InsertStatus::kTooFast, "too_fast"},
    {InsertStatus::kNotIncreasing, "not_increasing"},
    {InsertStatus::kFrozen, "frozen"},
});
constexpr std::string_view InsertStatusName(InsertStatus s) {
    return NameOf(kInsertStatusNames, s);
}

enum class QueryStatus : std::uint8_t { kWait, kOk, kNever };
enum class NeverReason : std::uint8_t { kNone, kNoData, kTooOld, kGap, kStale };
inline constexpr auto kNeverReasonNames = std::to_array<EnumName<NeverReason>>({
    {NeverReason::kNone, "none"},
    {NeverReason::kNoData, "no_data"},
    {NeverReason::kTooOld, "too_old"},
    {NeverReason::kGap, "gap"},
    {NeverReason::kStale, "stale"},
});

struct AngleQuery {
    QueryStatus status = QueryStatus::kWait;
    NeverReason reason = NeverReason::kNone;
    double pan_rad = 0.0;  ///< re-wrapped into the wrap range when pan_wrap
    double tilt_rad = 0.0;
    std::int64_t uncertainty_ns = 0;  ///< the larger of the bracketing samples'
    std::uint32_t flags = 0;
};

struct AngleTrackStats {
    std::array<std::uint64_t, kInsertStatusCount> inserts{};  ///< by InsertStatus
    std::uint64_t accepted() const {
        return inserts[static_cast<std::size_t>(InsertStatus::kAccepted)] +
               inserts[static_cast<std::size_t>(InsertStatus::kAcceptedResync)];
    }
};

class AngleTrack {
  public:
    /// @throw std::invalid_argument naming the field (capacity < 2, negative bounds, a
    /// non-positive wrap period).
    explicit AngleTrack(AngleTrackConfig config = {});

    /// Physical checks (range, speed against the previous accepted sample), then into the ring.
    InsertStatus Insert(const PtSample& sample);

    /// The angles at host time `t_ns` given the current host time `now_ns` (pass INT64_MAX
    /// when no more samples will come, e.g. at the end of a replay).
    AngleQuery Query(std::int64_t t_ns, std::int64_t now_ns) const;

    /// True when the newest sample is older than stale_after_ns at `now_ns` (or none yet).
    bool IsStale(std::int64_t now_ns) const;

    void Clear();
    std::size_t size() const { return size_; }
    const AngleTrackStats& stats() const { return stats_; }
    const AngleTrackConfig& config() const { return config_; }

  private:
    struct Entry {
        std::int64_t valid_ns;  // t − L
        std::int64_t host_ns;   // t
        double pan_rad;
        double tilt_rad;
        std::int64_t uncertainty_ns;
        std::uint32_t flags;
    };
    const Entry& At(std::size_t k) const { return ring_[(head_ + k) % ring_.size()]; }
    double PanDelta(double from, double to) const;
    double WrapPan(double pan) const;
    AngleQuery Blend(const Entry& a, const Entry& b, std::int64_t t_ns) const;

    AngleTrackConfig config_;
    std::vector<Entry> ring_;
    std::size_t head_ = 0;
    std::size_t size_ = 0;
    std::uint32_t consecutive_rejects_ = 0;
    AngleTrackStats stats_;
};

}  // namespace hatch::pt
