// WriteSimulation and PointsCsvSink: what `hatch-sim SCENE.yaml --out DIR` writes today.
#include <array>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>
#include <nlohmann/json.hpp>

#include "hatch/sim/output.hpp"
#include "rail_car_scene.hpp"

namespace hatch::sim {
namespace {

/// The shared rail car, swept in 1 s, two cycles.
Scene Small() {
    Scene s = RailCarScene();
    s.pt.sweep_from_deg = -40.0;
    s.pt.sweep_to_deg = 40.0;
    s.pt.speed_deg_s = 80.0;
    s.pt.return_speed_deg_s = 160.0;
    s.cycles.count = 2;
    s.cycles.period_s = 2.0;
    return s;
}

std::filesystem::path TempDir(const char* tag) {
    return std::filesystem::temp_directory_path() /
           ("sim_output_test_" + std::string(tag) + "_" + std::to_string(::getpid()));
}

TEST(SimOutputTest, WritesTruthAndScanPoints) {
    const std::filesystem::path dir = TempDir("full");
    const OutputSummary s = WriteSimulation(Small(), dir, {.points_csv = true});
    // capture.pcapng, hatchd.yaml, points.csv, truth.json.
    ASSERT_EQ(s.files.size(), 4U);
    EXPECT_TRUE(std::filesystem::exists(dir / "capture.pcapng"));
    EXPECT_TRUE(std::filesystem::exists(dir / "hatchd.yaml"));
    EXPECT_EQ(s.stats.cycles, 2U);

    std::ifstream truth_in(dir / "truth.json");
    const nlohmann::json truth = nlohmann::json::parse(truth_in);
    ASSERT_EQ(truth["cycles"].size(), 2U);
    EXPECT_EQ(truth["scene"]["hatch"]["width_m"], 2.9);

    // Independently: echoes fired within the scan windows.
    Simulator sim(Small());
    struct Count : SimSink {
        const Simulator* sim = nullptr;
        std::uint64_t n = 0;
        SimFiring first{};
        void OnFiring(const SimFiring& f) override {
            const CycleTruth& c = sim->truth()[static_cast<std::size_t>(f.cycle)];
            if (f.host_time_ns < c.scan_start_ns || f.host_time_ns > c.scan_end_ns) {
                return;
            }
            for (float d : f.distance_m[0]) {
                if (d > 0.0F && n++ == 0) {
                    first = f;
                }
            }
        }
    } count;
    count.sim = &sim;
    sim.Run(count);

    std::ifstream csv(dir / "points.csv");
    std::string line;
    std::getline(csv, line);
    EXPECT_EQ(line, "t_s,cycle,laser,x_m,y_m,z_m,distance_m,intensity,pan_deg,tilt_deg");
    std::getline(csv, line);
    std::uint64_t rows = 1;
    std::string extra;
    while (std::getline(csv, extra)) {
        ++rows;
    }
    EXPECT_EQ(rows, count.n);
    ASSERT_GT(rows, 10000U);

    // The first row is the first echo, converted to P.
    std::istringstream row(line);
    std::string field;
    std::vector<double> v;
    while (std::getline(row, field, ',')) {
        v.push_back(std::stod(field));
    }
    ASSERT_EQ(v.size(), 10U);
    const int laser = static_cast<int>(v[2]);
    const Eigen::Vector3d p = sim.PointInP(count.first, 0, laser);
    EXPECT_NEAR(v[3], p.x(), 1e-5);
    EXPECT_NEAR(v[4], p.y(), 1e-5);
    EXPECT_NEAR(v[5], p.z(), 1e-5);
    std::filesystem::remove_all(dir);
}

TEST(SimOutputTest, TruthOnlyAndFileErrors) {
    const std::filesystem::path dir = TempDir("truth");
    const OutputSummary s = WriteSimulation(Small(), dir, {.capture = false});
    ASSERT_EQ(s.files.size(), 1U);
    EXPECT_TRUE(std::filesystem::exists(dir / "truth.json"));
    EXPECT_FALSE(std::filesystem::exists(dir / "points.csv"));
    std::filesystem::remove_all(dir);
    // A directory that cannot be created (a regular file is in the way).
    const std::filesystem::path blocker = TempDir("blocker");
    std::ofstream(blocker) << "x";
    EXPECT_THROW(WriteSimulation(Small(), blocker / "sub"), std::runtime_error);
    std::filesystem::remove(blocker);
}

// /dev/full takes open(2) and fails every write(2) with ENOSPC, like a disk that is full; the
// capture file of an output folder is made a link to it.
std::filesystem::path FullDiskCapture(const std::filesystem::path& dir) {
    std::filesystem::remove_all(dir);
    std::filesystem::create_directories(dir);
    const std::filesystem::path capture = dir / "capture.pcapng";
    std::filesystem::create_symlink("/dev/full", capture);
    return capture;
}

TEST(SimOutputTest, ACaptureThatCannotBeWrittenThrowsNamingIt) {
    const std::filesystem::path dir = TempDir("full_disk");
    const std::filesystem::path capture = FullDiskCapture(dir);
    std::string what;
    try {
        (void)WriteSimulation(Small(), dir, {});
    } catch (const std::runtime_error& e) {
        what = e.what();
    }
    EXPECT_NE(what.find(capture.string()), std::string::npos) << what;
    EXPECT_NE(what.find(std::strerror(ENOSPC)), std::string::npos) << what;
    // A run that lost its capture leaves no hatchd.yaml or truth.json that would look complete.
    EXPECT_FALSE(std::filesystem::exists(dir / "hatchd.yaml"));
    EXPECT_FALSE(std::filesystem::exists(dir / "truth.json"));
    std::filesystem::remove_all(dir);
}

TEST(SimOutputTest, TheBinaryExitsNonZeroNamingACaptureItCannotWrite) {
    const std::filesystem::path dir = TempDir("full_disk_cli");
    const std::filesystem::path capture = FullDiskCapture(dir);
    const std::string cmd = std::string(HATCH_SIM_BIN) + " " + HATCH_SCENES_DIR +
                            "/railcar-s1-empty.yaml --out " + dir.string() + " 2>&1";
    std::string out;
    FILE* p = ::popen(cmd.c_str(), "r");
    ASSERT_NE(p, nullptr);
    std::array<char, 4096> buf{};
    std::size_t n = 0;
    while ((n = std::fread(buf.data(), 1, buf.size(), p)) > 0) {
        out.append(buf.data(), n);
    }
    const int status = ::pclose(p);
    ASSERT_TRUE(WIFEXITED(status)) << out;
    EXPECT_EQ(WEXITSTATUS(status), 1) << out;
    EXPECT_NE(out.find("hatch-sim: capture: cannot write '" + capture.string() +
                       "': " + std::strerror(ENOSPC)),
              std::string::npos)
        << out;
    EXPECT_EQ(out.find("wrote"), std::string::npos) << out;
    std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace hatch::sim
