// PT commander (drivers/pt/README.md "Register map": 32-bit targets in one FC16 write).
#include "hatch/pt/commander.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <sstream>
#include <stdexcept>

namespace hatch::pt {
namespace {

constexpr double kRadToDeg = 180.0 / std::numbers::pi;

std::string Refusal(Signal s, double v, const SignalSpec& spec, EncodeStatus st) {
    std::ostringstream o;
    o << SignalName(s) << " " << v << " refused (" << EncodeStatusName(st) << ")";
    if (spec.has_limits)
        o << ": limits [" << spec.min_deg << ", " << spec.max_deg << "]";
    return o.str();
}

}  // namespace

Commander::Commander(const RegisterMap& map, CommanderConfig config) : map_(map), cfg_(config) {
    if (!map_.spec(Signal::kPanTarget).enabled || !map_.spec(Signal::kTiltTarget).enabled) {
        throw std::invalid_argument("pt.register_map.pan_target/tilt_target: needed to command");
    }
    if (!(cfg_.position_tolerance_deg > 0.0)) {
        throw std::invalid_argument("pt.commander.position_tolerance_deg: must be > 0");
    }
    if (!(cfg_.travel_speed_deg_s > 0.0)) {
        throw std::invalid_argument("pt.commander.travel_speed_deg_s: must be > 0");
    }
    if (!(cfg_.clamp_tolerance_deg >= 0.0)) {
        throw std::invalid_argument("pt.commander.clamp_tolerance_deg: must be >= 0");
    }
}

double Commander::PanError(double pan_deg) const {
    const SignalSpec& p = map_.spec(Signal::kPanPos);
    const double d = pan_deg - target_.pan_deg;
    return p.wrap ? std::remainder(d, p.wrap_max_deg - p.wrap_min_deg) : d;
}

CommandOutcome Commander::Build(Pose target, double speed_deg_s, std::int64_t now_ns) {
    CommandOutcome out;
    if (!std::isfinite(speed_deg_s) || !(speed_deg_s > 0.0)) {
        out.reason = "speed must be finite and > 0";
        return out;
    }
    const SignalSpec& pan_pos = map_.spec(Signal::kPanPos);
    if (pan_pos.wrap && std::isfinite(target.pan_deg)) {
        const double period = pan_pos.wrap_max_deg - pan_pos.wrap_min_deg;
        target.pan_deg -= std::floor((target.pan_deg - pan_pos.wrap_min_deg) / period) * period;
    }
    // Per-axis speeds so that both axes arrive together (a straight sweep in pan/tilt space).
    double pan_speed = speed_deg_s;
    double tilt_speed = speed_deg_s;
    if (last_pose_) {
        const double dp =
            std::fabs(pan_pos.wrap ? std::remainder(target.pan_deg - last_pose_->pan_deg,
                                                    pan_pos.wrap_max_deg - pan_pos.wrap_min_deg)
                                   : target.pan_deg - last_pose_->pan_deg);
        const double dt = std::fabs(target.tilt_deg - last_pose_->tilt_deg);
        const double dmax = std::max(dp, dt);
        if (dmax > 0.0) {
            pan_speed = speed_deg_s * dp / dmax;
            tilt_speed = speed_deg_s * dt / dmax;
        }
    }
    std::vector<RegisterWrite> writes;
    struct Item {
        Signal sig;
        double value;
    };
    std::vector<Item> items = {{Signal::kPanTarget, target.pan_deg},
                               {Signal::kTiltTarget, target.tilt_deg}};
    for (const Item speed :
         {Item{Signal::kPanSpeed, pan_speed}, Item{Signal::kTiltSpeed, tilt_speed}}) {
        const SignalSpec& s = map_.spec(speed.sig);
        if (!s.enabled)
            continue;
        // Speeds are clamped into their limits (a too-slow leg axis still gets the minimum).
        items.push_back({speed.sig, std::clamp(speed.value, s.min_deg, s.max_deg)});
    }
    double sent_pan = target.pan_deg;
    double sent_tilt = target.tilt_deg;
    for (const Item& it : items) {
        RegisterWrite w;
        double sent = it.value;
        const EncodeStatus st =
            map_.EncodeWrite(it.sig, it.value, cfg_.clamp_tolerance_deg, w, &sent);
        if (st != EncodeStatus::kOk && st != EncodeStatus::kClamped) {
            out.reason = Refusal(it.sig, it.value, map_.spec(it.sig), st);
            return out;
        }
        if (it.sig == Signal::kPanTarget)
            sent_pan = sent;
        if (it.sig == Signal::kTiltTarget)
            sent_tilt = sent;
        writes.push_back(std::move(w));
    }
    out.accepted = true;
    out.command.id = next_id_++;
    out.command.writes = MergeWrites(std::move(writes));
    out.command.expect_motion = true;
    target_ = {sent_pan, sent_tilt};
    issued_ns_ = now_ns;
    // Expected duration from the known pose, or the full limit span when none is known yet.
    double dist = 0.0;
    if (last_pose_) {
        dist = std::max(std::fabs(PanError(last_pose_->pan_deg)),
                        std::fabs(last_pose_->tilt_deg - target_.tilt_deg));
    } else {
        const SignalSpec& pt = map_.spec(Signal::kPanTarget);
        const SignalSpec& tt = map_.spec(Signal::kTiltTarget);
        dist = std::max(pt.max_deg - pt.min_deg, tt.max_deg - tt.min_deg);
    }
    const double expected_s = dist / speed_deg_s;
    deadline_ns_ = now_ns + static_cast<std::int64_t>(cfg_.timeout_factor * expected_s * 1e9) +
                   cfg_.timeout_margin_ns;
    return out;
}

CommandOutcome Commander::MoveTo(Pose target, double speed_deg_s, std::int64_t now_ns) {
    CommandOutcome out = Build(target, speed_deg_s, now_ns);
    if (out.accepted)
        phase_ = CommandPhase::kMoving;
    return out;
}

CommandOutcome Commander::StartSweep(Pose from, Pose to, double speed_deg_s, std::int64_t now_ns) {
    // Refuse the whole sweep up front when its far end is out of limits.
    const Pose saved_target = target_;
    const std::optional<Pose> saved_pose = last_pose_;
    last_pose_ = from;
    CommandOutcome leg = Build(to, speed_deg_s, now_ns);
    last_pose_ = saved_pose;
    target_ = saved_target;
    if (!leg.accepted)
        return leg;
    CommandOutcome out = Build(from, cfg_.travel_speed_deg_s, now_ns);
    if (!out.accepted)
        return out;
    sweep_to_ = to;
    sweep_speed_ = speed_deg_s;
    phase_ = CommandPhase::kToSweepStart;
    return out;
}

void Commander::Tick(std::int64_t now_ns) {
    if (busy() && now_ns > deadline_ns_)
        phase_ = CommandPhase::kTimedOut;
}

std::optional<PtCommand> Commander::OnSample(const PtSample& s) {
    last_pose_ = Pose{s.pan_rad * kRadToDeg, s.tilt_rad * kRadToDeg};
    if (!busy())
        return std::nullopt;
    Tick(s.t_ns);
    if (!busy())
        return std::nullopt;
    const bool close =
        std::fabs(PanError(last_pose_->pan_deg)) <= cfg_.position_tolerance_deg &&
        std::fabs(last_pose_->tilt_deg - target_.tilt_deg) <= cfg_.position_tolerance_deg;
    const bool bit = cfg_.use_in_position_bit && map_.spec(Signal::kInPosition).enabled &&
                     (s.flags & kFlagInPosition) != 0 &&
                     s.t_ns - issued_ns_ >= cfg_.in_position_holdoff_ns;
    if (!close && !bit)
        return std::nullopt;
    if (phase_ == CommandPhase::kToSweepStart) {
        CommandOutcome leg = Build(sweep_to_, sweep_speed_, s.t_ns);
        if (!leg.accepted) {  // checked in StartSweep; the pose it was checked from may differ
            phase_ = CommandPhase::kDone;
            return std::nullopt;
        }
        phase_ = CommandPhase::kSweeping;
        return leg.command;
    }
    phase_ = CommandPhase::kDone;
    return PtCommand{next_id_++, {}, false};  // clears the poller's motion expectation
}

}  // namespace hatch::pt
