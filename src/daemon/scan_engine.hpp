// The data path shared by live and replay (one graph, other sources): framed M8 packets → the M8
// receive chain (m8::DecodeStream: decode, loss, sensor-to-host time; `hatchd decode` runs the
// same chain and stops there) → wait for the PT angle track → T_P_L per firing → geofence →
// pipeline, with the sweep segmenter cutting scans from the PT samples. Sources (sockets, the
// poller thread, the capture reader) only call the On* methods; the engine has no I/O and no
// clock of its own, so the same traffic gives the same cycles, bit for bit.
#pragma once

#include "cycle_json.hpp"
#include "hatch/estimator.hpp"
#include "hatch/full_hatch.hpp"
#include "hatch/m8/codec.hpp"
#include "hatch/m8/points.hpp"
#include "hatch/m8/stream.hpp"
#include "hatch/m8/tracking.hpp"
#include "hatch/pipeline.hpp"
#include "hatch/pt/angle_track.hpp"
#include "hatch/track_window.hpp"
#include "hatch/tracker.hpp"
#include "hatch/transform.hpp"
#include "platform_track.hpp"
#include "sweep_segmenter.hpp"

#include <array>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

namespace hatch::daemon {

/// When lost M8 data stops a scan from counting (docs/cycle-object.md "loss").
struct LossPolicyConfig {
    /// Lost firings (never arrived, or arrived without a PT angle) over received + lost.
    /// Measured (tools/measure-loss.py, docs/beyond-paper.md): random loss of 20 % of the
    /// datagrams moved no corner by more than 2.8 mm on a rail car, a ship swipe and a circular
    /// scan; 30 %, 3.9 mm.
    double max_lost_fraction = 0.2;
    /// The widest contiguous hole in the scan's firings, in degrees of the scan axis. The M8's
    /// eight beams fan out over 21° and each sees a wall over only part of it, so a hole costs
    /// some beams' view of a wall; measured, holes up to 2° moved no corner by more than 3.3 mm
    /// and hid no wall, while 4° hid part of a ship's wall and 8° moved a rail car's by 11 mm.
    double max_hole_deg = 2.0;

    void Validate() const;  ///< throws std::invalid_argument naming the field
};

struct ScanEngineConfig {
    PipelineConfig hatch;
    PtMount mount;
    m8::DecoderConfig decoder;
    m8::PointConfig points;
    m8::ClockConfig clock;
    m8::LossConfig loss;
    pt::AngleTrackConfig track;
    SweepSegmenterConfig segmenter;
    TransformWP T_W_P;
    /// world.platform.source `modbus`: the platform position comes from OnPlatformSample and is
    /// checked per scan (stale → no corners_w; moved during the scan → not found).
    std::optional<PlatformTrackConfig> platform_modbus;
    const char* platform_source =
        PlatformSourceName(PlatformSource::kStatic);  ///< for the cycle object's "platform"
    /// What happens at a scan's end (estimator.hpp): acceptance, rectangle fit, tracking, the
    /// exactly full hatch and the answer for the PLC.
    EstimatorConfig estimator;
    /// The loss policy: lost firings cost only themselves; a scan is evaluated unless too much
    /// was lost or one hole is wide enough to hide a wall.
    LossPolicyConfig loss_policy;
    /// Packets that may wait for a PT sample after their firings (≈ 0.93 ms each); beyond, the
    /// oldest is dropped and counted (the PT link is late or dead).
    std::size_t max_waiting_packets = 1024;
    /// After a scan's end, how long to wait for M8 firings past it before finishing anyway.
    int64_t finish_timeout_ns = 300'000'000;
    /// Added to engine times to give UNIX seconds in the cycle object: 0 in replay (capture
    /// time is UNIX time); realtime − monotonic, live.
    int64_t unix_offset_ns = 0;

    /// The M8 receive chain's settings (decoder, loss, clock), for the engine's chain and for
    /// any other run of it (`hatchd decode`).
    m8::StreamConfig Stream() const { return {decoder, loss, clock}; }
};

struct ScanEngineStatus {
    m8::RejectCounters decode_rejects;
    m8::LossStats loss;
    m8::ClockStats clock;
    pt::AngleTrackStats track;
    SegmenterCounters segmenter;
    uint64_t packets = 0;
    uint64_t firings = 0;
    uint64_t firings_between_scans = 0;
    uint64_t firings_dropped_overflow = 0;               ///< the waiting queue was full
    std::map<std::string, uint64_t> firings_dropped_pt;  ///< in scans: no PT angle, by reason
    uint64_t firings_between_scans_without_pt = 0;
    uint64_t stream_gaps = 0;
    uint64_t stream_gap_bytes = 0;
    uint64_t cycles = 0;
    uint64_t cycles_found = 0;
    uint64_t cycles_valid = 0;         ///< cycles whose answer for the PLC was valid
    uint64_t scans_not_evaluated = 0;  ///< over the loss limits, or another data problem
    uint64_t scans_with_loss = 0;      ///< evaluated, but with some firings lost
    uint64_t scans_discarded = 0;      ///< too short or too long per the segmenter
    /// Cycles by how their line search ran (HoughWindowUse: full, track, track_fallback).
    std::array<uint64_t, 3> hough_window{};
    std::size_t waiting_packets = 0;
    int64_t last_cycle_end_ns = 0;
    PlatformTrackStats platform;  ///< world.platform.source modbus only
};

class ScanEngine {
  public:
    using CycleSink = std::function<void(const CycleResult&, const CycleContext&)>;
    /// Optional: times the sink's caller wants for T2 (steady clock in ns); defaults to none.
    using Clock = std::function<int64_t()>;

