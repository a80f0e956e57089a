#include "control_handlers.hpp"

#include "debug_images.hpp"
#include "plc_control.hpp"

#include <spdlog/spdlog.h>

#include <string>
#include <utility>

namespace hatch::daemon {
using nlohmann::json;

namespace {

ControlReply Refused(const ScanRequestReply& r) {
    return ControlReply{false, r.code, r.message, json::object()};
}

std::string CyclePrefix(uint64_t seq) {
    return "cycle_" + std::to_string(seq);
}

}  // namespace

ControlHandlers::ControlHandlers(const DaemonConfig& config,
                                 ScanEngine& engine,
                                 ScanController& controller,
                                 WebWiring& web,
                                 WarnLimiter& warn,
                                 ControlHooks hooks)
    : cfg_(config),
      engine_(engine),
      controller_(controller),
      web_(web),
      warn_(warn),
      hooks_(std::move(hooks)),
      platform_{config.world.platform_xyz_m, config.world.yaw_deg} {}

ControlReply ControlHandlers::ControllerReply() const {
    ControlReply ok;
    ok.data = {{"state", ControllerStateName(controller_.state())},
               {"stopped", controller_.stopped()},
               {"inhibited", controller_.inhibited()}};
    return ok;
}

ControlReply ControlHandlers::Scan() {
    std::optional<pt::PtCommand> command;
    const ScanRequestReply r = controller_.Request(hooks_.now_ns(), command);
    hooks_.submit(std::move(command));
    if (!r.accepted) {
        return Refused(r);
    }
    ControlReply ok;
    ok.data = {{"accepted", true}, {"expected_duration_s", r.expected_duration_s}};
    return ok;
}

ControlReply ControlHandlers::Stop() {
    std::optional<pt::PtCommand> command;
    const ScanRequestReply r = controller_.Stop(hooks_.now_ns(), command);
    const bool parking = command.has_value();
    hooks_.submit(std::move(command));
    hooks_.publish_plc();
    if (!r.accepted) {
        return Refused(r);
    }
    spdlog::info("scan: stopped by command{}", parking ? "; parking the PT" : "");
    ControlReply ok = ControllerReply();
    ok.data["parking"] = parking;
    return ok;
}

ControlReply ControlHandlers::Inhibit() {
    controller_.Inhibit(true);
    hooks_.publish_plc();
    return ControllerReply();
}

ControlReply ControlHandlers::Resume() {
    controller_.Resume(hooks_.now_ns());
    hooks_.publish_plc();
    return ControllerReply();
}

ControlReply ControlHandlers::SetPlatform(const PlatformUpdate& u) {
    if (cfg_.world.platform_source != PlatformSource::kJson) {
        return ControlReply{false, "unavailable",
                            "world.platform.source is not 'json': the platform position is not "
                            "set over the socket",
                            json::object()};
    }
    platform_.xyz_m.x() = u.x_m;
    platform_.xyz_m.y() = u.y_m;
    if (u.z_m) {
        platform_.xyz_m.z() = *u.z_m;
    }
    if (u.yaw_deg) {
        platform_.yaw_deg = *u.yaw_deg;
    }
    engine_.SetPlatform(platform_.Transform());
    ControlReply ok;
    ok.data = {{"platform_xyz_m", {platform_.xyz_m.x(), platform_.xyz_m.y(), platform_.xyz_m.z()}},
               {"yaw_deg", platform_.yaw_deg}};
    return ok;
}

ControlReply ControlHandlers::SaveRing(const json& request) {
    return web_.SaveRing(request, hooks_.now_ns());
}

plc::CommandResult ControlHandlers::OnPlcCommand(const PlcCommand& c) {
    using plc::CommandResult;
    const PlcCommandPlan p = DecodePlcCommand(c.word);
    CommandResult result = p.bad ? CommandResult::kBadCommand : CommandResult::kOk;
    if (!p.bad) {
        controller_.Inhibit(p.inhibit);
        if (p.stop) {
            (void)Stop();
        }
        if (p.ack) {
            controller_.Acknowledge(hooks_.now_ns());
        }
        if (p.scan) {
            std::optional<pt::PtCommand> command;
            const ScanRequestReply r = controller_.Request(hooks_.now_ns(), command);
            hooks_.submit(std::move(command));
            result = FirstFailure(result, ScanRequestResult(r.accepted, r.code));
        }
        if (p.save_ring) {
            // The PLC cannot name it: the time and the command's seq do (docs/plc.md).
            const int64_t now = hooks_.now_ns();
            const ControlReply saved =
                web_.SaveRingAs(RingSaveName("plc", now) + "-" + std::to_string(c.seq), now);
            result = FirstFailure(result, RingSaveResult(saved.ok, saved.code));
        }
    }
    spdlog::info("plc: command {:#06x} (seq {}): result {}", c.word, c.seq,
                 static_cast<int>(result));
    return result;
}

void ControlHandlers::OnCycle(const CycleResult& result, uint64_t seq) {
    const bool want_images = cfg_.log.debug_images || debug_next_;
    if (want_images && !cfg_.log.debug_dir.empty()) {
        debug_next_ = false;
        try {
            (void)WriteDebugImages(engine_.pipeline(), result, cfg_.log.debug_dir,
                                   CyclePrefix(seq));
            ++debug_images_written_;
        } catch (const std::exception& e) {
            ++debug_images_failed_;
            warn_.Warn("debug_images", hooks_.now_ns(), "debug images: {}", e.what());
        }
    }
    last_result_ = result;
    last_seq_ = seq;
}

ControlReply ControlHandlers::DebugImages() {
    if (cfg_.log.debug_dir.empty()) {
        return {false, "unavailable", "log.debug_dir is not set", json::object()};
    }
    if (!last_result_ || engine_.accumulating()) {
        // The pipeline holds only the scan in progress: write the next cycle's images instead.
        debug_next_ = true;
        ControlReply r;
        r.data = {{"written", false}, {"armed", true}, {"dir", cfg_.log.debug_dir}};
        return r;
    }
    try {
        const auto files = WriteDebugImages(engine_.pipeline(), *last_result_, cfg_.log.debug_dir,
                                            CyclePrefix(last_seq_));
        ++debug_images_written_;
        json names = json::array();
        for (const auto& f : files) {
            names.push_back(f.string());
        }
        ControlReply r;
        r.data = {{"written", true}, {"seq", last_seq_}, {"files", names}};
        return r;
    } catch (const std::exception& e) {
        ++debug_images_failed_;
        return {false, "failed", e.what(), json::object()};
    }
}

}  // namespace hatch::daemon
