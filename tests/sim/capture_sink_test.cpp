// hatch-sim's capture checked by a dissector the project did not write:
// tshark reads it without malformed packets or checksum errors, sees the Modbus/TCP polling,
// and counts the M8 bytes the sink says it wrote in the TCP stream from port 4141.
#include "hatch/sim/capture_sink.hpp"
#include "hatch/capture/capture_replay.hpp"
#include "hatch/capture/file_reader.hpp"
#include "hatch/sim/output.hpp"
#include "hatch/sim/scene.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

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

/// A capture of `scene` in a temporary directory, read back by the project's own replayer.
struct ReadBack {
    OutputSummary summary;
    capture::CaptureStats stats;
    std::vector<capture::ModbusExchange> exchanges;
    uint64_t m8_bytes = 0;     ///< stream bytes delivered (TCP)
    uint64_t datagrams = 0;    ///< M8 datagrams delivered whole (UDP)
    bool time_ordered = true;  ///< every frame stamped no earlier than the one before
    std::vector<uint8_t> file;
};

ReadBack SimulateAndRead(const Scene& scene, bool udp, const std::string& tag) {
    const fs::path dir =
        fs::temp_directory_path() / ("sim_capture_read_" + std::to_string(::getpid()) + "_" + tag);
    OutputOptions opt;
    opt.m8_udp = udp;
    ReadBack r;
    r.summary = WriteSimulation(scene, dir, opt);
    const std::string path = (dir / "capture.pcapng").string();
    {
        std::ifstream in(path, std::ios::binary);
        r.file.assign(std::istreambuf_iterator<char>(in), {});
    }
    {
        capture::CaptureFileReader reader = capture::CaptureFileReader::Open(path);
        capture::CaptureRecord rec;
        int64_t last = 0;
        while (reader.Next(rec) == capture::ReadStatus::kRecord) {
            r.time_ordered = r.time_ordered && rec.time_ns >= last;
            last = rec.time_ns;
        }
    }
    capture::CaptureSinks sinks;
    sinks.on_m8_stream = [&](const capture::StreamEvent& e) {
        if (e.kind == capture::StreamEvent::Kind::kData) {
            r.m8_bytes += e.bytes.size();
        }
    };
    sinks.on_m8_datagram = [&](const capture::Datagram&) { ++r.datagrams; };
    sinks.on_modbus = [&](const capture::ModbusExchange& x) { r.exchanges.push_back(x); };
    capture::CaptureReplayer replayer(capture::CaptureReplayConfig{}, sinks);
    capture::CaptureFileReader reader = capture::CaptureFileReader::Open(path);
    (void)replayer.Run(reader);
    r.stats = replayer.stats();
    fs::remove_all(dir);
    return r;
}

TEST(SimCaptureLoss, TcpSegmentsMissingFromTheCaptureLeaveHolesOfTheirBytes) {
    Scene scene = SmallScene();
    const ReadBack clean = SimulateAndRead(scene, false, "tcp_clean");
    EXPECT_EQ(clean.stats.m8_tcp.holes, 0U);
    EXPECT_EQ(clean.summary.capture_loss.tcp_segments_lost, 0U);
    scene.capture.tcp_segment_loss_probability = 0.01;
    const ReadBack lossy = SimulateAndRead(scene, false, "tcp_lossy");
    const CaptureLossStats& l = lossy.summary.capture_loss;
    // About 1 % of some 10,000 segments (6632-byte packets in 1448-byte segments).
    ASSERT_GT(l.tcp_segments, 8000U);
    EXPECT_EQ(l.tcp_segments, clean.summary.capture_loss.tcp_segments);
    EXPECT_GT(l.tcp_segments_lost, l.tcp_segments / 200);
    EXPECT_LT(l.tcp_segments_lost, l.tcp_segments / 50);
    // Each lost segment is a jump in the sequence numbers: the bytes that reach the reader plus
    // the holes it reports are the whole stream, and neighbouring losses merge into one hole.
    EXPECT_EQ(lossy.m8_bytes + lossy.stats.m8_tcp.hole_bytes, clean.m8_bytes);
    EXPECT_GE(lossy.stats.m8_tcp.holes, 1U);
    EXPECT_LE(lossy.stats.m8_tcp.holes, l.tcp_segments_lost);
    EXPECT_LE(lossy.stats.m8_tcp.hole_bytes, l.tcp_segments_lost * 1448U);
    EXPECT_GE(lossy.stats.m8_tcp.hole_bytes, lossy.stats.m8_tcp.holes);
    // The PT's own connection loses nothing.
    EXPECT_EQ(lossy.exchanges.size(), clean.exchanges.size());
    EXPECT_TRUE(lossy.time_ordered);
    // Reproducible from the seed; another seed loses other segments.
    EXPECT_EQ(SimulateAndRead(scene, false, "tcp_again").file, lossy.file);
    scene.seed += 1;
    EXPECT_NE(SimulateAndRead(scene, false, "tcp_other").file, lossy.file);
}

