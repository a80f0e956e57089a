// The simulator's scene: one config struct per part of the world, defaults on every field, units
// in the names ("Scene"). Frames and angles follow docs/frames.md: P has z down,
// so every depth is a positive distance below the PT. Degrees only here and in YAML/JSON; the
// physics works in radians.
#pragma once

#include <array>
#include <cstdint>
#include <numbers>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "hatch/enum_table.hpp"

namespace hatch::sim {

inline constexpr double kRadToDeg = 180.0 / std::numbers::pi;
inline constexpr double kDegToRad = std::numbers::pi / 180.0;
inline constexpr int kEncoderCounts =
    10400;  ///< encoder counts per revolution (docs/m8-wire.md "Geometry")

/// The hatch: the opening the crane must clear, in its own frame H (origin at the centre of the
/// opening, x along the length). H is P rotated by `yaw_deg` about z and shifted by the centre.
struct HatchConfig {
    double length_m = 23.75;                ///< inner opening along H x (≈ P x)
    double width_m = 15.3;                  ///< inner opening along H y (≈ P y)
    Eigen::Vector2d centre_xy_m{4.0, 2.0};  ///< centre of the opening in P, cycle 0
    double yaw_deg = 0.0;                   ///< about P z (x towards y), |yaw| ≤ 5
    double depth_m = 28.0;                  ///< h_e: coaming top below the PT
    double wall_thickness_m = 0.2;          ///< plate thickness = width of the top face
    double wall_depth_m = 12.0;             ///< how far the plates reach below h_e
    double deck_depth_m = 29.5;             ///< deck around the coaming (only used with a gap)
    double floor_depth_m = 45.0;            ///< hold floor (and ground inside the gap)
};

/// The outer surface around the hatch (deck or ground), the paper's h_o (§4.1).
struct SurroundConfig {
    double depth_m = 29.5;  ///< h_o, deeper (scenarios 1, 2) or shallower (3, 4) than h_e
    double gap_m = 0.0;     ///< from the coaming's outer face to where the outer surface begins
    /// How much deeper the outer surface lies per metre along H x and y from the hatch centre (a
    /// quay's drainage: 0.01 is 1 %); depth_m is its depth below the centre. Level by default.
    Eigen::Vector2d depth_slope_xy{0.0, 0.0};
};

/// A conical pile at the angle of repose; its centre is in H (it moves with the hatch).
struct PileConfig {
    Eigen::Vector2d centre_xy_m{0.0, 0.0};
    double peak_depth_m = 26.0;  ///< depth of the apex below the PT
    double repose_deg = 35.0;    ///< slope of the flanks
};

/// A grab crater: a paraboloid bowl pressed into the cargo, centre in H.
struct CraterConfig {
    Eigen::Vector2d centre_xy_m{0.0, 0.0};
    double radius_m = 2.0;
    double depth_m = 1.0;  ///< how much deeper the bowl's centre is than the surface around it
};

/// Cargo as a height field inside the opening: a level, piles on it, craters in it. It may rise
/// above h_e against a wall (the paper's 'OL', §6.5 Table 1); it never sinks below the floor.
struct CargoConfig {
    double level_depth_m = 40.0;  ///< depth of the flat cargo surface
    double cell_m = 0.1;          ///< height-field node spacing (surface is piecewise linear)
    std::vector<PileConfig> piles;
    std::vector<CraterConfig> craters;
};

enum class ClockSource { kGps, kFreeRunning };
inline constexpr auto kClockSourceNames = std::to_array<EnumName<ClockSource>>(
    {{ClockSource::kGps, "gps"}, {ClockSource::kFreeRunning, "free_running"}});

/// The Quanergy M8 (docs/m8-wire.md "Geometry", "Timing").
struct SensorConfig {
    /// Beam elevations, laser 0 (lowest) to 7: the vendor radians of docs/m8-wire.md "Geometry".
    std::array<double, 8> vertical_angles_deg = {-0.318505 * kRadToDeg,
                                                 -0.2692 * kRadToDeg,
                                                 -0.218009 * kRadToDeg,
                                                 -0.165195 * kRadToDeg,
                                                 -0.111003 * kRadToDeg,
                                                 -0.0557982 * kRadToDeg,
                                                 0.0,
                                                 0.0557982 * kRadToDeg};
    double firing_rate_hz = 53828.0;   ///< independent of the spin rate (docs/m8-wire.md)
    double spin_rate_hz = 20.0;        ///< the paper's frame rate f (§6.1)
    int start_position = 0;            ///< encoder count at sim time 0
    int packet_type = 0x00;            ///< 0x00 (3 returns) or 0x04 (one return), for the encoder
    int body_version = 5;              ///< type-00 body API version, for the encoder
    int return_id = 0;                 ///< which return a type-04 stream carries
    double range_noise_m = 0.02;       ///< σ of the Gaussian range error, along the beam
    double dropout_probability = 0.0;  ///< a surface echo that is lost
    double dust_probability = 0.0;     ///< a near weak echo in front of the surface
    Eigen::Vector2d dust_range_m{1.0, 8.0};  ///< dust echo distance, uniform in [min, max]
    int dust_intensity = 8;                  ///< intensity of a dust echo (weak)
    double min_range_m = 0.5;                ///< echoes nearer than this are not reported
    double max_range_m = 150.0;              ///< no echo beyond this: distance 0
    ClockSource clock = ClockSource::kGps;
    double uptime_at_start_s = 3600.0;  ///< free-running clock: sensor uptime at sim time 0
    double drift_ppm = 0.0;             ///< free-running clock rate error
};

enum class ScanPattern { kSwipe, kCircular };
inline constexpr auto kScanPatternNames = std::to_array<EnumName<ScanPattern>>(
    {{ScanPattern::kSwipe, "swipe"}, {ScanPattern::kCircular, "circular"}});

/// Where within a Modbus exchange the PT reads the angle it reports: when the request arrives,
/// halfway, or as it sends the reply. hatchd stamps a sample at the exchange's midpoint
/// (docs/frames.md "Time"), so anything but the midpoint shifts the apparent latency by ±delay/2.
enum class SamplePoint { kRequest, kMidpoint, kReply };
inline constexpr auto kSamplePointNames = std::to_array<EnumName<SamplePoint>>({
    {SamplePoint::kRequest, "request"},
    {SamplePoint::kMidpoint, "midpoint"},
    {SamplePoint::kReply, "reply"},
});

/// The pan-tilt unit and its scripted sweep (paper §6.1; the chain of docs/frames.md).
struct PtConfig {
    Eigen::Vector3d mount_xyz_m = Eigen::Vector3d::Zero();         ///< t_TL
    Eigen::Vector3d mount_rpy_deg{0.0, 90.0, 0.0};                 ///< R_TL, the swipe mount
    Eigen::Vector3d tilt_axis_offset_m = Eigen::Vector3d::Zero();  ///< t_BT
    ScanPattern pattern = ScanPattern::kSwipe;  ///< swipe sweeps tilt, circular sweeps pan
    double sweep_from_deg = -40.0;
    double sweep_to_deg = 40.0;
    double speed_deg_s = 8.0;          ///< sweep speed (paper: 8 deg/s tilt)
    double return_speed_deg_s = 20.0;  ///< back to `sweep_from_deg` between scans
    /// Odd cycles sweep to→from at `speed_deg_s`, with no return leg between scans: forward and
    /// backward sweeps alternate, which is what PT latency calibration needs (paper §6.5).
    bool bidirectional = false;
    double accel_deg_s2 = 0.0;   ///< ramp up and down at this rate; 0 = instant speed
    double fixed_deg = 0.0;      ///< the other axis: pan in swipe, tilt in circular
    double poll_rate_hz = 50.0;  ///< reported samples per second
    double latency_s = 0.02;     ///< a reported angle was true this long before its time
    /// Each reply comes this long after its request, uniform in [min, max], from the seed.
    Eigen::Vector2d reply_delay_ms{0.4, 0.4};
    SamplePoint sample_point = SamplePoint::kMidpoint;
};

/// What the capture loses on the capturing host (tcpdump's "dropped by kernel"), not what the
/// network loses: a lost TCP segment is absent from the file while the host received and
/// acknowledged it, so the sequence numbers jump. Probabilities per M8 segment, datagram or IPv4
/// fragment, drawn from the scene's seed. UDP datagram loss also applies to --live.
struct CaptureLossConfig {
    double tcp_segment_loss_probability = 0.0;   ///< M8 TCP data segments (--out, TCP)
    double udp_datagram_loss_probability = 0.0;  ///< whole M8 datagrams (--out --udp, --live UDP)
    double ip_fragment_loss_probability = 0.0;   ///< single fragments of M8 datagrams (--out --udp)
};

/// Errors in the hatchd.yaml hatch-sim writes (never in the physics): a commissioning engineer's
/// measured PT latency and mount that are slightly off the truth.
struct ConfigErrorConfig {
    double pt_latency_ms = 0.0;                               ///< added to pt.latency_ms
    Eigen::Vector3d mount_rpy_deg = Eigen::Vector3d::Zero();  ///< added to lidar.mount.rpy_deg
};

/// How the hatch moves relative to P between cycles (paper §6.4), never during a scan.
struct MotionConfig {
    int step_at_cycle = -1;  ///< first cycle after the step; -1 none
    Eigen::Vector2d step_xy_m = Eigen::Vector2d::Zero();
    Eigen::Vector2d drift_xy_m_per_cycle = Eigen::Vector2d::Zero();
};

/// The crane's grab, hanging in view around each scan start ("Cycles": the crane period
/// between scans, a grab that occludes part of the view). A box fixed in P.
struct GrabConfig {
    bool enabled = false;
    Eigen::Vector3d size_m{3.0, 3.0, 2.5};  ///< extent along P x, y, z
    Eigen::Vector2d centre_xy_m{0.0, 0.0};  ///< in P
    double bottom_depth_m = 20.0;           ///< depth of its lowest face
    double visible_from_s = -5.0;           ///< relative to each scan start
    double visible_to_s = 1.0;              ///< relative to each scan start
};

struct CyclesConfig {
    int count = 1;
    double period_s = 30.0;   ///< crane cycle T: scan start to next scan start
    double lead_in_s = 0.5;   ///< streaming before the first scan
    double lead_out_s = 0.5;  ///< streaming after the last scan
    MotionConfig motion;
    GrabConfig grab;
};

struct Scene {
    std::string name = "scene";
    std::uint64_t seed = 1;       ///< same scene + seed → identical output
    double start_unix_s = 1.7e9;  ///< host (capture) clock at sim time 0
    HatchConfig hatch;
    SurroundConfig surround;
    CargoConfig cargo;
    SensorConfig sensor;
    PtConfig pt;
    CyclesConfig cycles;
    CaptureLossConfig capture;
    ConfigErrorConfig config_error;
};

/// Cross-field and range checks. Throws std::invalid_argument naming the field.
void Validate(const Scene& scene);

/// Parses scene YAML (config/scenes/README.md). Unknown keys, wrong types and out-of-range values
/// throw std::invalid_argument naming the key and its line; the result is Validate()d.
Scene ParseSceneYaml(const std::string& text, const std::string& source_name = "scene");

/// Reads and parses a scene file. Throws std::runtime_error when it cannot be read.
Scene LoadSceneFile(const std::string& path);

/// A PT move over distance_deg (≥ 0) at speed_deg_s, ramped at accel_deg_s2 (0: no ramp):
/// trapezoidal, or triangular when the move is too short to reach full speed.
double MoveDurationS(double distance_deg, double speed_deg_s, double accel_deg_s2);
/// How far that move has come after t_s (clamped to [0, distance_deg]).
double MoveProgressDeg(double distance_deg, double speed_deg_s, double accel_deg_s2, double t_s);

/// Duration of one sweep, seconds.
double SweepDurationS(const PtConfig& pt);
/// Duration of the move back to the sweep's start, seconds (0 when bidirectional: no return).
double ReturnDurationS(const PtConfig& pt);
/// The sign of the scan-axis angle change during cycle i's sweep: +1 when the angle grows.
/// A bidirectional PT reverses every odd cycle.
int SweepDirection(const PtConfig& pt, int cycle);

}  // namespace hatch::sim
