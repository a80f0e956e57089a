#include "scan_engine.hpp"

#include <algorithm>
#include <numbers>
#include <sstream>

namespace hatch::daemon {

namespace {
constexpr double kRadToDeg = 180.0 / std::numbers::pi;

const char* NeverName(pt::NeverReason r) {
    switch (r) {
        case pt::NeverReason::kNone:
            return "pt_none";
        case pt::NeverReason::kNoData:
            return "pt_no_data";
        case pt::NeverReason::kTooOld:
            return "pt_too_old";
        case pt::NeverReason::kGap:
            return "pt_gap";
        case pt::NeverReason::kStale:
            return "pt_stale";
    }
    return "pt_unknown";
}
}  // namespace

struct ScanEngine::Waiting {
    m8::DecodedPacket packet;
    std::size_t next = 0;     // next firing to process
    bool gap_before = false;  // data was lost just before this packet
    uint64_t gap_bytes = 0;
    int64_t rx_ns = 0;
};

ScanEngine::ScanEngine(const ScanEngineConfig& config, CycleSink sink, Clock cpu_clock)
    : config_(config),
      sink_(std::move(sink)),
      cpu_clock_(std::move(cpu_clock)),
      decoder_(config.decoder),
      projector_(config.points),
      loss_(config.loss),
      clock_(config.clock),
      track_(config.track),
      segmenter_(config.segmenter),
      pipeline_(std::make_unique<HatchPipeline>(config.hatch)),
      tracker_(config.tracker),
      ring_(std::max<std::size_t>(config.max_waiting_packets, 1)),
      points_(m8::PointProjector::kMaxPointsPerFiring) {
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
    status_.decode_rejects = decoder_.counters();
    status_.loss = loss_.stats();
    status_.clock = clock_.stats();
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
        }
        head_ = (head_ + 1) % ring_.size();
        --size_;
    }
    Waiting& w = ring_[(head_ + size_) % ring_.size()];
    if (decoder_.Decode(bytes, w.packet) != m8::Reject::kNone) {
        return;  // counted by the decoder, by reason
    }
    ++status_.packets;
    status_.firings += m8::kFiringsPerPacket;
    if (loss_.Observe(w.packet) > 0) {
        pending_gap_ = true;
    }
    if (clock_.Stamp(w.packet, host_rx_ns) == m8::ClockEstimator::Event::kJump) {
        pending_gap_ = true;  // the sensor's time base changed: times near it are not trusted
    }
    w.next = 0;
    w.gap_before = pending_gap_;
    w.gap_bytes = pending_gap_bytes_;
    w.rx_ns = host_rx_ns;
    pending_gap_ = false;
    pending_gap_bytes_ = 0;
    ++size_;
    Process(host_rx_ns);
}

void ScanEngine::OnStreamGap(uint64_t bytes, int64_t host_ns) {
    ++status_.stream_gaps;
    status_.stream_gap_bytes += bytes;
    pending_gap_ = true;
    pending_gap_bytes_ += bytes;
    decoder_.Reset();
    loss_.Reset();
    Process(host_ns);
}

