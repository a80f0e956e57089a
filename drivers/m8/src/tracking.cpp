#include "hatch/m8/tracking.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace hatch::m8 {

int EncoderDelta(uint16_t a, uint16_t b) {
    int d = (static_cast<int>(b) - static_cast<int>(a)) % kEncoderCounts;
    if (d > kEncoderCounts / 2) {
        d -= kEncoderCounts;
    } else if (d <= -kEncoderCounts / 2) {
        d += kEncoderCounts;
    }
    return d;
}

// ---------------------------------------------------------------- loss

LossTracker::LossTracker(const LossConfig& config) : config_(config) {
    if (!(config_.packet_period_ns > 0.0)) {
        throw std::invalid_argument("m8 loss: packet_period_ns must be > 0");
    }
    if (!(config_.gap_factor > 1.0)) {
        throw std::invalid_argument("m8 loss: gap_factor must be > 1");
    }
    if (!(config_.jump_threshold_s * 1e9 > config_.gap_factor * config_.packet_period_ns)) {
        throw std::invalid_argument("m8 loss: jump_threshold_s must exceed the gap threshold");
    }
    if (!(config_.encoder_tolerance_counts >= 0.0)) {
        throw std::invalid_argument("m8 loss: encoder_tolerance_counts must be >= 0");
    }
}

uint64_t LossTracker::Observe(const DecodedPacket& packet) {
    ++stats_.packets;
    ++cycle_.received;
    const auto& first = packet.firings.front();
    const auto& last = packet.firings.back();
    // In-packet encoder trend (counts per firing); its sign is the spin direction, which the
    // sensor does not fix (docs/m8-wire.md "Geometry").
    const double step = EncoderDelta(first.position, last.position) / double{kFiringsPerPacket - 1};
    uint64_t missing = 0;
    if (have_prev_) {
        const int64_t dt = packet.stamp_ns - prev_stamp_ns_;
        const auto dt_d = static_cast<double>(dt);
        if (dt <= 0 || dt_d > config_.jump_threshold_s * 1e9) {
            ++stats_.time_jumps;
        } else if (dt_d > config_.gap_factor * config_.packet_period_ns) {
            const auto periods = std::llround(dt_d / config_.packet_period_ns);
            missing = periods > 1 ? static_cast<uint64_t>(periods - 1) : 0;
            if (missing > 0) {
                ++stats_.gaps;
                stats_.missing_packets += missing;
                cycle_.missing += missing;
            }
        }
        // Encoder continuity: the step from the previous packet's last firing to this one's
        // first should follow the trend. A reduced FOV (docs/m8-wire.md "Geometry") also breaks
        // it once a turn, which is why the stamps, not the encoder, decide the loss count.
        const double expected = 0.5 * (step + prev_step_counts_);
        const int d = EncoderDelta(prev_last_position_, first.position);
        if (std::abs(static_cast<double>(d) - expected) > config_.encoder_tolerance_counts) {
            ++stats_.encoder_discontinuities;
        }
    }
    have_prev_ = true;
    prev_stamp_ns_ = packet.stamp_ns;
    prev_last_position_ = last.position;
    prev_step_counts_ = step;
    return missing;
}

// ---------------------------------------------------------------- clock

ClockEstimator::ClockEstimator(const ClockConfig& config) : config_(config) {
    if (config_.block_packets < 1) {
        throw std::invalid_argument("m8 clock: block_packets must be >= 1");
    }
    if (config_.window_blocks < 2 || config_.window_blocks > kMaxWindowBlocks) {
        throw std::invalid_argument("m8 clock: window_blocks must be in [2, " +
                                    std::to_string(kMaxWindowBlocks) + "]");
    }
    if (!(config_.min_fit_span_s > 0.0)) {
        throw std::invalid_argument("m8 clock: min_fit_span_s must be > 0");
    }
    if (!(config_.max_drift_ppm >= 0.0)) {
        throw std::invalid_argument("m8 clock: max_drift_ppm must be >= 0");
    }
    if (!(config_.jump_threshold_ms > 0.0)) {
        throw std::invalid_argument("m8 clock: jump_threshold_ms must be > 0");
    }
    if (config_.jump_confirm_packets < 1) {
        throw std::invalid_argument("m8 clock: jump_confirm_packets must be >= 1");
    }
}

void ClockEstimator::Restart(int64_t sensor_ns, int64_t offset_ns) {
    ring_size_ = 0;
    ring_head_ = 0;
    cur_ = {sensor_ns, offset_ns};
    cur_count_ = 1;
    above_run_ = 0;
    ref_sensor_ns_ = sensor_ns;
    offset_ns_ = static_cast<double>(offset_ns);
    drift_ = 0.0;
}

