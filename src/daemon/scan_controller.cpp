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

const char* ControllerStateName(ControllerState s) {
    switch (s) {
        case ControllerState::kWaitingForPt:
            return "waiting_for_pt";
        case ControllerState::kIdle:
            return "idle";
        case ControllerState::kSweeping:
            return "sweeping";
        case ControllerState::kPausing:
            return "pausing";
        case ControllerState::kBackoff:
            return "backoff";
    }
    return "?";
}

ScanController::ScanController(const pt::RegisterMapConfig& map,
                               const ScanSection& scan,
                               const pt::CommanderConfig& commander,
                               int64_t stale_after_ns)
    : map_(map), scan_(scan), commander_(map_, commander), stale_after_ns_(stale_after_ns) {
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
    switch (state_) {
        case ControllerState::kWaitingForPt:
            if (!alive) {
                return std::nullopt;
            }
            if (scan_.trigger == ScanTrigger::kAuto || requested_) {
                return StartSweep(now_ns);
            }
            state_ = ControllerState::kIdle;
            return std::nullopt;
        case ControllerState::kIdle:
            if (!alive) {
                state_ = ControllerState::kWaitingForPt;
                return std::nullopt;
            }
            return requested_ ? StartSweep(now_ns) : std::nullopt;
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
            if (scan_.trigger == ScanTrigger::kCommand && !requested_) {
                state_ = ControllerState::kIdle;  // a command-mode retry waits for a new request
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
            {"trigger", scan_.trigger == ScanTrigger::kAuto ? "auto" : "command"},
            {"sweeps_started", stats_.sweeps_started},
            {"sweeps_done", stats_.sweeps_done},
            {"sweeps_timed_out", stats_.sweeps_timed_out},
            {"requests", stats_.requests},
            {"requests_refused", stats_.requests_refused},
            {"commands_failed", stats_.commands_failed},
            {"last_problem", stats_.last_problem}};
}

}  // namespace hatch::daemon
