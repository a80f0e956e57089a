// Replay: the box-hatch traffic written as a capture the way tcpdump would record it on the
// crane PC (M8 TCP stream from port 4141 in 1448-byte segments, Modbus/TCP polling of the PT),
// played back through hatch::daemon::Replay and through the hatchd binary.
#include "replay.hpp"

#include "box_traffic.hpp"
#include "hatch/capture/capture_writer.hpp"
#include "hatch/m8/csv.hpp"
#include "hatch/pt/register_map.hpp"
#include "http_get.hpp"
#include "version.hpp"

#include <gtest/gtest.h>

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <csignal>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <optional>
#include <span>
#include <sstream>

namespace hatch::daemon {
namespace {

namespace fs = std::filesystem;
using capture::CaptureFileWriter;
using capture::Endpoint;
using capture::Ipv4;

const char* kConfigYaml = R"(
geofence: {x_m: [-10, 10], y_m: [-8, 8], z_m: [5, 13]}
scan: {min_sweep_deg: 20, trigger: command, speed_deg_s: 20}
)";

// The PT registers of a sample: the default map (int32 0.01 deg at 0 and 2, status at 4).
std::vector<uint16_t> Registers(const pt::RegisterMap& map, const pt::PtSample& s) {
    std::vector<uint16_t> regs(5, 0);
    std::array<uint16_t, 2> w{};
    map.EncodeValue(pt::Signal::kPanPos, s.pan_rad / test::kDeg, w);
    regs[0] = w[0];
    regs[1] = w[1];
    map.EncodeValue(pt::Signal::kTiltPos, s.tilt_rad / test::kDeg, w);
    regs[2] = w[0];
    regs[3] = w[1];
    return regs;
}

enum class Transport { kTcp, kUdp };

// The crane PC's flows as tcpdump records them: the M8 stream (or its datagrams) and the PT's
// Modbus/TCP. Addresses only label the flows inside the file; nothing is sent anywhere.
const Endpoint kHost{Ipv4(127, 0, 0, 1), 50000, {}};
const Endpoint kM8{Ipv4(127, 0, 0, 2), 4141, {}};
const Endpoint kPtClient{Ipv4(127, 0, 0, 1), 50001, {}};
const Endpoint kPt{Ipv4(127, 0, 0, 3), 502, {}};

// The sequence numbers a capture's two connections ended at (TcpStreamWriter's next ones): where
// the next part of the same recording goes on.
struct FlowSeqs {
    capture::TcpWriterConfig m8, pt;
};

struct Flows {
    explicit Flows(CaptureFileWriter& out, const FlowSeqs& seqs = {}, const Endpoint& host = kHost)
        : m8_tcp(out, host, kM8, {}, seqs.m8),
          pt_tcp(out, kPtClient, kPt, {}, seqs.pt),
          modbus(pt_tcp) {}
    FlowSeqs Next() const {
        FlowSeqs next;
        next.m8.server_isn = m8_tcp.server_next_seq() - 1;
        next.m8.client_isn = m8_tcp.client_next_seq() - 1;
        next.pt.server_isn = pt_tcp.server_next_seq() - 1;
        next.pt.client_isn = pt_tcp.client_next_seq() - 1;
        return next;
    }
    capture::TcpStreamWriter m8_tcp;
    capture::TcpStreamWriter pt_tcp;
    capture::ModbusTcpWriter modbus;
};

// Writes the traffic into `flows`; returns the PT samples as replay will decode them (quantised
// angles). `udp_to`: the host's end of the M8 datagrams.
std::vector<test::Event> WriteTraffic(CaptureFileWriter& out,
                                      Flows& flows,
                                      std::span<const test::Event> traffic,
                                      const pt::RegisterMap& map,
                                      Transport transport,
                                      const Endpoint& udp_to = kHost) {
    std::vector<test::Event> decoded;
    uint16_t ip_id = 1;
    for (const test::Event& e : traffic) {
        if (e.is_packet) {
            if (transport == Transport::kTcp) {
                flows.m8_tcp.Send(e.t_ns, e.bytes);
            } else {
                capture::WriteUdp(out, e.t_ns, kM8, udp_to, e.bytes, ip_id++);
            }
            decoded.push_back(e);
        } else {
            const auto regs = Registers(map, e.sample);
            flows.modbus.Read(e.t_ns - 100'000, e.t_ns + 100'000, 1, 3, 0, regs);
            pt::PtReading r;
            (void)map.Decode(pt::Table::kHolding, 0, regs, r);
            test::Event d = e;
            d.sample.pan_rad = r.pan_rad;
            d.sample.tilt_rad = r.tilt_rad;
            d.sample.uncertainty_ns = 100'000;
            decoded.push_back(d);
        }
    }
    return decoded;
}

// Writes the traffic as one capture, its connections opening in it; returns the PT samples as
// replay will decode them.
std::vector<test::Event> WriteCapture(const std::string& path,
                                      const std::vector<test::Event>& traffic,
                                      const pt::RegisterMap& map,
                                      bool pcapng,
                                      Transport transport) {
    capture::CaptureWriterConfig wc;
    wc.format = pcapng ? capture::FileFormat::kPcapng : capture::FileFormat::kPcapNano;
    CaptureFileWriter out = CaptureFileWriter::Create(path, wc);
    Flows flows(out);
    const int64_t t0 = traffic.front().t_ns - 1'000'000;
    if (transport == Transport::kTcp) {
        flows.m8_tcp.Open(t0);
    }
    flows.pt_tcp.Open(t0);
    std::vector<test::Event> decoded = WriteTraffic(out, flows, traffic, map, transport);
    out.Flush();
    return decoded;
}

struct ReplayFixture : ::testing::Test {
    static void SetUpTestSuite() {
        traffic_ = new std::vector<test::Event>(test::MakeTraffic(test::BoxScene{}));
    }
    static void TearDownTestSuite() { delete traffic_; }
    static std::vector<test::Event>* traffic_;

