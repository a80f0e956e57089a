#include "scan_controller.hpp"

#include <cmath>
#include <stdexcept>

namespace hatch::daemon {
namespace {

constexpr int64_t kRetryNs = 2'000'000'000;  // after a timed-out or refused sweep

int64_t SecondsToNs(double s) {
    return static_cast<int64_t>(std::llround(s * 1e9));
}

}  // namespace

ScanController::ScanController(const pt::RegisterMapConfig& map,
                               const ScanSection& scan,
                               const pt::CommanderConfig& commander,
                               int64_t stale_after_ns)
    : map_(map),
      scan_(scan),
      commander_(map_, commander),
      travel_speed_deg_s_(commander.travel_speed_deg_s),
      stale_after_ns_(stale_after_ns) {
    if (!(scan_.speed_deg_s > 0.0) || !(scan_.pause_s >= 0.0)) {
        throw std::invalid_argument("scan.speed_deg_s/pause_s: need speed > 0 and pause >= 0");
    }
    // Both ends must be commandable with this map, or every sweep would be refused at run time.
    pt::Commander probe(map_, commander);
    for (const double end : {scan_.from_deg, scan_.to_deg}) {
        const pt::CommandOutcome o = probe.MoveTo(PoseAt(end), scan_.speed_deg_s, 0);
        if (!o.accepted) {
            throw std::invalid_argument(std::string("scan.") +
                                        (end == scan_.from_deg ? "from_deg" : "to_deg") +
                                        ": the PT refuses it: " + o.reason);
        }
    }
    const pt::CommandOutcome park = probe.MoveTo(ParkPose(), travel_speed_deg_s_, 0);
    if (!park.accepted) {
        throw std::invalid_argument("scan.park_deg: the PT refuses it: " + park.reason);
    }
}

pt::Pose ScanController::ParkPose() const {
    if (scan_.has_park) {
        return pt::Pose{scan_.park_pan_deg, scan_.park_tilt_deg};
    }
    return PoseAt(scan_.from_deg);
}

pt::Pose ScanController::PoseAt(double scan_axis_deg) const {
    if (scan_.mode == ScanMode::kSwipe) {
        return pt::Pose{scan_.hold_pan_deg, scan_axis_deg};
    }
    return pt::Pose{scan_axis_deg, scan_.hold_pan_deg};
}

std::optional<pt::PtCommand> ScanController::StartSweep(int64_t now_ns) {
    const double a = forward_ ? scan_.from_deg : scan_.to_deg;
    const double b = forward_ ? scan_.to_deg : scan_.from_deg;
    pt::CommandOutcome o = commander_.StartSweep(PoseAt(a), PoseAt(b), scan_.speed_deg_s, now_ns);
    if (!o.accepted) {
        stats_.last_problem = "sweep refused: " + o.reason;
        state_ = ControllerState::kBackoff;
        next_start_ns_ = now_ns + kRetryNs;
        return std::nullopt;
    }
    ++stats_.sweeps_started;
    state_ = ControllerState::kSweeping;
    requested_ = false;
    if (scan_.bidirectional) {
        forward_ = !forward_;
    }
    return std::move(o.command);
}

std::optional<pt::PtCommand> ScanController::OnSample(const pt::PtSample& sample) {
    last_sample_ns_ = sample.t_ns;
    std::optional<pt::PtCommand> out = commander_.OnSample(sample);
    if (out) {
        return out;  // the sweep leg after the travel to its start
    }
    return OnTick(sample.t_ns);
}

bool ScanController::Alive(int64_t now_ns) const {
    return last_sample_ns_ != INT64_MIN && now_ns - last_sample_ns_ <= stale_after_ns_;
}

std::optional<pt::PtCommand> ScanController::OnTick(int64_t now_ns) {
    const bool alive = Alive(now_ns);
    commander_.Tick(now_ns);
    const bool automatic = scan_.trigger == ScanTrigger::kAuto && !inhibited_;
    switch (state_) {
        case ControllerState::kStopped:
            // Parking, or parked: the park move ends like any move; nothing else starts.
            if (commander_.phase() == pt::CommandPhase::kTimedOut) {
                stats_.last_problem = "stopped: the PT did not reach the park pose in time";
                commander_.Cancel();
            } else if (commander_.phase() == pt::CommandPhase::kDone) {
                commander_.Cancel();
            }
            return std::nullopt;
        case ControllerState::kWaitingForPt:
            if (!alive) {
                return std::nullopt;
            }
            if (automatic || requested_) {
                return StartSweep(now_ns);
            }
            state_ = ControllerState::kIdle;
            return std::nullopt;
        case ControllerState::kIdle:
            if (!alive) {
                state_ = ControllerState::kWaitingForPt;
                return std::nullopt;
            }
            return requested_ || automatic ? StartSweep(now_ns) : std::nullopt;
        case ControllerState::kSweeping:
            if (commander_.phase() == pt::CommandPhase::kDone) {
                ++stats_.sweeps_done;
            } else if (commander_.phase() == pt::CommandPhase::kTimedOut) {
                ++stats_.sweeps_timed_out;
                stats_.last_problem = alive ? "sweep timed out: the PT did not reach its target"
                                            : "sweep timed out: no PT samples";
                // The next attempt starts over from the first end, wherever the PT stopped.
                forward_ = true;
                state_ = ControllerState::kBackoff;
                next_start_ns_ = now_ns + kRetryNs;
                return std::nullopt;
            } else {
                return std::nullopt;
            }
            commander_.Cancel();
            if (scan_.trigger == ScanTrigger::kCommand) {
                state_ = alive ? ControllerState::kIdle : ControllerState::kWaitingForPt;
                return std::nullopt;
            }
            state_ = ControllerState::kPausing;
            next_start_ns_ = now_ns + SecondsToNs(scan_.pause_s);
            [[fallthrough]];
        case ControllerState::kPausing:
        case ControllerState::kBackoff:
            if (now_ns < next_start_ns_ && !(state_ == ControllerState::kPausing && requested_)) {
                return std::nullopt;
            }
            if (!alive) {
                state_ = ControllerState::kWaitingForPt;
                return std::nullopt;
            }
            if (!automatic && !requested_) {
                // A command-mode retry waits for a new request; an inhibited one for Resume.
                state_ = ControllerState::kIdle;
                return std::nullopt;
            }
            return StartSweep(now_ns);
    }
    return std::nullopt;
}

ScanRequestReply ScanController::Request(int64_t now_ns, std::optional<pt::PtCommand>& command) {
    ++stats_.requests;
    ScanRequestReply r;
    const double sweep_s = std::fabs(scan_.to_deg - scan_.from_deg) / scan_.speed_deg_s;
    if (stopped_) {
        ++stats_.requests_refused;
        r.code = "stopped";
        r.message = "stopped by a stop command: resume (or acknowledge on Modbus) first";
        return r;
    }
    if (!Alive(now_ns)) {
        ++stats_.requests_refused;
        r.code = "unavailable";
        r.message = "the PT link has no fresh samples; no sweep can be commanded";
        return r;
    }
    if (state_ == ControllerState::kSweeping) {
        ++stats_.requests_refused;
        r.code = "busy";
        r.message = "a sweep is running";
        return r;
    }
    requested_ = true;
    command = OnTick(now_ns);
    if (state_ != ControllerState::kSweeping) {
        ++stats_.requests_refused;
        requested_ = false;
        r.code = "unavailable";
        r.message =
            stats_.last_problem.empty() ? "the sweep could not be started" : stats_.last_problem;
        return r;
    }
    r.accepted = true;
    r.expected_duration_s = sweep_s;
    return r;
}

ScanRequestReply ScanController::Stop(int64_t now_ns, std::optional<pt::PtCommand>& command) {
    ++stats_.stops;
    if (state_ == ControllerState::kSweeping) {
        ++stats_.sweeps_aborted;
    }
    commander_.Cancel();
    stopped_ = true;
    requested_ = false;
    state_ = ControllerState::kStopped;
    stats_.last_problem = "stopped by command";
    ScanRequestReply r;
    r.accepted = true;
    if (Alive(now_ns)) {
        pt::CommandOutcome o = commander_.MoveTo(ParkPose(), travel_speed_deg_s_, now_ns);
        if (o.accepted) {
            command = std::move(o.command);
        } else {
            stats_.last_problem = "stopped; the park pose was refused: " + o.reason;
        }
    } else {
        stats_.last_problem = "stopped; no fresh PT samples, so no park move was sent";
    }
    return r;
}

void ScanController::Inhibit(bool inhibited) {
    inhibited_ = inhibited;
}

void ScanController::Acknowledge(int64_t now_ns) {
    if (!stopped_) {
        return;
    }
    stopped_ = false;
    commander_.Cancel();
    forward_ = true;  // the PT is parked, not at the end of a sweep
    state_ = ControllerState::kWaitingForPt;
    stats_.last_problem.clear();
    (void)now_ns;
}

void ScanController::Resume(int64_t now_ns) {
    inhibited_ = false;
    Acknowledge(now_ns);
}

void ScanController::OnCommandResult(uint64_t id, bool ok, int error) {
    (void)id;
    if (!ok) {
        ++stats_.commands_failed;
        stats_.last_problem = "a PT register write failed (errno " + std::to_string(error) + ")";
    }
}

void ScanController::OnSubmitFailed() {
    ++stats_.commands_failed;
    stats_.last_problem = "the PT command queue was full";
}

nlohmann::json ScanController::StatusJson() const {
    return {{"state", ControllerStateName(state_)},
            {"trigger", NameOf(kScanTriggerNames, scan_.trigger)},
            {"sweeps_started", stats_.sweeps_started},
            {"sweeps_done", stats_.sweeps_done},
            {"sweeps_timed_out", stats_.sweeps_timed_out},
            {"requests", stats_.requests},
            {"requests_refused", stats_.requests_refused},
            {"commands_failed", stats_.commands_failed},
            {"stopped", stopped_},
            {"inhibited", inhibited_},
            {"stops", stats_.stops},
            {"sweeps_aborted", stats_.sweeps_aborted},
            {"park_deg", {ParkPose().pan_deg, ParkPose().tilt_deg}},
            {"last_problem", stats_.last_problem}};
}

}  // namespace hatch::daemon
