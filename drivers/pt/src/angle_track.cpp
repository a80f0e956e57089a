// Angle track (docs/frames.md "Time"; drivers/pt/README.md "Timestamps and sample checks").
#include "hatch/pt/angle_track.hpp"

#include <cmath>
#include <limits>
#include <stdexcept>

namespace hatch::pt {

namespace {

// a − b without overflow: query times come from outside (replay passes INT64_MAX as "now").
std::int64_t SatSub(std::int64_t a, std::int64_t b) {
    constexpr std::int64_t kMax = std::numeric_limits<std::int64_t>::max();
    constexpr std::int64_t kMin = std::numeric_limits<std::int64_t>::min();
    if (b < 0 && a > kMax + b)
        return kMax;
    if (b > 0 && a < kMin + b)
        return kMin;
    return a - b;
}

}  // namespace

std::optional<PtSample> SampleFromReading(const PtReading& reading,
                                          std::int64_t t_ns,
                                          std::int64_t uncertainty_ns) {
    if ((reading.present & (kHasPan | kHasTilt)) != (kHasPan | kHasTilt))
        return std::nullopt;
    PtSample s;
    s.t_ns = t_ns;
    s.pan_rad = reading.pan_rad;
    s.tilt_rad = reading.tilt_rad;
    s.uncertainty_ns = uncertainty_ns;
    if (reading.moving)
        s.flags |= kFlagMoving;
    if (reading.in_position)
        s.flags |= kFlagInPosition;
    if (reading.fault)
        s.flags |= kFlagFault;
    return s;
}

AngleTrack::AngleTrack(AngleTrackConfig config) : config_(config) {
    if (config_.capacity < 2 || config_.capacity > (1u << 24)) {
        throw std::invalid_argument("pt.track.capacity: must be in 2..16777216");
    }
    if (config_.max_gap_ns <= 0)
        throw std::invalid_argument("pt.track.max_gap_ns: must be > 0");
    if (config_.max_extrapolation_ns < 0) {
        throw std::invalid_argument("pt.track.max_extrapolation_ns: must be >= 0");
    }
    constexpr std::int64_t kHour = 3'600'000'000'000;
    if (config_.stale_after_ns <= 0 || config_.stale_after_ns > kHour) {
        throw std::invalid_argument("pt.track.stale_after_ns: must be in (0, 1 h]");
    }
    if (config_.latency_ns < -kHour || config_.latency_ns > kHour) {
        throw std::invalid_argument("pt.track.latency_ns: must be within ±1 h");
    }
    if (config_.max_gap_ns > kHour || config_.max_extrapolation_ns > kHour) {
        throw std::invalid_argument("pt.track.max_gap_ns/max_extrapolation_ns: at most 1 h");
    }
    if (config_.pan_wrap && !(config_.pan_wrap_period_rad > 0.0)) {
        throw std::invalid_argument("pt.track.pan_wrap_period_rad: must be > 0");
    }
    if (!(config_.pan_min_rad <= config_.pan_max_rad)) {
        throw std::invalid_argument("pt.track.pan_min_rad: must be <= pan_max_rad");
    }
    if (!(config_.tilt_min_rad <= config_.tilt_max_rad)) {
        throw std::invalid_argument("pt.track.tilt_min_rad: must be <= tilt_max_rad");
    }
    if (!(config_.pan_max_speed_rad_s > 0.0) || !(config_.tilt_max_speed_rad_s > 0.0)) {
        throw std::invalid_argument(
            "pt.track.pan_max_speed_rad_s/tilt_max_speed_rad_s: must be > 0");
    }
    ring_.resize(config_.capacity);
}

void AngleTrack::Clear() {
    head_ = 0;
    size_ = 0;
    consecutive_rejects_ = 0;
}

double AngleTrack::PanDelta(double from, double to) const {
    const double d = to - from;
    if (!config_.pan_wrap)
        return d;
    // Shortest signed difference across the wrap (drivers/pt/README.md "Timestamps and sample
    // checks").
    return std::remainder(d, config_.pan_wrap_period_rad);
}

double AngleTrack::WrapPan(double pan) const {
    if (!config_.pan_wrap)
        return pan;
    const double p = config_.pan_wrap_period_rad;
    double w = pan - std::floor((pan - config_.pan_wrap_min_rad) / p) * p;
    if (w >= config_.pan_wrap_min_rad + p)
        w = config_.pan_wrap_min_rad;
    return w;
}

InsertStatus AngleTrack::Insert(const PtSample& s) {
    auto count = [this](InsertStatus st) {
        ++stats_.inserts[static_cast<std::size_t>(st)];
        return st;
    };
    if (!std::isfinite(s.pan_rad) || !std::isfinite(s.tilt_rad) || s.uncertainty_ns < 0 ||
        s.uncertainty_ns > 3'600'000'000'000) {
        return count(InsertStatus::kNonFinite);
    }
    if (config_.reject_frozen && (s.flags & kFlagFrozen) != 0)
        return count(InsertStatus::kFrozen);
    if (s.pan_rad < config_.pan_min_rad || s.pan_rad > config_.pan_max_rad ||
        s.tilt_rad < config_.tilt_min_rad || s.tilt_rad > config_.tilt_max_rad) {
        return count(InsertStatus::kOutOfRange);
    }
    // Overflow guard: keep times in a range where t − L and differences cannot overflow.
    constexpr std::int64_t kTimeLimit = std::numeric_limits<std::int64_t>::max() / 4;
    if (s.t_ns > kTimeLimit || s.t_ns < -kTimeLimit)
        return count(InsertStatus::kNonFinite);

    std::uint32_t extra_flags = 0;
    if (size_ > 0) {
        const Entry& last = At(size_ - 1);
        if (s.t_ns <= last.host_ns)
            return count(InsertStatus::kNotIncreasing);
        // Physics: |Δangle| ≤ v_max · (Δt + timing uncertainty of both) + resolution.
        const double dt_s =
            static_cast<double>(s.t_ns - last.host_ns + s.uncertainty_ns + last.uncertainty_ns) *
            1e-9;
        const double pan_allow = config_.pan_max_speed_rad_s * dt_s + config_.jump_tolerance_rad;
        const double tilt_allow = config_.tilt_max_speed_rad_s * dt_s + config_.jump_tolerance_rad;
        const bool too_fast = std::fabs(PanDelta(last.pan_rad, s.pan_rad)) > pan_allow ||
                              std::fabs(s.tilt_rad - last.tilt_rad) > tilt_allow;
        if (too_fast) {
            ++consecutive_rejects_;
            if (consecutive_rejects_ < config_.resync_after_rejects) {
                return count(InsertStatus::kTooFast);
            }
            // The earlier samples, not these, were probably wrong: start afresh, with a break.
            extra_flags = kFlagResync;
        }
    }
    consecutive_rejects_ = 0;
    Entry e{s.t_ns - config_.latency_ns,
            s.t_ns,
            s.pan_rad,
            s.tilt_rad,
            s.uncertainty_ns,
            (s.flags & ~kFlagExtrapolated) | extra_flags};
    if (size_ < ring_.size()) {
        ring_[(head_ + size_) % ring_.size()] = e;
        ++size_;
    } else {
        ring_[head_] = e;
        head_ = (head_ + 1) % ring_.size();
    }
    return count(extra_flags != 0 ? InsertStatus::kAcceptedResync : InsertStatus::kAccepted);
}

bool AngleTrack::IsStale(std::int64_t now_ns) const {
    if (size_ == 0)
        return true;
    return SatSub(now_ns, At(size_ - 1).host_ns) > config_.stale_after_ns;
}

AngleQuery AngleTrack::Blend(const Entry& a, const Entry& b, std::int64_t t_ns) const {
    AngleQuery q;
    q.status = QueryStatus::kOk;
    const double span = static_cast<double>(b.valid_ns - a.valid_ns);
    const double u = span > 0.0 ? static_cast<double>(t_ns - a.valid_ns) / span : 0.0;
    q.pan_rad = WrapPan(a.pan_rad + u * PanDelta(a.pan_rad, b.pan_rad));
    q.tilt_rad = a.tilt_rad + u * (b.tilt_rad - a.tilt_rad);
    q.uncertainty_ns = a.uncertainty_ns > b.uncertainty_ns ? a.uncertainty_ns : b.uncertainty_ns;
    q.flags = (a.flags | b.flags) & ~kFlagResync;
    return q;
}

AngleQuery AngleTrack::Query(std::int64_t t_ns, std::int64_t now_ns) const {
    AngleQuery q;
    auto never = [&q](NeverReason r) {
        q.status = QueryStatus::kNever;
        q.reason = r;
        return q;
    };
    // A sample valid at t reaches the host at about t + L: wait that long plus the bound.
    const bool waited_enough = SatSub(now_ns, t_ns) > config_.latency_ns + config_.stale_after_ns;
    if (size_ == 0)
        return waited_enough ? never(NeverReason::kNoData) : q;

    const Entry& oldest = At(0);
    const Entry& newest = At(size_ - 1);
    if (t_ns < oldest.valid_ns)
        return never(NeverReason::kTooOld);
    if (t_ns > newest.valid_ns) {
        if (!waited_enough)
            return q;  // Wait: a bracketing sample may still come
        const std::int64_t ahead = SatSub(t_ns, newest.valid_ns);
        if (size_ >= 2 && ahead <= config_.max_extrapolation_ns &&
            (newest.flags & kFlagResync) == 0) {
            const Entry& prev = At(size_ - 2);
            if (newest.valid_ns - prev.valid_ns <= config_.max_gap_ns) {
                AngleQuery e = Blend(prev, newest, t_ns);  // u > 1: linear extrapolation
                e.flags |= kFlagExtrapolated;
                return e;
            }
        }
        return never(NeverReason::kStale);
    }
    // Binary search for the first sample with valid_ns > t (it exists: t <= newest).
    std::size_t lo = 0;
    std::size_t hi = size_ - 1;
    while (lo < hi) {
        const std::size_t mid = lo + (hi - lo) / 2;
        if (At(mid).valid_ns > t_ns) {
            hi = mid;
        } else {
            lo = mid + 1;
        }
    }
    if (At(lo).valid_ns <= t_ns) {  // t == newest
        return Blend(newest, newest, t_ns);
    }
    const Entry& a = At(lo - 1);  // lo >= 1 because t >= oldest
    const Entry& b = At(lo);
    if (a.valid_ns == t_ns)
        return Blend(a, a, t_ns);
    if (b.valid_ns - a.valid_ns > config_.max_gap_ns || (b.flags & kFlagResync) != 0) {
        return never(NeverReason::kGap);
    }
    return Blend(a, b, t_ns);
}

}  // namespace hatch::pt
