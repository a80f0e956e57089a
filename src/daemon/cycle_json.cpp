#include "cycle_json.hpp"

#include <numbers>

namespace hatch::daemon {

namespace {
constexpr double kRadToDeg = 180.0 / std::numbers::pi;

nlohmann::json Xy(const Eigen::Vector2d& p) {
    return nlohmann::json::array({p.x(), p.y()});
}
}  // namespace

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
    // A cycle whose data was incomplete is never reported as found: the corners could be wrong.
    const bool found = r.found && c.complete;
    j["found"] = found;
    if (!found) {
        // The data's own problem comes first: it is the cause when both apply.
        j["reason"] = c.complete ? r.reason
                                 : "scan incomplete: " + c.incomplete_reason +
                                       (r.found ? std::string() : "; " + r.reason);
    }
    nlohmann::json edges = nlohmann::json::object();
    for (Side s : {Side::kXMin, Side::kXMax, Side::kYMin, Side::kYMax}) {
        const Edge& e = r.edges[static_cast<std::size_t>(s)];
        if (!e.valid) {
            edges[SideName(s)] = nullptr;
            continue;
        }
        edges[SideName(s)] = {{"rho_m", e.line.rho_m},
                              {"theta_deg", e.line.theta_rad * kRadToDeg},
                              {"votes", e.votes},
                              {"length_m", e.length_m}};
    }
    j["edges"] = edges;
    if (found) {
        nlohmann::json cp = nlohmann::json::array(), cw = nlohmann::json::array(),
                       names = nlohmann::json::array();
        for (const Corner& k : r.corners) {
            cp.push_back(Xy(k.p_m));
            cw.push_back(Xy(c.T_W_P.Apply2(k.p_m)));
            names.push_back(std::string(SideName(k.a)) + "/" + SideName(k.b));
        }
        j["corners_p"] = cp;
        j["corners_w"] = cw;
        j["corner_edges"] = names;
        j["size_m"] = Xy(r.size_m);
    } else {
        j["corners_p"] = nullptr;
        j["corners_w"] = nullptr;
        j["size_m"] = nullptr;
    }
    j["t2_ms"] = c.t2_ms;
    j["last_firing_wait_ms"] = c.last_firing_wait_ms;
    nlohmann::json dropped = nlohmann::json::object();
    for (const auto& [why, n] : c.points_dropped) {
        dropped[why] = n;
    }
    j["points"] = {{"decoded", c.points_decoded},     {"in_geofence", c.points_in_geofence},
                   {"voxels", r.counters.voxels_set}, {"pixels_x", r.counters.pixels_x},
                   {"pixels_y", r.counters.pixels_y}, {"dropped", dropped}};
    j["lines"] = {{"candidates_x", r.counters.candidates_x},
                  {"accepted_x", r.counters.accepted_x},
                  {"candidates_y", r.counters.candidates_y},
                  {"accepted_y", r.counters.accepted_y}};
    return j;
}

}  // namespace hatch::daemon
