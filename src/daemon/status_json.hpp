// The live daemon's `status` reply, part by part (tools/hatchctl/README.md, docs/json-schema/
// reply.schema.json): each source's status struct turned into the JSON the PLC gateway,
// hatchctl and the page read. Pure functions of the structs and of ages worked out by the
// caller, so each part is tested against a struct filled by hand (status_json_test.cpp), and
// live.cpp only gathers the structs.
#pragma once

#include <nlohmann/json.hpp>

#include <array>
#include <cstdint>
#include <string>

#include "config.hpp"
#include "hatch/m8/framer.hpp"
#include "hatch/m8/net.hpp"
#include "hatch/pt/poller.hpp"
#include "platform_track.hpp"
#include "record.hpp"
#include "scan_engine.hpp"

namespace hatch::daemon {

/// Packets refused, by reason; reasons with none left out.
nlohmann::json RejectsJson(const m8::RejectCounters& rejects);

/// Cycles by how their line search ran (track_window.hpp): full, track, track_fallback.
nlohmann::json HoughWindowJson(const std::array<uint64_t, 3>& by_use);

/// The M8 link over TCP. `endpoint` is host:port as configured.
nlohmann::json M8TcpJson(const m8::TcpClientStatus& s, const std::string& endpoint);

/// The M8 link over UDP. UDP has no connection: "connected" means a packet within the last
/// second. `last_packet_age_ns` is negative before the first packet.
nlohmann::json M8UdpJson(const m8::UdpReceiverStatus& s, uint16_t port, int64_t last_packet_age_ns);

/// What the receive chain counted (decode rejects, loss, clock, stream gaps), added to the M8
/// part of either transport.
void AddM8ChainJson(nlohmann::json& m8, const ScanEngineStatus& engine);

/// The PT link. `link` is the configured link's word (tcp, rtu); `last_sample_age_s` is -1
/// before the first sample; the angle track's inserts come from the engine.
nlohmann::json PtJson(const pt::PollerStats& p,
                      const std::string& link,
                      double last_sample_age_s,
                      const ScanEngineStatus& engine);

/// Where the platform is: the pose's position as the daemon holds it (static: as loaded; json:
/// as set_platform last set it), or (world.platform.source modbus) the newest reading, its age
/// at `now_ns` and the engine's insert counters.
nlohmann::json PlatformJson(PlatformSource source,
                            const PlatformTrack* track,
                            const PlatformTrackStats& stats,
                            const Eigen::Vector3d& held_xyz_m,
                            int64_t now_ns);

/// `hatchd record`'s capture: where it goes, what it holds, and whether writing it failed (the
/// caller merges it into "record", beside the ring's part).
nlohmann::json RecorderJson(const std::string& path, const RecorderStats& r);

/// The pipeline's part: the engine's cycle and firing counters, and the newest cycle as the
/// daemon published it.
struct LastCycleStatus {
    uint64_t seq = 0;           ///< 0 before the first cycle
    double age_s = -1.0;        ///< -1 before the first cycle
    bool found = false;         ///< the measurement
    bool valid = false;         ///< the answer for the PLC
    std::string reason;         ///< why it was not found (empty when found)
    std::string result_reason;  ///< why the answer is not valid
    uint64_t debug_images_written = 0;
    uint64_t debug_images_failed = 0;
};
nlohmann::json PipelineJson(const ScanEngineStatus& engine,
                            bool accumulating,
                            const LastCycleStatus& last);

}  // namespace hatch::daemon
