// Loss and clock tracking for the M8 stream. The packets carry no sequence number
// (docs/m8-wire.md "Timing"), so loss is inferred from the packet stamps and encoder continuity;
// the sensor clock (GPS or since boot) is mapped to the host's monotonic clock with an offset
// and drift estimate (docs/frames.md "Time"). Pure: times are passed in.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>

#include "hatch/m8/codec.hpp"

namespace hatch::m8 {

// ---------------------------------------------------------------- loss

struct LossConfig {
    /// Nominal packet period: 50 firings at 53 828 Hz (docs/m8-wire.md "Timing"), 928.9 µs.
    double packet_period_ns = kFiringsPerPacket * 1e9 / kFiringRateHz;
    /// A stamp step above gap_factor periods means round(step/period) − 1 packets were lost.
    double gap_factor = 1.5;
    /// A step ≤ 0 or above this is a clock jump (GPS lock, reboot), not a loss.
    double jump_threshold_s = 1.0;
    /// Encoder step between packets may differ from the in-packet step by this many counts.
    double encoder_tolerance_counts = 8.0;
};

struct LossStats {
    uint64_t packets = 0;                  ///< packets observed
    uint64_t gaps = 0;                     ///< stamp steps that imply lost packets
    uint64_t missing_packets = 0;          ///< packets inferred lost from the stamps
    uint64_t time_jumps = 0;               ///< stamp steps ≤ 0 or above jump_threshold_s
    uint64_t encoder_discontinuities = 0;  ///< encoder steps between packets off the trend
};

/// Per-cycle completeness: received / (received + missing), 1 when nothing was expected.
struct Completeness {
    uint64_t received = 0;
    uint64_t missing = 0;
    double Fraction() const {
        const uint64_t total = received + missing;
        return total == 0 ? 1.0 : static_cast<double>(received) / static_cast<double>(total);
    }
};

class LossTracker {
  public:
    /// @throw std::invalid_argument naming the field on a non-positive period or factor ≤ 1.
    explicit LossTracker(const LossConfig& config = {});

    /// Observe one accepted packet, in arrival order. Returns the packets it implies were lost
    /// just before it (0 normally).
    uint64_t Observe(const DecodedPacket& packet);
    /// Forget continuity (after a reconnect, where loss is counted by the transport instead).
    void Reset() { have_prev_ = false; }

    /// Start a new cycle's completeness figure; CycleCompleteness() reports since then.
    void BeginCycle() { cycle_ = {}; }
    const Completeness& CycleCompleteness() const { return cycle_; }
    const LossStats& stats() const { return stats_; }

  private:
    LossConfig config_;
    LossStats stats_;
    Completeness cycle_;
    bool have_prev_ = false;
    int64_t prev_stamp_ns_ = 0;
    uint16_t prev_last_position_ = 0;
    double prev_step_counts_ = 0.0;
};

/// Signed encoder difference b − a wrapped into (−5200, 5200].
int EncoderDelta(uint16_t a, uint16_t b);

// ---------------------------------------------------------------- clock

struct ClockConfig {
    /// Offsets host_rx − sensor_stamp are reduced to one minimum per block of this many packets
    /// (the minimum is the sample least delayed by the network, ≈ 93 ms of packets by default).
    int block_packets = 100;
    /// Blocks kept for the offset/drift line fit (≈ 3 s by default).
    int window_blocks = 32;
    /// Drift is fitted only when the window spans at least this long; zero before.
    double min_fit_span_s = 1.0;
    /// Fitted drift is clamped to ±max_drift_ppm (a crystal is within tens of ppm).
    double max_drift_ppm = 500.0;
    /// An offset sample below the estimate by more than this is a jump at once; above it by
    /// more than this for jump_confirm_packets packets in a row is a jump too (else jitter).
    double jump_threshold_ms = 20.0;
    int jump_confirm_packets = 20;
};

struct ClockStats {
    uint64_t samples = 0;
    uint64_t jumps = 0;           ///< sensor time base changes (GPS lock, reboot)
    double offset_ns = 0.0;       ///< host − sensor at the reference point
    double drift_ppm = 0.0;       ///< d(host − sensor)/d(sensor) in ppm
    double last_residual_ns = 0;  ///< latest sample minus the estimate (≥ 0 but for jitter)
};

class ClockEstimator {
  public:
    static constexpr int kMaxWindowBlocks = 256;

    /// @throw std::invalid_argument naming the field when a value is out of range.
    explicit ClockEstimator(const ClockConfig& config = {});

    enum class Event : uint8_t { kNone, kFirst, kJump };

    /// One sample: the packet's sensor stamp and its host receive time (monotonic ns).
    Event Observe(int64_t sensor_ns, int64_t host_rx_ns);
    /// Host time of a sensor time, from the current estimate. Valid after the first Observe.
    int64_t HostTimeNs(int64_t sensor_ns) const;
    /// Observe the packet's stamp and then give every firing its host time (sensor time kept).
    Event Stamp(DecodedPacket& packet, int64_t host_rx_ns);

    bool has_estimate() const { return stats_.samples > 0; }
    const ClockStats& stats() const { return stats_; }

  private:
    void Restart(int64_t sensor_ns, int64_t offset_ns);
    void Refit();

    struct Block {
        int64_t sensor_ns;
        int64_t offset_ns;
    };
    ClockConfig config_;
    ClockStats stats_;
    std::array<Block, kMaxWindowBlocks> ring_{};
    int ring_size_ = 0;
    int ring_head_ = 0;  // next write slot
    Block cur_{};        // minimum of the current block
    int cur_count_ = 0;
    int above_run_ = 0;
    int64_t ref_sensor_ns_ = 0;  // the estimate is offset_ns + drift·(s − ref)
    double offset_ns_ = 0.0;
    double drift_ = 0.0;  // dimensionless
};

}  // namespace hatch::m8
