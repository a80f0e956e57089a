// The cycle object of design.md ("JSON over TCP"): what the socket, `replay` on stdout and the
// history all carry. One function builds it from the pipeline's result and the cycle's context.
#pragma once

#include "hatch/full_hatch.hpp"
#include "hatch/result.hpp"
#include "hatch/track_window.hpp"
#include "hatch/tracker.hpp"
#include "hatch/transform.hpp"
#include "platform_track.hpp"

#include <nlohmann/json.hpp>

#include <cstdint>
#include <map>
#include <optional>
#include <string>

namespace hatch::daemon {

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
    double last_firing_wait_ms = 0.0;        ///< how long the last firing waited for its PT sample
    TransformWP T_W_P;                       ///< platform pose for corners_w
    const char* platform_source = "static";  ///< world.platform.source
    /// modbus source: where the platform was for this scan; corners_w are null when !known.
    std::optional<PlatformAtScan> platform;
    std::optional<TrackedHatch> tracked;     ///< the track after this cycle ("tracked")
    std::optional<FullHatchFit> full_hatch;  ///< when the known-size fit ran ("full_hatch")
    /// The fit replaced the cycle's walls for the track ("full_hatch"."used"); false when it ran
    /// only beside a good cycle (hatch.full_hatch_every_cycle).
    bool full_hatch_used = true;
    /// How the line search ran (issue 5, track_window.hpp): "hough_window", and why a narrowed
    /// search was not kept ("hough_window_fallback", only with track_fallback).
    HoughWindowUse hough_window = HoughWindowUse::kFull;
    std::string hough_window_fallback;
    uint64_t points_decoded = 0;
    uint64_t points_in_geofence = 0;
    std::map<std::string, uint64_t> points_dropped;  ///< by reason
    bool complete = true;                            ///< no data lost during the scan
    std::string incomplete_reason;
};

/// {"type":"cycle", "seq", "scan", "found", "reason", "corners_p", "corners_w", "edges",
///  "size_m", "t2_ms", "points", ...}: angles in degrees, lengths in metres. Issue 5 adds
///  "corners_safe_p"/"corners_safe_w" (the estimate shrunk by the margin and k·σ), "edge_method",
///  "safety_margin_m", "margin_sigma_factor", and per edge "sigma_rho_m", "sigma_theta_deg"
///  (null when not estimated), "pixels", "refined", "refine_status", "hough_rho_m",
///  "hough_theta_deg", "safe_offset_m", "hough_window" ("full" | "track" | "track_fallback") and
///  "hough_window_fallback" (the narrowed search's outcome, with track_fallback).
nlohmann::json CycleToJson(const CycleResult& result, const CycleContext& context);

}  // namespace hatch::daemon
