// Per-cycle truth and truth.json (docs/frames.md "Edges" and "Corners").
#include "hatch/sim/truth.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <stdexcept>

#include <nlohmann/json.hpp>

namespace hatch::sim {

namespace {

constexpr double kPi = std::numbers::pi;

nlohmann::json Vec(const Eigen::Vector2d& v) {
    return {v.x(), v.y()};
}
nlohmann::json Vec(const Eigen::Vector3d& v) {
    return {v.x(), v.y(), v.z()};
}
double Seconds(std::int64_t ns) {
    return static_cast<double>(ns) * 1e-9;
}
}  // namespace

std::array<CornerTruth, 4> OrderCorners(const std::array<CornerTruth, 4>& corners,
                                        const Eigen::Vector2d& centre) {
    std::array<CornerTruth, 4> c = corners;
    // Increasing polar angle about the centre (x towards y)...
    std::sort(c.begin(), c.end(), [&](const CornerTruth& a, const CornerTruth& b) {
        return std::atan2(a.xy_m.y() - centre.y(), a.xy_m.x() - centre.x()) <
               std::atan2(b.xy_m.y() - centre.y(), b.xy_m.x() - centre.x());
    });
    // ...then rotated so that c0 is the corner nearest the P origin.
    const auto nearest =
        std::min_element(c.begin(), c.end(), [](const CornerTruth& a, const CornerTruth& b) {
            return a.xy_m.squaredNorm() < b.xy_m.squaredNorm();
        });
    std::rotate(c.begin(), nearest, c.end());
    return c;
}

CycleTruth ComputeHatchTruth(const HatchConfig& hatch, const HatchPose& pose) {
    CycleTruth t;
    t.pose = pose;
    const double l2 = hatch.length_m / 2, w2 = hatch.width_m / 2, psi = pose.yaw_rad;
    const Eigen::Vector2d& c = pose.centre_xy_m;
    const Eigen::Vector2d ex(std::cos(psi), std::sin(psi));   // hatch x axis in P
    const Eigen::Vector2d ey(-std::sin(psi), std::cos(psi));  // hatch y axis in P
    // Each edge's normal is a hatch axis, so θ = ψ (x edges) or ψ + π/2 (y edges) and
    // ρ = n·centre ∓ half size (docs/frames.md "Edges": ρ = x cos θ + y sin θ, signed).
    t.edges[0] = {EdgeName::kXMin, ex.dot(c) - l2, psi, hatch.width_m};
    t.edges[1] = {EdgeName::kXMax, ex.dot(c) + l2, psi, hatch.width_m};
    t.edges[2] = {EdgeName::kYMin, ey.dot(c) - w2, psi + kPi / 2, hatch.length_m};
    t.edges[3] = {EdgeName::kYMax, ey.dot(c) + w2, psi + kPi / 2, hatch.length_m};
    std::array<CornerTruth, 4> raw;
    int k = 0;
    for (const int sx : {-1, 1}) {
        for (const int sy : {-1, 1}) {
            raw[static_cast<std::size_t>(k++)] = {c + ex * (sx * l2) + ey * (sy * w2),
                                                  sx < 0 ? EdgeName::kXMin : EdgeName::kXMax,
                                                  sy < 0 ? EdgeName::kYMin : EdgeName::kYMax};
        }
    }
    t.corners = OrderCorners(raw, c);
    t.size_m = {hatch.length_m, hatch.width_m};
    return t;
}

nlohmann::json SceneToJson(const Scene& s) {
    using nlohmann::json;
    json piles = json::array();
    for (const PileConfig& p : s.cargo.piles) {
        piles.push_back({{"centre_xy_m", Vec(p.centre_xy_m)},
                         {"peak_depth_m", p.peak_depth_m},
                         {"repose_deg", p.repose_deg}});
    }
    json craters = json::array();
    for (const CraterConfig& c : s.cargo.craters) {
        craters.push_back({{"centre_xy_m", Vec(c.centre_xy_m)},
                           {"radius_m", c.radius_m},
                           {"depth_m", c.depth_m}});
    }
    const HatchConfig& h = s.hatch;
    const SensorConfig& m = s.sensor;
    const PtConfig& p = s.pt;
    json scene = {
        {"name", s.name},
        {"seed", s.seed},
        {"start_unix_s", s.start_unix_s},
        {"hatch",
         {{"length_m", h.length_m},
          {"width_m", h.width_m},
          {"centre_xy_m", Vec(h.centre_xy_m)},
          {"yaw_deg", h.yaw_deg},
          {"depth_m", h.depth_m},
          {"wall_thickness_m", h.wall_thickness_m},
          {"wall_depth_m", h.wall_depth_m},
          {"deck_depth_m", h.deck_depth_m},
          {"floor_depth_m", h.floor_depth_m}}},
        {"surround",
         {{"depth_m", s.surround.depth_m},
          {"gap_m", s.surround.gap_m},
          {"depth_slope_xy", {s.surround.depth_slope_xy.x(), s.surround.depth_slope_xy.y()}}}},
        {"cargo",
         {{"level_depth_m", s.cargo.level_depth_m},
          {"cell_m", s.cargo.cell_m},
          {"piles", piles},
          {"craters", craters}}},
        {"sensor",
         {{"vertical_angles_deg", m.vertical_angles_deg},
          {"firing_rate_hz", m.firing_rate_hz},
          {"spin_rate_hz", m.spin_rate_hz},
          {"start_position", m.start_position},
          {"packet_type", m.packet_type},
          {"body_version", m.body_version},
          {"return_id", m.return_id},
          {"range_noise_m", m.range_noise_m},
          {"dropout_probability", m.dropout_probability},
          {"dust_probability", m.dust_probability},
          {"dust_range_m", Vec(m.dust_range_m)},
          {"dust_intensity", m.dust_intensity},
          {"min_range_m", m.min_range_m},
          {"max_range_m", m.max_range_m},
          {"clock", NameOf(kClockSourceNames, m.clock)},
          {"uptime_at_start_s", m.uptime_at_start_s},
          {"drift_ppm", m.drift_ppm}}},
        {"pt",
         {{"mount", {{"xyz_m", Vec(p.mount_xyz_m)}, {"rpy_deg", Vec(p.mount_rpy_deg)}}},
          {"tilt_axis_offset_m", Vec(p.tilt_axis_offset_m)},
          {"pattern", NameOf(kScanPatternNames, p.pattern)},
          {"sweep_from_deg", p.sweep_from_deg},
          {"sweep_to_deg", p.sweep_to_deg},
          {"speed_deg_s", p.speed_deg_s},
          {"return_speed_deg_s", p.return_speed_deg_s},
          {"accel_deg_s2", p.accel_deg_s2},
          {"fixed_deg", p.fixed_deg},
          {"poll_rate_hz", p.poll_rate_hz},
          {"latency_s", p.latency_s}}},
        {"cycles",
         {{"count", s.cycles.count},
          {"period_s", s.cycles.period_s},
          {"lead_in_s", s.cycles.lead_in_s},
          {"lead_out_s", s.cycles.lead_out_s},
          {"motion",
           {{"step_at_cycle", s.cycles.motion.step_at_cycle},
            {"step_xy_m", Vec(s.cycles.motion.step_xy_m)},
            {"drift_xy_m_per_cycle", Vec(s.cycles.motion.drift_xy_m_per_cycle)}}},
          {"grab",
           {{"enabled", s.cycles.grab.enabled},
            {"size_m", Vec(s.cycles.grab.size_m)},
            {"centre_xy_m", Vec(s.cycles.grab.centre_xy_m)},
            {"bottom_depth_m", s.cycles.grab.bottom_depth_m},
            {"visible_from_s", s.cycles.grab.visible_from_s},
            {"visible_to_s", s.cycles.grab.visible_to_s}}}}},
    };
    // Written only when set, so that every scene from before the option gives the same bytes.
    if (p.bidirectional) {
        scene["pt"]["bidirectional"] = true;
    }
    const PtConfig defaults;
    if (p.reply_delay_ms != defaults.reply_delay_ms || p.sample_point != defaults.sample_point) {
        scene["pt"]["reply_delay_ms"] = Vec(p.reply_delay_ms);
        scene["pt"]["sample_point"] = NameOf(kSamplePointNames, p.sample_point, "midpoint");
    }
    const CaptureLossConfig& c = s.capture;
    if (c.tcp_segment_loss_probability > 0.0 || c.udp_datagram_loss_probability > 0.0 ||
        c.ip_fragment_loss_probability > 0.0) {
        scene["capture"] = {{"tcp_segment_loss_probability", c.tcp_segment_loss_probability},
                            {"udp_datagram_loss_probability", c.udp_datagram_loss_probability},
                            {"ip_fragment_loss_probability", c.ip_fragment_loss_probability}};
    }
    const ConfigErrorConfig& e = s.config_error;
    if (e.pt_latency_ms != 0.0 || !e.mount_rpy_deg.isZero()) {
        scene["config_error"] = {{"pt_latency_ms", e.pt_latency_ms},
                                 {"mount_rpy_deg", Vec(e.mount_rpy_deg)}};
    }
    return scene;
}

nlohmann::json TruthToJson(const Scene& scene, const std::vector<CycleTruth>& cycles) {
    using nlohmann::json;
    json out_cycles = json::array();
    for (const CycleTruth& c : cycles) {
        json corners = json::array();
        for (const CornerTruth& k : c.corners) {
            corners.push_back({{"xy_m", Vec(k.xy_m)},
                               {"edges", {EdgeNameString(k.edge_a), EdgeNameString(k.edge_b)}}});
        }
        json edges = json::object();
        for (const EdgeTruth& e : c.edges) {
            edges[EdgeNameString(e.name)] = {{"rho_m", e.rho_m},
                                             {"theta_deg", e.theta_rad * kRadToDeg},
                                             {"length_m", e.length_m}};
        }
        json scan = {{"start", Seconds(c.scan_start_ns)},
                     {"end", Seconds(c.scan_end_ns)},
                     {"duration_s", Seconds(c.scan_end_ns - c.scan_start_ns)}};
        // As hatchd's cycle object has it (+1: the scan-axis angle grows). Only bidirectional
        // scenes carry it, so that older scenes' truth.json keeps its bytes; absent, every scan
        // runs sweep_from → sweep_to.
        if (scene.pt.bidirectional) {
            scan["direction"] = c.direction;
        }
        json cycle = {
            {"index", c.index},
            {"scan", scan},
            {"hatch_centre_xy_m", Vec(c.pose.centre_xy_m)},
            {"hatch_yaw_deg", c.pose.yaw_rad * kRadToDeg},
            {"corners_p", corners},
            {"edges", edges},
            {"size_m", Vec(c.size_m)},
            {"h_e_m", scene.hatch.depth_m},
            {"h_o_m", scene.surround.depth_m},
        };
        if (c.walls) {
            // In view or not (what the detection target counts), and how much of each top edge.
            json in_view = json::object(), fraction = json::object(), longest = json::object(),
                 face = json::object();
            for (std::size_t k = 0; k < c.edges.size(); ++k) {
                const char* side = EdgeNameString(c.edges[k].name);
                in_view[side] = (*c.walls)[k].in_view;
                fraction[side] = (*c.walls)[k].fraction;
                longest[side] = (*c.walls)[k].longest_m;
                face[side] = (*c.walls)[k].face_m;
            }
            cycle["walls_visible"] = in_view;
            cycle["walls_visible_fraction"] = fraction;
            cycle["walls_visible_longest_m"] = longest;
            cycle["walls_face_m"] = face;
        }
        out_cycles.push_back(cycle);
    }
    return {{"frames", "docs/frames.md"}, {"scene", SceneToJson(scene)}, {"cycles", out_cycles}};
}

void WriteJsonFile(const std::string& path, const nlohmann::json& j) {
    std::ofstream out(path);
    if (!out) {
        throw std::runtime_error("cannot write truth file '" + path + "'");
    }
    out << j.dump(2) << '\n';
    if (!out) {
        throw std::runtime_error("error while writing truth file '" + path + "'");
    }
}

void WriteTruthJson(const std::string& path,
                    const Scene& scene,
                    const std::vector<CycleTruth>& cycles) {
    WriteJsonFile(path, TruthToJson(scene, cycles));
}

}  // namespace hatch::sim