    void SetUp() override {
        dir_ = fs::temp_directory_path() /
               ("hatchd_replay_" + std::to_string(::getpid()) + "_" +
                ::testing::UnitTest::GetInstance()->current_test_info()->name());
        fs::create_directories(dir_);
        std::ofstream(dir_ / "hatchd.yaml") << kConfigYaml;
        config_ = ParseConfig(kConfigYaml, "test");
    }
    void TearDown() override { fs::remove_all(dir_); }

    // How the second file of a recording cut in two begins.
    struct SecondPart {
        bool handshake = false;           // its M8 connection opens afresh
        uint32_t lost_bytes = 0;          // M8 bytes the capture lost at the boundary
        uint16_t host_port = kHost.port;  // the host's end of the M8 flow
    };

    // The traffic in two files cut at its middle, as tcpdump -C cuts a recording: the first
    // opens the connections, the second goes on with them mid-stream, as `second` says, from
    // the first's last record time on. Both replayed in order.
    ReplayReport ReplayTwoParts(Transport transport,
                                const SecondPart& second,
                                std::vector<nlohmann::json>& cycles) {
        const pt::RegisterMap map(config_.pt.registers);
        const std::span<const test::Event> all(*traffic_);
        const std::size_t mid = all.size() / 2;
        const std::string first = (dir_ / "part1.pcapng").string(),
                          next = (dir_ / "part2.pcapng").string();
        FlowSeqs seqs;
        {
            CaptureFileWriter out = CaptureFileWriter::Create(first, {});
            Flows flows(out);
            const int64_t t0 = all.front().t_ns - 1'000'000;
            if (transport == Transport::kTcp) {
                flows.m8_tcp.Open(t0);
            }
            flows.pt_tcp.Open(t0);
            (void)WriteTraffic(out, flows, all.first(mid), map, transport);
            out.Flush();
            seqs = flows.Next();
        }
        seqs.m8.server_isn += second.lost_bytes;
        Endpoint host = kHost;
        host.port = second.host_port;
        CaptureFileWriter out = CaptureFileWriter::Create(next, {});
        Flows flows(out, seqs, host);
        if (second.handshake) {
            flows.m8_tcp.Open(all[mid - 1].t_ns);
        }
        (void)WriteTraffic(out, flows, all.subspan(mid), map, transport, host);
        out.Flush();
        return Replay(config_, {first, next}, {},
                      [&](const nlohmann::json& j) { cycles.push_back(j); });
    }

    std::vector<nlohmann::json> ReplayFile(const std::string& path) {
        std::vector<nlohmann::json> cycles;
        (void)Replay(config_, {path}, {}, [&](const nlohmann::json& j) { cycles.push_back(j); });
        return cycles;
    }

