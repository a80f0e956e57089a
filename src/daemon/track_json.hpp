// The "tracked" object of a cycle ("Tracking across cycles"): the hatch as the tracker
// holds it after this cycle, beside the cycle's raw result, with every wall that was not seen in
// this cycle saying so (carried, or gated out, and from what). Built from HatchTracker's output;
// the cycle object (cycle_json.hpp) gets it as "tracked".
#pragma once

#include "hatch/full_hatch.hpp"
#include "hatch/tracker.hpp"
#include "hatch/transform.hpp"

#include <nlohmann/json.hpp>

namespace hatch::daemon {

/// A point in the plane as the cycle object writes it: [x, y] in metres.
nlohmann::json XyJson(const Eigen::Vector2d& p);
/// Four corners as [[x, y], ...] in P, or in W when T_W_P is given.
nlohmann::json CornersJson(const std::array<Corner, 4>& corners, const TransformWP* T_W_P);
/// Each corner's two edges, ["x_min/y_min", ...] in the corners' order (docs/frames.md "Corners").
nlohmann::json CornerEdgesJson(const std::array<Corner, 4>& corners);

/// {"valid", "status", "note", "track_id", "track_cycles", "centre_m", "yaw_deg", "size_m",
///  "corners_p", "corners_w" (when T_W_P is given), "corner_edges", "velocity_m_s",
///  "sigma": {"centre_m", "yaw_deg", "size_m", "velocity_m_s", "edges_m": {side: σ}},
///  "confidence", "edges_observed", "cycles_since_full_observation",
///  "edges": {side: {"observed", "state": observed|gated|missing, "carried", "rho_m",
///  "theta_deg", "sigma_m", "cycles_since_observed", "note", and when measured
///  "measured": {"rho_m", "theta_deg", "innovation_m", "mahalanobis_sq"}}}}.
/// Angles in degrees, lengths in metres. Without a track: {"valid": false, "status", "note"}.
nlohmann::json TrackToJson(const TrackedHatch& tracked, const TransformWP* T_W_P = nullptr);

/// The exactly-full-hatch fit of a cycle, for the cycle object's "full_hatch" (optional):
/// {"found", "reason", "size_m", "corners_p", "walls_observed", "differs_from_cycle",
///  "candidates_rejected_as_cargo", "walls": {side: {"source", "observed", "rho_m", "theta_deg",
///  "length_m", "fill", "band_m", "steel", "note"}}}.
nlohmann::json FullHatchToJson(const FullHatchFit& fit);

}  // namespace hatch::daemon
