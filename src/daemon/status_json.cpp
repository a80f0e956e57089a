#include "status_json.hpp"

#include "config.hpp"
#include "hatch/enum_table.hpp"

namespace hatch::daemon {

using nlohmann::json;

json RejectsJson(const m8::RejectCounters& r) {
    json j = json::object();
    for (std::size_t i = 0; i < r.by_reason.size(); ++i) {
        if (r.by_reason[i] != 0) {
            j[std::string(m8::RejectName(static_cast<m8::Reject>(i)))] = r.by_reason[i];
        }
    }
    return j;
}

json HoughWindowJson(const std::array<uint64_t, 3>& by_use) {
    json j = json::object();
    for (std::size_t i = 0; i < by_use.size(); ++i) {
        j[std::string(HoughWindowUseName(static_cast<HoughWindowUse>(i)))] = by_use[i];
    }
    return j;
}

json M8TcpJson(const m8::TcpClientStatus& s, const std::string& endpoint) {
    return {{"transport", LidarTransportName(LidarTransport::kTcp)},
            {"endpoint", endpoint},
            {"state", m8::LinkStateName(s.state)},
            {"connected", s.state == m8::LinkState::kConnected},
            {"connects", s.connects},
            {"connect_failures", s.connect_failures},
            {"disconnects", s.disconnects},
            {"silence_timeouts", s.silence_timeouts},
            {"bytes", s.bytes},
            {"packets", s.packets},
            {"packets_per_s", s.packets_per_s},
            {"bytes_per_s", s.bytes_per_s},
            {"framer_resyncs", s.framer.resyncs},
            {"framer_rejects", RejectsJson(s.framer.rejects)},
            {"last_error", s.last_error}};
}

json M8UdpJson(const m8::UdpReceiverStatus& s, uint16_t port, int64_t last_packet_age_ns) {
    const bool any = last_packet_age_ns >= 0;
    return {{"transport", LidarTransportName(LidarTransport::kUdp)},
            {"port", port},
            {"connected", any && last_packet_age_ns < 1'000'000'000},
            {"last_packet_age_s", any ? static_cast<double>(last_packet_age_ns) * 1e-9 : -1.0},
            {"datagrams", s.datagrams},
            {"packets", s.packets},
            {"packets_per_s", s.packets_per_s},
            {"truncated", s.truncated},
            {"kernel_drops", s.kernel_drops},
            {"framer_rejects", RejectsJson(s.framer.rejects)},
            {"last_error", s.last_error}};
}

void AddM8ChainJson(json& m8j, const ScanEngineStatus& e) {
    m8j["decode_rejects"] = RejectsJson(e.decode_rejects);
    m8j["loss"] = {{"gaps", e.loss.gaps},
                   {"missing_packets", e.loss.missing_packets},
                   {"time_jumps", e.loss.time_jumps},
                   {"encoder_discontinuities", e.loss.encoder_discontinuities}};
    m8j["clock"] = {{"jumps", e.clock.jumps}, {"drift_ppm", e.clock.drift_ppm}};
    m8j["stream_gaps"] = e.stream_gaps;
}

json PtJson(const pt::PollerStats& p,
            const std::string& link,
            double last_sample_age_s,
            const ScanEngineStatus& e) {
    json exceptions = json::object();
    for (std::size_t i = 0; i < p.exceptions.size(); ++i) {
        if (p.exceptions[i] != 0) {
            exceptions[i == 0 ? std::string("other") : std::to_string(i)] = p.exceptions[i];
        }
    }
    json ptj = {{"link", link},
                {"state", pt::LinkStateName(p.state)},
                {"connected", p.state != pt::LinkState::kDisconnected},
                {"stale", p.state == pt::LinkState::kStale},
                {"frozen", p.state == pt::LinkState::kFrozen},
                {"polls", p.polls},
                {"samples", p.samples},
                {"last_sample_age_s", last_sample_age_s},
                {"timeouts", p.timeouts},
                {"exceptions", exceptions},
                {"protocol_errors", p.protocol_errors},
                {"link_errors", p.link_errors},
                {"decode_errors", p.decode_errors},
                {"reconnects", p.reconnects()},
                {"connect_failures", p.connect_failures},
                {"rtt_p50_ms", static_cast<double>(p.rtt_p50_ns) * 1e-6},
                {"rtt_p99_ms", static_cast<double>(p.rtt_p99_ns) * 1e-6},
                {"writes_ok", p.writes_ok},
                {"writes_failed", p.writes_failed},
                {"last_errno", p.last_errno}};
    json track = json::object();
    for (std::size_t i = 0; i < e.track.inserts.size(); ++i) {
        track[std::string(pt::InsertStatusName(static_cast<pt::InsertStatus>(i)))] =
            e.track.inserts[i];
    }
    ptj["track_inserts"] = track;
    return ptj;
}

json PlatformJson(PlatformSource source,
                  const PlatformTrack* track,
                  const PlatformTrackStats& stats,
                  const Eigen::Vector3d& held_xyz_m,
                  int64_t now_ns) {
    json platform = {{"source", PlatformSourceName(source)}};
    if (track == nullptr) {
        const Eigen::Vector3d& xyz = held_xyz_m;
        platform["xyz_m"] = {xyz.x(), xyz.y(), xyz.z()};
        return platform;
    }
    json inserts = json::object();
    for (std::size_t i = 0; i < kPlatformInsertCount; ++i) {
        inserts[std::string(PlatformInsertName(static_cast<PlatformInsert>(i)))] = stats.inserts[i];
    }
    const Eigen::Vector3d xyz = track->last_xyz_m();
    platform["xyz_m"] = track->has_reading() ? json{xyz.x(), xyz.y(), xyz.z()} : json();
    platform["last_reading_age_s"] =
        track->has_reading() ? static_cast<double>(now_ns - track->last_t_ns()) * 1e-9 : -1.0;
    platform["inserts"] = inserts;
    platform["scans_stale"] = stats.scans_stale;
    platform["scans_moving"] = stats.scans_moving;
    return platform;
}

json RecorderJson(const std::string& path, const RecorderStats& r) {
    return {{"path", path},
            {"m8_packets", r.m8_packets},
            {"pt_reads", r.pt_reads},
            {"failed", r.failed},
            {"error", r.error}};
}

json PipelineJson(const ScanEngineStatus& e, bool accumulating, const LastCycleStatus& last) {
    json dropped = json::object();
    for (const auto& [why, n] : e.firings_dropped_pt) {
        dropped[why] = n;
    }
    json pipeline = {{"cycles", e.cycles},
                     {"cycles_found", e.cycles_found},
                     {"cycles_valid", e.cycles_valid},
                     {"scans_not_evaluated", e.scans_not_evaluated},
                     {"scans_with_loss", e.scans_with_loss},
                     {"scans_discarded", e.scans_discarded},
                     {"hough_window", HoughWindowJson(e.hough_window)},
                     {"accumulating", accumulating},
                     {"last_cycle_seq", last.seq},
                     {"last_cycle_age_s", last.age_s},
                     {"last_found", last.found},
                     {"firings", e.firings},
                     {"firings_between_scans", e.firings_between_scans},
                     {"firings_dropped_pt", dropped},
                     {"firings_dropped_overflow", e.firings_dropped_overflow},
                     {"waiting_packets", e.waiting_packets},
                     {"debug_images_written", last.debug_images_written},
                     {"debug_images_failed", last.debug_images_failed}};
    if (!last.reason.empty()) {
        pipeline["last_reason"] = last.reason;
    }
    pipeline["last_valid"] = last.valid;
    if (!last.valid && last.seq > 0) {
        pipeline["last_result_reason"] = last.result_reason;
    }
    return pipeline;
}

}  // namespace hatch::daemon
