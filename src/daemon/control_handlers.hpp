// What the live daemon's control commands do (tools/hatchctl/README.md, docs/plc.md "Control
// block"): scan, stop, inhibit, resume, set_platform, debug_images and save_ring from the JSON
// socket and the page, and the PLC's command word. The class is given the parts it drives (the
// scan controller, the engine, the page's wiring, the warning limiter) and three hooks into the
// loop (its clock, the poller's queue, the PLC's registers); live.cpp owns those parts and
// registers these handlers with the JSON server, the page and the Modbus server. Everything runs
// on the loop thread. No socket and no thread here, so each command is tested against a real
// controller and engine fed by hand (control_handlers_test.cpp).
//
// The platform pose set_platform changes is held here, not in the config: the loaded config
// stays as it was loaded, and the engine, `status` and set_platform's reply read the pose.
#pragma once

#include "config.hpp"
#include "hatch/pt/commander.hpp"
#include "health_monitor.hpp"
#include "json_commands.hpp"
#include "platform_track.hpp"
#include "plc_modbus.hpp"
#include "plc_registers.hpp"
#include "scan_controller.hpp"
#include "scan_engine.hpp"
#include "web_wiring.hpp"

#include <nlohmann/json.hpp>

#include <cstdint>
#include <functional>
#include <optional>

namespace hatch::daemon {

/// Where the handlers reach into the loop.
struct ControlHooks {
    std::function<int64_t()> now_ns;  ///< the daemon's clock (UNIX ns)
    /// Hands a command to the PT poller (and counts a full queue); called with nothing too.
    std::function<void(std::optional<pt::PtCommand>)> submit;
    /// Republishes the PLC's registers (the controller's state bits changed).
    std::function<void()> publish_plc;
};

class ControlHandlers {
  public:
    /// The references must outlive this object. The platform pose starts as `config` has it.
    ControlHandlers(const DaemonConfig& config,
                    ScanEngine& engine,
                    ScanController& controller,
                    WebWiring& web,
                    WarnLimiter& warn,
                    ControlHooks hooks);

    /// `scan`: a sweep now (command trigger) or the pause cut short (auto). Refused with the
    /// controller's code ("busy", "stopped", ...) and its message.
    ControlReply Scan();
    /// `stop`: stop and park; the reply says whether the PT was sent to park.
    ControlReply Stop();
    /// `inhibit` and `resume`: the controller's state after it.
    ControlReply Inhibit();
    ControlReply Resume();
    /// `set_platform` (world.platform.source json only, else "unavailable"): the new pose for
    /// the scans that end from now on. The arguments were validated by the dispatcher.
    ControlReply SetPlatform(const PlatformUpdate& update);
    /// `debug_images`: the last cycle's images into log.debug_dir, or, while a scan
    /// accumulates (the pipeline holds only that one), the next cycle's.
    ControlReply DebugImages();
    /// `save_ring`: {"name": ...} optional.
    ControlReply SaveRing(const nlohmann::json& request);

    /// The PLC's command word, done in the documented order (inhibit, stop, ack, scan, save):
    /// the result for its register (the first failure).
    plc::CommandResult OnPlcCommand(const PlcCommand& command);

    /// Every cycle, before it is published: writes its debug images when log.debug_images is on
    /// or a request armed it, and keeps it for a later `debug_images`.
    void OnCycle(const CycleResult& result, uint64_t seq);

    const PlatformPose& platform() const { return platform_; }
    uint64_t debug_images_written() const { return debug_images_written_; }
    uint64_t debug_images_failed() const { return debug_images_failed_; }

  private:
    ControlReply ControllerReply() const;

    const DaemonConfig& cfg_;
    ScanEngine& engine_;
    ScanController& controller_;
    WebWiring& web_;
    WarnLimiter& warn_;
    ControlHooks hooks_;
    PlatformPose platform_;
    std::optional<CycleResult> last_result_;
    uint64_t last_seq_ = 0;
    bool debug_next_ = false;  // `debug_images` asked while a scan was accumulating
    uint64_t debug_images_written_ = 0, debug_images_failed_ = 0;
};

}  // namespace hatch::daemon