    fs::path dir_;
    DaemonConfig config_;
};
std::vector<test::Event>* ReplayFixture::traffic_ = nullptr;

// The engine fed directly with the same (quantised) traffic, as the live path would feed it.
std::vector<nlohmann::json> Direct(const DaemonConfig& config, const std::vector<test::Event>& ev) {
    std::vector<nlohmann::json> out;
    ScanEngine engine(EngineConfigFrom(config), [&](const CycleResult& r, const CycleContext& c) {
        out.push_back(CycleToJson(r, c));
    });
    test::FeedAll(engine, ev);
    return out;
}

void ExpectSameCycles(const std::vector<nlohmann::json>& a, const std::vector<nlohmann::json>& b) {
    ASSERT_EQ(a.size(), b.size());
    for (std::size_t i = 0; i < a.size(); ++i) {
        EXPECT_EQ(a[i]["found"], b[i]["found"]) << i;
        EXPECT_EQ(a[i]["corners_p"], b[i]["corners_p"]) << i;  // bit for bit
        EXPECT_EQ(a[i]["points"]["voxels"], b[i]["points"]["voxels"]) << i;
        EXPECT_EQ(a[i]["scan"]["start"], b[i]["scan"]["start"]) << i;
    }
}

// The capture side of the chain, shared by replay and decode: what it hands on for each kind of
// stream event and datagram.
struct FramingLog {
    std::vector<std::pair<uint32_t, int64_t>> packets;  // the stamp's seconds, time
    std::vector<std::pair<uint64_t, int64_t>> gaps;     // bytes, time
    CaptureM8Framing framing{[this](std::span<const uint8_t> p, int64_t t) {
                                 m8::Header h;
                                 EXPECT_TRUE(m8::ReadHeader(p, h));
                                 EXPECT_EQ(p.size(), h.size);
                                 packets.emplace_back(h.seconds, t);
                             },
                             [this](uint64_t bytes, int64_t t) { gaps.emplace_back(bytes, t); }};
    void Stream(capture::StreamEvent::Kind kind,
                uint32_t id,
                int64_t t,
                std::span<const uint8_t> bytes = {},
                uint64_t missing = 0,
                bool mid_stream = false) {
        capture::StreamEvent ev;
        ev.kind = kind;
        ev.stream_id = id;
        ev.time_ns = t;
        ev.bytes = bytes;
        ev.missing_bytes = missing;
        ev.mid_stream = mid_stream;
        framing.OnStream(ev);
    }
};

TEST(CaptureM8Framing, EachStreamIsFramedOnItsOwnAndEveryLossIsAGap) {
    using Kind = capture::StreamEvent::Kind;
    const auto packet = [](uint32_t seconds) {
        m8::PacketSpec spec;
        spec.stamp_seconds = seconds;
        std::vector<uint8_t> bytes(m8::EncodedSize(spec));
        m8::EncodePacket(spec, bytes);
        return bytes;
    };
    const std::vector<uint8_t> a = packet(100), b = packet(200);
    const std::size_t half = a.size() / 2;
    FramingLog log;
    log.Stream(Kind::kOpen, 1, 10);  // the first connection of the capture: nothing lost
    log.Stream(Kind::kData, 1, 11, std::span(a).first(half));
    // A second connection interleaved with the first: its bytes never join the first's packet.
    log.Stream(Kind::kOpen, 2, 12);
    log.Stream(Kind::kData, 2, 13, std::span(b).first(half));
    log.Stream(Kind::kData, 1, 14, std::span(a).subspan(half));
    log.Stream(Kind::kData, 2, 15, std::span(b).subspan(half));
    // A hole in stream 2: the packet it cuts is dropped and the hole's size handed on.
    log.Stream(Kind::kData, 2, 16, std::span(a).first(100));
    log.Stream(Kind::kHole, 2, 17, {}, 5000);
    log.Stream(Kind::kData, 2, 18, a);
    log.Stream(Kind::kClose, 1, 19);
    log.Stream(Kind::kClose, 2, 19);
    EXPECT_EQ(log.packets,
              (std::vector<std::pair<uint32_t, int64_t>>{{100, 14}, {200, 15}, {100, 18}}));
    EXPECT_EQ(log.gaps, (std::vector<std::pair<uint64_t, int64_t>>{{0, 12}, {5000, 17}}));

    // A capture that starts inside a connection lost what came before it.
    FramingLog late;
    late.Stream(Kind::kOpen, 7, 20, {}, 0, true);
    EXPECT_EQ(late.gaps, (std::vector<std::pair<uint64_t, int64_t>>{{0, 20}}));

    // Datagrams: exactly one packet each, else counted and dropped.
    capture::Datagram d;
    d.time_ns = 30;
    d.payload = a;
    late.framing.OnDatagram(d);
    std::vector<uint8_t> longer = a;
    longer.push_back(0);
    d.payload = longer;
    late.framing.OnDatagram(d);
    EXPECT_EQ(late.packets, (std::vector<std::pair<uint32_t, int64_t>>{{100, 30}}));
    EXPECT_EQ(late.framing.datagram_rejects(), 1u);
}

TEST_F(ReplayFixture, PcapngTcpReplaysToTheSameCyclesAsTheDirectFeed) {
    const pt::RegisterMap map(config_.pt.registers);
    const std::string path = (dir_ / "capture.pcapng").string();
    const auto decoded = WriteCapture(path, *traffic_, map, true, Transport::kTcp);
    const auto replayed = ReplayFile(path);
    ASSERT_EQ(replayed.size(), 2U);
    for (const auto& c : replayed) {
        EXPECT_TRUE(c["found"]) << c.dump();
    }
    ExpectSameCycles(replayed, Direct(config_, decoded));
}

TEST_F(ReplayFixture, ClassicPcapAndFragmentedUdpGiveTheSameCycles) {
    const pt::RegisterMap map(config_.pt.registers);
    const std::string ng = (dir_ / "a.pcapng").string(), pc = (dir_ / "a.pcap").string(),
                      udp = (dir_ / "udp.pcapng").string();
    (void)WriteCapture(ng, *traffic_, map, true, Transport::kTcp);
    (void)WriteCapture(pc, *traffic_, map, false, Transport::kTcp);
    (void)WriteCapture(udp, *traffic_, map, true, Transport::kUdp);
    const auto a = ReplayFile(ng);
    ExpectSameCycles(a, ReplayFile(pc));
    ExpectSameCycles(a, ReplayFile(udp));
}

TEST_F(ReplayFixture, TheHatchdBinaryPrintsOneJsonLinePerCycle) {
    const pt::RegisterMap map(config_.pt.registers);
    const std::string path = (dir_ / "capture.pcapng").string();
    (void)WriteCapture(path, *traffic_, map, true, Transport::kTcp);
    const std::string cmd = std::string(HATCH_BINARY_DIR) + "/src/daemon/hatchd replay --config " +
                            (dir_ / "hatchd.yaml").string() + " " + path + " 2>" +
                            (dir_ / "log.txt").string();
    FILE* p = ::popen(cmd.c_str(), "r");
    ASSERT_NE(p, nullptr);
    std::string out;
    char buf[4096];
    while (std::size_t n = std::fread(buf, 1, sizeof buf, p)) {
        out.append(buf, n);
    }
    const int status = ::pclose(p);
    EXPECT_EQ(WEXITSTATUS(status), 0);
    std::istringstream lines(out);
    std::string line;
    int cycles = 0;
    while (std::getline(lines, line)) {
        const auto j = nlohmann::json::parse(line);
        EXPECT_EQ(j["type"], "cycle");
        EXPECT_EQ(j["seq"], ++cycles);
        EXPECT_TRUE(j["found"]) << line;
    }
    EXPECT_EQ(cycles, 2);
}

TEST_F(ReplayFixture, DecodePrintsOneCsvRowPerReturnZeroPoint) {
    const pt::RegisterMap map(config_.pt.registers);
    const std::string path = (dir_ / "capture.pcapng").string();
    (void)WriteCapture(path, *traffic_, map, true, Transport::kTcp);
    // Expected: every nonzero return-0 distance of every packet (the default selection).
    std::size_t expected = 0;
    m8::DecodedPacket pkt;
    for (const test::Event& e : *traffic_) {
        if (e.is_packet && m8::DecodePacket(e.bytes, {}, pkt) == m8::Reject::kNone) {
            for (const m8::Firing& f : pkt.firings) {
                for (uint32_t d : f.distance_raw[0]) {
                    expected += d != 0 ? 1U : 0U;
                }
            }
        }
    }
    const std::string cmd =
        std::string(HATCH_BINARY_DIR) + "/src/daemon/hatchd decode " + path + " 2>/dev/null";
    FILE* p = ::popen(cmd.c_str(), "r");
    ASSERT_NE(p, nullptr);
    std::size_t rows = 0;
    std::string first;
    char buf[1 << 16];
    std::string pending;
    while (std::size_t n = std::fread(buf, 1, sizeof buf, p)) {
        pending.append(buf, n);
        std::size_t pos;
        while ((pos = pending.find('\n')) != std::string::npos) {
            if (rows == 0) {
                first = pending.substr(0, pos);
            }
            ++rows;
            pending.erase(0, pos + 1);
        }
    }
    EXPECT_EQ(WEXITSTATUS(::pclose(p)), 0);
    EXPECT_EQ(first, std::string(m8::DecodeCsvHeader()));
    EXPECT_EQ(rows, expected + 1);  // the header line

    // The same packets as a raw byte stream (what `nc sensor 4141 > raw.bin` records).
    const std::string raw = (dir_ / "raw.bin").string();
    {
        std::ofstream out(raw, std::ios::binary);
        for (const test::Event& e : *traffic_) {
            if (e.is_packet) {
                out.write(reinterpret_cast<const char*>(e.bytes.data()),
                          static_cast<std::streamsize>(e.bytes.size()));
            }
        }
    }
    const std::string raw_cmd =
        std::string(HATCH_BINARY_DIR) + "/src/daemon/hatchd decode " + raw + " 2>/dev/null | wc -l";
    FILE* q = ::popen(raw_cmd.c_str(), "r");
    ASSERT_NE(q, nullptr);
    char count[64] = {};
    ASSERT_NE(std::fgets(count, sizeof count, q), nullptr);
    ::pclose(q);
    EXPECT_EQ(std::stoull(count), expected + 1);
}

// replay --serve: the cycles go to the socket too, and the history stays served after the end
// until SIGTERM, which ends the process cleanly.
TEST_F(ReplayFixture, ServeKeepsTheHistoryOnTheSocketUntilSigterm) {
    const pt::RegisterMap map(config_.pt.registers);
    const std::string path = (dir_ / "capture.pcapng").string();
    (void)WriteCapture(path, *traffic_, map, true, Transport::kTcp);
    // Any free port for the page too: --serve serves it whatever http.enabled says.
    std::ofstream(dir_ / "serve.yaml") << kConfigYaml << "server: {port: 0}\nhttp: {port: 0}\n";
    const std::string hatchd = std::string(HATCH_BINARY_DIR) + "/src/daemon/hatchd";
    const std::string yaml = (dir_ / "serve.yaml").string();
    int err_pipe[2];
    ASSERT_EQ(::pipe(err_pipe), 0);
    const pid_t pid = ::fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
        ::dup2(err_pipe[1], 2);
        const int devnull = ::open("/dev/null", O_WRONLY);
        ::dup2(devnull, 1);
        ::close(err_pipe[0]);
        ::execl(hatchd.c_str(), hatchd.c_str(), "replay", "--serve", "--config", yaml.c_str(),
                path.c_str(), static_cast<char*>(nullptr));
        ::_exit(127);
    }
    ::close(err_pipe[1]);
    // Read the log until the replay is done; it names the port.
    std::string log;
    char buf[4096];
    while (log.find("still serving") == std::string::npos) {
        const ssize_t n = ::read(err_pipe[0], buf, sizeof buf);
        if (n <= 0) {
            break;
        }
        log.append(buf, static_cast<std::size_t>(n));
    }
    const std::size_t at = log.find("serving JSON on 127.0.0.1:");
    ASSERT_NE(at, std::string::npos) << log;
    const int port = std::stoi(log.substr(at + 26));
    // One request for the history over plain TCP on loopback.
    const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in addr{};
    addr.sin_family = AF_INET;
    addr.sin_port = htons(static_cast<uint16_t>(port));
    addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    ASSERT_EQ(::connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr), 0);
    const std::string req = R"({"cmd":"history","n":10,"id":7})"
                            "\n";
    ASSERT_EQ(::write(fd, req.data(), req.size()), static_cast<ssize_t>(req.size()));
    std::string reply;
    while (reply.find('\n') == std::string::npos) {
        const ssize_t n = ::read(fd, buf, sizeof buf);
        ASSERT_GT(n, 0);
        reply.append(buf, static_cast<std::size_t>(n));
    }
    ::close(fd);
    const auto j = nlohmann::json::parse(reply.substr(0, reply.find('\n')));
    EXPECT_TRUE(j["ok"]) << reply;
    EXPECT_EQ(j["id"], 7);
    ASSERT_EQ(j["cycles"].size(), 2U) << reply;
    EXPECT_EQ(j["cycles"][1]["seq"], 2);
    // The page of the same replay: its last cycle is the history's last, its metrics count the
    // two cycles, and a replay has nothing to move.
    const std::size_t page_at = log.find("the page on http://127.0.0.1:");
    ASSERT_NE(page_at, std::string::npos) << log;
    const auto page_port = static_cast<uint16_t>(std::stoi(log.substr(page_at + 29)));
    const test::HttpReply cycle = test::HttpGet(page_port, "/api/cycle");
    ASSERT_EQ(cycle.status, 200) << cycle.head;
    const auto served = nlohmann::json::parse(cycle.body);
    EXPECT_EQ(served["seq"], 2);
    EXPECT_EQ(served["corners_p"], j["cycles"][1]["corners_p"]);
    EXPECT_EQ(served["run_id"], j["cycles"][1]["run_id"]);
    const test::HttpReply metrics = test::HttpGet(page_port, "/metrics");
    ASSERT_EQ(metrics.status, 200) << metrics.head;
    EXPECT_EQ(test::MetricSum(metrics.body, "hatchd_cycles_total"), 2.0) << metrics.body;
    EXPECT_EQ(test::MetricSum(metrics.body, "hatchd_build_info"), 1.0) << metrics.body;
    const test::HttpReply page_status = test::HttpGet(page_port, "/api/status");
    ASSERT_EQ(page_status.status, 200) << page_status.head;
    EXPECT_EQ(nlohmann::json::parse(page_status.body)["version"], hatch::daemon::Version());
    const test::HttpReply view = test::HttpGet(page_port, "/api/view");
    ASSERT_EQ(view.status, 200) << view.head;
    EXPECT_EQ(nlohmann::json::parse(view.body)["seq"], 2) << view.body.substr(0, 200);
    ASSERT_EQ(::kill(pid, SIGTERM), 0);
    int status = 0;
    ASSERT_EQ(::waitpid(pid, &status, 0), pid);
    EXPECT_TRUE(WIFEXITED(status));
    EXPECT_EQ(WEXITSTATUS(status), 0);
    ::close(err_pipe[0]);
}

