#include "health_monitor.hpp"

#include "record.hpp"
#include "scan_engine.hpp"
#include "status_json.hpp"

namespace hatch::daemon {

bool HealthMonitor::Check(int64_t now_ns,
                          const ScanEngineStatus& engine,
                          const std::optional<M8TcpHealth>& m8_tcp,
                          const pt::PollerStats& poller,
                          const RecorderStats* recorder) {
    uint64_t dropped_pt = 0;
    for (const auto& [why, n] : engine.firings_dropped_pt) {
        dropped_pt += n;
    }
    if (dropped_pt > seen_dropped_pt_) {
        warn_.Warn("engine.dropped_pt", now_ns,
                   "scan: {} firings dropped without a PT angle (total {})",
                   dropped_pt - seen_dropped_pt_, dropped_pt);
    }
    if (engine.firings_dropped_overflow > seen_overflow_) {
        warn_.Warn("engine.overflow", now_ns,
                   "scan: {} packets dropped waiting for PT samples (the PT link is late or dead)",
                   engine.firings_dropped_overflow - seen_overflow_);
    }
    const uint64_t rejects = engine.decode_rejects.TotalRejected();
    if (rejects > seen_rejects_) {
        warn_.Warn("m8.rejects", now_ns, "m8: {} packets rejected by the decoder (total {}): {}",
                   rejects - seen_rejects_, rejects, RejectsJson(engine.decode_rejects).dump());
    }
    if (engine.loss.gaps > seen_gaps_) {
        warn_.Warn("m8.loss", now_ns, "m8: packet loss: {} gap(s), {} packets missing in all",
                   engine.loss.gaps - seen_gaps_, engine.loss.missing_packets);
    }
    if (m8_tcp) {
        const m8::TcpClientStatus& t = m8_tcp->status;
        if (t.connect_failures > seen_connect_failures_) {
            warn_.Warn("m8.connect", now_ns,
                       "m8: cannot connect to {}:{} ({} attempts failed, errno {})", m8_tcp->host,
                       m8_tcp->port, t.connect_failures, t.last_error);
        }
        seen_connect_failures_ = t.connect_failures;
    }
    seen_dropped_pt_ = dropped_pt;
    seen_overflow_ = engine.firings_dropped_overflow;
    seen_rejects_ = rejects;
    seen_gaps_ = engine.loss.gaps;

    uint64_t exceptions = 0;
    for (const uint64_t n : poller.exceptions) {
        exceptions += n;
    }
    bool pt_state_changed = false;
    if (poller.state != seen_pt_state_) {
        if (poller.state == pt::LinkState::kConnected) {
            spdlog::info("pt: {}", pt::LinkStateName(poller.state));
        } else {
            warn_.Warn("pt.state", now_ns, "pt: link {} (errno {})",
                       pt::LinkStateName(poller.state), poller.last_errno);
        }
        seen_pt_state_ = poller.state;
        pt_state_changed = true;
    }
    if (poller.timeouts > seen_pt_timeouts_) {
        warn_.Warn("pt.timeouts", now_ns, "pt: {} timeouts (total {})",
                   poller.timeouts - seen_pt_timeouts_, poller.timeouts);
    }
    if (exceptions > seen_pt_exceptions_) {
        warn_.Warn("pt.exceptions", now_ns, "pt: {} Modbus exception replies (total {})",
                   exceptions - seen_pt_exceptions_, exceptions);
    }
    seen_pt_timeouts_ = poller.timeouts;
    seen_pt_exceptions_ = exceptions;
    if (recorder != nullptr && recorder->failed && !recorder_failure_logged_) {
        recorder_failure_logged_ = true;
        spdlog::error("record: {}; recording stopped, the daemon runs on", recorder->error);
    }
    return pt_state_changed;
}

}  // namespace hatch::daemon
