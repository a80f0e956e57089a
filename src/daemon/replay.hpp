// Replay (design.md "Replay is the same graph with other sources"): the capture reader yields
// the M8 stream (or datagrams) and the Modbus/TCP exchanges with their capture times; they go
// through the same ScanEngine as live traffic. No threads; as fast as possible, or paced.
#pragma once

#include "config.hpp"
#include "hatch/capture/capture_replay.hpp"
#include "scan_engine.hpp"

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace hatch::daemon {

/// The engine's config from the daemon's, for live and replay alike.
ScanEngineConfig EngineConfigFrom(const DaemonConfig& config);
/// The capture reader's flow selection from the daemon's config (M8 port, Modbus port).
capture::CaptureReplayConfig CaptureConfigFrom(const DaemonConfig& config);

struct ReplayOptions {
    double rate = 0.0;  ///< 0: as fast as possible; R: R × real time
    int loops = 1;      ///< how many times to play the list of captures (0: forever)
    /// When set, every cycle's debug images go here (debug_images.hpp), as cycle_<seq>_*.
    std::string debug_dir;
    /// Called between capture records (e.g. to let a JSON server's loop run); may be empty.
    std::function<void()> between_records;
    /// Called right after `emit` with the same cycle object, while the engine's pipeline still
    /// holds the scan (its grids are reset when the next scan begins): what the page draws is
    /// built here. May be empty.
    std::function<void(const ScanEngine& engine,
                       const CycleResult& result,
                       const CycleContext& context,
                       const nlohmann::json& cycle)>
        on_cycle;
};

struct ReplayReport {
    uint64_t cycles = 0;
    uint64_t cycles_found = 0;
    uint64_t files = 0;
    std::vector<std::string> notes;  ///< one line per file: how it ended, what it held
    ScanEngineStatus engine;
    capture::CaptureStats capture;
    uint64_t modbus_exceptions = 0;
    uint64_t modbus_not_decoded = 0;  ///< responses without both pan and tilt
    uint64_t datagram_rejects = 0;
};

/// Plays `files` through one engine per loop; every cycle goes to `emit` as the JSON object of
/// design.md (seq counts on across loops). Throws std::runtime_error naming a file that cannot
/// be opened; bad contents are counted and reported, never thrown.
ReplayReport Replay(const DaemonConfig& config,
                    const std::vector<std::string>& files,
                    const ReplayOptions& options,
                    const std::function<void(const nlohmann::json&)>& emit);

}  // namespace hatch::daemon
