#include "cycle_json.hpp"

#include "track_json.hpp"

#include <numbers>

namespace hatch::daemon {

namespace {
constexpr double kRadToDeg = 180.0 / std::numbers::pi;

// An uncertainty that was not estimated (edge_method nearest) is null, never a made-up zero.
nlohmann::json Sigma(const EdgeFit& f, double value) {
    return f.status == RefineStatus::kNotRun ? nlohmann::json(nullptr) : nlohmann::json(value);
}
}  // namespace

nlohmann::json ResultToJson(const HatchResult& r, const TransformWP* T_W_P) {
    nlohmann::json j;
    j["valid"] = r.valid;
    j["reason"] = r.valid ? nlohmann::json(nullptr) : nlohmann::json(r.reason);
    j["source"] = ResultSourceName(r.source);
    if (!r.has_corners) {
        for (const char* k : {"corners_p", "corners_w", "corners_safe_p", "corners_safe_w",
                              "size_m", "corner_sigma_m"}) {
            j[k] = nullptr;
        }
        j["walls"] = nullptr;
        j["walls_seen"] = 0;
        return j;
    }
    j["corners_p"] = CornersJson(r.corners, nullptr);
    j["corners_w"] = T_W_P != nullptr ? CornersJson(r.corners, T_W_P) : nlohmann::json(nullptr);
    j["corner_edges"] = CornerEdgesJson(r.corners);
    // 0 means not estimated (the paper's Eq. (7) lines without tracking): null, never zero.
    nlohmann::json sig = nlohmann::json::array();
    for (const double v : r.corner_sigma_m) {
        sig.push_back(v > 0.0 ? nlohmann::json(v) : nlohmann::json(nullptr));
    }
    j["corner_sigma_m"] = sig;
    // The calibration's part of it (lidar.mount.sigma_deg, pt.latency_sigma_ms), at depth_m.
    j["calibration_sigma_m"] = r.calibration_sigma_m;
    j["depth_m"] = r.depth_m;
    j["corners_safe_p"] =
        r.safe_valid ? CornersJson(r.corners_safe, nullptr) : nlohmann::json(nullptr);
    j["corners_safe_w"] = r.safe_valid && T_W_P != nullptr ? CornersJson(r.corners_safe, T_W_P)
                                                           : nlohmann::json(nullptr);
    j["size_m"] = XyJson(r.size_m);
    j["size_sigma_m"] = XyJson(r.size_sigma_m);
    j["yaw_deg"] = r.yaw_rad * kRadToDeg;
    nlohmann::json walls = nlohmann::json::object();
    for (Side s : {Side::kXMin, Side::kXMax, Side::kYMin, Side::kYMax}) {
        const ResultWall& w = r.walls[static_cast<std::size_t>(s)];
        walls[SideName(s)] = {{"state", WallStateName(w.state)},
                              {"cycles_since_seen", w.cycles_since_seen},
                              {"rho_m", w.line.rho_m},
                              {"theta_deg", w.line.theta_rad * kRadToDeg},
                              {"sigma_m", w.sigma_m}};
    }
    j["walls"] = walls;
    j["walls_seen"] = r.walls_seen;
    j["age_s"] = r.age_s;
    j["age_cycles"] = r.age_cycles;
    j["track_id"] = r.track_id;
    return j;
}

nlohmann::json LossToJson(const ScanLoss& l) {
    nlohmann::json by = nlohmann::json::object();
    for (std::size_t i = 1; i < kLossCauses; ++i) {
        if (static_cast<LossCause>(i) != LossCause::kNoData) {
            by[LossCauseName(static_cast<LossCause>(i))] = l.lost_by_cause[i];
        }
    }
    nlohmann::json j = {{"evaluated", l.evaluated},
                        {"firings_received", l.firings_received},
                        {"firings_lost", l.firings_lost},
                        {"fraction", l.fraction},
                        {"lost_by_cause", by},
                        {"largest_hole",
                         {{"deg", l.largest_hole.deg},
                          {"s", l.largest_hole.s},
                          {"from_deg", l.largest_hole.from_deg},
                          {"to_deg", l.largest_hole.to_deg},
                          {"cause", LossCauseName(l.largest_hole.cause)}}},
                        {"stream_gaps", l.stream_gaps},
                        {"gap_bytes", l.gap_bytes},
                        {"max_fraction", l.max_fraction},
                        {"max_hole_deg", l.max_hole_deg}};
    if (!l.evaluated) {
        j["reason"] = l.reason;
    }
    return j;
}

nlohmann::json CycleToJson(const CycleResult& r, const CycleContext& c) {
    nlohmann::json j;
    j["type"] = "cycle";
    j["seq"] = c.seq;
    j["scan"] = {{"id", c.scan_id},
                 {"start", c.scan_start_unix_s},
                 {"end", c.scan_end_unix_s},
                 {"duration_s", c.scan_end_unix_s - c.scan_start_unix_s},
                 {"direction", c.scan_direction},
                 {"complete", c.complete}};
    if (!c.complete) {
        j["scan"]["incomplete_reason"] = c.incomplete_reason;
    }
    // The estimator never reports a scan that was not evaluated (loss over the limits, the
    // platform moved) as found: its reason then names the data's problem first.
    const bool found = r.found;
    j["found"] = found;
    if (!found) {
        j["reason"] = r.reason;
    }
    nlohmann::json edges = nlohmann::json::object();
    for (Side s : {Side::kXMin, Side::kXMax, Side::kYMin, Side::kYMax}) {
        const Edge& e = r.edges[static_cast<std::size_t>(s)];
        if (!e.valid) {
            edges[SideName(s)] = nullptr;
            continue;
        }
        const EdgeFit& f = r.edge_fits[static_cast<std::size_t>(s)];
        // rho_m / theta_deg stay the edge the corners are built from (refined or Eq. (7));
        // hough_* is the Eq. (7) line it started from.
        edges[SideName(s)] = {{"rho_m", e.line.rho_m},
                              {"theta_deg", e.line.theta_rad * kRadToDeg},
                              {"votes", e.votes},
                              {"length_m", e.length_m},
                              {"hough_rho_m", f.hough_line.rho_m},
                              {"hough_theta_deg", f.hough_line.theta_rad * kRadToDeg},
                              {"refined", f.refined},
                              {"refine_status", RefineStatusName(f.status)},
                              {"sigma_rho_m", Sigma(f, f.sigma_rho_m)},
                              {"sigma_theta_deg", Sigma(f, f.sigma_theta_rad * kRadToDeg)},
                              {"pixels", f.pixels},
                              {"safe_offset_m", f.safe_offset_m},
                              {"acceptance", AcceptanceName(f.acceptance)},
                              {"top_depth_m", f.top_depth_m ? nlohmann::json(*f.top_depth_m)
                                                            : nlohmann::json(nullptr)},
                              {"own_theta_deg", f.own_line.theta_rad * kRadToDeg}};
    }
    j["edges"] = edges;
    if (found) {
        j["corners_p"] = CornersJson(r.corners, nullptr);
        j["corners_w"] = CornersJson(r.corners, &c.T_W_P);
        j["corner_edges"] = CornerEdgesJson(r.corners);
        j["size_m"] = XyJson(r.size_m);
    } else {
        j["corners_p"] = nullptr;
        j["corners_w"] = nullptr;
        j["size_m"] = nullptr;
    }
    // The safe outline: the estimate shrunk by the stated margin plus k·σ per edge,
    // corner i joining the same edges as corners_p[i]. Null when there is none to give.
    if (found && r.safe_valid) {
        j["corners_safe_p"] = CornersJson(r.corners_safe, nullptr);
        j["corners_safe_w"] = CornersJson(r.corners_safe, &c.T_W_P);
    } else {
        j["corners_safe_p"] = nullptr;
        j["corners_safe_w"] = nullptr;
    }
    // W needs the platform position (`world.platform`): from Modbus it may be unknown for this
    // scan (never read, or stale), and then no W coordinate is given at all, never a guessed one.
    const bool w_known = !c.platform || c.platform->known;
    nlohmann::json platform = {
        {"source", c.platform_source},
        {"known", w_known},
        {"xyz_m", {c.T_W_P.t_WP_m.x(), c.T_W_P.t_WP_m.y(), c.T_W_P.t_WP_m.z()}}};
    if (c.platform) {
        platform["age_s"] = c.platform->age_s;
        platform["motion_m"] = c.platform->motion_m;
        if (!c.platform->reason.empty()) {
            platform["reason"] = c.platform->reason;
        }
        if (!w_known) {
            platform["xyz_m"] = nullptr;
            j["corners_w"] = nullptr;
            j["corners_safe_w"] = nullptr;
        }
    }
    j["platform"] = platform;
    j["result"] = c.result ? ResultToJson(*c.result, w_known ? &c.T_W_P : nullptr)
                           : ResultToJson(HatchResult{}, nullptr);
    j["loss"] = LossToJson(c.loss);
    if (r.rectangle_fitted) {
        j["rectangle"] = {{"yaw_deg", r.yaw_rad * kRadToDeg},
                          {"sigma_yaw_deg", r.sigma_yaw_rad * kRadToDeg},
                          {"corner_sigma_m", r.corner_sigma_m}};
    }
    j["edge_method"] = EdgeMethodName(r.edge_method);
    j["safety_margin_m"] = r.safety_margin_m;
    j["margin_sigma_factor"] = r.margin_sigma_factor;
    j["t2_ms"] = c.t2_ms;
    j["last_firing_wait_ms"] = c.last_firing_wait_ms;
    j["end_known_after_ms"] = c.end_known_after_ms;
    if (c.tracked) {
        j["tracked"] = TrackToJson(*c.tracked, w_known ? &c.T_W_P : nullptr);
    }
    if (c.full_hatch) {
        j["full_hatch"] = FullHatchToJson(*c.full_hatch);
        j["full_hatch"]["used"] = c.full_hatch_used;
    }
    j["hough_window"] = HoughWindowUseName(c.hough_window);
    if (c.hough_window == HoughWindowUse::kTrackFallback) {
        j["hough_window_fallback"] = c.hough_window_fallback;
    }
    j["wall_tier"] = WallTierName(r.wall_tier);
    if (r.wall_tier == WallTier::kShallow) {
        j["wall_tier_reason"] = c.shallow_reason;
    }
    nlohmann::json dropped = nlohmann::json::object();
    for (const auto& [why, n] : c.points_dropped) {
        dropped[why] = n;
    }
    j["points"] = {{"decoded", c.points_decoded},
                   {"in_geofence", c.points_in_geofence},
                   {"voxels", r.counters.voxels_set},
                   {"pixels_x", r.counters.pixels_x},
                   {"pixels_y", r.counters.pixels_y},
                   {"pixels_shallow_x", r.counters.pixels_shallow_x},
                   {"pixels_shallow_y", r.counters.pixels_shallow_y},
                   {"dropped", dropped}};
    j["lines"] = {
        {"candidates_x", r.counters.candidates_x},
        {"accepted_x", r.counters.accepted_x},
        {"candidates_y", r.counters.candidates_y},
        {"accepted_y", r.counters.accepted_y},
        {"edges_refined", r.counters.edges_refined},
        {"refine_failed",
         {{RefineStatusName(RefineStatus::kTooFewPixels), r.counters.refine_too_few_pixels},
          {RefineStatusName(RefineStatus::kNoFace), r.counters.refine_no_face},
          {RefineStatusName(RefineStatus::kDegenerate), r.counters.refine_degenerate}}},
        {"safe_degenerate", r.counters.safe_degenerate}};
    return j;
}

}  // namespace hatch::daemon
