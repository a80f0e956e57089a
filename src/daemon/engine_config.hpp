// The scan engine's config from the daemon's: one function, for live and replay alike, so the two
// run the same graph with the same settings.
#pragma once

#include "config.hpp"
#include "scan_engine.hpp"

namespace hatch::daemon {

/// A time-base change of the M8's clock (reboot, GPS lock) is confirmed only after this many
/// packets in a row above the estimate, about 0.25 s at the M8's ~1,077 packets/s: a loop starved
/// for tens of ms reads a burst whose receive times all lag, which must not pass for a jump (it
/// would mark the scan incomplete). A real jump still marks the scan incomplete; the packets of
/// the confirmation window are in that scan. The driver's default (20) suits a quiet reader.
inline constexpr int kJumpConfirmPackets = 270;

ScanEngineConfig EngineConfigFrom(const DaemonConfig& config);

}  // namespace hatch::daemon