TEST_F(ReplayFixture, DebugImagesArePngsAndThePlyHoldsEveryVoxel) {
    const pt::RegisterMap map(config_.pt.registers);
    const std::string path = (dir_ / "capture.pcapng").string();
    (void)WriteCapture(path, *traffic_, map, true, Transport::kTcp);
    ReplayOptions opt;
    opt.debug_dir = (dir_ / "debug").string();
    std::vector<nlohmann::json> cycles;
    (void)Replay(config_, {path}, opt, [&](const nlohmann::json& j) { cycles.push_back(j); });
    ASSERT_EQ(cycles.size(), 2U);
    for (const char* suffix : {"_pmx.png", "_pmy.png", "_hough_x.png", "_hough_y.png"}) {
        std::ifstream png(dir_ / "debug" / (std::string("cycle_1") + suffix), std::ios::binary);
        char sig[8] = {};
        png.read(sig, 8);
        EXPECT_EQ(std::string(sig + 1, 3), "PNG") << suffix;
    }
    std::ifstream ply(dir_ / "debug" / "cycle_1_g.ply", std::ios::binary);
    std::string line;
    uint64_t vertices = 0;
    while (std::getline(ply, line) && line != "end_header") {
        if (line.rfind("element vertex ", 0) == 0) {
            vertices = std::stoull(line.substr(15));
        }
    }
    EXPECT_EQ(vertices, cycles[0]["points"]["voxels"].get<uint64_t>());
    const auto header_end = ply.tellg();
    ply.seekg(0, std::ios::end);
    EXPECT_EQ(static_cast<uint64_t>(ply.tellg() - header_end), vertices * 12);
}

