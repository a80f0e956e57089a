// `hatchd calibrate --mount` (calibrate_mount.hpp) on hatch-sim captures whose true mount is
// known: the scene's physics uses the swipe mount [0, 90, 0], and `config_error.mount_rpy_deg` puts
// a wrong one into the hatchd.yaml it writes. The ground around the rail car is level, so the
// calibration must give the true mount back, and the corners replayed with it must be nearer the
// truth than with the config's.
#include "calibrate_mount.hpp"

#include "config.hpp"
#include "hatch/sim/output.hpp"
#include "hatch/sim/scene.hpp"
#include "replay.hpp"
#include "test_dir.hpp"
#include "truth_match.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <numbers>
#include <stdexcept>

namespace hatch::daemon {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

sim::Scene Scene(const std::string& file) {
    return sim::LoadSceneFile(std::string(HATCH_SCENES_DIR) + "/" + file);
}

// The angle between the calibrated mount and the scene's true one, degrees.
double AngleToTruth(const MountFitResult& fit, const sim::Scene& scene) {
    const Eigen::Matrix3d R_true =
        PtMount::FromXyzRpy(scene.pt.mount_xyz_m, scene.pt.mount_rpy_deg).R_TL;
    return Eigen::AngleAxisd(fit.R_TL.transpose() * R_true).angle() / kDeg;
}

// The largest corner error of the scan's cycles against truth.json.
double WorstCornerError(const DaemonConfig& config,
                        const std::string& capture,
                        const nlohmann::json& truth) {
    std::vector<nlohmann::json> cycles;
    (void)Replay(config, {capture}, {}, [&](const nlohmann::json& j) { cycles.push_back(j); });
    EXPECT_EQ(cycles.size(), truth["cycles"].size());
    double worst = 0.0;
    for (std::size_t i = 0; i < cycles.size() && i < truth["cycles"].size(); ++i) {
        EXPECT_TRUE(cycles[i]["found"].get<bool>()) << "cycle " << i;
        worst = std::max(worst, test::WorstCornerError(cycles[i], truth["cycles"][i]["corners_p"]));
    }
    return worst;
}

// The head 0.25° off about the tilt axis and 0.3° about T's z (roll +0.15, yaw −0.15 at pitch 90),
// on the empty rail car with ground 10.5 m down: the config's corners are 0.02–0.05 m off; the
// calibrated ones must be within the estimator's own few millimetres.
TEST(CalibrateMount, GivesTheTrueMountBackFromTheGroundAroundARailCar) {
    const hatch::test::TestDir dir("hatchd_calibrate_mount_");
    sim::Scene scene = Scene("railcar-s1-empty.yaml");
    scene.cycles.count = 1;
    scene.config_error.mount_rpy_deg = {0.15, 0.25, -0.15};
    (void)sim::WriteSimulation(scene, dir.dir, {});
    const std::string capture = dir.File("capture.pcapng");
    const DaemonConfig config = LoadConfig(dir.File("hatchd.yaml"));
    ASSERT_NEAR(config.lidar.mount_rpy_deg.y(), 90.25, 1e-9);

    const MountCalibrationResult r = CalibrateMount(config, {capture});
    ASSERT_TRUE(r.fit.ok) << r.fit.reason;
    EXPECT_EQ(r.cycles, 1U);
    EXPECT_NEAR(r.fit.depth_m, scene.surround.depth_m, 0.02);
    // The correction is the error undone: −0.25° about the tilt axis, −0.3° about T's z.
    EXPECT_NEAR(r.fit.delta_rad.y() / kDeg, -0.25, 0.01);
    ASSERT_TRUE(r.fit.z_fitted);
    EXPECT_NEAR(r.fit.delta_rad.z() / kDeg, 0.3, 0.02);
    EXPECT_LT(AngleToTruth(r.fit, scene), 0.02);
    EXPECT_LT(r.fit.rms_after_m, 0.5 * r.fit.rms_before_m);
    EXPECT_NEAR(r.corner_shift_at_depth_m, 0.25 * kDeg * scene.surround.depth_m, 0.005);

    std::ifstream in(dir.File("truth.json"));
    const nlohmann::json truth = nlohmann::json::parse(in);
    const double before = WorstCornerError(config, capture, truth);
    DaemonConfig calibrated = config;
    calibrated.lidar.mount_rpy_deg = r.fit.rpy_deg;
    const double after = WorstCornerError(calibrated, capture, truth);
    std::printf("worst corner error: %.4f m with the config's mount, %.4f m calibrated\n", before,
                after);
    EXPECT_GT(before, 0.02);
    EXPECT_LT(after, 0.015);
}

// A one-way sweep cannot tell a PT latency error from a tilt offset (both turn every scan line by
// ω·ΔL about the tilt axis); a sweep both ways can, because the latency's part changes sign with
// the direction. Here the config's latency is 40 ms wrong (0.6° of tilt at 15°/s), and the
// estimate of the mount is still within 0.01° of the truth.
TEST(CalibrateMount, SweepsBothWaysCancelAWrongLatency) {
    const hatch::test::TestDir dir("hatchd_calibrate_mount_");
    sim::Scene scene = Scene("railcar-latency.yaml");
    ASSERT_TRUE(scene.pt.bidirectional);
    scene.config_error.mount_rpy_deg = {0.0, 0.25, 0.0};
    scene.config_error.pt_latency_ms = -scene.pt.latency_s * 1e3;
    (void)sim::WriteSimulation(scene, dir.dir, {});
    const DaemonConfig config = LoadConfig(dir.File("hatchd.yaml"));
    ASSERT_EQ(config.pt.track.latency_ns, 0);
    const MountCalibrationResult r = CalibrateMount(config, {dir.File("capture.pcapng")});
    ASSERT_TRUE(r.fit.ok) << r.fit.reason;
    EXPECT_EQ(r.cycles, 4U);
    EXPECT_NEAR(r.fit.delta_rad.y() / kDeg, -0.25, 0.01);
    EXPECT_LT(AngleToTruth(r.fit, scene), 0.02);
}

// The reversal on hatch-sim's ground: two captures of ground that drains 1 % along x and 0.5 %
// against y (0.57° and 0.29°, more than the head's error), one from pan 0° and one from pan 180°,
// fitted with the surface's slope free: the slope and the true mount come back. Taken for level
// from one pan, the slope goes into the mount.
TEST(CalibrateMount, TwoPansFitTheSlopeAndTheMount) {
    const hatch::test::TestDir dir("hatchd_calibrate_mount_");
    sim::Scene scene = Scene("railcar-s1-empty.yaml");
    scene.cycles.count = 1;
    scene.config_error.mount_rpy_deg = {0.0, 0.25, 0.0};
    scene.surround.depth_slope_xy = {0.01, -0.005};
    (void)sim::WriteSimulation(scene, dir.dir / "pan0", {});
    scene.pt.fixed_deg = 180.0;
    (void)sim::WriteSimulation(scene, dir.dir / "pan180", {});
    const DaemonConfig config = LoadConfig(dir.File("pan0/hatchd.yaml"));
    MountCalibrateOptions options;
    options.fit.fit_slope = true;
    const std::vector<std::string> both = {dir.File("pan0/capture.pcapng"),
                                           dir.File("pan180/capture.pcapng")};
    const MountCalibrationResult r = CalibrateMount(config, both, options);
    ASSERT_TRUE(r.fit.ok) << r.fit.reason;
    EXPECT_EQ(r.cycles, 2U);
    EXPECT_TRUE(r.fit.slope_fitted);
    EXPECT_NEAR(r.fit.slope.x(), 0.01, 2e-4);
    EXPECT_NEAR(r.fit.slope.y(), -0.005, 2e-4);
    EXPECT_LT(AngleToTruth(r.fit, scene), 0.02);
    const MountCalibrationResult level = CalibrateMount(config, {both[0]});
    ASSERT_TRUE(level.fit.ok) << level.fit.reason;
    EXPECT_GT(AngleToTruth(level.fit, scene), 0.4) << "the slope, 0.64°, taken for the head's";
    // From one pan the slope and the tilt are one unknown: no estimate, and the reason says what
    // to do.
    const MountCalibrationResult one =
        CalibrateMount(config, {dir.File("pan0/capture.pcapng")}, options);
    EXPECT_FALSE(one.fit.ok);
    EXPECT_NE(one.fit.reason.find("180"), std::string::npos) << one.fit.reason;
}

// No surface where the user says the reference is: no estimate, the reason says how many points
// were there, and the command exits 2.
TEST(CalibrateMount, NoSurfaceInTheDepthRangeGivesNoEstimate) {
    const hatch::test::TestDir dir("hatchd_calibrate_mount_");
    sim::Scene scene = Scene("railcar-s1-empty.yaml");
    scene.cycles.count = 1;
    (void)sim::WriteSimulation(scene, dir.dir, {});
    MountCalibrateOptions options;
    options.fit.min_depth_m = 40.0;
    options.fit.max_depth_m = 60.0;
    const MountCalibrationResult r =
        CalibrateMount(LoadConfig(dir.File("hatchd.yaml")), {dir.File("capture.pcapng")}, options);
    EXPECT_FALSE(r.fit.ok);
    EXPECT_NE(r.fit.reason.find("points in the depth range"), std::string::npos) << r.fit.reason;
    EXPECT_GT(r.fit.points, 0U);
    const nlohmann::json j = MountCalibrationToJson(r);
    EXPECT_EQ(j["type"], "mount_calibration");
    EXPECT_FALSE(j["ok"].get<bool>());
    EXPECT_EQ(j["reason"], r.fit.reason);
    EXPECT_EQ(
        RunCalibrateMountCommand(dir.File("hatchd.yaml"), {dir.File("capture.pcapng")}, options),
        2);
}

TEST(CalibrateMount, OptionsAreValidated) {
    MountCalibrateOptions o;
    o.firing_stride = 0;
    EXPECT_THROW(o.Validate(), std::invalid_argument);
    o = {};
    o.max_samples = 10;
    EXPECT_THROW(o.Validate(), std::invalid_argument);
    o = {};
    o.fit.bin_m = -1.0;
    EXPECT_THROW(o.Validate(), std::invalid_argument);
    EXPECT_NO_THROW(MountCalibrateOptions{}.Validate());
}

}  // namespace
}  // namespace hatch::daemon