TEST(SimCaptureLoss, UdpDatagramsAndSingleFragmentsLoseWholeDatagrams) {
    Scene scene = SmallScene();
    const ReadBack clean = SimulateAndRead(scene, true, "udp_clean");
    const uint64_t sent = clean.summary.capture_loss.udp_datagrams;
    ASSERT_GT(sent, 1500U);
    EXPECT_EQ(clean.datagrams, sent);
    // A 6632-byte packet goes in five fragments at MTU 1500.
    EXPECT_EQ(clean.summary.capture_loss.ip_fragments, 5 * sent);

    scene.capture.udp_datagram_loss_probability = 0.02;
    const ReadBack whole = SimulateAndRead(scene, true, "udp_whole");
    const CaptureLossStats& w = whole.summary.capture_loss;
    EXPECT_GT(w.udp_datagrams_lost, sent / 100);
    EXPECT_LT(w.udp_datagrams_lost, sent / 25);
    EXPECT_EQ(whole.datagrams, sent - w.udp_datagrams_lost);
    EXPECT_EQ(whole.stats.defrag.timed_out + whole.stats.defrag.evicted, 0U);  // none partial

    scene.capture.udp_datagram_loss_probability = 0.0;
    scene.capture.ip_fragment_loss_probability = 0.01;
    const ReadBack frag = SimulateAndRead(scene, true, "udp_frag");
    const CaptureLossStats& f = frag.summary.capture_loss;
    EXPECT_EQ(f.udp_datagrams_lost, 0U);
    EXPECT_GT(f.ip_fragments_lost, f.ip_fragments / 200);
    EXPECT_LT(f.ip_fragments_lost, f.ip_fragments / 50);
    EXPECT_LE(f.datagrams_lost_by_fragment, f.ip_fragments_lost);
    // One missing fragment loses its datagram at reassembly.
    EXPECT_EQ(frag.datagrams, sent - f.datagrams_lost_by_fragment);
    EXPECT_EQ(frag.stats.defrag.fragments, f.ip_fragments - f.ip_fragments_lost);
    EXPECT_TRUE(frag.time_ordered);
}

/// The PT's reply timing: each exchange's request and response around the sample instant, which
/// is on the poll grid (start_unix_s + j / poll_rate_hz).
TEST(SimCaptureTiming, ReplyDelaysAndTheSamplePointPlaceTheExchange) {
    Scene scene = SmallScene();
    const double period_ns = 1e9 / scene.pt.poll_rate_hz;
    const auto grid_offset_ns = [&](int64_t t_ns) {
        const double rel = static_cast<double>(t_ns) - scene.start_unix_s * 1e9;
        return rel - std::round(rel / period_ns) * period_ns;
    };
    {
        // The default: 0.4 ms, centred on the sample, as before the keys existed.
        const ReadBack r = SimulateAndRead(scene, false, "timing_default");
        ASSERT_GT(r.exchanges.size(), 50U);
        for (const capture::ModbusExchange& x : r.exchanges) {
            ASSERT_EQ(x.response_time_ns - x.request_time_ns, 400'000);
            ASSERT_NEAR(grid_offset_ns(x.SampleTimeNs()), 0.0, 2.0);
        }
    }
    scene.pt.reply_delay_ms = {2.0, 5.0};
    for (const SamplePoint point :
         {SamplePoint::kRequest, SamplePoint::kMidpoint, SamplePoint::kReply}) {
        scene.pt.sample_point = point;
        const ReadBack r =
            SimulateAndRead(scene, false, "timing_" + std::to_string(static_cast<int>(point)));
        ASSERT_GT(r.exchanges.size(), 50U);
        double min_ms = 1e9, max_ms = 0.0;
        for (const capture::ModbusExchange& x : r.exchanges) {
            const double delay_ms =
                static_cast<double>(x.response_time_ns - x.request_time_ns) * 1e-6;
            min_ms = std::min(min_ms, delay_ms);
            max_ms = std::max(max_ms, delay_ms);
            const int64_t at = point == SamplePoint::kRequest ? x.request_time_ns
                               : point == SamplePoint::kReply ? x.response_time_ns
                                                              : x.SampleTimeNs();
            ASSERT_NEAR(grid_offset_ns(at), 0.0, 2.0) << static_cast<int>(point);
        }
        // Uniform in [2, 5] ms: over a hundred exchanges it spans most of the interval.
        EXPECT_GE(min_ms, 2.0);
        EXPECT_LE(max_ms, 5.0);
        EXPECT_LT(min_ms, 2.5);
        EXPECT_GT(max_ms, 4.5);
        // A request 5 ms before its sample is still written in time order.
        EXPECT_TRUE(r.time_ordered);
    }
}

TEST(SimCaptureConfig, ConfigErrorsGoIntoHatchdYamlOnly) {
    Scene scene = SmallScene();
    scene.pt.latency_s = 0.04;
    const std::string plain = HatchdConfigYaml(scene, false);
    EXPECT_NE(plain.find("latency_ms: 40\n"), std::string::npos) << plain;
    EXPECT_NE(plain.find("rpy_deg: [0, 90, 0]"), std::string::npos) << plain;
    scene.config_error.pt_latency_ms = -3.0;
    scene.config_error.mount_rpy_deg = {0.2, -0.3, 0.25};
    const std::string off = HatchdConfigYaml(scene, false);
    EXPECT_NE(off.find("latency_ms: 37\n"), std::string::npos) << off;
    EXPECT_NE(off.find("rpy_deg: [0.2, 89.7, 0.25]"), std::string::npos) << off;
    // The physics keeps the truth: the same firings with and without the errors.
    Scene truth = SmallScene();
    truth.pt.latency_s = 0.04;
    const ReadBack a = SimulateAndRead(truth, false, "cfg_truth");
    const ReadBack b = SimulateAndRead(scene, false, "cfg_off");
    EXPECT_EQ(a.file, b.file);
}

TEST(SimCaptureConfig, AYawBeyondThreeDegreesWidensTheHoughWindow) {
    Scene scene = SmallScene();
    scene.hatch.yaw_deg = 2.5;
    EXPECT_EQ(HatchdConfigYaml(scene, false).find("hough_half_range_deg"), std::string::npos);
    scene.hatch.yaw_deg = -4.6;
    EXPECT_NE(HatchdConfigYaml(scene, false).find("hough_half_range_deg: 7\n"), std::string::npos);
}

}  // namespace
}  // namespace hatch::sim
