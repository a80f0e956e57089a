// PT latency self-calibration (calibrate.hpp) against hatch-sim captures whose true
// latency is known: a bidirectional rail car with 40 ms, calibrated from a config that says 0;
// the same with a PT that replies 2–5 ms after each request and reads its angle at the reply or
// at the request (the estimate is relative to hatchd's midpoint stamp); a short
// ship whose edges jump across the cell within a millisecond of the truth (the polish); a
// one-direction capture, which cannot be calibrated; and the option checks.
#include "calibrate.hpp"

#include "config.hpp"
#include "hatch/sim/capture_sink.hpp"
#include "hatch/sim/output.hpp"
#include "hatch/sim/scene.hpp"
#include "replay.hpp"
#include "test_dir.hpp"
#include "truth_match.hpp"

#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>

namespace hatch::daemon {
namespace {

namespace fs = std::filesystem;

fs::path TempDir(const std::string& tag) {
    return fs::temp_directory_path() /
           ("hatchd_calibrate_" + std::to_string(::getpid()) + "_" + tag);
}

sim::Scene RailCarLatency() {
    return sim::LoadSceneFile(std::string(HATCH_SCENES_DIR) + "/railcar-latency.yaml");
}

/// The latency the calibration must find: hatch-sim's capture has every M8 packet leave the
/// sensor m8_delay_ns after its stamp, and hatchd maps sensor time to host time by the packets'
/// receive times (m8 ClockEstimator), so on hatchd's clock the firings are that much late and
/// the latency that puts the walls right is the PT's less that delay (40 − 0.5 ms here).
double EffectiveLatencyMs(const sim::Scene& scene) {
    return scene.pt.latency_s * 1e3 -
           static_cast<double>(sim::CaptureSinkConfig{}.m8_delay_ns) * 1e-6;
}

/// hatch-sim's PT (pt.sample_point) reads its angle at the request, halfway or at the reply, and
/// hatchd stamps the sample at the midpoint of request and response (docs/frames.md "Time"): the
/// angle was true at read − L = stamp − (L + offset), offset = +d/2 when the PT reads as the
/// request arrives (the stamp is d/2 after the read), −d/2 when it reads as it replies. With
/// delays uniform in [2, 5] ms the mean d is 3.5 ms.
constexpr double kReplyDelayMinMs = 2.0;
constexpr double kReplyDelayMaxMs = 5.0;
constexpr double kMeanReplyDelayMs = 0.5 * (kReplyDelayMinMs + kReplyDelayMaxMs);

double StampOffsetMs(sim::SamplePoint point) {
    switch (point) {
        case sim::SamplePoint::kRequest:
            return 0.5 * kMeanReplyDelayMs;
        case sim::SamplePoint::kReply:
            return -0.5 * kMeanReplyDelayMs;
        case sim::SamplePoint::kMidpoint:
            break;
    }
    return 0.0;
}

sim::Scene RailCarReplyDelay(sim::SamplePoint point) {
    sim::Scene scene = RailCarLatency();
    scene.pt.reply_delay_ms = {kReplyDelayMinMs, kReplyDelayMaxMs};
    scene.pt.sample_point = point;
    return scene;
}

/// Simulates `scene` into `dir` and returns its hatchd.yaml with the PT latency set to
/// `config_latency_ms` (hatch-sim writes the true one).
DaemonConfig Simulate(const sim::Scene& scene, const fs::path& dir, double config_latency_ms) {
    (void)sim::WriteSimulation(scene, dir, {});
    DaemonConfig config = LoadConfig((dir / "hatchd.yaml").string());
    config.pt.track.latency_ns = static_cast<int64_t>(std::llround(config_latency_ms * 1e6));
    return config;
}

class CalibrateBidirectional : public ::testing::Test {
  protected:
    static void SetUpTestSuite() {
        dir_ = new fs::path(TempDir("bidirectional"));
        scene_ = new sim::Scene(RailCarLatency());
        config_ = new DaemonConfig(Simulate(*scene_, *dir_, 0.0));
    }
    static void TearDownTestSuite() {
        fs::remove_all(*dir_);
        delete config_;
        delete scene_;
        delete dir_;
    }
    static std::vector<std::string> Files() { return {(*dir_ / "capture.pcapng").string()}; }

