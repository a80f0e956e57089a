// The scan controller (in live mode hatchd *drives* the PT, not only reads it): sweeps the scan
// axis from `scan.from_deg` to `scan.to_deg` at `scan.speed_deg_s`, continuously (`trigger:
// auto`, with `pause_s` between sweeps) or when a JSON `scan` asks (`trigger: command`). It
// decides; pt::Commander builds the register writes; the poller sends them. No I/O and no clock
// of its own: the daemon feeds it samples and ticks, and submits what it returns.
//
// The sweep segmenter, not this class, decides where a scan begins and ends (from the angles),
// so a sweep the PT ran for some other reason is still a scan, and a sweep this class started
// but the PT never ran is none.
#pragma once

#include "config.hpp"
#include "hatch/enum_table.hpp"
#include "hatch/pt/commander.hpp"
#include "hatch/pt/register_map.hpp"

#include <nlohmann/json.hpp>

#include <cstdint>
#include <optional>
#include <string>

namespace hatch::daemon {

enum class ControllerState : uint8_t {
    kWaitingForPt,  ///< no PT sample yet (or the link is stale): nothing to command
    kIdle,          ///< trigger command: waiting for a request
    kSweeping,      ///< a sweep (with its travel leg) is running
    kPausing,       ///< auto: between sweeps
    kBackoff,       ///< a sweep timed out or was refused; retrying later
    kStopped,       ///< `stop`: parked (or parking); nothing moves the PT until `resume`
};
inline constexpr auto kControllerStateNames = std::to_array<EnumName<ControllerState>>({
    {ControllerState::kWaitingForPt, "waiting_for_pt"},
    {ControllerState::kIdle, "idle"},
    {ControllerState::kSweeping, "sweeping"},
    {ControllerState::kPausing, "pausing"},
    {ControllerState::kBackoff, "backoff"},
    {ControllerState::kStopped, "stopped"},
});
constexpr const char* ControllerStateName(ControllerState s) {
    return NameOf(kControllerStateNames, s);
}

struct ScanControllerStats {
    uint64_t sweeps_started = 0;
    uint64_t sweeps_done = 0;
    uint64_t sweeps_timed_out = 0;
    uint64_t requests = 0;  ///< JSON scan requests
    uint64_t requests_refused = 0;
    uint64_t commands_failed = 0;  ///< register writes the poller reported as failed
    uint64_t stops = 0;
    uint64_t sweeps_aborted = 0;  ///< sweeps a stop cut short
    std::string last_problem;     ///< the latest refusal, timeout or write failure
};

struct ScanRequestReply {
    bool accepted = false;
    std::string code;  ///< "busy", "unavailable", "stopped" when refused
    std::string message;
    double expected_duration_s = 0.0;  ///< the sweep itself, without the travel to its start
};

class ScanController {
  public:
    /// @throw std::invalid_argument naming scan.* when the sweep cannot be commanded with this
    /// register map (no target registers, a sweep end beyond the limits).
    ScanController(const pt::RegisterMapConfig& map,
                   const ScanSection& scan,
                   const pt::CommanderConfig& commander,
                   int64_t stale_after_ns);

    /// Every PT sample (times on the daemon's clock). May return the next leg's writes.
    std::optional<pt::PtCommand> OnSample(const pt::PtSample& sample);
    /// Time passes: timeouts, the end of a pause, a stale link. May return a sweep's writes.
    std::optional<pt::PtCommand> OnTick(int64_t now_ns);
    /// A JSON `scan` request. In command mode it starts a sweep when idle; in auto mode it cuts
    /// a pause short. The writes to submit come back through `command`.
    ScanRequestReply Request(int64_t now_ns, std::optional<pt::PtCommand>& command);
    /// Stop and park: a running sweep is abandoned and the PT sent to the park pose
    /// (scan.park_deg, else the sweep's start) at travel speed. Latched: no sweep starts, not
    /// even a requested one, until Resume() or Acknowledge(). The park writes
    /// come back through `command` (none when the PT link has no fresh samples: then nothing
    /// is moving under hatchd's command anyway, and the latch still holds).
    ScanRequestReply Stop(int64_t now_ns, std::optional<pt::PtCommand>& command);
    /// Automatic sweeps (trigger auto) start no more; a running sweep finishes, and a JSON
    /// `scan` request is still served. false allows them again.
    void Inhibit(bool inhibited);
    /// Clears a stop (the next sweep starts from the first end) and the inhibit.
    void Resume(int64_t now_ns);
    /// Clears a stop only (the PLC's acknowledge); the inhibit stays as it is.
    void Acknowledge(int64_t now_ns);
    bool stopped() const { return stopped_; }
    bool inhibited() const { return inhibited_; }
    /// What the poller said about a submitted command.
    void OnCommandResult(uint64_t id, bool ok, int error);
    /// The poller's queue was full: the command never went out (a sweep will time out).
    void OnSubmitFailed();

    ControllerState state() const { return state_; }
    const ScanControllerStats& stats() const { return stats_; }
    nlohmann::json StatusJson() const;

  private:
    std::optional<pt::PtCommand> StartSweep(int64_t now_ns);
    pt::Pose PoseAt(double scan_axis_deg) const;
    pt::Pose ParkPose() const;
    bool Alive(int64_t now_ns) const;  // a PT sample within stale_after_ns

    pt::RegisterMap map_;  // before commander_: the commander keeps a reference
    ScanSection scan_;
    pt::Commander commander_;
    double travel_speed_deg_s_;
    int64_t stale_after_ns_;
    ControllerState state_ = ControllerState::kWaitingForPt;
    int64_t last_sample_ns_ = INT64_MIN;
    int64_t next_start_ns_ = INT64_MIN;
    bool forward_ = true;  // the next sweep runs from → to
    bool requested_ = false;
    bool stopped_ = false;    // latched by Stop(), cleared by Resume()/Acknowledge()
    bool inhibited_ = false;  // no automatic sweeps
    ScanControllerStats stats_;
};

}  // namespace hatch::daemon