TEST_F(ReplayFixture, LoopingPlaysTheCaptureAgainWithSeqCountingOn) {
    const pt::RegisterMap map(config_.pt.registers);
    const std::string path = (dir_ / "capture.pcapng").string();
    (void)WriteCapture(path, *traffic_, map, true, Transport::kTcp);
    ReplayOptions opt;
    opt.loops = 2;
    std::vector<nlohmann::json> cycles;
    (void)Replay(config_, {path}, opt, [&](const nlohmann::json& j) { cycles.push_back(j); });
    ASSERT_EQ(cycles.size(), 4U);
    for (std::size_t i = 0; i < 4; ++i) {
        EXPECT_EQ(cycles[i]["seq"], i + 1);
        EXPECT_TRUE(cycles[i]["found"]);
    }
    // The second pass finds what the first did.
    EXPECT_EQ(cycles[2]["corners_p"], cycles[0]["corners_p"]);
}

TEST_F(ReplayFixture, ATruncatedCaptureEndsWithAnIncompleteCycleNotACrash) {
    const pt::RegisterMap map(config_.pt.registers);
    const std::string path = (dir_ / "capture.pcapng").string();
    (void)WriteCapture(path, *traffic_, map, true, Transport::kTcp);
    fs::resize_file(path, fs::file_size(path) / 3 + 17);  // cut inside a block
    const auto cycles = ReplayFile(path);
    ASSERT_EQ(cycles.size(), 1U);
    EXPECT_FALSE(cycles[0]["found"]);
    const std::string reason = cycles[0]["reason"].get<std::string>();
    EXPECT_NE(reason.find("not evaluated"), std::string::npos) << cycles[0].dump();
    EXPECT_NE(reason.find("ended before the scan"), std::string::npos) << reason;
    EXPECT_FALSE(cycles[0]["loss"]["evaluated"]);
    EXPECT_FALSE(cycles[0]["result"]["valid"]);
}