    static fs::path* dir_;
    static sim::Scene* scene_;
    static DaemonConfig* config_;
};
fs::path* CalibrateBidirectional::dir_ = nullptr;
sim::Scene* CalibrateBidirectional::scene_ = nullptr;
DaemonConfig* CalibrateBidirectional::config_ = nullptr;

TEST_F(CalibrateBidirectional, RecoversTheSimulatedLatencyFromAWrongStart) {
    const double truth_ms = scene_->pt.latency_s * 1e3;
    ASSERT_DOUBLE_EQ(truth_ms, 40.0);
    std::vector<std::string> progress;
    CalibrateOptions options;
    options.progress = [&](const std::string& line) { progress.push_back(line); };
    const CalibrationResult r = CalibrateLatency(*config_, Files(), options);
    ASSERT_TRUE(r.ok) << r.reason;
    std::printf("estimate %.2f ± %.2f ms (scatter %.2f, fit %.2f), %zu pairs, %.1f s\n",
                r.latency_ms, r.sigma_ms, r.sigma_scatter_ms, r.sigma_fit_ms, r.pairs_used,
                r.elapsed_s);
    EXPECT_EQ(r.start_latency_ms, 0.0);
    EXPECT_EQ(r.measure, "x_m");
    EXPECT_EQ(r.cycles, 4U);
    EXPECT_EQ(r.forward_cycles, 2U);
    EXPECT_EQ(r.backward_cycles, 2U);
    EXPECT_GE(r.pairs_used, 2U);
    EXPECT_GT(r.sigma_ms, 0.0);
    EXPECT_LT(std::abs(r.latency_ms - truth_ms), 5.0);
    EXPECT_LT(std::abs(r.latency_ms - EffectiveLatencyMs(*scene_)), 3.0 * r.sigma_ms);
    // A lagging track at 0 ms puts forward scans behind backward ones along x (the footprint
    // moves +x on a forward tilt sweep, docs/frames.md): the shift at the start is well negative,
    // and at the estimate it is gone to within the scatter.
    EXPECT_LT(r.shift_at_start, -0.05);
    EXPECT_GT(r.slope_per_ms, 0.0);  // more latency, less lag
    EXPECT_LT(std::abs(r.residual_shift), 0.2 * std::abs(r.shift_at_start));
    EXPECT_EQ(r.residual_pairs, r.pairs_used);
    EXPECT_EQ(r.cycles_found_at_estimate, 4U);
    // Start, probe, the fine window (some may coincide), the verification.
    EXPECT_GE(r.trials.size(), 5U);
    EXPECT_EQ(progress.size(), r.trials.size());
    EXPECT_EQ(r.trials.front().latency_ms, 0.0);
    EXPECT_EQ(r.trials[1].latency_ms, 40.0);

    const nlohmann::json j = CalibrationToJson(r);
    EXPECT_EQ(j["type"], "calibration");
    EXPECT_TRUE(j["ok"]);
    EXPECT_DOUBLE_EQ(j["latency_ms"].get<double>(), r.latency_ms);
    EXPECT_DOUBLE_EQ(j["sigma_ms"].get<double>(), r.sigma_ms);
    EXPECT_EQ(j["trials"].size(), r.trials.size());
    EXPECT_EQ(j["pairs"].size(), r.pairs.size());
    EXPECT_FALSE(j.contains("reason"));
}

TEST(Calibrate, ADriftingHatchFromAboveLandsOnTheSameLatency) {
    // The car creeps 4 cm along the sweep every cycle: pairs whose forward scan came first
    // and the others differ by 2·4 cm, about ±9 ms of latency; the estimate is the mean of the
    // two groups, so the drift cancels, and it shows as the alternation. The start is above the
    // truth, with the probe below it (it would leave the allowed range otherwise).
    sim::Scene scene = RailCarLatency();
    scene.cycles.motion.drift_xy_m_per_cycle = {0.04, 0.0};
    const hatch::test::TestDir tmp("hatchd_calibrate_drift_");
    const fs::path& dir = tmp.dir;
    const DaemonConfig config = Simulate(scene, dir, 90.0);
    CalibrateOptions options;
    options.max_latency_ms = 100.0;
    options.fine_steps = 1;  // fewer trials: precision is the other test's business
    options.verify = false;
    const CalibrationResult r =
        CalibrateLatency(config, {(dir / "capture.pcapng").string()}, options);
    ASSERT_TRUE(r.ok) << r.reason;
    std::printf(
        "drifting: estimate %.2f ± %.2f ms (scatter %.2f, fit %.2f), alternation %.2f ms, "
        "%zu pairs\n",
        r.latency_ms, r.sigma_ms, r.sigma_scatter_ms, r.sigma_fit_ms, r.alternation_ms,
        r.pairs_used);
    EXPECT_EQ(r.start_latency_ms, 90.0);
    EXPECT_EQ(r.trials[1].latency_ms, 50.0);
    EXPECT_GT(r.shift_at_start, 0.05);
    EXPECT_EQ(r.pairs_used, 3U);  // none taken for an outlier
    EXPECT_EQ(r.pairs_rejected, 0U);
    ASSERT_EQ(r.pairs.size(), 3U);
    EXPECT_TRUE(r.pairs[0].forward_first);
    EXPECT_FALSE(r.pairs[1].forward_first);
    // Forward first, the car has moved +x by the backward scan: the pair's shift is smaller, so
    // its zero crossing lies at a higher latency (the slope is positive).
    EXPECT_GT(r.alternation_ms, 4.0);
    EXPECT_LT(std::abs(r.latency_ms - 40.0), 5.0);
    // With three pairs the scatter has one degree of freedom left: σ is not to be trusted to
    // 3σ here, so the bound is absolute (a plain mean of the pairs would be 3 ms off).
    EXPECT_LT(std::abs(r.latency_ms - EffectiveLatencyMs(scene)), 1.5);
}

/// Mean and largest corner error of every found cycle against truth.json (corners matched by
/// their edge names); `found` counts the cycles found.
struct CornerErrors {
    double mean_m = 0.0, max_m = 0.0;
    std::size_t found = 0, corners = 0;
};
CornerErrors CornerErrorsOf(const DaemonConfig& config,
                            const std::string& capture,
                            const nlohmann::json& truth) {
    std::vector<nlohmann::json> cycles;
    (void)Replay(config, {capture}, {}, [&](const nlohmann::json& j) { cycles.push_back(j); });
    CornerErrors e;
    for (std::size_t i = 0; i < cycles.size() && i < truth["cycles"].size(); ++i) {
        const nlohmann::json& c = cycles[i];
        if (!c["found"].get<bool>()) {
            continue;
        }
        ++e.found;
        for (const test::TruthCornerError& t :
             test::CornerErrors(c, truth["cycles"][i]["corners_p"])) {
            if (std::isfinite(t.error_m)) {
                e.mean_m += t.error_m;
                e.max_m = std::max(e.max_m, t.error_m);
                ++e.corners;
            }
        }
    }
    e.mean_m /= static_cast<double>(std::max<std::size_t>(e.corners, 1));
    return e;
}

TEST(Calibrate, AReplyTimedPtIsCalibratedForTheMidpointStamp) {
    // The PT reads its angle as it sends the reply, 2–5 ms after the request: hatchd's midpoint
    // stamps are half the delay early, so the latency that puts the walls right on them is the
    // PT's own less 1.75 ms (and less the M8's 0.5 ms delivery delay). The command says so, and
    // the round trips it saw bound where the PT's own latency lies.
    const sim::Scene scene = RailCarReplyDelay(sim::SamplePoint::kReply);
    const hatch::test::TestDir tmp("hatchd_calibrate_reply_");
    const fs::path& dir = tmp.dir;
    DaemonConfig config = Simulate(scene, dir, 0.0);
    const std::string capture = (dir / "capture.pcapng").string();
    CalibrateOptions options;
    options.start_latency_ms = 0.0;  // hatchd.yaml says the PT's own 40 ms
    options.progress = [](const std::string&) {};
    ::testing::internal::CaptureStdout();
    ::testing::internal::CaptureStderr();
    const int rc = RunCalibrateCommand((dir / "hatchd.yaml").string(), {capture}, options);
    const std::string out = ::testing::internal::GetCapturedStdout();
    const std::string err = ::testing::internal::GetCapturedStderr();
    ASSERT_EQ(rc, 0) << err;
    const nlohmann::json j = nlohmann::json::parse(out);
    const double estimate_ms = j["latency_ms"].get<double>();
    const double sigma_ms = j["sigma_ms"].get<double>();
    const double pt_ms = EffectiveLatencyMs(scene);  // the PT's own latency on hatchd's clock
    const double truth_ms = pt_ms + StampOffsetMs(scene.pt.sample_point);
    std::printf(
        "reply-timed: estimate %.2f ± %.2f ms (truth for the midpoint stamp %.2f, PT's own "
        "%.2f), round trip mean %.2f ms\n",
        estimate_ms, sigma_ms, truth_ms, pt_ms, j["round_trip_ms"]["mean"].get<double>());
    EXPECT_EQ(j["latency_reference"], "exchange_midpoint");
    EXPECT_LT(std::abs(estimate_ms - truth_ms), 3.0 * sigma_ms);
    EXPECT_LT(std::abs(estimate_ms - truth_ms), 0.5);
    // Not the PT's own latency: that is 1.75 ms (12σ) away.
    EXPECT_GT(pt_ms - estimate_ms, 1.0);

    // The round trips: every exchange of the 30 s capture at 50 Hz, uniform in [2, 5] ms.
    const nlohmann::json& rt = j["round_trip_ms"];
    EXPECT_GT(rt["exchanges"].get<std::size_t>(), 1400U);
    EXPECT_GE(rt["min"].get<double>(), kReplyDelayMinMs - 1e-6);
    EXPECT_LE(rt["max"].get<double>(), kReplyDelayMaxMs + 1e-6);
    EXPECT_NEAR(rt["mean"].get<double>(), kMeanReplyDelayMs, 0.1);
    EXPECT_NEAR(rt["median"].get<double>(), kMeanReplyDelayMs, 0.15);
    EXPECT_NEAR(rt["p05"].get<double>(), 2.15, 0.1);
    EXPECT_NEAR(rt["p95"].get<double>(), 4.85, 0.1);
    const double h_ms = j["sample_point_half_range_ms"].get<double>();
    EXPECT_DOUBLE_EQ(h_ms, 0.5 * rt["mean"].get<double>());
    // Read at the reply: the PT's own latency is the estimate plus half the round trip.
    EXPECT_LT(std::abs(j["latency_if_read_at_reply_ms"].get<double>() - pt_ms),
              3.0 * sigma_ms + 0.1);
    EXPECT_DOUBLE_EQ(j["latency_if_read_at_request_ms"].get<double>(), estimate_ms - h_ms);
    // The M8's delivery delay is in the estimate too (its clock fit places every firing that
    // late): with it added, the PT's datasheet latency itself.
    const double m8_delay_ms = static_cast<double>(sim::CaptureSinkConfig{}.m8_delay_ns) * 1e-6;
    EXPECT_NEAR(j["m8_clock_offset_ms"].get<double>(), m8_delay_ms, 0.01);
    EXPECT_LT(std::abs(j["latency_if_read_at_reply_ms"].get<double>() +
                       j["m8_clock_offset_ms"].get<double>() - scene.pt.latency_s * 1e3),
              3.0 * sigma_ms + 0.1);
    const double low_ms = j["datasheet_interval_ms"][0].get<double>();
    const double high_ms = j["datasheet_interval_ms"][1].get<double>();
    EXPECT_LT(low_ms, pt_ms);
    EXPECT_GT(high_ms, pt_ms);
    EXPECT_NEAR(high_ms - low_ms, 2.0 * (h_ms + 2.0 * sigma_ms), 1e-9);
    EXPECT_GT(j["datasheet_sigma_ms"].get<double>(), h_ms / std::sqrt(3.0) - 1e-9);
    EXPECT_NE(err.find("relative to the midpoint of each PT request and response"),
              std::string::npos)
        << err;
    EXPECT_NE(err.find("PT round trip (response − request) median"), std::string::npos) << err;

    // The corners: as good with the estimate as with the exact mean latency of the stamps, and
    // better than with the PT's own latency.
    std::ifstream in(dir / "truth.json");
    const nlohmann::json truth = nlohmann::json::parse(in);
    auto corners_at = [&](double latency_ms) {
        config.pt.track.latency_ns = static_cast<int64_t>(std::llround(latency_ms * 1e6));
        return CornerErrorsOf(config, capture, truth);
    };
    const CornerErrors at_estimate = corners_at(estimate_ms);
    const CornerErrors at_truth = corners_at(truth_ms);
    const CornerErrors at_pt = corners_at(pt_ms);
    std::printf(
        "corner mean / max: %.4f / %.4f m at the estimate, %.4f / %.4f at %.2f ms, "
        "%.4f / %.4f at %.2f ms\n",
        at_estimate.mean_m, at_estimate.max_m, at_truth.mean_m, at_truth.max_m, truth_ms,
        at_pt.mean_m, at_pt.max_m, pt_ms);
    EXPECT_EQ(at_estimate.found, 4U);
    EXPECT_LT(at_estimate.mean_m, at_truth.mean_m + 0.0005);
    EXPECT_LT(at_estimate.max_m, at_truth.max_m + 0.001);
    EXPECT_LT(at_estimate.mean_m, at_pt.mean_m);
}

TEST(Calibrate, APtReadingAtTheRequestShiftsTheEstimateTheOtherWay) {
    // The same PT reading as the request arrives: its stamps are half the delay late, and the
    // estimate lies 1.75 ms above its own latency.
    const sim::Scene scene = RailCarReplyDelay(sim::SamplePoint::kRequest);
    const hatch::test::TestDir tmp("hatchd_calibrate_request_");
    const fs::path& dir = tmp.dir;
    const DaemonConfig config = Simulate(scene, dir, 0.0);
    CalibrateOptions options;
    options.fine_steps = 1;  // fewer trials: precision is the reply test's business
    const CalibrationResult r =
        CalibrateLatency(config, {(dir / "capture.pcapng").string()}, options);
    ASSERT_TRUE(r.ok) << r.reason;
    const double pt_ms = EffectiveLatencyMs(scene);
    const double truth_ms = pt_ms + StampOffsetMs(scene.pt.sample_point);
    std::printf("request-timed: estimate %.2f ± %.2f ms (truth %.2f), read at the request %.2f\n",
                r.latency_ms, r.sigma_ms, truth_ms, r.latency_if_read_at_request_ms);
    EXPECT_LT(std::abs(r.latency_ms - truth_ms), 3.0 * r.sigma_ms);
    EXPECT_LT(std::abs(r.latency_ms - truth_ms), 0.5);
    EXPECT_GT(r.latency_ms - pt_ms, 1.0);
    EXPECT_NEAR(r.round_trip.mean_ms, kMeanReplyDelayMs, 0.1);
    EXPECT_LT(std::abs(r.latency_if_read_at_request_ms - pt_ms), 3.0 * r.sigma_ms + 0.1);
    EXPECT_LT(r.datasheet_low_ms, pt_ms);
    EXPECT_GT(r.datasheet_high_ms, pt_ms);
}

TEST(Calibrate, EdgesThatJumpAcrossTheCellArePolishedToTheirCrossing) {
    // The ship of ship-latency, two sweeps: at 28 m its x edges, aligned with the grid, move
    // from one cell to the next within a millisecond or two of the right latency, and the
    // forward-minus-backward shift is flat (±one cell) on either side. The fine trials' line
    // crosses zero 0.3–0.7 ms off the jump (docs/beyond-paper.md); the polish finds the jump.
    sim::Scene scene = sim::LoadSceneFile(std::string(HATCH_SCENES_DIR) + "/ship-latency.yaml");
    scene.pt.sweep_from_deg = -20.0;  // both x edges (−15.5° and 29.7°) and their walls in view
    scene.pt.sweep_to_deg = 42.0;
    scene.cycles.count = 2;
    scene.cycles.period_s = 8.0;
    scene.pt.reply_delay_ms = {kReplyDelayMinMs, kReplyDelayMaxMs};
    scene.pt.sample_point = sim::SamplePoint::kReply;
    const hatch::test::TestDir tmp("hatchd_calibrate_polish_");
    const fs::path& dir = tmp.dir;
    DaemonConfig config = Simulate(scene, dir, 20.0);
    const std::string capture = (dir / "capture.pcapng").string();
    const CalibrationResult r = CalibrateLatency(config, {capture}, {});
    ASSERT_TRUE(r.ok) << r.reason;
    const double truth_ms = EffectiveLatencyMs(scene) + StampOffsetMs(scene.pt.sample_point);
    std::ifstream in(dir / "truth.json");
    const nlohmann::json truth = nlohmann::json::parse(in);
    config.pt.track.latency_ns = static_cast<int64_t>(std::llround(r.latency_ms * 1e6));
    const CornerErrors at_estimate = CornerErrorsOf(config, capture, truth);
    config.pt.track.latency_ns = static_cast<int64_t>(std::llround(truth_ms * 1e6));
    const CornerErrors at_truth = CornerErrorsOf(config, capture, truth);
    std::printf(
        "polish: estimate %.2f ± %.2f ms (the fit's crossing %.2f), truth %.2f; corner "
        "mean %.4f m at the estimate, %.4f m at the truth\n",
        r.latency_ms, r.sigma_ms, r.latency_ms - r.polish_ms, truth_ms, at_estimate.mean_m,
        at_truth.mean_m);
    EXPECT_EQ(r.pairs_used, 1U);
    EXPECT_LT(std::abs(r.latency_ms - truth_ms), 0.2);
    EXPECT_LT(std::abs(r.latency_ms - truth_ms), 3.0 * r.sigma_ms);
    // At the estimate the shift is gone: well within the one-cell (0.05 m) plateaus around it.
    EXPECT_LT(std::abs(r.residual_shift), 0.005);
    EXPECT_EQ(at_estimate.found, 2U);
    EXPECT_LT(at_estimate.mean_m, at_truth.mean_m + 0.002);
}

// The full ship-latency scene (60 ms), calibrated from a config that says 20 ms; prints the
// figures of the calibration report. Long (about a minute): run it by hand with
//   calibrate_test --gtest_also_run_disabled_tests --gtest_filter=*ShipLatency*
TEST(Calibrate, DISABLED_ShipLatencyFullLength) {
    const sim::Scene scene =
        sim::LoadSceneFile(std::string(HATCH_SCENES_DIR) + "/ship-latency.yaml");
    const hatch::test::TestDir tmp("hatchd_calibrate_ship_latency_");
    const fs::path& dir = tmp.dir;
    const auto t0 = std::chrono::steady_clock::now();
    DaemonConfig config = Simulate(scene, dir, 20.0);
    const double sim_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const std::string capture = (dir / "capture.pcapng").string();
    CalibrateOptions options;
    options.progress = [](const std::string& line) { std::printf("  %s\n", line.c_str()); };
    const CalibrationResult r = CalibrateLatency(config, {capture}, options);
    ASSERT_TRUE(r.ok) << r.reason;
    std::ifstream in(dir / "truth.json");
    const nlohmann::json truth = nlohmann::json::parse(in);
    const CornerErrors wrong = CornerErrorsOf(config, capture, truth);
    config.pt.track.latency_ns = static_cast<int64_t>(std::llround(r.latency_ms * 1e6));
    const CornerErrors right = CornerErrorsOf(config, capture, truth);
    std::printf(
        "ship-latency: simulated %.1f ms (effective %.1f ms), estimate %.2f ± %.2f ms "
        "(scatter %.2f, fit %.2f), %zu pairs used, %zu rejected, %zu trials, %.1f s "
        "(simulation %.1f s)\n"
        "shift %.4f m at 20 ms, residual %.4f ± %.4f m at the estimate, slope %.5f m/ms\n"
        "corner error at 20 ms: mean %.3f m, max %.3f m (%zu found); at the estimate: mean %.3f "
        "m, max %.3f m (%zu found)\n",
        scene.pt.latency_s * 1e3, EffectiveLatencyMs(scene), r.latency_ms, r.sigma_ms,
        r.sigma_scatter_ms, r.sigma_fit_ms, r.pairs_used, r.pairs_rejected, r.trials.size(),
        r.elapsed_s, sim_s, r.shift_at_start, r.residual_shift, r.residual_sd, r.slope_per_ms,
        wrong.mean_m, wrong.max_m, wrong.found, right.mean_m, right.max_m, right.found);
    EXPECT_LT(std::abs(r.latency_ms - scene.pt.latency_s * 1e3), 5.0);
    EXPECT_LT(std::abs(r.latency_ms - EffectiveLatencyMs(scene)), 3.0 * r.sigma_ms);
    EXPECT_LT(right.mean_m, wrong.mean_m);
}

TEST(Calibrate, OneDirectionCaptureNeedsSweepsInBothDirections) {
    sim::Scene scene = RailCarLatency();
    scene.pt.bidirectional = false;
    // A return fast enough for the segmenter to call it travel (outside 15 deg/s ± 50 %); at
    // 20 deg/s it would be cut as a backward scan, and the calibration would use it.
    scene.pt.return_speed_deg_s = 45.0;
    scene.cycles.count = 2;
    scene.cycles.period_s = 9.0;
    const hatch::test::TestDir tmp("hatchd_calibrate_forward_only_");
    const fs::path& dir = tmp.dir;
    const DaemonConfig config = Simulate(scene, dir, 0.0);
    const std::vector<std::string> files = {(dir / "capture.pcapng").string()};
    const CalibrationResult r = CalibrateLatency(config, files, {});
    // The command: the same answer as one JSON line on stdout, the reason on stderr, exit 2.
    ::testing::internal::CaptureStdout();
    ::testing::internal::CaptureStderr();
    const int rc = RunCalibrateCommand((dir / "hatchd.yaml").string(), files);
    const std::string out = ::testing::internal::GetCapturedStdout();
    const std::string err = ::testing::internal::GetCapturedStderr();
    EXPECT_EQ(rc, 2);
    ASSERT_FALSE(out.empty());
    EXPECT_EQ(out.find('\n'), out.size() - 1);  // one line
    const nlohmann::json line = nlohmann::json::parse(out);
    EXPECT_EQ(line["type"], "calibration");
    EXPECT_FALSE(line["ok"]);
    EXPECT_DOUBLE_EQ(line["start_latency_ms"].get<double>(), 40.0);  // hatchd.yaml's own value
    EXPECT_NE(err.find("calibrate: no estimate: needs sweeps in both directions"),
              std::string::npos)
        << err;
    EXPECT_FALSE(r.ok);
    EXPECT_EQ(r.reason, "needs sweeps in both directions: 2 cycles, 2 forward and 0 backward");
    EXPECT_EQ(r.trials.size(), 1U);  // nothing more is tried
    const nlohmann::json j = CalibrationToJson(r);
    EXPECT_FALSE(j["ok"]);
    EXPECT_TRUE(j["latency_ms"].is_null());
    EXPECT_EQ(j["reason"], r.reason);
}

TEST(Calibrate, EmptyCaptureListGivesNoEstimate) {
    const CalibrationResult r = CalibrateLatency(DaemonConfig{}, {}, {});
    EXPECT_FALSE(r.ok);
    EXPECT_EQ(r.cycles, 0U);
    EXPECT_EQ(r.reason, "needs sweeps in both directions: 0 cycles, 0 forward and 0 backward");
}

TEST(Calibrate, MissingCaptureIsARuntimeError) {
    EXPECT_THROW((void)CalibrateLatency(DaemonConfig{}, {"/nonexistent/capture.pcapng"}, {}),
                 std::runtime_error);
}

TEST(Calibrate, BadOptionsNameTheField) {
    auto message = [](const CalibrateOptions& o) {
        try {
            o.Validate();
        } catch (const std::invalid_argument& e) {
            return std::string(e.what());
        }
        return std::string("no error");
    };
    CalibrateOptions o;
    EXPECT_EQ(message(o), "no error");
    o.fine_steps = 0;
    EXPECT_NE(message(o).find("calibrate.fine_steps"), std::string::npos);
    o = {};
    o.probe_step_ms = 0.0;
    EXPECT_NE(message(o).find("calibrate.probe_step_ms"), std::string::npos);
    o = {};
    o.min_latency_ms = -1.0;
    EXPECT_NE(message(o).find("calibrate.min_latency_ms"), std::string::npos);
    o = {};
    o.max_latency_ms = 0.0;
    EXPECT_NE(message(o).find("calibrate.max_latency_ms"), std::string::npos);
    o = {};
    o.polish_steps = -1;
    EXPECT_NE(message(o).find("calibrate.polish_steps"), std::string::npos);
    o = {};
    o.polish_tolerance_ms = 0.0;
    EXPECT_NE(message(o).find("calibrate.polish_tolerance_ms"), std::string::npos);
    o = {};
    o.start_latency_ms = std::nan("");
    EXPECT_NE(message(o).find("calibrate.start_latency_ms"), std::string::npos);
    EXPECT_THROW((void)CalibrateLatency(DaemonConfig{}, {}, o), std::invalid_argument);
}

}  // namespace
}  // namespace hatch::daemon
