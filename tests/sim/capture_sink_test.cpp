// hatch-sim's capture checked by a dissector the project did not write (issue 10 "Checks"):
// tshark reads it without malformed packets or checksum errors, sees the Modbus/TCP polling,
// and counts the M8 bytes the sink says it wrote in the TCP stream from port 4141.
#include "hatch/sim/capture_sink.hpp"
#include "hatch/sim/output.hpp"
#include "hatch/sim/scene.hpp"

#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <string>

namespace hatch::sim {
namespace {

namespace fs = std::filesystem;

std::string Shell(const std::string& cmd) {
    std::string out;
    FILE* p = ::popen(cmd.c_str(), "r");
    if (p == nullptr) {
        return out;
    }
    char buf[1 << 14];
    while (std::size_t n = std::fread(buf, 1, sizeof buf, p)) {
        out.append(buf, n);
    }
    ::pclose(p);
    return out;
}

Scene SmallScene() {
    Scene s;
    s.hatch.length_m = 14.0;
    s.hatch.width_m = 2.9;
    s.hatch.centre_xy_m = {0.5, 0.2};
    s.hatch.depth_m = 7.0;
    s.hatch.wall_depth_m = 3.0;
    s.hatch.deck_depth_m = 8.0;
    s.hatch.floor_depth_m = 10.0;
    s.surround.depth_m = 8.0;
    s.cargo.level_depth_m = 9.0;
    s.pt.sweep_from_deg = -20.0;
    s.pt.sweep_to_deg = 20.0;
    s.pt.speed_deg_s = 40.0;
    s.pt.return_speed_deg_s = 80.0;
    s.cycles.count = 1;
    s.cycles.period_s = 2.0;
    return s;
}

class SimCapture : public ::testing::TestWithParam<bool> {};  // M8 over UDP?

TEST_P(SimCapture, TsharkFindsNoErrorsAndCountsTheM8Bytes) {
    if (Shell("command -v tshark").empty()) {
        GTEST_SKIP() << "tshark is not installed (tools/install-deps.sh installs it)";
    }
    const bool udp = GetParam();
    const fs::path dir = fs::temp_directory_path() /
                         ("sim_capture_test_" + std::to_string(::getpid()) + (udp ? "_udp" : ""));
    OutputOptions opt;
    opt.m8_udp = udp;
    (void)WriteSimulation(SmallScene(), dir, opt);
    const std::string cap = (dir / "capture.pcapng").string();
    const std::string base = "tshark -n -r " + cap +
                             " -o tcp.check_checksum:TRUE -o ip.check_checksum:TRUE"
                             " -o udp.check_checksum:TRUE ";
    // No malformed packet, no checksum or other error-level expert info.
    EXPECT_EQ(
        Shell(
            base +
            "-Y '_ws.malformed || _ws.expert.severity >= error' 2>&1 | grep -v 'Running as user'"),
        "");
    // The PT polling: Modbus/TCP read requests and responses, function code 3.
    const std::string modbus =
        Shell(base + "-Y 'mbtcp && modbus.func_code == 3' 2>/dev/null | wc -l");
    EXPECT_GT(std::stoul(modbus), 100U) << modbus;
    // Every M8 packet byte is in the TCP stream from 4141 (or in reassembled UDP datagrams).
    const std::string field = udp ? "udp.length" : "tcp.len";
    const std::string filter = udp ? "udp.srcport == 4141" : "tcp.srcport == 4141 && tcp.len > 0";
    const std::string sum = Shell(base + "-Y '" + filter + "' -T fields -e " + field +
                                  " 2>/dev/null | awk '{s += $1} END {print s + 0}'");
    Simulator sim(SmallScene());
    const uint64_t firings_in_packets = [&] {
        struct Count : SimSink {
            uint64_t n = 0;
            void OnFiring(const SimFiring&) override { ++n; }
        } c;
        sim.Run(c);
        return c.n / 50 * 50;
    }();
    const uint64_t m8_bytes = firings_in_packets / 50 * 6632;
    // UDP lengths include the 8-byte UDP header of each datagram.
    const uint64_t expected = udp ? m8_bytes + 8 * (firings_in_packets / 50) : m8_bytes;
    EXPECT_EQ(std::stoull(sum), expected);
    fs::remove_all(dir);
}

INSTANTIATE_TEST_SUITE_P(TcpAndUdp, SimCapture, ::testing::Values(false, true));

}  // namespace
}  // namespace hatch::sim