void ScanEngine::OnPtSample(const pt::PtSample& sample) {
    const pt::InsertStatus st = track_.Insert(sample);
    if (st == pt::InsertStatus::kAccepted || st == pt::InsertStatus::kAcceptedResync) {
        // The segmenter sees the angle at the time it was true (frames.md: t − L).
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
        if (last_firing_ns_ < s->end_ns - 2'000'000) {
            std::ostringstream os;
            os << "M8 data stopped " << static_cast<double>(s->end_ns - last_firing_ns_) * 1e-6
               << " ms before the scan ended";
            MarkIncomplete(os.str());
        }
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
            // Firings come in time order: one outside the current scan means it is over.
            if (current_ && (!scan || scan->id != current_->id)) {
                const ScanInterval* ending = segmenter_.ScanAt(current_->start_ns);
                if (after_gap && ending && last_firing_ns_ < ending->end_ns) {
                    MarkIncomplete("M8 stream gap at the end of the scan");
                }
                FinishScan();
            }
            if (scan && !current_ && scan->id > last_finished_id_) {
                BeginScan(*scan);
                if (after_gap && last_firing_ns_ != INT64_MIN) {
                    MarkIncomplete("M8 stream gap at the start of the scan");
                }
            } else if (current_ && after_gap) {
                std::ostringstream os;
                os << "M8 stream gap during the scan";
                if (w.gap_bytes > 0) {
                    os << " (" << w.gap_bytes << " bytes lost)";
                }
                MarkIncomplete(os.str());
            }
            if (current_) {
                ++scan_firings_;
                if (q.status == pt::QueryStatus::kOk) {
                    Ingest(w.packet, w.next, q);
                    last_wait_ns_ = now_ns == INT64_MAX ? 0 : now_ns - w.rx_ns;
                    last_ingest_rx_ns_ = w.rx_ns;
                } else {
                    ++scan_dropped_;
                    ++status_.firings_dropped_pt[NeverName(q.reason)];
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
    // One T_P_L per firing (frames.md), then its points in float, kept inside the geofence.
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
    if (scan_firings_ > 0 &&
        static_cast<double>(scan_dropped_) >
            config_.max_dropped_fraction * static_cast<double>(scan_firings_)) {
        std::ostringstream os;
        os.precision(3);
        os << "no PT angle for "
           << 100.0 * static_cast<double>(scan_dropped_) / static_cast<double>(scan_firings_)
           << " % of the scan's firings";
        MarkIncomplete(os.str());
    }
    // The platform must have held still: the scan's points share one P frame only if it did.
    std::optional<PlatformAtScan> platform;
    if (platform_) {
        platform = platform_->AtScan(scan.start_ns, scan.end_ns);
        if (platform->moved) {
            MarkIncomplete(platform->reason);
        }
    }

    // T2 (paper §6.5): from the moment the scan's end is known to the result. How long the end
    // took to become known after the last ingested firing (PT samples bracketing it, the
    // segmenter's stop confirmation) is reported beside it.
    // With a confident track, the line search looks near the predicted walls first (issue 5,
    // track_window.hpp), falling back to the full search in this cycle; inside T2.
    const int64_t finish_start_ns = cpu_clock_ ? cpu_clock_() : 0;
    std::optional<PredictedWalls> prediction;
    if (config_.track_cycles && config_.hatch.track_window.enabled) {
        prediction = tracker_.PredictWalls(static_cast<double>(scan.end_ns) * 1e-9);
    }
    WindowedCycle windowed = FinishWithTrack(*pipeline_, prediction);
    CycleResult result = std::move(windowed.result);
    const int64_t finish_end_ns = cpu_clock_ ? cpu_clock_() : 0;
    ++status_.hough_window[static_cast<std::size_t>(windowed.use)];
    std::optional<TrackedHatch> tracked;
    std::optional<FullHatchFit> full_hatch;
    bool full_hatch_used = false;
    if (config_.track_cycles) {
        // An incomplete scan's edges are not evidence: the track coasts through it.
        EdgeObservations obs = scan_complete_ ? ObservationsFromCycle(result) : EdgeObservations{};
        std::optional<KnownSize> size;
        if (const std::optional<SizePrior> s_prior = tracker_.Size()) {
            size = KnownSizeFromTrack(*s_prior);
        } else if (config_.full_hatch.known_size_m) {
            size = KnownSizeFromConfig(*config_.full_hatch.known_size_m);
        } else if (config_.hatch.known_length_x_m > 0.0) {
            size = KnownSizeFromConfig(
                {config_.hatch.known_length_x_m, config_.hatch.known_width_y_m});
        }
        // The fit is needed when the cycle is not found or not of the known size; with
        // hatch.full_hatch_every_cycle (evaluation) it also runs beside a good cycle, reported
        // with "used": false and not fed to the track.
        full_hatch_used =
            size && (!result.found || (result.size_m - size->size_m).cwiseAbs().maxCoeff() >
                                          config_.full_hatch.size_tolerance_m);
        if (scan_complete_ && size && (full_hatch_used || config_.hatch.full_hatch_every_cycle)) {
            const FullHatchImages images{&pipeline_->image_x(), &pipeline_->image_y(),
                                         pipeline_->image_frame()};
            full_hatch = FitFullHatch(result, *size, config_.full_hatch, &images);
            if (full_hatch_used && full_hatch->found) {
                obs = ObservationsFromFit(*full_hatch, result);
            }
        }
        tracked = tracker_.Update(obs, static_cast<double>(scan.end_ns) * 1e-9);
    }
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
    ctx.complete = scan_complete_;
    ctx.incomplete_reason = scan_incomplete_;
    ctx.last_firing_wait_ms = static_cast<double>(last_wait_ns_) * 1e-6;
    ctx.tracked = std::move(tracked);
    ctx.full_hatch = std::move(full_hatch);
    ctx.full_hatch_used = full_hatch_used;
    ctx.hough_window = windowed.use;
    ctx.hough_window_fallback = std::move(windowed.fallback_reason);
    if (cpu_clock_) {
        ctx.t2_ms = static_cast<double>(finish_end_ns - finish_start_ns) * 1e-6;
    }
    if (last_ingest_rx_ns_ != INT64_MIN && process_now_ns_ != INT64_MAX) {
        // Engine time (host live, capture in replay): the last ingested firing's arrival → the
        // event that made the end known.
        ctx.end_known_after_ms = static_cast<double>(process_now_ns_ - last_ingest_rx_ns_) * 1e-6;
    }
    ++status_.cycles;
    status_.cycles_found += (result.found && ctx.complete) ? 1U : 0U;
    status_.last_cycle_end_ns = scan.end_ns;
    sink_(result, ctx);
}

}  // namespace hatch::daemon