    /// @throw std::invalid_argument (from the modules) naming the first bad field.
    ScanEngine(const ScanEngineConfig& config, CycleSink sink, Clock cpu_clock = {});
    ~ScanEngine();

    /// One framed M8 packet and its host receive time (capture time in replay).
    void OnPacket(std::span<const uint8_t> packet, int64_t host_rx_ns);
    /// The transport or the capture lost bytes before the next packet (reconnect, hole).
    void OnStreamGap(uint64_t bytes, int64_t host_ns);
    /// One PT sample (host time of its request/response midpoint; latency is the track's job).
    void OnPtSample(const pt::PtSample& sample);
    /// One platform position read from Modbus (engine time of the read; `world.platform`).
    /// Ignored unless the config's platform source is modbus.
    void OnPlatformSample(int64_t t_ns, const Eigen::Vector3d& xyz_m);
    /// The platform readings (modbus source), else null.
    const PlatformTrack* platform_track() const { return platform_ ? &*platform_ : nullptr; }
    const HatchEstimator& estimator() const { return estimator_; }
    /// Time passes (live: a timer; replay: each record's time): finishes a scan whose M8 data
    /// stopped coming.
    void OnTick(int64_t now_ns);
    /// No more data will come (end of a replay): stamp what can be, finish the open scan.
    void Flush();

    void SetPlatform(const TransformWP& T_W_P) { config_.T_W_P = T_W_P; }
    /// Called with every firing of a scan that got its PT angle, before it is projected (for
    /// `hatchd calibrate --mount`, which refits the mount from what the M8 measured). Empty: none.
    using FiringTap = std::function<void(
        const m8::DecodedPacket& packet, const m8::Firing& firing, const pt::AngleQuery& angles)>;
    void SetFiringTap(FiringTap tap) { firing_tap_ = std::move(tap); }
    const ScanEngineStatus& status() const;
    const HatchPipeline& pipeline() const { return *pipeline_; }
    /// True while a scan is being accumulated: the pipeline no longer holds the last cycle.
    bool accumulating() const { return current_.has_value(); }

  private:
    struct Waiting;
    void Process(int64_t now_ns);
    void Ingest(const m8::DecodedPacket& packet, std::size_t firing, const pt::AngleQuery& q);
    void BeginScan(const ScanInterval& scan);
    void FinishScan();
    void MarkIncomplete(const std::string& why);
    void NoteLoss(LossCause cause);
    void CloseHole(int64_t t_ns, double angle_deg, LossCause cause_if_none);
    ScanLoss LossOfScan(const ScanInterval& scan) const;

    ScanEngineConfig config_;
    CycleSink sink_;
    Clock cpu_clock_;
    FiringTap firing_tap_;
    m8::DecodeStream m8_;
    m8::PointProjector projector_;
    pt::AngleTrack track_;
    SweepSegmenter segmenter_;
    std::unique_ptr<HatchPipeline> pipeline_;
    HatchEstimator estimator_;
    std::optional<PlatformTrack> platform_;

    std::vector<Waiting> ring_;
    std::size_t head_ = 0, size_ = 0;
    std::vector<Eigen::Vector3f> points_;  // one firing's P points (reused)

    std::optional<ScanInterval> current_;  // the scan the pipeline is accumulating
    int64_t last_firing_ns_ = INT64_MIN;   // newest firing processed (stamped or dropped)
    int64_t last_sample_ns_ = INT64_MIN;
    int64_t last_ingest_rx_ns_ = INT64_MIN;  // arrival of the last ingested firing's packet
    int64_t process_now_ns_ = 0;             // the engine time of the running Process call
    int64_t last_wait_ns_ = 0;               // how long the last ingested firing waited for PT
    uint64_t last_finished_id_ = 0;
    bool pending_gap_ = false;
    uint64_t pending_gap_bytes_ = 0;
    bool pending_stream_gap_ = false;  // the transport lost bytes before the next packet
    // Per scan:
    m8::PointCounters scan_points_;
    uint64_t scan_firings_ = 0, scan_dropped_ = 0;
    bool scan_complete_ = true;  // no problem besides lost firings
    std::string scan_incomplete_;
    // Loss accounting of the scan (docs/cycle-object.md "loss").
    std::array<uint64_t, kLossCauses> scan_lost_{};
    uint64_t scan_received_ = 0;
    uint64_t scan_stream_gaps_ = 0, scan_gap_bytes_ = 0;
    LossCause hole_cause_ = LossCause::kNone;  // what lost the firings since the last received
    int64_t last_received_ns_ = INT64_MIN;     // newest firing of the scan that was received
    double last_received_deg_ = 0.0;
    ScanHole largest_hole_;
    uint64_t seq_ = 0;
    mutable ScanEngineStatus status_;
};

}  // namespace hatch::daemon
