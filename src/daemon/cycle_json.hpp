// The cycle object (docs/cycle-object.md): what the socket, `replay` on stdout and the
// history all carry. One function builds it from the pipeline's result and the cycle's context.
#pragma once

#include "hatch/enum_table.hpp"
#include "hatch/estimator.hpp"
#include "hatch/full_hatch.hpp"
#include "hatch/result.hpp"
#include "hatch/track_window.hpp"
#include "hatch/tracker.hpp"
#include "hatch/transform.hpp"
#include "platform_track.hpp"

#include <nlohmann/json.hpp>

#include <array>
#include <cstdint>
#include <map>
#include <optional>
#include <string>

namespace hatch::daemon {

/// What lost firings of a scan (docs/cycle-object.md "loss").
enum class LossCause : uint8_t {
    kNone = 0,
    kStreamGap,      ///< the transport lost bytes (a capture's missing TCP segment, a reconnect)
    kPacketLoss,     ///< packets missing by the sensor's stamps (UDP datagrams, IPv4 fragments)
    kNoPtAngle,      ///< no PT sample brackets the firing
    kQueueOverflow,  ///< the firing waited too long for its PT sample
    kNoData,         ///< nothing came, and nothing says why
};
inline constexpr std::size_t kLossCauses = 6;
inline constexpr auto kLossCauseNames = std::to_array<EnumName<LossCause>>({
    {LossCause::kNone, "none"},
    {LossCause::kStreamGap, "stream_gap"},
    {LossCause::kPacketLoss, "packet_loss"},
    {LossCause::kNoPtAngle, "no_pt_angle"},
    {LossCause::kQueueOverflow, "queue_overflow"},
    {LossCause::kNoData, "no_data"},
});
constexpr const char* LossCauseName(LossCause c) {
    return NameOf(kLossCauseNames, c);
}

/// The widest stretch of a scan with no firing received.
struct ScanHole {
    double s = 0.0;    ///< its duration
    double deg = 0.0;  ///< how far the scan axis moved meanwhile
    double from_deg = 0.0, to_deg = 0.0;
    LossCause cause = LossCause::kNone;
};

struct ScanLoss {
    bool evaluated = true;  ///< within the loss policy's limits (and no other data problem)
    std::string reason;     ///< when not evaluated: the figures behind it
    uint64_t firings_received = 0;
    uint64_t firings_lost = 0;
    double fraction = 0.0;  ///< lost / (received + lost)
    std::array<uint64_t, kLossCauses> lost_by_cause{};
    ScanHole largest_hole;
    uint64_t stream_gaps = 0;
    uint64_t gap_bytes = 0;
    double max_fraction = 0.0;  ///< the limits in force
    double max_hole_deg = 0.0;
};

struct CycleContext {
    uint64_t seq = 0;  ///< increases by one per emitted cycle, never reused
    uint64_t scan_id = 0;
    double scan_start_unix_s = 0.0;  ///< host clock live, capture clock in replay
    double scan_end_unix_s = 0.0;
    int scan_direction = 0;  ///< +1 / −1 along the scan axis
    double t2_ms = 0.0;      ///< the scan's end known → result ready (lines, edges, corners)
    /// The last ingested firing's arrival → the event that made the scan's end known (PT samples,
    /// the segmenter's stop confirmation): how long the daemon had to wait before it could finish.
    double end_known_after_ms = 0.0;
    double last_firing_wait_ms = 0.0;  ///< how long the last firing waited for its PT sample
    TransformWP T_W_P;                 ///< platform pose for corners_w
    const char* platform_source =
        PlatformSourceName(PlatformSource::kStatic);  ///< world.platform.source
    /// modbus source: where the platform was for this scan; corners_w are null when !known.
    std::optional<PlatformAtScan> platform;
    std::optional<TrackedHatch> tracked;     ///< the track after this cycle ("tracked")
    std::optional<FullHatchFit> full_hatch;  ///< when the known-size fit ran ("full_hatch")
    /// The fit replaced the cycle's walls for the track ("full_hatch"."used"); false when it ran
    /// only beside a good cycle (hatch.full_hatch_every_cycle).
    bool full_hatch_used = true;
    /// How the line search ran (track_window.hpp): "hough_window", and why a narrowed
    /// search was not kept ("hough_window_fallback", only with track_fallback).
    HoughWindowUse hough_window = HoughWindowUse::kFull;
    std::string hough_window_fallback;
    /// The walls came from the shallow images (WallTier): why the deep ones gave no hatch.
    std::string shallow_reason;
    uint64_t points_decoded = 0;
    uint64_t points_in_geofence = 0;
    std::map<std::string, uint64_t> points_dropped;  ///< by reason
    bool complete = true;                            ///< no data lost during the scan
    std::string incomplete_reason;
    ScanLoss loss;  ///< what the scan lost, and whether it was evaluated
    /// The answer for the PLC (estimator.hpp), set by the engine.
    std::optional<HatchResult> result;
};

/// {"type":"cycle", "seq", "scan", "found", "reason", "corners_p", "corners_w", "edges",
///  "size_m", "t2_ms", "points", ...}: angles in degrees, lengths in metres. The track adds
///  "corners_safe_p"/"corners_safe_w" (the estimate shrunk by the margin and k·σ), "edge_method",
///  "safety_margin_m", "margin_sigma_factor", and per edge "sigma_rho_m", "sigma_theta_deg"
///  (null when not estimated), "pixels", "refined", "refine_status", "hough_rho_m",
///  "hough_theta_deg", "safe_offset_m", "hough_window" ("full" | "track" | "track_fallback") and
///  "hough_window_fallback" (the narrowed search's outcome, with track_fallback), "wall_tier"
///  ("deep" | "shallow": the images the walls were traced in) and "wall_tier_reason" (with
///  shallow: why the deep images gave no hatch).
nlohmann::json CycleToJson(const CycleResult& result, const CycleContext& context);

/// The cycle object's "result" (docs/cycle-object.md): W coordinates only with `T_W_P`.
nlohmann::json ResultToJson(const HatchResult& result, const TransformWP* T_W_P);
/// The cycle object's "loss".
nlohmann::json LossToJson(const ScanLoss& loss);

}  // namespace hatch::daemon