TEST_F(ReplayFixture, ACaptureWithoutM8TrafficSaysSo) {
    const std::string path = (dir_ / "empty.pcapng").string();
    {
        CaptureFileWriter out = CaptureFileWriter::Create(path, {});
        out.Flush();
    }
    ReplayReport r = Replay(config_, {path}, {}, [](const nlohmann::json&) {});
    EXPECT_EQ(r.cycles, 0U);
    // The file's line, then the stream's: what was looked for and not found.
    ASSERT_EQ(r.notes.size(), 2U);
    EXPECT_NE(r.notes[1].find("no M8 traffic"), std::string::npos) << r.notes[1];
    EXPECT_THROW(
        Replay(config_, {(dir_ / "missing.pcapng").string()}, {}, [](const nlohmann::json&) {}),
        ReplayInputError);
    // Looping over it would replay nothing forever: an error instead, saying why.
    ReplayOptions forever;
    forever.loops = 0;
    try {
        (void)Replay(config_, {path}, forever, [](const nlohmann::json&) {});
        ADD_FAILURE() << "--loop over a capture without M8 traffic returned";
    } catch (const std::runtime_error& e) {
        EXPECT_NE(std::string(e.what()).find("no M8 traffic"), std::string::npos) << e.what();
    }
}

// The parts of a pcapng file: its header blocks (section header, interfaces) begin every part,
// the other blocks are shared out in order, `n` parts of about equal count.
std::vector<std::string> SplitPcapng(const std::string& path, int n, const fs::path& dir) {
    std::ifstream in(path, std::ios::binary);
    const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    std::string header;
    std::vector<std::string> blocks;
    for (std::size_t at = 0; at + 8 <= bytes.size();) {
        uint32_t type = 0, length = 0;
        std::memcpy(&type, bytes.data() + at, 4);
        std::memcpy(&length, bytes.data() + at + 4, 4);
        const std::string block = bytes.substr(at, length);
        (type == 0x0A0D0D0A || type == 1 ? header : blocks.emplace_back()) += block;
        at += length;
    }
    std::vector<std::string> parts;
    const std::size_t per =
        (blocks.size() + static_cast<std::size_t>(n) - 1) / static_cast<std::size_t>(n);
    for (int k = 0; k < n; ++k) {
        const std::string part = (dir / ("part" + std::to_string(k) + ".pcapng")).string();
        std::ofstream out(part, std::ios::binary);
        out << header;
        const auto from = static_cast<std::size_t>(k) * per;
        for (std::size_t i = from; i < std::min(blocks.size(), from + per); ++i) {
            out << blocks[i];
        }
        parts.push_back(part);
    }
    return parts;
}

// The consecutive parts of one recording (the ring's segments, tcpdump -C) replay as the whole
// does, bit for bit: one stream across the boundaries, whatever a packet or a scan straddles.
TEST_F(ReplayFixture, ConsecutivePartsReplayAsTheWholeCapture) {
    const pt::RegisterMap map(config_.pt.registers);
    const std::string path = (dir_ / "capture.pcapng").string();
    (void)WriteCapture(path, *traffic_, map, true, Transport::kTcp);
    const auto whole = ReplayFile(path);
    ASSERT_EQ(whole.size(), 2U);
    const std::vector<std::string> parts = SplitPcapng(path, 5, dir_);
    std::vector<nlohmann::json> split;
    const ReplayReport r =
        Replay(config_, parts, {}, [&](const nlohmann::json& j) { split.push_back(j); });
    EXPECT_EQ(r.totals.streams, 1U);
    ASSERT_EQ(split.size(), whole.size());
    for (std::size_t i = 0; i < whole.size(); ++i) {
        EXPECT_EQ(split[i]["corners_p"], whole[i]["corners_p"]) << i;
        EXPECT_EQ(split[i]["edges"], whole[i]["edges"]) << i;
        EXPECT_EQ(split[i]["points"], whole[i]["points"]) << i;
        EXPECT_EQ(split[i]["loss"], whole[i]["loss"]) << i;
    }
    EXPECT_NE(r.notes[1].find("continues the previous file"), std::string::npos) << r.notes[1];
}