void ClockEstimator::Refit() {
    const int n = ring_size_;
    const int oldest = (ring_head_ - n + kMaxWindowBlocks) % kMaxWindowBlocks;
    const int newest = (ring_head_ - 1 + kMaxWindowBlocks) % kMaxWindowBlocks;
    const Block& b0 = ring_[static_cast<std::size_t>(oldest)];
    const Block& bn = ring_[static_cast<std::size_t>(newest)];
    const double span_s = static_cast<double>(bn.sensor_ns - b0.sensor_ns) * 1e-9;
    if (n < 3 || span_s < config_.min_fit_span_s) {
        // Too short to see drift: the offset is the smallest block minimum.
        int64_t best = bn.offset_ns;
        for (int i = 0; i < n; ++i) {
            best = std::min(
                best, ring_[static_cast<std::size_t>((oldest + i) % kMaxWindowBlocks)].offset_ns);
        }
        offset_ns_ = static_cast<double>(best);
        ref_sensor_ns_ = bn.sensor_ns;
        drift_ = 0.0;
        return;
    }
    // Least-squares line through the block minima, relative to the oldest (no overflow).
    double sx = 0, sy = 0, sxx = 0, sxy = 0;
    for (int i = 0; i < n; ++i) {
        const Block& b = ring_[static_cast<std::size_t>((oldest + i) % kMaxWindowBlocks)];
        const double x = static_cast<double>(b.sensor_ns - b0.sensor_ns);
        const double y = static_cast<double>(b.offset_ns - b0.offset_ns);
        sx += x;
        sy += y;
        sxx += x * x;
        sxy += x * y;
    }
    const double nn = static_cast<double>(n);
    const double den = nn * sxx - sx * sx;
    double slope = den > 0.0 ? (nn * sxy - sx * sy) / den : 0.0;
    const double lim = config_.max_drift_ppm * 1e-6;
    slope = std::clamp(slope, -lim, lim);
    const double intercept = (sy - slope * sx) / nn;
    // Lower envelope: shift the line down to the lowest minimum, since the minima sit above the
    // true offset by their residual latency and the least delayed one is the best witness.
    double lowest = 0.0;
    for (int i = 0; i < n; ++i) {
        const Block& b = ring_[static_cast<std::size_t>((oldest + i) % kMaxWindowBlocks)];
        const double x = static_cast<double>(b.sensor_ns - b0.sensor_ns);
        const double y = static_cast<double>(b.offset_ns - b0.offset_ns);
        const double res = y - (intercept + slope * x);
        lowest = i == 0 ? res : std::min(lowest, res);
    }
    drift_ = slope;
    ref_sensor_ns_ = b0.sensor_ns;
    offset_ns_ = static_cast<double>(b0.offset_ns) + intercept + lowest;
}

ClockEstimator::Event ClockEstimator::Observe(int64_t sensor_ns, int64_t host_rx_ns) {
    const int64_t o = host_rx_ns - sensor_ns;
    Event ev = Event::kNone;
    if (stats_.samples == 0) {
        Restart(sensor_ns, o);
        ev = Event::kFirst;
    } else {
        const double est = offset_ns_ + drift_ * static_cast<double>(sensor_ns - ref_sensor_ns_);
        const double e = static_cast<double>(o) - est;
        stats_.last_residual_ns = e;
        const double thr = config_.jump_threshold_ms * 1e6;
        bool jump = e < -thr;
        if (!jump && e > thr) {
            // Could be one very late packet; only a run of them is a new time base.
            if (++above_run_ < config_.jump_confirm_packets) {
                ++stats_.samples;
                return Event::kNone;
            }
            jump = true;
        } else if (!jump) {
            above_run_ = 0;
        }
        if (jump) {
            ++stats_.jumps;
            Restart(sensor_ns, o);
            ev = Event::kJump;
        } else {
            if (o < cur_.offset_ns) {
                cur_ = {sensor_ns, o};
            }
            ++cur_count_;
            if (ring_size_ == 0 && static_cast<double>(o) < offset_ns_) {
                // Before the first block closes, the running minimum is the estimate.
                offset_ns_ = static_cast<double>(o);
                ref_sensor_ns_ = sensor_ns;
            }
        }
    }
    ++stats_.samples;
    if (cur_count_ >= config_.block_packets) {
        ring_[static_cast<std::size_t>(ring_head_)] = cur_;
        ring_head_ = (ring_head_ + 1) % kMaxWindowBlocks;
        ring_size_ = std::min(ring_size_ + 1, config_.window_blocks);
        cur_count_ = 0;
        cur_ = {sensor_ns, INT64_MAX};
        Refit();
    }
    stats_.offset_ns = offset_ns_ + drift_ * static_cast<double>(sensor_ns - ref_sensor_ns_);
    stats_.drift_ppm = drift_ * 1e6;
    return ev;
}

int64_t ClockEstimator::HostTimeNs(int64_t sensor_ns) const {
    const double off = offset_ns_ + drift_ * static_cast<double>(sensor_ns - ref_sensor_ns_);
    return sensor_ns + static_cast<int64_t>(std::llround(off));
}

ClockEstimator::Event ClockEstimator::Stamp(DecodedPacket& packet, int64_t host_rx_ns) {
    const Event ev = Observe(packet.stamp_ns, host_rx_ns);
    for (Firing& f : packet.firings) {
        f.host_time_ns = HostTimeNs(f.sensor_time_ns);
    }
    return ev;
}

}  // namespace hatch::m8
