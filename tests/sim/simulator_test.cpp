// The physics stage end to end: points converted back to P with the true pose
// lie on the scene's surfaces, misses are 0, occlusion holds, returns follow docs/m8-wire.md,
// clocks and PT samples follow docs/frames.md "Time", and the same seed gives the same output.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <vector>

#include <gtest/gtest.h>

#include "hatch/sim/simulator.hpp"
#include "rail_car_scene.hpp"

namespace hatch::sim {
namespace {

/// Records everything, in arrival order.
class RecordingSink : public SimSink {
  public:
    void OnFiring(const SimFiring& f) override {
        firings.push_back(f);
        times.push_back(f.host_time_ns);
    }
    void OnPtSample(const PtSample& s) override {
        samples.push_back(s);
        times.push_back(s.host_time_ns);
    }
    void OnCycleEnd(const CycleTruth& t) override {
        cycles.push_back(t);
        times.push_back(t.scan_end_ns);
    }
    std::vector<SimFiring> firings;
    std::vector<PtSample> samples;
    std::vector<CycleTruth> cycles;
    std::vector<std::int64_t> times;
};

/// Return 0 of every laser of every firing that has an echo, as a point in P.
struct Point {
    const SimFiring* firing;
    int laser;
    Eigen::Vector3d p_P;
};
std::vector<Point> Points(const Simulator& sim, const RecordingSink& sink) {
    std::vector<Point> out;
    for (const SimFiring& f : sink.firings) {
        for (int l = 0; l < kLasers; ++l) {
            const Eigen::Vector3d p = sim.PointInP(f, 0, l);
            if (!std::isnan(p.x())) {
                out.push_back({&f, l, p});
            }
        }
    }
    return out;
}

Scene RailCar() {
    return RailCarScene();
}

/// Distances from p_H to each kind of surface of the scene, computed from the scene's numbers
/// alone (not by casting): plate boxes, outer surface top and hole faces, floor, and the cargo's
/// analytic formula (vertical distance). Indexed by Surface.
std::array<double, kSurfaceCount> DistancesToScene(const Scene& s, const Eigen::Vector3d& p) {
    const double l2 = s.hatch.length_m / 2, w2 = s.hatch.width_m / 2, t = s.hatch.wall_thickness_m;
    const double ze = s.hatch.depth_m, zb = ze + s.hatch.wall_depth_m;
    auto box = [&](double x0, double x1, double y0, double y1, double z0, double z1) {
        // Distance to the box's surface (points slightly inside count by their depth).
        const double dx = std::max({x0 - p.x(), 0.0, p.x() - x1});
        const double dy = std::max({y0 - p.y(), 0.0, p.y() - y1});
        const double dz = std::max({z0 - p.z(), 0.0, p.z() - z1});
        const double outside = std::sqrt(dx * dx + dy * dy + dz * dz);
        if (outside > 0.0) {
            return outside;
        }
        return std::min({p.x() - x0, x1 - p.x(), p.y() - y0, y1 - p.y(), p.z() - z0, z1 - p.z()});
    };
    std::array<double, kSurfaceCount> d;
    d.fill(1e9);
    auto consider = [&](Surface surface, double v) {
        double& slot = d[static_cast<std::size_t>(surface)];
        slot = std::min(slot, v);
    };
    consider(Surface::kWall, box(-l2 - t, -l2, -w2 - t, w2 + t, ze, zb));
    consider(Surface::kWall, box(l2, l2 + t, -w2 - t, w2 + t, ze, zb));
    consider(Surface::kWall, box(-l2, l2, -w2 - t, -w2, ze, zb));
    consider(Surface::kWall, box(-l2, l2, w2, w2 + t, ze, zb));
    const double ox = l2 + t + s.surround.gap_m, oy = w2 + t + s.surround.gap_m;
    if (std::abs(p.x()) >= ox - 1e-6 || std::abs(p.y()) >= oy - 1e-6) {
        consider(Surface::kSurround, std::abs(p.z() - s.surround.depth_m));
    }
    if (p.z() >= s.surround.depth_m) {
        consider(Surface::kSurround,
                 std::min(std::abs(std::abs(p.x()) - ox), std::abs(std::abs(p.y()) - oy)));
    }
    if (std::abs(p.x()) < ox && std::abs(p.y()) < oy) {  // the floor lies inside the outer hole
        consider(Surface::kFloor, std::abs(p.z() - s.hatch.floor_depth_m));
    }
    if (std::abs(p.x()) <= l2 && std::abs(p.y()) <= w2) {
        consider(
            Surface::kCargo,
            std::abs(p.z() - CargoDepthAnalytic(s.cargo, s.hatch.floor_depth_m, p.x(), p.y())));
    }
    return d;
}

/// The rail car scanned the paper's other way (§6.1.1): pan −90° → 90° at tilt 0.
Scene RailCarCircular() {
    Scene s = RailCar();
    s.pt.pattern = ScanPattern::kCircular;
    s.pt.sweep_from_deg = -90.0;
    s.pt.sweep_to_deg = 90.0;
    s.pt.speed_deg_s = 90.0;
    s.pt.return_speed_deg_s = 180.0;
    return s;
}

class SimulatorPatternTest : public ::testing::TestWithParam<ScanPattern> {};

TEST_P(SimulatorPatternTest, PointsLieOnTheScenesSurfaces) {
    const Scene scene = GetParam() == ScanPattern::kSwipe ? RailCar() : RailCarCircular();
    Simulator sim(scene);
    RecordingSink sink;
    sim.Run(sink);
    World world(scene);
    world.SetHatchPose(sim.HatchPoseOfCycle(0));
    int on[kSurfaceCount] = {};
    std::size_t checked = 0;
    for (const auto& [f, l, p_P] : Points(sim, sink)) {
        // 1e-4 m: float storage of distances and of T_P_L. Cargo: the height field's linear
        // interpolation of the cone between 5 cm nodes (≤ cell·tan(repose)/2 at a kink).
        const std::array<double, kSurfaceCount> d = DistancesToScene(scene, world.ToHatch(p_P));
        Surface which = Surface::kNone;
        for (const Surface s : {Surface::kWall, Surface::kSurround, Surface::kFloor}) {
            if (which == Surface::kNone && d[static_cast<std::size_t>(s)] < 1e-4) {
                which = s;
            }
        }
        if (which == Surface::kNone && d[static_cast<std::size_t>(Surface::kCargo)] < 0.02) {
            which = Surface::kCargo;
        }
        ASSERT_NE(which, Surface::kNone)
            << "firing " << f->index << " laser " << l << " p_H " << world.ToHatch(p_P).transpose();
        ++on[static_cast<int>(which)];
        ++checked;
    }
    EXPECT_GT(checked, 100000U);
    EXPECT_GT(on[static_cast<int>(Surface::kWall)], 1000);
    EXPECT_GT(on[static_cast<int>(Surface::kCargo)], 10000);
    EXPECT_GT(on[static_cast<int>(Surface::kSurround)], 10000);
    EXPECT_EQ(sim.stats().hits, checked);
    EXPECT_EQ(sim.stats().rays, sim.stats().hits + sim.stats().misses);
}

INSTANTIATE_TEST_SUITE_P(SwipeAndCircular,
                         SimulatorPatternTest,
                         ::testing::Values(ScanPattern::kSwipe, ScanPattern::kCircular));

TEST(SimulatorTest, NoiseIsAlongTheBeamWithTheConfiguredSigma) {
    Scene scene = RailCar();
    scene.sensor.range_noise_m = 0.05;
    Simulator sim(scene);
    RecordingSink sink;
    sim.Run(sink);
    World world(scene);
    world.SetHatchPose(sim.HatchPoseOfCycle(0));
    double sum = 0.0, sum2 = 0.0;
    std::size_t n = 0;
    for (std::size_t k = 0; k < sink.firings.size(); k += 7) {
        const SimFiring& f = sink.firings[k];
        const TransformPL T = TransformPL::At(sim.mount(), f.pose.pan_rad, f.pose.tilt_rad);
        for (int l = 0; l < kLasers; ++l) {
            const double d = f.distance_m[0][static_cast<std::size_t>(l)];
            if (d == 0.0) {
                continue;
            }
            const double v =
                scene.sensor.vertical_angles_deg[static_cast<std::size_t>(l)] * kDegToRad;
            const Eigen::Vector3d dir =
                (T.R_PL().cast<double>() * BeamDirectionL(f.position, v)).normalized();
            const RayHit truth = world.Cast(T.t_PL().cast<double>(), dir, 150.0);
            ASSERT_NE(truth.surface, Surface::kNone);
            const double e = d - truth.distance_m;
            sum += e;
            sum2 += e * e;
            ++n;
        }
    }
    ASSERT_GT(n, 10000U);
    const double mean = sum / static_cast<double>(n);
    const double sd = std::sqrt(sum2 / static_cast<double>(n) - mean * mean);
    EXPECT_NEAR(mean, 0.0, 0.003);
    EXPECT_NEAR(sd, 0.05, 0.0025);
}

TEST(SimulatorTest, BeamsThatMissEverythingReturnZero) {
    Scene scene = RailCar();
    scene.sensor.max_range_m = 6.5;  // everything is at least 7 m away
    Simulator sim(scene);
    RecordingSink sink;
    sim.Run(sink);
    for (const SimFiring& f : sink.firings) {
        for (int r = 0; r < kReturns; ++r) {
            for (int l = 0; l < kLasers; ++l) {
                ASSERT_EQ(f.distance_m[static_cast<std::size_t>(r)][static_cast<std::size_t>(l)],
                          0.0F);
                ASSERT_EQ(f.intensity[static_cast<std::size_t>(r)][static_cast<std::size_t>(l)], 0);
            }
        }
    }
    EXPECT_EQ(sim.stats().hits, 0U);
    EXPECT_EQ(sim.stats().misses, sim.stats().rays);

    // In a normal scene, every beam pointing up (or level) in P is empty.
    Simulator normal(RailCar());
    RecordingSink all;
    normal.Run(all);
    std::size_t upward = 0;
    for (const SimFiring& f : all.firings) {
        const TransformPL T = TransformPL::At(normal.mount(), f.pose.pan_rad, f.pose.tilt_rad);
        for (int l = 0; l < kLasers; ++l) {
            const double v =
                normal.scene().sensor.vertical_angles_deg[static_cast<std::size_t>(l)] * kDegToRad;
            if ((T.R_PL().cast<double>() * BeamDirectionL(f.position, v)).z() <= 0.0) {
                ++upward;
                ASSERT_EQ(f.distance_m[0][static_cast<std::size_t>(l)], 0.0F);
            }
        }
    }
    EXPECT_GT(upward, all.firings.size() * 3);  // about half the beams look up
}

// A pile heaped above the coaming top against the x_max plate: no returned point lies on that
// plate's inner face below the cargo surface beside it, though points above it do exist.
TEST(SimulatorTest, WallBehindCargoIsNeverReturned) {
    Scene scene = RailCar();
    scene.hatch.yaw_deg = 0.0;
    scene.cargo.piles = {{{6.0, 0.0}, 6.5, 30.0}};  // depth ≈ 7.08 at x = 7 (h_e = 7)
    scene.cargo.level_depth_m = 8.5;
    Simulator sim(scene);
    RecordingSink sink;
    sim.Run(sink);
    World world(scene);
    const double l2 = scene.hatch.length_m / 2;
    int above = 0;
    for (const Point& point : Points(sim, sink)) {
        const Eigen::Vector3d p = world.ToHatch(point.p_P);
        if (std::abs(p.x() - l2) > 1e-4 || std::abs(p.y()) > scene.hatch.width_m / 2) {
            continue;  // not on the x_max inner face
        }
        const double cargo_depth = world.CargoDepthAt(l2 - 1e-3, p.y());
        ASSERT_LE(p.z(), cargo_depth + 1e-3) << "wall point behind cargo at " << p.transpose();
        ++above;
    }
    // The face above the cargo is hit near y = ±1.45 where the pile is lower.
    EXPECT_GT(above, 0);
}

TEST(SimulatorTest, ReturnsFollowTheM8Convention) {
    Scene scene = RailCar();
    scene.sensor.dust_probability = 1.0;
    scene.sensor.dust_range_m = {1.0, 2.0};
    Simulator sim(scene);
    RecordingSink sink;
    sim.Run(sink);
    std::size_t both = 0, dust_only = 0;
    for (const SimFiring& f : sink.firings) {
        for (std::size_t l = 0; l < kLasers; ++l) {
            const float r0 = f.distance_m[0][l], r1 = f.distance_m[1][l], r2 = f.distance_m[2][l];
            ASSERT_GE(r1, 1.0F);  // every beam has its dust echo first
            ASSERT_LE(r1, 2.0F);
            if (r2 > 2.0F) {
                // Dust + surface: first = dust, last = surface, strongest = the brighter (the
                // surface, unless it is far and grazing).
                ASSERT_EQ(f.intensity[1][l], 8);
                ASSERT_EQ(r0, f.intensity[1][l] > f.intensity[2][l] ? r1 : r2);
                ++both;
            } else {
                // Dust alone is a single echo: all three the same.
                ASSERT_EQ(r0, r1);
                ASSERT_EQ(r2, r1);
                ++dust_only;
            }
        }
    }
    EXPECT_GT(both, 100000U);
    EXPECT_GT(dust_only, 100000U);
    EXPECT_EQ(sim.stats().dust_echoes, sim.stats().rays);

    // A dust echo brighter than the surface becomes the strongest return.
    scene.sensor.dust_intensity = 255;
    Simulator bright(scene);
    RecordingSink b;
    bright.Run(b);
    std::size_t checked = 0;
    for (const SimFiring& f : b.firings) {
        for (std::size_t l = 0; l < kLasers; ++l) {
            if (f.distance_m[2][l] > 2.0F && f.intensity[2][l] < 255) {
                ASSERT_EQ(f.distance_m[0][l], f.distance_m[1][l]);
                ++checked;
            }
        }
    }
    EXPECT_GT(checked, 100000U);

    // No dust: a single echo repeated in all three returns.
    Simulator plain(RailCar());
    RecordingSink p;
    plain.Run(p);
    for (const SimFiring& f : p.firings) {
        ASSERT_EQ(f.distance_m[0], f.distance_m[1]);
        ASSERT_EQ(f.distance_m[0], f.distance_m[2]);
        ASSERT_EQ(f.intensity[0], f.intensity[2]);
    }
}

TEST(SimulatorTest, DropoutsRemoveSurfaceEchoes) {
    Scene scene = RailCar();
    scene.sensor.dropout_probability = 1.0;
    Simulator sim(scene);
    RecordingSink sink;
    sim.Run(sink);
    EXPECT_EQ(sim.stats().hits, 0U);
    EXPECT_GT(sim.stats().dropouts, 100000U);
    for (const SimFiring& f : sink.firings) {
        ASSERT_TRUE(std::all_of(f.distance_m[0].begin(), f.distance_m[0].end(),
                                [](float d) { return d == 0.0F; }));
    }
}

std::vector<std::uint8_t> Bytes(const RecordingSink& s) {
    std::vector<std::uint8_t> out;
    auto put = [&](const void* p, std::size_t n) {
        const auto* b = static_cast<const std::uint8_t*>(p);
        out.insert(out.end(), b, b + n);
    };
    for (const SimFiring& f : s.firings) {
        put(&f.host_time_ns, sizeof f.host_time_ns);
        put(&f.sensor_stamp_ns, sizeof f.sensor_stamp_ns);
        put(&f.position, sizeof f.position);
        put(f.distance_m.data(), sizeof f.distance_m);
        put(f.intensity.data(), sizeof f.intensity);
    }
    for (const PtSample& p : s.samples) {
        put(&p.host_time_ns, sizeof p.host_time_ns);
        put(&p.tilt_deg, sizeof p.tilt_deg);
    }
    return out;
}

TEST(SimulatorTest, SameSeedSameOutputOtherSeedOtherNoise) {
    Scene scene = RailCar();
    scene.sensor.range_noise_m = 0.03;
    scene.sensor.dust_probability = 0.05;
    scene.sensor.dropout_probability = 0.02;
    RecordingSink a, b, c;
    Simulator(scene).Run(a);
    Simulator(scene).Run(b);
    scene.seed = 2;
    Simulator(scene).Run(c);
    EXPECT_EQ(Bytes(a), Bytes(b));
    ASSERT_EQ(a.firings.size(), c.firings.size());
    std::size_t differ = 0;
    for (std::size_t k = 0; k < a.firings.size(); ++k) {
        EXPECT_EQ(a.firings[k].position, c.firings[k].position);  // geometry and timing are fixed
        differ += a.firings[k].distance_m != c.firings[k].distance_m ? 1U : 0U;
    }
    EXPECT_GT(differ, a.firings.size() / 4);
}

TEST(SimulatorTest, AdvanceInChunksEqualsOneRun) {
    RecordingSink whole, chunks;
    Simulator(RailCar()).Run(whole);
    Simulator sim(RailCar());
    std::int64_t t = sim.start_ns();
    while (sim.Advance(t, chunks)) {
        t += 37'000'000;  // 37 ms steps, as a paced live server would ask
    }
    EXPECT_EQ(Bytes(whole), Bytes(chunks));
    EXPECT_EQ(whole.cycles.size(), chunks.cycles.size());
    EXPECT_TRUE(std::is_sorted(whole.times.begin(), whole.times.end()));
}

TEST(SimulatorTest, FiringTimingEncoderAndClocks) {
    Scene scene = RailCar();
    scene.sensor.start_position = 10000;
    Simulator sim(scene);
    RecordingSink sink;
    sim.Run(sink);
    ASSERT_GT(sink.firings.size(), 1000U);
    // 53 828 firings/s → 18 578 ns apart (±1 ns of rounding).
    for (std::size_t k = 1; k < 1000; ++k) {
        const std::int64_t dt = sink.firings[k].host_time_ns - sink.firings[k - 1].host_time_ns;
        ASSERT_GE(dt, 18577);
        ASSERT_LE(dt, 18578);
    }
    // 20 Hz spin: 10400·20/53828 = 3.864 counts per firing, starting at 10000 and wrapping.
    for (std::size_t k : {0U, 1U, 100U, 5000U}) {
        const double counts = 10000.0 + 10400.0 * 20.0 * static_cast<double>(k) / 53828.0;
        EXPECT_EQ(sink.firings[k].position,
                  static_cast<int>(std::fmod(std::floor(counts), 10400.0)));
    }
    // GPS clock: the sensor stamp is host time.
    EXPECT_EQ(sink.firings[500].sensor_stamp_ns, sink.firings[500].host_time_ns);

    // Free-running: seconds since boot (uptime 100 s at sim start), 50 ppm fast.
    scene.sensor.clock = ClockSource::kFreeRunning;
    scene.sensor.uptime_at_start_s = 100.0;
    scene.sensor.drift_ppm = 50.0;
    Simulator fr(scene);
    RecordingSink s2;
    fr.Run(s2);
    const SimFiring& f = s2.firings.back();
    const double elapsed_s = 100.0 + static_cast<double>(f.host_time_ns - fr.start_ns()) * 1e-9;
    EXPECT_NEAR(static_cast<double>(f.sensor_stamp_ns) * 1e-9, elapsed_s * (1.0 + 50e-6), 1e-8);
}

TEST(SimulatorTest, PtSamplesCarryTheLatencyAndThePollRate) {
    Scene scene = RailCar();
    scene.pt.latency_s = 0.1;
    scene.pt.poll_rate_hz = 40.0;
    Simulator sim(scene);
    RecordingSink sink;
    sim.Run(sink);
    ASSERT_GT(sink.samples.size(), 80U);
    EXPECT_EQ(sink.samples[1].host_time_ns - sink.samples[0].host_time_ns, 25'000'000);
    const double scan_start_s =
        static_cast<double>(sink.cycles.at(0).scan_start_ns - sim.start_ns()) * 1e-9;
    for (const PtSample& s : sink.samples) {
        const double t = static_cast<double>(s.host_time_ns - sim.start_ns()) * 1e-9;
        const double true_at = t - 0.1;  // the angle reported at t was true 0.1 s earlier
        if (true_at > scan_start_s && true_at < scan_start_s + 2.0) {
            EXPECT_NEAR(s.tilt_deg, -55.0 + 55.0 * (true_at - scan_start_s), 1e-6);
            EXPECT_DOUBLE_EQ(s.pan_deg, 0.0);
        }
    }
    // The firings carry the true, not the reported, pose.
    const SimFiring& mid = sink.firings[sink.firings.size() / 2];
    const double t_mid = static_cast<double>(mid.host_time_ns - sim.start_ns()) * 1e-9;
    EXPECT_NEAR(mid.pose.tilt_rad * kRadToDeg, -55.0 + 55.0 * (t_mid - scan_start_s), 1e-6);
}

// The sign check of docs/frames.md: with the swipe mount the scan plane meets depth D at
// x = D·tan β, so the level-beam (v = 0, laser 6) points on flat cargo satisfy x/z = tan β.
TEST(SimulatorTest, SwipeMountSignCheck) {
    Scene scene = RailCar();
    scene.hatch.yaw_deg = 0.0;
    scene.hatch.centre_xy_m = {0.0, 0.0};
    scene.cargo.piles.clear();
    Simulator sim(scene);
    RecordingSink sink;
    sim.Run(sink);
    std::size_t n = 0;
    for (const SimFiring& f : sink.firings) {
        const Eigen::Vector3d p = sim.PointInP(f, 0, 6);
        if (std::isnan(p.x()) || std::abs(p.z() - scene.cargo.level_depth_m) > 1e-4) {
            continue;
        }
        ASSERT_NEAR(p.x() / p.z(), std::tan(f.pose.tilt_rad), 1e-5);
        ++n;
    }
    EXPECT_GT(n, 1000U);
}

TEST(SimulatorTest, CyclesTruthAndHatchMotion) {
    Scene scene = RailCar();
    scene.cycles.count = 3;
    scene.cycles.motion.step_at_cycle = 2;
    scene.cycles.motion.step_xy_m = {0.5, 0.0};
    scene.cycles.motion.drift_xy_m_per_cycle = {0.0, 0.01};
    Simulator sim(scene);
    RecordingSink sink;
    sim.Run(sink);
    ASSERT_EQ(sink.cycles.size(), 3U);
    for (int i = 0; i < 3; ++i) {
        const CycleTruth& t = sink.cycles[static_cast<std::size_t>(i)];
        EXPECT_EQ(t.index, i);
        EXPECT_EQ(t.scan_start_ns - sim.start_ns(), 100'000'000 + 4'000'000'000LL * i);
        EXPECT_EQ(t.scan_end_ns - t.scan_start_ns, 2'000'000'000);
        const double x = 1.0 + (i >= 2 ? 0.5 : 0.0), y = 0.3 + 0.01 * i;
        EXPECT_NEAR(t.pose.centre_xy_m.x(), x, 1e-12);
        EXPECT_NEAR(t.pose.centre_xy_m.y(), y, 1e-12);
        const CycleTruth expect = ComputeHatchTruth(scene.hatch, t.pose);
        EXPECT_EQ(t.corners[0].xy_m, expect.corners[0].xy_m);
    }
    // Firings during scan 2 see the moved hatch, those during scan 1 do not.
    EXPECT_EQ(sim.CycleAt(sink.cycles[1].scan_end_ns), 1);
    EXPECT_EQ(sim.CycleAt(sink.cycles[1].scan_end_ns + 1), 2);
    EXPECT_EQ(sim.CycleAt(sink.cycles[2].scan_start_ns), 2);
    // The PT is back at the start before each sweep.
    EXPECT_NEAR(sim.TruePoseAt(sink.cycles[1].scan_start_ns).tilt_rad * kRadToDeg, -55.0, 1e-9);
}

// The grab hangs in view from 0.5 s before to 0.3 s after each scan start, 4 m below the PT
// where the fan looks at the sweep's start (x ≈ −1.4·z at −55° tilt): its points appear only
// then, and within its box.
TEST(SimulatorTest, GrabOccludesOnlyInItsWindow) {
    Scene scene = RailCar();
    scene.cycles.count = 2;
    scene.cycles.lead_in_s = 1.0;
    GrabConfig& g = scene.cycles.grab;
    g.enabled = true;
    g.size_m = {2.0, 2.0, 1.5};
    g.centre_xy_m = {-5.0, 0.0};
    g.bottom_depth_m = 4.0;
    g.visible_from_s = -0.5;
    g.visible_to_s = 0.3;
    Simulator sim(scene);
    RecordingSink sink;
    sim.Run(sink);
    std::size_t on_grab = 0;
    for (const auto& [f, l, p] : Points(sim, sink)) {
        if (p.z() > 4.0 + 1e-4) {
            continue;  // everything else is at least 6 m down
        }
        ASSERT_TRUE(sim.GrabVisibleAt(f->host_time_ns))
            << "grab point outside its window at firing " << f->index;
        ASSERT_GE(p.z(), 2.5 - 1e-4);
        ASSERT_LE(std::abs(p.x() + 5.0), 1.0 + 1e-4);
        ASSERT_LE(std::abs(p.y()), 1.0 + 1e-4);
        ++on_grab;
    }
    EXPECT_GT(on_grab, 1000U);
    const std::int64_t s1 = sink.cycles.at(1).scan_start_ns;
    EXPECT_TRUE(sim.GrabVisibleAt(s1 - 400'000'000));
    EXPECT_TRUE(sim.GrabVisibleAt(s1 + 299'000'000));
    EXPECT_FALSE(sim.GrabVisibleAt(s1 + 310'000'000));
    EXPECT_FALSE(sim.GrabVisibleAt(s1 - 510'000'000));
}

TEST(SimulatorTest, PoseSourceReplacesTheScript) {
    Scene scene = RailCar();
    scene.pt.latency_s = 0.05;
    Simulator sim(scene);
    // A PT that tilts at 10 deg/s from −20°, whatever the scene's script says.
    const std::int64_t t0 = sim.start_ns();
    sim.SetPoseSource([t0](std::int64_t t) {
        return PtPose{0.1, (-20.0 + 10.0 * static_cast<double>(t - t0) * 1e-9) * kDegToRad};
    });
    RecordingSink sink;
    sim.Run(sink);
    for (std::size_t k = 0; k < sink.firings.size(); k += 1000) {
        const SimFiring& f = sink.firings[k];
        ASSERT_NEAR(f.pose.tilt_rad * kRadToDeg,
                    -20.0 + 10.0 * static_cast<double>(f.host_time_ns - t0) * 1e-9, 1e-9);
        ASSERT_DOUBLE_EQ(f.pose.pan_rad, 0.1);
    }
    for (const PtSample& s : sink.samples) {
        const double t = static_cast<double>(s.host_time_ns - t0) * 1e-9;
        ASSERT_NEAR(s.tilt_deg, -20.0 + 10.0 * (t - 0.05), 1e-9);
    }
}

// The truth edges are where the simulated plates are: every point on an inner face satisfies
// its edge's ρ = x cos θ + y sin θ in P (yawed hatch).
/// Which inner face (0..3: x_min, x_max, y_min, y_max) a P point lies on, below the coaming top
/// and away from the corners; −1 for none.
int InnerFaceOf(const Scene& scene, const World& world, const Eigen::Vector3d& p_P) {
    if (p_P.z() < scene.hatch.depth_m + 0.01) {
        return -1;
    }
    const double l2 = scene.hatch.length_m / 2, w2 = scene.hatch.width_m / 2;
    const Eigen::Vector3d p = world.ToHatch(p_P);
    if (std::abs(p.y()) < w2 - 0.01) {
        return std::abs(p.x() + l2) < 1e-4 ? 0 : (std::abs(p.x() - l2) < 1e-4 ? 1 : -1);
    }
    if (std::abs(p.x()) < l2 - 0.01) {
        return std::abs(p.y() + w2) < 1e-4 ? 2 : (std::abs(p.y() - w2) < 1e-4 ? 3 : -1);
    }
    return -1;
}

// The truth edges are where the simulated plates are: every point on an inner face satisfies
// its edge's ρ = x cos θ + y sin θ in P (yawed hatch).
TEST(SimulatorTest, InnerFacePointsLieOnTheTruthEdges) {
    const Scene scene = RailCar();
    Simulator sim(scene);
    RecordingSink sink;
    sim.Run(sink);
    World world(scene);
    world.SetHatchPose(sim.HatchPoseOfCycle(0));
    const CycleTruth& truth = sim.truth().at(0);
    int per_edge[4] = {0, 0, 0, 0};
    for (const Point& point : Points(sim, sink)) {
        const int edge = InnerFaceOf(scene, world, point.p_P);
        if (edge < 0) {
            continue;
        }
        const EdgeTruth& e = truth.edges[static_cast<std::size_t>(edge)];
        ASSERT_NEAR(point.p_P.x() * std::cos(e.theta_rad) + point.p_P.y() * std::sin(e.theta_rad),
                    e.rho_m, 2e-4);
        ++per_edge[edge];
    }
    for (int k = 0; k < 4; ++k) {
        EXPECT_GT(per_edge[k], 20) << EdgeNameString(static_cast<EdgeName>(k));
    }
}

// Every sample scene's sweep covers the whole hatch: its first scan returns points on all four
// inner faces (the paper's Assumption 4: the scanner must see every edge plane), except where
// the scene buries part of a wall on purpose (truth's walls_visible_fraction says so): such a
// wall, in view, still shows some face.
TEST(SimulatorTest, EverySampleSceneSeesAllFourInnerFaces) {
    struct FaceCounter : SimSink {
        const Simulator* sim = nullptr;
        const World* world = nullptr;
        std::array<int, 4> faces{};
        void OnFiring(const SimFiring& f) override {
            const CycleTruth& c = sim->truth().front();
            if (f.host_time_ns < c.scan_start_ns) {
                return;
            }
            for (int l = 0; l < kLasers; ++l) {
                const Eigen::Vector3d p = sim->PointInP(f, 0, l);
                const int face = std::isnan(p.x()) ? -1 : InnerFaceOf(sim->scene(), *world, p);
                if (face >= 0) {
                    ++faces[static_cast<std::size_t>(face)];
                }
            }
        }
    };
    int scenes = 0;
    for (const auto& entry : std::filesystem::directory_iterator(HATCH_SCENES_DIR)) {
        if (entry.path().extension() != ".yaml") {
            continue;
        }
        SCOPED_TRACE(entry.path().filename().string());
        Scene scene = LoadSceneFile(entry.path().string());
        // Exact points, so that a face point is recognised within 0.1 mm.
        scene.sensor.range_noise_m = 0.0;
        scene.sensor.dust_probability = 0.0;
        scene.sensor.dropout_probability = 0.0;
        Simulator sim(scene);
        World world(sim.scene());
        world.SetHatchPose(sim.HatchPoseOfCycle(0));
        FaceCounter counter;
        counter.sim = &sim;
        counter.world = &world;
        sim.Advance(sim.truth().front().scan_end_ns + 1, counter);  // the first scan only
        ASSERT_TRUE(sim.truth().front().walls.has_value());
        for (std::size_t k = 0; k < 4; ++k) {
            // The full hatches show only ~1 m of face above the cargo: > 1000 points there,
            // > 5000 on the empty ones (seen when this test was written); railcar-heap-end's
            // x_max, 41 % visible, about 400.
            const WallVisibility& v = (*sim.truth().front().walls)[k];
            ASSERT_TRUE(v.in_view) << EdgeNameString(static_cast<EdgeName>(k));
            EXPECT_GT(counter.faces[k], v.fraction > 0.99 ? 500 : 100)
                << EdgeNameString(static_cast<EdgeName>(k));
        }
        ++scenes;
    }
    EXPECT_GE(scenes, 6);
}

TEST(SimulatorTest, RampedSweepFollowsTheTrapezoid) {
    Scene scene = RailCar();
    scene.pt.accel_deg_s2 = 110.0;  // 0.5 s ramps over 110° at 55 deg/s: a 2.5 s scan
    scene.cycles.period_s = 6.0;
    Simulator sim(scene);
    const CycleTruth& c = sim.truth().at(0);
    EXPECT_EQ(c.scan_end_ns - c.scan_start_ns, 2'500'000'000);
    auto tilt_deg_at = [&](double s) {
        return sim.TruePoseAt(c.scan_start_ns + std::llround(s * 1e9)).tilt_rad * kRadToDeg;
    };
    EXPECT_NEAR(tilt_deg_at(0.25), -55.0 + 3.4375, 1e-6);
    EXPECT_NEAR(tilt_deg_at(1.25), 0.0, 1e-6);
    EXPECT_NEAR(tilt_deg_at(2.5), 55.0, 1e-6);
    // The return ramps too: 110° at 110 deg/s with 110 deg/s² ramps takes 2 s; then it holds.
    EXPECT_NEAR(tilt_deg_at(2.5 + 0.5), 55.0 - 13.75, 1e-6);
    EXPECT_NEAR(tilt_deg_at(2.5 + 2.0), -55.0, 1e-6);
    EXPECT_NEAR(tilt_deg_at(5.9), -55.0, 1e-6);
}

// pt.bidirectional (latency calibration): cycle 0 sweeps from → to, cycle 1 to → from at
// the same speed, cycle 2 from → to again; between sweeps the PT holds where it stopped.
TEST(SimulatorTest, BidirectionalSweepsAlternateWithoutAReturn) {
    Scene scene = RailCar();
    scene.pt.bidirectional = true;
    scene.pt.latency_s = 0.05;
    scene.cycles.count = 3;
    scene.cycles.period_s = 2.5;  // a 2 s sweep and 0.5 s at rest: no time for a return leg
    Simulator sim(scene);
    ASSERT_EQ(sim.truth().size(), 3U);
    auto tilt_deg_at = [&](int cycle, double s) {
        const CycleTruth& c = sim.truth().at(static_cast<std::size_t>(cycle));
        return sim.TruePoseAt(c.scan_start_ns + std::llround(s * 1e9)).tilt_rad * kRadToDeg;
    };
    for (int i = 0; i < 3; ++i) {
        const CycleTruth& c = sim.truth()[static_cast<std::size_t>(i)];
        EXPECT_EQ(c.direction, i == 1 ? -1 : 1);
        EXPECT_EQ(c.scan_end_ns - c.scan_start_ns, 2'000'000'000);
        EXPECT_EQ(c.scan_start_ns - sim.start_ns(), std::llround((0.1 + 2.5 * i) * 1e9));
    }
    EXPECT_NEAR(tilt_deg_at(0, -0.05), -55.0, 1e-9);  // waiting at the start
    EXPECT_NEAR(tilt_deg_at(0, 0.5), -27.5, 1e-9);
    EXPECT_NEAR(tilt_deg_at(0, 2.0), 55.0, 1e-9);
    EXPECT_NEAR(tilt_deg_at(0, 2.4), 55.0, 1e-9);  // holds at the end, no return
    EXPECT_NEAR(tilt_deg_at(1, 0.5), 27.5, 1e-9);
    EXPECT_NEAR(tilt_deg_at(1, 1.0), 0.0, 1e-9);
    EXPECT_NEAR(tilt_deg_at(1, 2.3), -55.0, 1e-9);
    EXPECT_NEAR(tilt_deg_at(2, 0.5), -27.5, 1e-9);
    EXPECT_NEAR(tilt_deg_at(2, 2.0 + 0.1), 55.0, 1e-9);  // lead-out: holds after the last

    // The samples report the angle of latency_s earlier, on the way back as well.
    RecordingSink sink;
    sim.Run(sink);
    const double start1_s =
        static_cast<double>(sim.truth()[1].scan_start_ns - sim.start_ns()) * 1e-9;
    std::size_t back = 0;
    for (const PtSample& ps : sink.samples) {
        const double true_at = static_cast<double>(ps.host_time_ns - sim.start_ns()) * 1e-9 - 0.05;
        if (true_at > start1_s && true_at < start1_s + 2.0) {
            EXPECT_NEAR(ps.tilt_deg, 55.0 - 55.0 * (true_at - start1_s), 1e-6);
            ++back;
        }
    }
    EXPECT_EQ(back, 100U);  // 50 Hz over the 2 s backward sweep
    EXPECT_EQ(sink.cycles.size(), 3U);
}

TEST(SimulatorTest, BidirectionalSameSeedSameOutput) {
    Scene scene = RailCar();
    scene.sensor.range_noise_m = 0.03;
    scene.sensor.dust_probability = 0.05;
    scene.pt.bidirectional = true;
    scene.cycles.count = 2;
    RecordingSink a, b, one_way;
    Simulator(scene).Run(a);
    Simulator(scene).Run(b);
    EXPECT_EQ(Bytes(a), Bytes(b));
    // Swept one way, the same scene gives the same first scan and another second one.
    scene.pt.bidirectional = false;
    Simulator one(scene);
    one.Run(one_way);
    ASSERT_EQ(a.firings.size(), one_way.firings.size());
    const std::int64_t end0 = one.truth()[0].scan_end_ns;
    const std::int64_t start1 = one.truth()[1].scan_start_ns;
    std::size_t same = 0, reversed = 0;
    for (std::size_t k = 0; k < a.firings.size(); ++k) {
        const SimFiring& fa = a.firings[k];
        const SimFiring& fo = one_way.firings[k];
        if (fa.host_time_ns <= end0) {
            same +=
                fa.distance_m == fo.distance_m && fa.pose.tilt_rad == fo.pose.tilt_rad ? 1U : 0U;
            ASSERT_EQ(fa.pose.tilt_rad, fo.pose.tilt_rad);
        } else if (fa.host_time_ns > start1 && fa.host_time_ns < start1 + 1'900'000'000) {
            // Mirror images: one sweeps up from −55°, the other down from 55°.
            ASSERT_NEAR(fa.pose.tilt_rad, -fo.pose.tilt_rad, 1e-12);
            ++reversed;
        }
    }
    EXPECT_GT(same, 50000U);
    EXPECT_GT(reversed, 50000U);
}

TEST(SimulatorTest, BidirectionalCircularPansBack) {
    Scene scene = RailCarCircular();
    scene.pt.bidirectional = true;
    scene.cycles.count = 2;
    scene.cycles.period_s = 2.5;  // 180° at 90 deg/s: 2 s
    Simulator sim(scene);
    const CycleTruth& c1 = sim.truth().at(1);
    EXPECT_EQ(c1.direction, -1);
    const PtPose p = sim.TruePoseAt(c1.scan_start_ns + 500'000'000);
    EXPECT_NEAR(p.pan_rad * kRadToDeg, 90.0 - 45.0, 1e-9);
    EXPECT_DOUBLE_EQ(p.tilt_rad, 0.0);
}

TEST(SimulatorTest, CircularPatternPansAtFixedTilt) {
    Scene scene = RailCarCircular();
    scene.pt.fixed_deg = 5.0;
    Simulator sim(scene);
    const std::int64_t s0 = sim.truth().at(0).scan_start_ns;
    const PtPose mid = sim.TruePoseAt(s0 + 1'000'000'000);  // 1 s into the sweep
    EXPECT_NEAR(mid.pan_rad * kRadToDeg, 0.0, 1e-9);
    EXPECT_NEAR(mid.tilt_rad * kRadToDeg, 5.0, 1e-12);
    EXPECT_NEAR(sim.TruePoseAt(s0 + 1'500'000'000).pan_rad * kRadToDeg, 45.0, 1e-9);
    EXPECT_NEAR(sim.TruePoseAt(sim.truth().at(0).scan_end_ns).pan_rad * kRadToDeg, 90.0, 1e-9);
    EXPECT_NEAR(sim.TruePoseAt(s0 - 1).pan_rad * kRadToDeg, -90.0, 1e-9);
}

TEST(SimulatorTest, InvalidSceneThrowsAtConstruction) {
    Scene scene = RailCar();
    scene.sensor.spin_rate_hz = 0.0;
    EXPECT_THROW(Simulator{scene}, std::invalid_argument);
}

TEST(SimulatorTest, EncoderAngleMatchesTheProtocolTable) {
    // docs/m8-wire.md "Worked checks".
    EXPECT_NEAR(EncoderAngleRad(0), 0.0, 1e-12);
    EXPECT_NEAR(EncoderAngleRad(1), 0.00060415, 1e-8);
    EXPECT_NEAR(EncoderAngleRad(2600), 1.5707963, 1e-7);
    EXPECT_NEAR(EncoderAngleRad(5199), 3.1409885, 1e-7);
    EXPECT_NEAR(EncoderAngleRad(5200), -3.1415927, 1e-7);
    EXPECT_NEAR(EncoderAngleRad(7800), -1.5707963, 1e-7);
    const Eigen::Vector3d d = BeamDirectionL(1300, -0.318505) * 5.0;  // codec_test's laser 0
    EXPECT_NEAR(d.x(), 3.357713, 1e-6);
    EXPECT_NEAR(d.y(), 3.357713, 1e-6);
    EXPECT_NEAR(d.z(), -1.565735, 1e-6);
}

}  // namespace
}  // namespace hatch::sim
