// Cuts scans out of the PT angle stream: where a scan begins and ends is decided from the PT
// angles alone, so live and replay cut the same scans. A scan is one monotonic
// sweep of the scan axis (tilt for swipe, pan for circular) of at least a minimum extent.
//
// Scan boundaries are sample times: a scan opens at the sample that confirms the motion and
// closes at the sample that confirms a stop or a reversal. A firing at time t then belongs to a
// scan iff start ≤ t ≤ end, which is decided by the samples alone — never by when the firing
// happened to arrive — so live and replay of the same traffic cut the same scans.
#pragma once

#include <cstdint>
#include <deque>
#include <optional>
#include <string>

namespace hatch::daemon {

enum class ScanAxis : uint8_t { kTilt, kPan };

struct SweepSegmenterConfig {
    ScanAxis axis = ScanAxis::kTilt;  ///< swipe: tilt; circular: pan
    double start_speed_deg_s = 1.0;   ///< faster than this (same sign) counts as moving
    double stop_speed_deg_s = 0.3;    ///< slower than this counts as stopped
    int confirm_samples = 2;          ///< consecutive samples that confirm a start or a stop
    double min_sweep_deg = 10.0;      ///< a shorter sweep is reported but not accepted
    double max_scan_s = 120.0;        ///< a sweep longer than this is closed (and rejected)
    double max_sample_gap_s = 0.5;    ///< a silence longer than this closes an open scan
    /// The scan speed; a sweep whose mean speed is outside (1 ± speed_tolerance) × this is
    /// travel (e.g. the fast return to the start), not a scan. 0 accepts any speed.
    double expected_speed_deg_s = 0.0;
    double speed_tolerance = 0.5;

    void Validate() const;  ///< throws std::invalid_argument naming the field
};

struct ScanInterval {
    uint64_t id = 0;        ///< 1, 2, ... in order of opening
    int64_t start_ns = 0;   ///< host (or capture) time of the sample that confirmed motion
    int64_t end_ns = 0;     ///< ... that confirmed the stop; INT64_MAX while open
    double from_deg = 0.0;  ///< scan-axis angle at start and at end
    double to_deg = 0.0;
    int direction = 0;  ///< +1 or −1
    bool open = true;
    bool accepted = false;  ///< closed with |to − from| ≥ min_sweep_deg and within max_scan_s
    std::string reason;     ///< why a closed scan was not accepted
};

struct SegmenterCounters {
    uint64_t samples = 0;
    uint64_t out_of_order = 0;  ///< samples not newer than the previous one: ignored
    uint64_t scans_opened = 0;
    uint64_t scans_accepted = 0;
    uint64_t scans_rejected = 0;
};

class SweepSegmenter {
  public:
    explicit SweepSegmenter(const SweepSegmenterConfig& config);

    struct Event {
        enum class Kind : uint8_t { kOpened, kClosed } kind;
        ScanInterval scan;
    };

    /// Feeds one PT sample (angles in degrees, time in ns, latency already applied). At most two
    /// events can follow one sample (a reversal closes one scan and opens the next); they are
    /// returned in order.
    std::deque<Event> OnSample(int64_t t_ns, double pan_deg, double tilt_deg);

    /// No more samples will come: closes the open scan at the newest sample, judged by the same
    /// rules (sweep, duration, speed) as any other. nullopt when no scan was open.
    std::optional<ScanInterval> CloseAtEnd();

    /// The scan a firing at t belongs to, from the intervals seen so far (the last few are kept):
    /// nullopt when t lies between scans or before the history.
    /// Returns a pointer into the segmenter (no copy: it is asked once per firing), valid until
    /// the next OnSample or CloseAtEnd.
    const ScanInterval* ScanAt(int64_t t_ns) const;

    /// Time of the newest sample processed; ScanAt is final for t ≤ this.
    int64_t horizon_ns() const { return last_t_ns_; }
    const std::optional<ScanInterval>& open_scan() const { return open_; }
    const SegmenterCounters& counters() const { return counters_; }

  private:
    std::optional<Event> Close(int64_t t_ns, double angle_deg, const char* why_not);

    SweepSegmenterConfig config_;
    bool have_last_ = false;
    int64_t last_t_ns_ = INT64_MIN;
    double last_angle_deg_ = 0.0;
    int pending_sign_ = 0;   // sign of the motion being confirmed (0 = none)
    int pending_count_ = 0;  // consecutive samples agreeing with it
    int stop_count_ = 0;
    uint64_t next_id_ = 1;
    std::optional<ScanInterval> open_;
    std::deque<ScanInterval> closed_;  // newest last, bounded
    SegmenterCounters counters_;
};

}  // namespace hatch::daemon