// Separate captures are separate streams: the same one twice finds its cycles twice, and a
// capture cut short does not swallow the next one (its open scan ends with it, incomplete).
TEST_F(ReplayFixture, EveryCaptureThatDoesNotContinueThePreviousIsAStreamOfItsOwn) {
    const pt::RegisterMap map(config_.pt.registers);
    const std::string path = (dir_ / "capture.pcapng").string();
    (void)WriteCapture(path, *traffic_, map, true, Transport::kTcp);
    const auto once = ReplayFile(path);
    ASSERT_EQ(once.size(), 2U);

    std::vector<nlohmann::json> twice;
    ReplayReport r =
        Replay(config_, {path, path}, {}, [&](const nlohmann::json& j) { twice.push_back(j); });
    EXPECT_EQ(r.totals.streams, 2U);
    ASSERT_EQ(twice.size(), 4U);
    for (std::size_t i = 0; i < 4; ++i) {
        EXPECT_EQ(twice[i]["seq"], i + 1);
        EXPECT_EQ(twice[i]["corners_p"], once[i % 2]["corners_p"]) << i;
    }

    const std::string cut = (dir_ / "cut.pcapng").string();
    fs::copy_file(path, cut);
    fs::resize_file(cut, fs::file_size(cut) / 3 + 17);  // inside a block, inside the first scan
    std::vector<nlohmann::json> after_cut;
    r = Replay(config_, {cut, path}, {}, [&](const nlohmann::json& j) { after_cut.push_back(j); });
    ASSERT_EQ(after_cut.size(), 3U);
    EXPECT_FALSE(after_cut[0]["found"]);
    EXPECT_NE(after_cut[0]["reason"].get<std::string>().find("ended before the scan"),
              std::string::npos);
    EXPECT_EQ(after_cut[1]["corners_p"], once[0]["corners_p"]);
    EXPECT_EQ(after_cut[2]["corners_p"], once[1]["corners_p"]);
    EXPECT_NE(r.notes[0].find("truncated"), std::string::npos) << r.notes[0];
}

// The next file of a rotation (tcpdump -C or -G, the ring's segments) goes on with the same M8
// flow where the file before left it: one stream, as the whole recording replays, over TCP and
// UDP alike, and a few segments the capture lost at the boundary are a hole in it.
TEST_F(ReplayFixture, TheNextPartOfARecordingGoesOnWithItsStream) {
    const pt::RegisterMap map(config_.pt.registers);
    for (const Transport transport : {Transport::kTcp, Transport::kUdp}) {
        const std::string path = (dir_ / "whole.pcapng").string();
        (void)WriteCapture(path, *traffic_, map, true, transport);
        const auto whole = ReplayFile(path);
        ASSERT_EQ(whole.size(), 2U);
        std::vector<nlohmann::json> parts;
        const ReplayReport r = ReplayTwoParts(transport, {}, parts);
        EXPECT_EQ(r.totals.streams, 1U);
        ASSERT_EQ(r.notes.size(), 2U);
        EXPECT_NE(r.notes[1].find("continues the previous file"), std::string::npos) << r.notes[1];
        ExpectSameCycles(parts, whole);
        EXPECT_EQ(r.totals.stream_gaps, 0U);
    }
    std::vector<nlohmann::json> cycles;
    const uint32_t lost = 3 * 1448;  // three segments
    const ReplayReport r = ReplayTwoParts(Transport::kTcp, {.lost_bytes = lost}, cycles);
    EXPECT_EQ(r.totals.streams, 1U);
    EXPECT_EQ(r.totals.stream_gaps, 1U);
    EXPECT_EQ(r.totals.stream_gap_bytes, lost);
}

// A file that begins within two seconds of the last one's end but whose M8 traffic is another
// flow is another recording: a new connection (its handshake), the same connection far from
// where the last file left it, another port of the host, over TCP or UDP. A stream of its own.
TEST_F(ReplayFixture, AnotherRecordingRightAfterTheLastIsAStreamOfItsOwn) {
    const struct {
        Transport transport;
        SecondPart second;
        const char* what;
    } cases[] = {
        {Transport::kTcp, {.handshake = true}, "a new connection"},
        {Transport::kTcp, {.lost_bytes = 1U << 30}, "sequence numbers 1 GiB on"},
        {Transport::kTcp, {.host_port = 50002}, "another host port"},
        {Transport::kUdp, {.host_port = 50002}, "datagrams to another port"},
    };
    for (const auto& c : cases) {
        std::vector<nlohmann::json> cycles;
        const ReplayReport r = ReplayTwoParts(c.transport, c.second, cycles);
        EXPECT_EQ(r.totals.streams, 2U) << c.what;
        ASSERT_EQ(r.notes.size(), 2U) << c.what;  // one line a file
        EXPECT_EQ(r.notes[1].find("continues"), std::string::npos) << c.what << ": " << r.notes[1];
    }
}

