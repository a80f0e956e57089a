// What the PLC's control block asks for and what hatchd answers (docs/plc.md "Control block",
// "Status bits"): the decisions only, as pure functions of plain values, so each rule is tested
// against the documented bits by hand (plc_control_test.cpp). live.cpp does what they decide
// (the controller, the ring, the register image, the log).
#pragma once

#include "plc_registers.hpp"
#include "scan_controller.hpp"

#include <cstdint>
#include <string_view>

namespace hatch::daemon {

/// What one command word asks for. A bad word asks for nothing at all, not even its inhibit.
struct PlcCommandPlan {
    bool bad = false;        ///< unknown bits, or stop together with scan: do nothing
    bool inhibit = false;    ///< the inhibit level the word wants (applied whenever not bad)
    bool stop = false;       ///< stop and park
    bool ack = false;        ///< acknowledge a latched stop (never in the same word as a stop)
    bool scan = false;       ///< request a scan
    bool save_ring = false;  ///< save the recording ring
};

/// Decodes the command word (plc::CommandBit). A stop takes the word's ack with it: the stop is
/// meant to hold, so the same word cannot clear it again.
PlcCommandPlan DecodePlcCommand(uint16_t word);

/// A scan request's answer as the PLC sees it: ok when accepted, else by the refusal's code
/// (ScanRequestReply::code): "busy", "stopped", anything else unavailable.
plc::CommandResult ScanRequestResult(bool accepted, std::string_view code);

/// A ring save's answer (ControlReply ok and code): ok, unavailable when the ring is off
/// ("unavailable"), failed otherwise.
plc::CommandResult RingSaveResult(bool ok, std::string_view code);

/// One word has one result register: the first thing that went wrong is what the PLC reads, so
/// a later failure never hides an earlier one.
plc::CommandResult FirstFailure(plc::CommandResult so_far, plc::CommandResult next);

/// What register 2 (the status bits) is made of, gathered by the caller.
struct PlcStatusInputs {
    bool running = false;  ///< the live loop runs
    bool m8_ok = false;    ///< the M8 connected (TCP), or a packet within the last second (UDP)
    bool pt_ok = false;    ///< the PT link connected with fresh samples
    ControllerState controller_state = ControllerState::kWaitingForPt;
    bool engine_accumulating = false;  ///< a scan is being accumulated
    bool last_cycle_valid = false;     ///< the newest cycle's result.valid
    bool stopped = false;              ///< a stop holds
    bool inhibited = false;            ///< automatic sweeps inhibited
    bool allow_control = false;        ///< plc.modbus.allow_control
};

/// The status word (plc::StatusBit).
uint16_t PlcStatusBits(const PlcStatusInputs& in);

}  // namespace hatch::daemon
