// PT commander: move to a pose, run a sweep (from, to, speed), detect when it is done
// (in-position bit, angle within tolerance, or timeout). It builds the FC16 writes; the poller
// sends them between polls. No I/O: feed it samples, it returns commands.
#pragma once

#include <cstdint>
#include <optional>
#include <string>

#include "hatch/pt/angle_track.hpp"
#include "hatch/pt/poller.hpp"
#include "hatch/pt/register_map.hpp"

namespace hatch::pt {

struct CommanderConfig {
    double clamp_tolerance_deg = 0.5;     ///< a target this far outside its limits is clamped
    double position_tolerance_deg = 0.1;  ///< "reached" when both axes are this close
    bool use_in_position_bit = true;
    /// The in-position bit counts only from this long after the command (the device may still
    /// show the previous move's bit).
    std::int64_t in_position_holdoff_ns = 200'000'000;
    double travel_speed_deg_s = 20.0;  ///< moving to a pose or to the sweep start
    double timeout_factor = 1.5;       ///< timeout = factor × expected duration + margin
    std::int64_t timeout_margin_ns = 3'000'000'000;
};

enum class CommandPhase : std::uint8_t {
    kIdle,
    kMoving,        ///< MoveTo in progress
    kToSweepStart,  ///< sweep: travelling to `from`
    kSweeping,      ///< sweep: travelling from `from` to `to` at the sweep speed
    kDone,
    kTimedOut,
};

struct Pose {
    double pan_deg = 0.0;
    double tilt_deg = 0.0;
};

struct CommandOutcome {
    bool accepted = false;
    std::string reason;  ///< why refused (names the signal and the limit)
    PtCommand command;   ///< to Poller::Submit when accepted
};

class Commander {
  public:
    /// @throw std::invalid_argument when the map has no pan_target/tilt_target, or on a bad
    /// config field.
    Commander(const RegisterMap& map, CommanderConfig config = {});

    CommandOutcome MoveTo(Pose target, double speed_deg_s, std::int64_t now_ns);
    /// Travel to `from` at travel speed, then to `to` at `speed_deg_s` (split between the axes
    /// so both arrive together).
    CommandOutcome StartSweep(Pose from, Pose to, double speed_deg_s, std::int64_t now_ns);
    void Cancel() { phase_ = CommandPhase::kIdle; }

    /// Done detection; returns the next leg's command when a sweep reaches its start.
    std::optional<PtCommand> OnSample(const PtSample& sample);
    /// Timeout check without a sample (a dead link must still end the command).
    void Tick(std::int64_t now_ns);

    CommandPhase phase() const { return phase_; }
    bool busy() const {
        return phase_ == CommandPhase::kMoving || phase_ == CommandPhase::kToSweepStart ||
               phase_ == CommandPhase::kSweeping;
    }
    Pose target() const { return target_; }

  private:
    CommandOutcome Build(Pose target, double speed_deg_s, std::int64_t now_ns);
    double PanError(double pan_deg) const;

    const RegisterMap& map_;
    CommanderConfig cfg_;
    CommandPhase phase_ = CommandPhase::kIdle;
    Pose target_;
    Pose sweep_to_;
    double sweep_speed_ = 0.0;
    std::optional<Pose> last_pose_;
    std::int64_t issued_ns_ = 0;
    std::int64_t deadline_ns_ = 0;
    std::uint64_t next_id_ = 1;
};

}  // namespace hatch::pt
