// The wiring both modes call: the scan engine's config from the daemon's, and a PT poll into the
// engine, one function each for live and replay alike, so the two run the same graph with the same
// settings and hand it the same samples in the same order.
#pragma once

#include "config.hpp"
#include "hatch/pt/register_map.hpp"
#include "scan_engine.hpp"

#include <optional>

namespace hatch::daemon {

/// A time-base change of the M8's clock (reboot, GPS lock) is confirmed only after this many
/// packets in a row above the estimate, about 0.25 s at the M8's ~1,077 packets/s: a loop starved
/// for tens of ms reads a burst whose receive times all lag, which must not pass for a jump (it
/// would mark the scan incomplete). A real jump still marks the scan incomplete; the packets of
/// the confirmation window are in that scan. The driver's default (20) suits a quiet reader.
inline constexpr int kJumpConfirmPackets = 270;

ScanEngineConfig EngineConfigFrom(const DaemonConfig& config);

/// What one PT poll gave the engine.
struct PollFed {
    bool platform = false;  ///< the poll held the platform's position (its x and y at least)
    bool sample = false;    ///< and a PT sample
};

/// One PT poll into the engine, live and replay alike: the platform position read with it goes
/// in before the PT sample, so that a sample that ends the scan finds it in the platform track
/// (the engine keeps it only with world.platform.source modbus; z is the config's when the poll
/// has none). Times are the engine's: live shifts the poller's before the call, a recording holds
/// them already.
PollFed FeedPoll(ScanEngine& engine,
                 const DaemonConfig& config,
                 const pt::PtReading& reading,
                 const std::optional<pt::PtSample>& sample);

}  // namespace hatch::daemon
