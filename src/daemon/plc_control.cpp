#include "plc_control.hpp"

namespace hatch::daemon {

PlcCommandPlan DecodePlcCommand(uint16_t word) {
    const auto has = [word](uint16_t bit) { return (word & bit) != 0; };
    PlcCommandPlan p;
    if ((word & ~plc::kCommandBits) != 0 || (has(plc::kCmdStop) && has(plc::kCmdScan))) {
        p.bad = true;
        return p;
    }
    // The word is the PLC's whole wish: bit 2 is the inhibit it wants, whatever else is set.
    p.inhibit = has(plc::kCmdInhibit);
    p.stop = has(plc::kCmdStop);
    p.ack = !p.stop && has(plc::kCmdAck);
    p.scan = has(plc::kCmdScan);
    p.save_ring = has(plc::kCmdSaveRing);
    return p;
}

plc::CommandResult ScanRequestResult(bool accepted, std::string_view code) {
    using plc::CommandResult;
    if (accepted) {
        return CommandResult::kOk;
    }
    return code == "busy"      ? CommandResult::kBusy
           : code == "stopped" ? CommandResult::kStopped
                               : CommandResult::kUnavailable;
}

plc::CommandResult RingSaveResult(bool ok, std::string_view code) {
    using plc::CommandResult;
    if (ok) {
        return CommandResult::kOk;
    }
    return code == "unavailable" ? CommandResult::kUnavailable : CommandResult::kFailed;
}

plc::CommandResult FirstFailure(plc::CommandResult so_far, plc::CommandResult next) {
    return so_far == plc::CommandResult::kOk ? next : so_far;
}

uint16_t PlcStatusBits(const PlcStatusInputs& in) {
    uint16_t bits = 0;
    const auto set = [&bits](bool on, uint16_t bit) {
        if (on) {
            bits = static_cast<uint16_t>(bits | bit);
        }
    };
    const bool sweeping = in.controller_state == ControllerState::kSweeping;
    set(in.running, plc::kRunning);
    set(in.m8_ok, plc::kM8Ok);
    set(in.pt_ok, plc::kPtOk);
    set(in.engine_accumulating || sweeping, plc::kScanActive);
    set(in.last_cycle_valid, plc::kResultValid);
    // Something a person must look at: a link down, or sweeps that fail.
    set(!in.m8_ok || !in.pt_ok || in.controller_state == ControllerState::kBackoff, plc::kFault);
    set(in.stopped, plc::kStopped);
    set(in.inhibited, plc::kInhibited);
    set(in.allow_control, plc::kControlAllowed);
    return bits;
}

}  // namespace hatch::daemon