// A PT whose tilt is an input register while pan is a holding one: the poller reads both at
// every poll and makes one sample of them, stamped from the pan read (the plan's first). The
// capture holds the two reads as two exchanges, and replay gathers them into that one sample.
// A poll whose tilt read is missing from the capture gives no sample, and is counted.
TEST_F(ReplayFixture, APollOfTwoReadsIsOneSampleStampedFromItsFirstRead) {
    const std::string yaml = std::string(kConfigYaml) + R"(
pt:
  registers:
    signals:
      pan_pos:  {table: holding, address: 0, type: int32, scale: 0.01, wrap_deg: [0.0, 360.0]}
      tilt_pos: {table: input, address: 0, type: int32, scale: 0.01}
)";
    const DaemonConfig config = ParseConfig(yaml, "test");
    const pt::RegisterMap map(config.pt.registers);
    ASSERT_EQ(map.read_plan().size(), 2U);
    const std::string path = (dir_ / "two_reads.pcapng").string();
    CaptureFileWriter out = CaptureFileWriter::Create(path, {});
    Flows flows(out);
    flows.m8_tcp.Open(traffic_->front().t_ns - 1'000'000);
    flows.pt_tcp.Open(traffic_->front().t_ns - 1'000'000);
    std::vector<test::Event> decoded;
    uint64_t polls = 0, tilt_lost = 0;
    for (const test::Event& e : *traffic_) {
        if (e.is_packet) {
            flows.m8_tcp.Send(e.t_ns, e.bytes);
            decoded.push_back(e);
            continue;
        }
        std::array<uint16_t, 2> pan{}, tilt{};
        map.EncodeValue(pt::Signal::kPanPos, e.sample.pan_rad / test::kDeg, pan);
        map.EncodeValue(pt::Signal::kTiltPos, e.sample.tilt_rad / test::kDeg, tilt);
        flows.modbus.Read(e.t_ns - 100'000, e.t_ns + 100'000, 1, 3, 0, pan);
        if (++polls % 50 == 0) {
            ++tilt_lost;  // the capture lost this poll's second read
            continue;
        }
        flows.modbus.Read(e.t_ns + 150'000, e.t_ns + 350'000, 1, 4, 0, tilt);
        pt::PtReading r;
        (void)map.Decode(pt::Table::kHolding, 0, pan, r);
        (void)map.Decode(pt::Table::kInput, 0, tilt, r);
        test::Event d = e;
        d.sample.pan_rad = r.pan_rad;
        d.sample.tilt_rad = r.tilt_rad;
        d.sample.uncertainty_ns = 100'000;  // half the pan read's round trip
        decoded.push_back(d);
    }
    out.Flush();
    ASSERT_GT(tilt_lost, 0U);
    std::vector<nlohmann::json> replayed;
    const ReplayReport report =
        Replay(config, {path}, {}, [&](const nlohmann::json& j) { replayed.push_back(j); });
    ASSERT_EQ(replayed.size(), 2U);
    for (const auto& c : replayed) {
        EXPECT_TRUE(c["found"]) << c.dump();
    }
    ExpectSameCycles(replayed, Direct(config, decoded));
    EXPECT_EQ(report.modbus_not_decoded, tilt_lost);
}

// A file that is no capture is an error naming it and where reading stopped; --keep-going
// (keep_going) skips it with the same words and plays the rest.
TEST_F(ReplayFixture, AnUnreadableCaptureIsAnErrorNamingTheFileUnlessKeepGoing) {
    const pt::RegisterMap map(config_.pt.registers);
    const std::string good = (dir_ / "capture.pcapng").string();
    (void)WriteCapture(good, *traffic_, map, true, Transport::kTcp);
    const std::string noise = (dir_ / "noise.pcap").string();
    std::ofstream(noise, std::ios::binary) << std::string(4096, '\x5a');
    const std::string empty = (dir_ / "empty.pcap").string();
    std::ofstream(empty, std::ios::binary).flush();
    // A good header, then a record whose length no capture can have.
    const std::string bad_block = (dir_ / "bad_block.pcapng").string();
    {
        std::ifstream in(good, std::ios::binary);
        std::string head(4096, '\0');
        in.read(head.data(), 4096);
        const uint32_t huge = 0xFFFFFFF0U;
        std::memcpy(head.data() + 4, &huge, 4);  // the section header's own length
        std::ofstream(bad_block, std::ios::binary) << head;
    }
    const struct {
        std::string path, words;
        std::optional<uint64_t> offset;
    } cases[] = {
        {noise, "not a pcap or pcapng capture", 0},
        {empty, "not a pcap or pcapng capture", 0},
        {bad_block, "corrupt", 0},
        {dir_.string(), "is a directory", std::nullopt},
        {(dir_ / "missing.pcap").string(), "No such file", std::nullopt},
    };
    for (const auto& c : cases) {
        try {
            (void)Replay(config_, {c.path, good}, {}, [](const nlohmann::json&) {});
            ADD_FAILURE() << c.path << ": no error";
        } catch (const ReplayInputError& e) {
            EXPECT_EQ(e.file(), c.path);
            EXPECT_EQ(e.offset(), c.offset) << e.what();
            EXPECT_NE(std::string(e.what()).find(c.words), std::string::npos) << e.what();
            EXPECT_EQ(std::string(e.what()).rfind(c.path, 0), 0U) << e.what();
        }
        ReplayOptions keep;
        keep.keep_going = true;
        std::vector<nlohmann::json> cycles;
        const ReplayReport r = Replay(config_, {c.path, good}, keep,
                                      [&](const nlohmann::json& j) { cycles.push_back(j); });
        ASSERT_EQ(r.problems.size(), 1U) << c.path;
        EXPECT_NE(r.problems[0].find(c.words), std::string::npos) << r.problems[0];
        ASSERT_EQ(cycles.size(), 2U) << c.path;
        EXPECT_TRUE(cycles[0]["found"]);
        EXPECT_EQ(r.totals.streams, 1U);
    }
}

}  // namespace
}  // namespace hatch::daemon
