#include "track_json.hpp"

#include <numbers>

namespace hatch::daemon {

namespace {

constexpr double kRadToDeg = 180.0 / std::numbers::pi;
constexpr std::array<Side, 4> kSides = {Side::kXMin, Side::kXMax, Side::kYMin, Side::kYMax};

}  // namespace

nlohmann::json XyJson(const Eigen::Vector2d& p) {
    return nlohmann::json::array({p.x(), p.y()});
}

nlohmann::json CornersJson(const std::array<Corner, 4>& corners, const TransformWP* T_W_P) {
    nlohmann::json out = nlohmann::json::array();
    for (const Corner& c : corners) {
        out.push_back(XyJson(T_W_P != nullptr ? T_W_P->Apply2(c.p_m) : c.p_m));
    }
    return out;
}

nlohmann::json CornerEdgesJson(const std::array<Corner, 4>& corners) {
    nlohmann::json out = nlohmann::json::array();
    for (const Corner& c : corners) {
        out.push_back(std::string(SideName(c.a)) + "/" + SideName(c.b));
    }
    return out;
}

nlohmann::json TrackToJson(const TrackedHatch& t, const TransformWP* T_W_P) {
    nlohmann::json j;
    j["valid"] = t.valid;
    j["status"] = TrackStatusName(t.status);
    if (!t.note.empty()) {
        j["note"] = t.note;
    }
    if (!t.valid) {
        return j;
    }
    j["track_id"] = t.track_id;
    j["track_cycles"] = t.track_cycles;
    j["centre_m"] = XyJson(t.centre_m);
    j["yaw_deg"] = t.yaw_rad * kRadToDeg;
    j["size_m"] = XyJson(t.size_m);
    if (t.corners_valid) {
        j["corners_p"] = CornersJson(t.corners, nullptr);
        if (T_W_P != nullptr) {
            j["corners_w"] = CornersJson(t.corners, T_W_P);
        }
        j["corner_edges"] = CornerEdgesJson(t.corners);
    } else {
        j["corners_p"] = nullptr;
    }
    j["velocity_m_s"] = XyJson(t.velocity_m_s);
    nlohmann::json edge_sigma = nlohmann::json::object();
    nlohmann::json edges = nlohmann::json::object();
    for (const Side s : kSides) {
        const TrackedEdge& e = t.edges[static_cast<std::size_t>(s)];
        edge_sigma[SideName(s)] = e.sigma_m;
        nlohmann::json je = {{"observed", e.observed},
                             {"state", EdgeUseName(e.use)},
                             {"carried", !e.observed},
                             {"rho_m", e.line.rho_m},
                             {"theta_deg", e.line.theta_rad * kRadToDeg},
                             {"sigma_m", e.sigma_m},
                             {"cycles_since_observed", e.cycles_since_observed},
                             {"note", e.note}};
        if (e.measured) {
            je["measured"] = {{"rho_m", e.measured_line.rho_m},
                              {"theta_deg", e.measured_line.theta_rad * kRadToDeg},
                              {"innovation_m", e.innovation_m},
                              {"mahalanobis_sq", e.mahalanobis_sq}};
        }
        edges[SideName(s)] = je;
    }
    j["sigma"] = {{"centre_m", XyJson(t.centre_sigma_m)},
                  {"yaw_deg", t.yaw_sigma_rad * kRadToDeg},
                  {"size_m", XyJson(t.size_sigma_m)},
                  {"velocity_m_s", XyJson(t.velocity_sigma_m_s)},
                  {"edges_m", edge_sigma}};
    j["confidence"] = t.confidence;
    j["edges_observed"] = t.edges_observed;
    j["cycles_since_full_observation"] = t.cycles_since_full_observation;
    j["edges"] = edges;
    return j;
}

nlohmann::json FullHatchToJson(const FullHatchFit& f) {
    nlohmann::json j;
    j["found"] = f.found;
    if (!f.reason.empty()) {
        j["reason"] = f.reason;
    }
    j["size_m"] = f.found ? XyJson(f.size_m) : nlohmann::json(nullptr);
    j["corners_p"] = f.found ? CornersJson(f.corners, nullptr) : nlohmann::json(nullptr);
    if (f.found) {
        j["corner_edges"] = CornerEdgesJson(f.corners);  // as the cycle's "corner_edges"
    }
    j["walls_observed"] = f.walls_observed;
    j["differs_from_cycle"] = f.differs_from_cycle;
    j["candidates_rejected_as_cargo"] = f.candidates_rejected_as_cargo;
    nlohmann::json walls = nlohmann::json::object();
    for (const Side s : kSides) {
        const FullHatchWall& w = f.walls[static_cast<std::size_t>(s)];
        if (w.source == WallSource::kNone) {
            walls[SideName(s)] = nullptr;
            continue;
        }
        nlohmann::json jw = {{"source", WallSourceName(w.source)},
                             {"observed", w.observed},
                             {"rho_m", w.line.rho_m},
                             {"theta_deg", w.line.theta_rad * kRadToDeg},
                             {"note", w.note}};
        if (w.observed) {
            jw["length_m"] = w.length_m;
            jw["fill"] = w.shape.fill;
            jw["band_m"] = w.shape.band_m;
            jw["steel"] = w.shape.steel;
        }
        walls[SideName(s)] = jw;
    }
    j["walls"] = walls;
    return j;
}

}  // namespace hatch::daemon
