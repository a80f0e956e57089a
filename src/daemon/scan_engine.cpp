#include "scan_engine.hpp"

#include <algorithm>
#include <numbers>
#include <sstream>
#include <stdexcept>

namespace hatch::daemon {

namespace {
constexpr double kRadToDeg = 180.0 / std::numbers::pi;

// Keys of the status's firings_dropped_pt: the PT's reason, marked as the PT's.
std::string NeverName(pt::NeverReason r) {
    return std::string("pt_") + NameOf(pt::kNeverReasonNames, r, "unknown");
}
}  // namespace

struct ScanEngine::Waiting {
    m8::DecodedPacket packet;
    std::size_t next = 0;     // next firing to process
    bool gap_before = false;  // data was lost just before this packet
    uint64_t gap_bytes = 0;
    LossCause cause = LossCause::kNone;
    bool clock_jump = false;  // the sensor's time base changed at this packet
    int64_t rx_ns = 0;
};

void LossPolicyConfig::Validate() const {
    if (!(max_lost_fraction >= 0.0 && max_lost_fraction <= 1.0)) {
        throw std::invalid_argument("scan.max_lost_fraction: must be in [0, 1]");
    }
    if (!(max_hole_deg > 0.0 && max_hole_deg <= 360.0)) {
        throw std::invalid_argument("scan.max_hole_deg: must be in (0, 360]");
    }
}

ScanEngine::ScanEngine(const ScanEngineConfig& config, CycleSink sink, Clock cpu_clock)
    : config_(config),
      sink_(std::move(sink)),
      cpu_clock_(std::move(cpu_clock)),
      m8_(config.Stream()),
      projector_(config.points),
      track_(config.track),
      segmenter_(config.segmenter),
      pipeline_(std::make_unique<HatchPipeline>(config.hatch)),
      estimator_(config.estimator, config.hatch),
      ring_(std::max<std::size_t>(config.max_waiting_packets, 1)),
      points_(m8::PointProjector::kMaxPointsPerFiring) {
    config_.loss_policy.Validate();
    pipeline_->Reset();
    if (config_.platform_modbus) {
        platform_.emplace(*config_.platform_modbus);
    }
}

ScanEngine::~ScanEngine() = default;

void ScanEngine::OnPlatformSample(int64_t t_ns, const Eigen::Vector3d& xyz_m) {
    if (platform_) {
        (void)platform_->Insert(t_ns, xyz_m);  // counted by reason in the track's stats
    }
}

const ScanEngineStatus& ScanEngine::status() const {
    const m8::StreamStats m8 = m8_.stats();
    status_.decode_rejects = m8.decode;
    status_.loss = m8.loss;
    status_.clock = m8.clock;
    status_.track = track_.stats();
    status_.segmenter = segmenter_.counters();
    status_.waiting_packets = size_;
    if (platform_) {
        status_.platform = platform_->stats();
    }
    return status_;
}

void ScanEngine::OnPacket(std::span<const uint8_t> bytes, int64_t host_rx_ns) {
    if (size_ == ring_.size()) {
        // The PT is late or gone and the queue is full: the oldest data goes, counted.
        Waiting& old = ring_[head_];
        const std::size_t lost = m8::kFiringsPerPacket - old.next;
        status_.firings_dropped_overflow += lost;
        if (current_) {
            scan_dropped_ += lost;
            scan_firings_ += lost;
            NoteLoss(LossCause::kQueueOverflow);
        }
        head_ = (head_ + 1) % ring_.size();
        --size_;
    }
    Waiting& w = ring_[(head_ + size_) % ring_.size()];
    m8::Arrival arrival;
    if (m8_.Decode(bytes, host_rx_ns, w.packet, arrival) != m8::Reject::kNone) {
        return;  // counted by the decoder, by reason
    }
    ++status_.packets;
    status_.firings += m8::kFiringsPerPacket;
    // The stamps say how many packets went missing before this one, across a transport gap too
    // (the sensor's clock runs on); a step beyond the jump threshold is no count but a hole.
    const uint64_t missing = arrival.missing_before;
    pending_gap_ = pending_gap_ || missing > 0;
    w.clock_jump = arrival.clock_jump;
    w.next = 0;
    w.gap_before = pending_gap_ || w.clock_jump;
    w.gap_bytes = pending_gap_bytes_;
    w.cause = pending_stream_gap_ ? LossCause::kStreamGap
              : missing > 0       ? LossCause::kPacketLoss
                                  : LossCause::kNone;
    w.rx_ns = host_rx_ns;
    pending_gap_ = false;
    pending_gap_bytes_ = 0;
    pending_stream_gap_ = false;
    ++size_;
    Process(host_rx_ns);
}

void ScanEngine::OnStreamGap(uint64_t bytes, int64_t host_ns) {
    ++status_.stream_gaps;
    status_.stream_gap_bytes += bytes;
    pending_gap_ = true;
    pending_gap_bytes_ += bytes;
    pending_stream_gap_ = true;
    if (current_) {
        ++scan_stream_gaps_;
        scan_gap_bytes_ += bytes;
    }
    // The chain's loss tracker keeps its continuity: the next packet's stamp says how many were
    // lost.
    m8_.NoteGap();
    Process(host_ns);
}

void ScanEngine::OnPtSample(const pt::PtSample& sample) {
    const pt::InsertStatus st = track_.Insert(sample);
    if (st == pt::InsertStatus::kAccepted || st == pt::InsertStatus::kAcceptedResync) {
        // The segmenter sees the angle at the time it was true (docs/frames.md "Time": t − L).
        (void)segmenter_.OnSample(sample.t_ns - config_.track.latency_ns,
                                  sample.pan_rad * kRadToDeg, sample.tilt_rad * kRadToDeg);
    }
    last_sample_ns_ = std::max(last_sample_ns_, sample.t_ns);
    // Now is the sample's arrival: its response time, midpoint + half the round trip — the
    // same number live (the poller's t1) and in replay (the captured response).
    Process(sample.t_ns + sample.uncertainty_ns);
}

void ScanEngine::OnTick(int64_t now_ns) {
    Process(now_ns);
    if (!current_) {
        return;
    }
    const ScanInterval* s = segmenter_.ScanAt(current_->start_ns);
    if (s && !s->open && s->id == current_->id && now_ns - s->end_ns > config_.finish_timeout_ns) {
        // M8 data that stopped before the scan's end leaves a hole at its end: the loss policy
        // judges it (FinishScan closes it).
        FinishScan();
    }
}

void ScanEngine::Flush() {
    Process(INT64_MAX);
    if (current_) {
        // A sweep the data cut short is judged like any other (a half-done return to the start
        // is travel, not a scan); a real scan cut short is reported, incomplete.
        const std::optional<ScanInterval> s = segmenter_.CloseAtEnd();
        if (s && s->accepted) {
            MarkIncomplete("the data ended before the scan did");
        }
        FinishScan();
    }
}

void ScanEngine::MarkIncomplete(const std::string& why) {
    if (scan_complete_) {
        scan_complete_ = false;
        scan_incomplete_ = why;
    }
}

void ScanEngine::Process(int64_t now_ns) {
    process_now_ns_ = now_ns;
    while (size_ > 0) {
        Waiting& w = ring_[head_];
        while (w.next < m8::kFiringsPerPacket) {
            const m8::Firing& f = w.packet.firings[w.next];
            const int64_t t = f.host_time_ns;
            const pt::AngleQuery q = track_.Query(t, now_ns);
            if (q.status == pt::QueryStatus::kWait) {
                return;  // the angle track has no sample after t yet
            }
            const bool after_gap = w.gap_before && w.next == 0;
            const ScanInterval* scan = segmenter_.ScanAt(t);
            // Firings come in time order: one outside the current scan means it is over. Data
            // lost at its end is the hole FinishScan closes.
            if (current_ && (!scan || scan->id != current_->id)) {
                if (after_gap && w.cause != LossCause::kNone) {
                    hole_cause_ = w.cause;
                }
                FinishScan();
            }
            if (scan && !current_ && scan->id > last_finished_id_) {
                BeginScan(*scan);
                if (after_gap) {
                    NoteLoss(w.cause);  // data lost before the scan's first firing
                }
            } else if (current_ && after_gap) {
                NoteLoss(w.cause);
            }
            if (current_ && after_gap && w.clock_jump) {
                // The sensor's time base changed inside the scan: the firings' times, and so
                // their PT angles, are not trusted near it.
                MarkIncomplete("the M8's clock jumped during the scan (a reboot or a GPS lock)");
            }
            if (current_) {
                ++scan_firings_;
                if (q.status == pt::QueryStatus::kOk) {
                    const double angle_rad =
                        config_.segmenter.axis == ScanAxis::kTilt ? q.tilt_rad : q.pan_rad;
                    CloseHole(t, angle_rad * kRadToDeg, LossCause::kNoData);
                    Ingest(w.packet, w.next, q);
                    ++scan_received_;
                    last_wait_ns_ = now_ns == INT64_MAX ? 0 : now_ns - w.rx_ns;
                    last_ingest_rx_ns_ = w.rx_ns;
                } else {
                    ++scan_dropped_;
                    ++status_.firings_dropped_pt[NeverName(q.reason)];
                    NoteLoss(LossCause::kNoPtAngle);
                }
            } else {
                // Between scans a missing angle costs nothing (e.g. past the last PT sample at
                // the end of a capture); it is counted apart from the losses inside scans.
                ++status_.firings_between_scans;
                status_.firings_between_scans_without_pt += q.status != pt::QueryStatus::kOk;
            }
            last_firing_ns_ = std::max(last_firing_ns_, t);
            ++w.next;
        }
        head_ = (head_ + 1) % ring_.size();
        --size_;
    }
}

void ScanEngine::Ingest(const m8::DecodedPacket& packet,
                        std::size_t firing,
                        const pt::AngleQuery& q) {
    if (firing_tap_) {
        firing_tap_(packet, packet.firings[firing], q);
    }
    // One T_P_L per firing (docs/frames.md), then its points in float, kept inside the geofence.
    const TransformPL T_P_L = TransformPL::At(config_.mount, q.pan_rad, q.tilt_rad);
    const std::size_t n = projector_.FiringToP(packet, packet.firings[firing], T_P_L,
                                               config_.hatch.geofence, points_, scan_points_);
    pipeline_->AddPoints({points_.data(), n});
}

void ScanEngine::BeginScan(const ScanInterval& scan) {
    current_ = scan;
    pipeline_->Reset();
    scan_points_ = {};
    scan_firings_ = scan_dropped_ = 0;
    scan_complete_ = true;
    scan_incomplete_.clear();
    last_ingest_rx_ns_ = INT64_MIN;
    last_wait_ns_ = 0;
    scan_lost_ = {};
    scan_received_ = 0;
    scan_stream_gaps_ = scan_gap_bytes_ = 0;
    hole_cause_ = LossCause::kNone;
    // The first hole runs from the scan's start (the sample that confirmed the motion).
    last_received_ns_ = scan.start_ns;
    last_received_deg_ = scan.from_deg;
    largest_hole_ = {};
}

void ScanEngine::NoteLoss(LossCause cause) {
    if (hole_cause_ == LossCause::kNone) {
        hole_cause_ = cause;  // the first cause since the last firing received names the hole
    }
}

void ScanEngine::CloseHole(int64_t t_ns, double angle_deg, LossCause cause_if_none) {
    const double s = static_cast<double>(t_ns - last_received_ns_) * 1e-9;
    const double deg = std::abs(angle_deg - last_received_deg_);
    const LossCause cause = hole_cause_ != LossCause::kNone ? hole_cause_ : cause_if_none;
    // The firings that should have come between the last one received and this one, whatever
    // lost them (the sensor's stamps, the transport, the PT): none between consecutive
    // firings. Counted from the hole, so a loss longer than the stamps' jump threshold (a
    // second of data) is counted too.
    const double period_ns = config_.loss.packet_period_ns / m8::kFiringsPerPacket;
    const long long missing =
        std::llround(static_cast<double>(t_ns - last_received_ns_) / period_ns) - 1;
    if (missing > 0) {
        scan_lost_[static_cast<std::size_t>(cause)] += static_cast<uint64_t>(missing);
    }
    if (s > largest_hole_.s) {
        largest_hole_ = {s, deg, last_received_deg_, angle_deg, cause};
    }
    last_received_ns_ = std::max(last_received_ns_, t_ns);
    last_received_deg_ = angle_deg;
    hole_cause_ = LossCause::kNone;
}

ScanLoss ScanEngine::LossOfScan(const ScanInterval& scan) const {
    ScanLoss l;
    l.firings_received = scan_received_;
    l.lost_by_cause = scan_lost_;
    for (const uint64_t n : scan_lost_) {
        l.firings_lost += n;
    }
    const uint64_t all = l.firings_received + l.firings_lost;
    l.fraction = all == 0 ? 0.0 : static_cast<double>(l.firings_lost) / static_cast<double>(all);
    l.largest_hole = largest_hole_;
    l.stream_gaps = scan_stream_gaps_;
    l.gap_bytes = scan_gap_bytes_;
    l.max_fraction = config_.loss_policy.max_lost_fraction;
    l.max_hole_deg = config_.loss_policy.max_hole_deg;
    std::ostringstream os;
    os.precision(3);
    if (l.fraction > l.max_fraction) {
        std::size_t worst = 0;
        for (std::size_t i = 1; i < kLossCauses; ++i) {
            worst = scan_lost_[i] > scan_lost_[worst] ? i : worst;
        }
        os << 100.0 * l.fraction << " % of the scan's firings lost (" << l.firings_lost
           << ", mostly " << LossCauseName(static_cast<LossCause>(worst)) << "; limit "
           << 100.0 * l.max_fraction << " %)";
    }
    if (l.largest_hole.deg > l.max_hole_deg) {
        os << (os.tellp() > 0 ? "; " : "") << "a hole of " << l.largest_hole.deg
           << " deg of the sweep (" << l.largest_hole.s << " s, "
           << LossCauseName(l.largest_hole.cause) << ") from " << l.largest_hole.from_deg << " to "
           << l.largest_hole.to_deg << " deg (limit " << l.max_hole_deg << " deg)";
    }
    (void)scan;
    l.reason = os.str();
    l.evaluated = l.reason.empty();
    return l;
}

void ScanEngine::FinishScan() {
    const ScanInterval begun = *current_;
    current_.reset();
    last_finished_id_ = begun.id;
    const ScanInterval* s = segmenter_.ScanAt(begun.start_ns);
    ScanInterval scan = s && s->id == begun.id ? *s : begun;
    if (scan.open) {
        scan.end_ns = last_firing_ns_;
        MarkIncomplete("scan still open");
    } else if (!scan.accepted) {
        ++status_.scans_discarded;  // a jiggle or a runaway sweep: no cycle
        return;
    }
    // The last hole runs to the scan's end; M8 data that stopped early leaves it open.
    if (scan.end_ns > last_received_ns_) {
        CloseHole(scan.end_ns, scan.to_deg, LossCause::kNoData);
    }
    ScanLoss loss = LossOfScan(scan);
    // The platform must have held still: the scan's points share one P frame only if it did.
    std::optional<PlatformAtScan> platform;
    if (platform_) {
        platform = platform_->AtScan(scan.start_ns, scan.end_ns);
        if (platform->moved) {
            MarkIncomplete(platform->reason);
        }
    }
    ScanEvidence evidence;
    evidence.time_s = static_cast<double>(scan.end_ns) * 1e-9;
    evidence.evaluated = scan_complete_ && loss.evaluated;
    evidence.not_evaluated_reason = !scan_complete_ ? scan_incomplete_ : loss.reason;
    if (!scan_complete_) {
        loss.evaluated = false;
        loss.reason = scan_incomplete_ + (loss.reason.empty() ? "" : "; " + loss.reason);
    }

    // T2 (paper §6.5): from the moment the scan's end is known to the answer: lines, edges,
    // the track and the result (estimator.hpp). How long the end took to become known after
    // the last ingested firing (PT samples bracketing it, the segmenter's stop confirmation) is
    // reported beside it.
    const int64_t finish_start_ns = cpu_clock_ ? cpu_clock_() : 0;
    HatchEstimate estimate = estimator_.Estimate(*pipeline_, evidence);
    const int64_t finish_end_ns = cpu_clock_ ? cpu_clock_() : 0;
    ++status_.hough_window[static_cast<std::size_t>(estimate.hough_window)];
    CycleResult& result = estimate.measurement;

    CycleContext ctx;
    ctx.seq = ++seq_;
    ctx.scan_id = scan.id;
    ctx.scan_start_unix_s = static_cast<double>(scan.start_ns + config_.unix_offset_ns) * 1e-9;
    ctx.scan_end_unix_s = static_cast<double>(scan.end_ns + config_.unix_offset_ns) * 1e-9;
    ctx.scan_direction = scan.direction;
    ctx.T_W_P = config_.T_W_P;
    ctx.platform_source = config_.platform_source;
    if (platform) {
        ctx.T_W_P.t_WP_m = platform->xyz_m;
        ctx.platform = std::move(platform);
    }
    ctx.points_decoded = scan_points_.emitted + scan_points_.out_of_fence;
    ctx.points_in_geofence = scan_points_.emitted;
    ctx.points_dropped = {{"invalid", scan_points_.invalid},
                          {"out_of_range", scan_points_.out_of_range},
                          {"duplicate", scan_points_.duplicate},
                          {"out_of_fence", scan_points_.out_of_fence},
                          {"firings_without_pt", scan_dropped_}};
    ctx.complete = scan_complete_ && loss.firings_lost == 0;
    if (!scan_complete_) {
        ctx.incomplete_reason = scan_incomplete_;
    } else if (loss.firings_lost > 0) {
        std::ostringstream os;
        os.precision(3);
        os << loss.firings_lost << " firings lost (" << 100.0 * loss.fraction << " %)";
        ctx.incomplete_reason = os.str();
    }
    ctx.loss = loss;
    ctx.last_firing_wait_ms = static_cast<double>(last_wait_ns_) * 1e-6;
    ctx.tracked = std::move(estimate.tracked);
    ctx.full_hatch = std::move(estimate.full_hatch);
    ctx.full_hatch_used = estimate.full_hatch_used;
    ctx.hough_window = estimate.hough_window;
    ctx.hough_window_fallback = std::move(estimate.hough_window_fallback);
    ctx.shallow_reason = std::move(estimate.shallow_reason);
    ctx.result = std::move(estimate.result);
    if (cpu_clock_) {
        ctx.t2_ms = static_cast<double>(finish_end_ns - finish_start_ns) * 1e-6;
    }
    if (last_ingest_rx_ns_ != INT64_MIN && process_now_ns_ != INT64_MAX) {
        // Engine time (host live, capture in replay): the last ingested firing's arrival → the
        // event that made the end known.
        ctx.end_known_after_ms = static_cast<double>(process_now_ns_ - last_ingest_rx_ns_) * 1e-6;
    }
    ++status_.cycles;
    status_.cycles_found += result.found ? 1U : 0U;
    status_.cycles_valid += ctx.result->valid ? 1U : 0U;
    status_.scans_not_evaluated += evidence.evaluated ? 0U : 1U;
    status_.scans_with_loss += (evidence.evaluated && loss.firings_lost > 0) ? 1U : 0U;
    status_.last_cycle_end_ns = scan.end_ns;
    sink_(result, ctx);
}

}  // namespace hatch::daemon
