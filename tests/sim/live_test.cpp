// hatch-sim --live, on loopback with ephemeral ports: the M8
// stream's rate, validity and geometry against an independent ray cast at the PT's pose; the PT
// moving as written over Modbus with the beams following it; deviceInfo; the hatchd.yaml that
// `hatchd check-config` accepts; UDP; RTU on a pty; every fault command; the binary itself.
#include "hatch/sim/live.hpp"

#include <arpa/inet.h>
#include <fcntl.h>
#include <modbus.h>
#include <netinet/in.h>
#include <poll.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "hatch/m8/codec.hpp"
#include "hatch/m8/device_info.hpp"
#include "hatch/pt/register_map.hpp"
#include "hatch/sim/simulator.hpp"
#include "hatch/sim/world.hpp"
#include "hatch/transform.hpp"
#include "rail_car_scene.hpp"

namespace hatch::sim {
namespace {

namespace fs = std::filesystem;

std::int64_t Mono() {
    timespec ts{};
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

std::int64_t UnixNs() {
    timespec ts{};
    clock_gettime(CLOCK_REALTIME, &ts);
    return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

/// The rail car without noise, dust or dropouts: every echo is exactly the cast distance.
Scene CleanScene() {
    Scene s = RailCarScene();
    s.sensor.range_noise_m = 0.0;
    s.sensor.dropout_probability = 0.0;
    s.sensor.dust_probability = 0.0;
    return s;
}

LiveConfig EphemeralConfig() {
    LiveConfig c;
    c.m8_port = 0;
    c.device_info_port = 0;
    c.pt_port = 0;
    return c;
}

int Connect(int port) {
    const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(static_cast<std::uint16_t>(port));
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    if (::connect(fd, reinterpret_cast<const sockaddr*>(&a), sizeof a) != 0) {
        ::close(fd);
        return -1;
    }
    return fd;
}

/// Whole M8 packets from a TCP stream, with the host time at which each one was complete, and
/// what did not frame (bytes skipped up to the next signature, in order).
struct Stream {
    std::vector<std::vector<std::uint8_t>> packets;
    std::vector<std::int64_t> arrival_mono;
    std::vector<std::size_t> skipped;  ///< garbage runs between packets
    std::size_t bytes = 0;
    bool eof = false;
    std::vector<std::uint8_t> rest;

    void Feed(const std::uint8_t* p, std::size_t n, std::int64_t t) {
        bytes += n;
        rest.insert(rest.end(), p, p + n);
        std::size_t off = 0;
        std::size_t skip = 0;
        for (;;) {
            m8::Header h;
            if (!m8::ReadHeader(std::span(rest).subspan(off), h)) {
                break;
            }
            if (h.signature != m8::kSignature || m8::CheckHeader(h) != m8::Reject::kNone) {
                ++off;
                ++skip;
                continue;
            }
            if (rest.size() - off < h.size) {
                break;
            }
            if (skip > 0) {
                skipped.push_back(skip);
                skip = 0;
            }
            packets.emplace_back(rest.begin() + static_cast<std::ptrdiff_t>(off),
                                 rest.begin() + static_cast<std::ptrdiff_t>(off + h.size));
            arrival_mono.push_back(t);
            off += h.size;
        }
        rest.erase(rest.begin(), rest.begin() + static_cast<std::ptrdiff_t>(off - skip));
    }
};

/// Reads until `done(stream)`, EOF or the timeout.
void ReadUntil(int fd,
               Stream& s,
               const std::function<bool(const Stream&)>& done,
               std::int64_t timeout_ms) {
    std::vector<std::uint8_t> buf(1 << 16);
    const std::int64_t end = Mono() + timeout_ms * 1'000'000;
    while (!done(s) && Mono() < end) {
        pollfd p{fd, POLLIN, 0};
        if (::poll(&p, 1, 50) <= 0) {
            continue;
        }
        const ssize_t n = ::recv(fd, buf.data(), buf.size(), 0);
        if (n <= 0) {
            s.eof = true;
            return;
        }
        s.Feed(buf.data(), static_cast<std::size_t>(n), Mono());
    }
}

/// Connects to the M8 port and reads until `n` whole packets came (or the timeout).
Stream ReadPackets(int port, std::size_t n, std::int64_t timeout_ms) {
    Stream s;
    const int fd = Connect(port);
    EXPECT_GE(fd, 0);
    if (fd >= 0) {
        ReadUntil(
            fd, s, [n](const Stream& x) { return x.packets.size() >= n; }, timeout_ms);
        ::close(fd);
    }
    return s;
}

/// Connects and reads the first `n` packets; the connection stays open for more.
int OpenStream(int port, Stream& s, std::size_t n) {
    const int fd = Connect(port);
    EXPECT_GE(fd, 0);
    ReadUntil(
        fd, s, [n](const Stream& x) { return x.packets.size() >= n; }, 3000);
    return fd;
}

m8::DecodedPacket Decode(const std::vector<std::uint8_t>& bytes) {
    m8::DecodedPacket d;
    m8::DecoderConfig cfg;
    EXPECT_EQ(m8::DecodePacket(bytes, cfg, d), m8::Reject::kNone);
    return d;
}

/// Max |decoded − cast| over every 5th packet's beams, casting independently at (pan, tilt);
/// `echoes` counts the beams with a surface echo.
double MaxRangeError(const Scene& scene,
                     const std::vector<std::vector<std::uint8_t>>& packets,
                     double pan_deg,
                     double tilt_deg,
                     int& echoes) {
    World world(scene);
    world.SetHatchPose({scene.hatch.centre_xy_m, scene.hatch.yaw_deg * kDegToRad});
    const PtMount mount = PtMount::FromXyzRpy(scene.pt.mount_xyz_m, scene.pt.mount_rpy_deg,
                                              scene.pt.tilt_axis_offset_m);
    const TransformPL T = TransformPL::At(mount, pan_deg * kDegToRad, tilt_deg * kDegToRad);
    const Eigen::Vector3d o = T.t_PL().cast<double>();
    double worst = 0.0;
    echoes = 0;
    for (std::size_t k = 0; k < packets.size(); k += 5) {
        const m8::DecodedPacket d = Decode(packets[k]);
        for (const m8::Firing& f : d.firings) {
            for (std::size_t l = 0; l < m8::kLasers; ++l) {
                const double v = scene.sensor.vertical_angles_deg[l] * kDegToRad;
                const Eigen::Vector3d dir =
                    T.R_PL().cast<double>() * BeamDirectionL(f.position, v).normalized();
                const RayHit hit = world.Cast(o, dir, scene.sensor.max_range_m);
                const double want =
                    hit.surface != Surface::kNone && hit.distance_m >= scene.sensor.min_range_m
                        ? hit.distance_m
                        : 0.0;
                const double got = static_cast<double>(f.distance_raw[0][l]) * d.distance_unit_m;
                worst = std::max(worst, std::abs(got - want));
                echoes += got > 0.0 ? 1 : 0;
            }
        }
    }
    return worst;
}

/// A libmodbus TCP master on the live PT.
struct Master {
    explicit Master(int port) {
        ctx = modbus_new_tcp("127.0.0.1", port);
        modbus_set_response_timeout(ctx, 2, 0);
        connected = ctx != nullptr && modbus_connect(ctx) == 0;
    }
    ~Master() {
        if (ctx != nullptr) {
            modbus_close(ctx);
            modbus_free(ctx);
        }
    }
    /// Writes a tilt target and speed (default map, drivers/pt/README.md) in one FC16 each.
    bool MoveTilt(double target_deg, double speed_deg_s) {
        const pt::RegisterMap map(pt::DefaultRegisterMapConfig());
        std::array<std::uint16_t, 2> w{};
        map.EncodeValue(pt::Signal::kTiltSpeed, speed_deg_s, w);
        const std::uint16_t speed = w[0];
        map.EncodeValue(pt::Signal::kTiltTarget, target_deg, w);
        return modbus_write_register(ctx, 15, speed) == 1 &&
               modbus_write_registers(ctx, 12, 2, w.data()) == 2;
    }
    /// Pan and tilt as reported; false on an error or exception.
    bool Read(double& pan_deg, double& tilt_deg) {
        std::array<std::uint16_t, 16> r{};
        if (modbus_read_registers(ctx, 0, 16, r.data()) != 16) {
            return false;
        }
        const pt::RegisterMap map(pt::DefaultRegisterMapConfig());
        pan_deg = map.DecodeValue(pt::Signal::kPanPos, std::span(r).subspan(0, 2));
        tilt_deg = map.DecodeValue(pt::Signal::kTiltPos, std::span(r).subspan(2, 2));
        return true;
    }
    modbus_t* ctx = nullptr;
    bool connected = false;
};

bool WaitFor(const std::function<bool()>& cond, std::int64_t timeout_ms) {
    const std::int64_t end = Mono() + timeout_ms * 1'000'000;
    while (Mono() < end) {
        if (cond()) {
            return true;
        }
        // A poll of a condition that another thread changes, not a synchronisation sleep.
        timespec ts{0, 5'000'000};
        nanosleep(&ts, nullptr);
    }
    return cond();
}

TEST(SimLive, M8StreamIsValidAtTheFiringRateAndOnTheSurfaces) {
    const Scene scene = CleanScene();
    LiveServer server(scene, EphemeralConfig());
    server.Start();
    const Stream s = ReadPackets(server.m8_port(), 1200, 5000);
    ASSERT_GE(s.packets.size(), 1200U) << "eof " << s.eof;
    // Rate over the arrival window (skip the first 50: connection set-up).
    const double window_s = static_cast<double>(s.arrival_mono.back() - s.arrival_mono[50]) * 1e-9;
    const double rate = static_cast<double>(s.packets.size() - 51) / window_s;
    EXPECT_NEAR(rate, 53828.0 / 50.0, 0.04 * 53828.0 / 50.0);
    // Stamps (GPS clock = host UNIX): 50 firing periods apart, and near the wall clock.
    m8::DecodedPacket prev = Decode(s.packets[0]);
    for (std::size_t k = 1; k < s.packets.size(); ++k) {
        const m8::DecodedPacket d = Decode(s.packets[k]);
        ASSERT_NEAR(static_cast<double>(d.stamp_ns - prev.stamp_ns), 50e9 / 53828.0, 2.0)
            << "packet " << k;
        prev = d;
    }
    EXPECT_NEAR(static_cast<double>(prev.stamp_ns) * 1e-9, static_cast<double>(UnixNs()) * 1e-9,
                0.5);
    // The PT was never commanded: every beam was cast from the scene's initial pose.
    int echoes = 0;
    EXPECT_LT(MaxRangeError(scene, s.packets, scene.pt.fixed_deg, scene.pt.sweep_from_deg, echoes),
              2e-4);
    EXPECT_GT(echoes, 10000);
    const LiveStats st = server.Stats();
    EXPECT_EQ(st.clients, 1U);
    EXPECT_GE(st.packets_sent, s.packets.size());
}

TEST(SimLive, BeamsFollowTheCommandedPt) {
    const Scene scene = CleanScene();
    LiveServer server(scene, EphemeralConfig());
    server.Start();
    Master m(server.pt_port());
    ASSERT_TRUE(m.connected);
    double pan = 0.0, tilt = 0.0;
    ASSERT_TRUE(m.Read(pan, tilt));
    EXPECT_NEAR(tilt, scene.pt.sweep_from_deg, 0.01);
    const double target = 20.0;
    ASSERT_TRUE(m.MoveTilt(target, 30.0));
    // 75° at 30 deg/s: about 2.6 s. Wait on the PT's own truth, then on what it reports.
    ASSERT_TRUE(WaitFor(
        [&] {
            const pt::AxisState a = server.TiltAt(Mono());
            return a.done && std::abs(a.pos - target) < 1e-9;
        },
        6000));
    ASSERT_TRUE(m.Read(pan, tilt));
    EXPECT_NEAR(tilt, target, 0.01);
    const Stream s = ReadPackets(server.m8_port(), 200, 3000);
    ASSERT_GE(s.packets.size(), 200U);
    int echoes = 0;
    EXPECT_LT(MaxRangeError(scene, s.packets, 0.0, target, echoes), 2e-4);
    EXPECT_GT(echoes, 1000);
    // ... and not where the PT started: the beams moved with it.
    int old_echoes = 0;
    EXPECT_GT(MaxRangeError(scene, s.packets, 0.0, scene.pt.sweep_from_deg, old_echoes), 0.5);
    EXPECT_GE(server.Stats().pt.writes, 2U);
}

TEST(SimLive, DeviceInfoParsesWithTheSceneAngles) {
    Scene scene = CleanScene();
    scene.sensor.vertical_angles_deg[7] = 3.5;  // not the M8 default: must come from the sim
    LiveServer server(scene, EphemeralConfig());
    server.Start();
    const int fd = Connect(server.device_info_port());
    ASSERT_GE(fd, 0);
    const std::string req =
        "GET /PSIA/System/deviceInfo HTTP/1.0\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n";
    ASSERT_EQ(::send(fd, req.data(), req.size(), MSG_NOSIGNAL), static_cast<ssize_t>(req.size()));
    std::string reply;
    std::array<char, 4096> buf{};
    for (ssize_t n = 0; (n = ::recv(fd, buf.data(), buf.size(), 0)) > 0;) {
        reply.append(buf.data(), static_cast<std::size_t>(n));
    }
    ::close(fd);
    const m8::DeviceInfoResult r = m8::ParseDeviceInfoHttp(reply);
    ASSERT_TRUE(r.ok) << r.error << "\n" << reply;
    EXPECT_EQ(r.info.model, "M8");
    ASSERT_TRUE(r.info.vertical_angles_rad.has_value());
    EXPECT_NEAR((*r.info.vertical_angles_rad)[7], 3.5 * kDegToRad, 1e-9);
    EXPECT_EQ(r.info.encoder_ticks.value_or(0), kEncoderCounts);
    // Another path is a 404, which the parser refuses.
    const int fd2 = Connect(server.device_info_port());
    const std::string bad = "GET /nothing HTTP/1.0\r\n\r\n";
    ASSERT_EQ(::send(fd2, bad.data(), bad.size(), MSG_NOSIGNAL), static_cast<ssize_t>(bad.size()));
    std::string reply2;
    for (ssize_t n = 0; (n = ::recv(fd2, buf.data(), buf.size(), 0)) > 0;) {
        reply2.append(buf.data(), static_cast<std::size_t>(n));
    }
    ::close(fd2);
    EXPECT_EQ(reply2.rfind("HTTP/1.0 404", 0), 0U) << reply2;
    EXPECT_EQ(server.Stats().device_info_requests, 2U);
}

int RunCheckConfig(const std::string& yaml, const std::string& tag) {
    const fs::path p = fs::temp_directory_path() /
                       ("sim_live_test_" + std::to_string(::getpid()) + "_" + tag + ".yaml");
    std::ofstream(p) << yaml;
    const std::string cmd =
        std::string(HATCHD_BIN) + " check-config --config " + p.string() + " > /dev/null 2>&1";
    const int rc = std::system(cmd.c_str());
    fs::remove(p);
    return rc;
}

TEST(SimLive, ConfigOutIsAcceptedByHatchd) {
    const Scene scene = CleanScene();
    {
        LiveServer server(scene, EphemeralConfig());
        const std::string y = server.HatchdYaml();
        EXPECT_NE(y.find("port: " + std::to_string(server.m8_port())), std::string::npos) << y;
        EXPECT_NE(y.find("tcp: {host: 127.0.0.1, port: " + std::to_string(server.pt_port()) + "}"),
                  std::string::npos)
            << y;
        EXPECT_NE(y.find("pause_s: "), std::string::npos) << y;
        EXPECT_EQ(y.find("bidirectional"), std::string::npos) << y;
        EXPECT_EQ(RunCheckConfig(y, "tcp"), 0) << y;
    }
    {
        Scene both_ways = scene;
        both_ways.pt.bidirectional = true;
        LiveServer server(both_ways, EphemeralConfig());
        const std::string y = server.HatchdYaml();
        EXPECT_NE(y.find("  bidirectional: true\n"), std::string::npos) << y;
        EXPECT_EQ(RunCheckConfig(y, "bidirectional"), 0) << y;
    }
    {
        LiveConfig c = EphemeralConfig();
        c.m8_udp = true;
        c.m8_udp_port = 45123;
        c.pt_rtu_pty = true;
        LiveServer server(scene, c);
        const std::string y = server.HatchdYaml();
        EXPECT_NE(y.find("transport: udp"), std::string::npos) << y;
        EXPECT_NE(y.find("udp: {bind: 127.0.0.1, port: 45123}"), std::string::npos) << y;
        EXPECT_NE(y.find("device: " + server.pt_rtu_path()), std::string::npos) << y;
        EXPECT_EQ(RunCheckConfig(y, "udp_rtu"), 0) << y;
    }
}

TEST(SimLive, UdpDatagramsArePackets) {
    const int rx = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    ASSERT_EQ(::bind(rx, reinterpret_cast<const sockaddr*>(&a), sizeof a), 0);
    const int rcvbuf = 8 << 20;
    (void)setsockopt(rx, SOL_SOCKET, SO_RCVBUF, &rcvbuf, sizeof rcvbuf);
    socklen_t len = sizeof a;
    ASSERT_EQ(getsockname(rx, reinterpret_cast<sockaddr*>(&a), &len), 0);
    LiveConfig c = EphemeralConfig();
    c.m8_udp = true;
    c.m8_udp_port = ntohs(a.sin_port);
    LiveServer server(CleanScene(), c);
    EXPECT_EQ(server.ReadyLine().find("m8_udp=127.0.0.1:" + std::to_string(c.m8_udp_port)), 6U);
    server.Start();
    std::vector<std::uint8_t> buf(70000);
    std::size_t good = 0;
    std::int64_t first = 0, last = 0;
    const std::int64_t end = Mono() + 3'000'000'000;
    while (good < 600 && Mono() < end) {
        pollfd p{rx, POLLIN, 0};
        if (::poll(&p, 1, 50) <= 0) {
            continue;
        }
        const ssize_t n = ::recv(rx, buf.data(), buf.size(), 0);
        ASSERT_GT(n, 0);
        m8::DecodedPacket d;
        ASSERT_EQ(m8::DecodePacket(std::span(buf.data(), static_cast<std::size_t>(n)), {}, d),
                  m8::Reject::kNone);
        last = Mono();
        first = good == 0 ? last : first;
        ++good;
    }
    ::close(rx);
    ASSERT_EQ(good, 600U);
    const double rate = 599.0 / (static_cast<double>(last - first) * 1e-9);
    EXPECT_NEAR(rate, 53828.0 / 50.0, 0.06 * 53828.0 / 50.0);
}

TEST(SimLive, RtuOnAPtyMovesAsWritten) {
    LiveConfig c = EphemeralConfig();
    c.pt_rtu_pty = true;
    const Scene scene = CleanScene();
    LiveServer server(scene, c);
    ASSERT_EQ(server.pt_rtu_path().rfind("/dev/pts/", 0), 0U);
    EXPECT_NE(server.ReadyLine().find("pt_rtu=" + server.pt_rtu_path()), std::string::npos);
    server.Start();
    // Owned, so that a failed ASSERT below does not leak the context (LeakSanitizer reported it,
    // docs/reliability.md "Sanitizers").
    const std::unique_ptr<modbus_t, void (*)(modbus_t*)> owner(
        modbus_new_rtu(server.pt_rtu_path().c_str(), c.pt_rtu_baud, 'N', 8, 1), [](modbus_t* m) {
            modbus_close(m);
            modbus_free(m);
        });
    modbus_t* ctx = owner.get();
    ASSERT_NE(ctx, nullptr);
    modbus_set_slave(ctx, 1);
    modbus_set_response_timeout(ctx, 1, 0);
    ASSERT_EQ(modbus_connect(ctx), 0);
    const pt::RegisterMap map(pt::DefaultRegisterMapConfig());
    std::array<std::uint16_t, 16> r{};
    const std::int64_t t0 = Mono();
    ASSERT_EQ(modbus_read_registers(ctx, 0, 16, r.data()), 16) << modbus_strerror(errno);
    // The reply waited out the wire time (45 characters at 115200 baud, ≈ 3.9 ms).
    EXPECT_GE(Mono() - t0, 3'500'000);
    EXPECT_NEAR(map.DecodeValue(pt::Signal::kTiltPos, std::span(r).subspan(2, 2)),
                scene.pt.sweep_from_deg, 0.01);
    std::array<std::uint16_t, 2> w{};
    map.EncodeValue(pt::Signal::kTiltTarget, -50.0, w);
    ASSERT_EQ(modbus_write_registers(ctx, 12, 2, w.data()), 2);
    ASSERT_TRUE(WaitFor([&] { return std::abs(server.TiltAt(Mono()).pos + 50.0) < 1e-9; }, 3000));
    ASSERT_EQ(modbus_read_registers(ctx, 0, 16, r.data()), 16);
    EXPECT_NEAR(map.DecodeValue(pt::Signal::kTiltPos, std::span(r).subspan(2, 2)), -50.0, 0.01);
    EXPECT_GT(server.Stats().pty_bytes, 0U);
}

TEST(SimLive, M8FaultsDropGarbageStallReboot) {
    const Scene scene = CleanScene();
    LiveConfig c = EphemeralConfig();
    c.reboot_uptime_s = 20.0;
    LiveServer server(scene, c);
    server.Start();
    constexpr std::size_t kPacket = 6632;  // type 0x00
    {
        // drop: the client is closed in the middle of a packet.
        Stream s;
        const int fd = OpenStream(server.m8_port(), s, 20);
        EXPECT_EQ(server.Command("drop").reply, "OK drop");
        ReadUntil(
            fd, s, [](const Stream&) { return false; }, 3000);
        ::close(fd);
        EXPECT_TRUE(s.eof);
        EXPECT_EQ(s.bytes % kPacket, kPacket / 2);
    }
    {
        // garbage N: N bytes between two packets, and the stream goes on.
        Stream s;
        const int fd = OpenStream(server.m8_port(), s, 20);
        EXPECT_EQ(server.Command("garbage 777").reply, "OK garbage 777");
        ReadUntil(
            fd, s, [](const Stream& x) { return !x.skipped.empty() && x.packets.size() > 60; },
            3000);
        ASSERT_EQ(s.skipped.size(), 1U);
        EXPECT_EQ(s.skipped[0], 777U);
        // stall MS: a gap in arrival of about MS, and the stamps jump by it (the firings of
        // now, not a backlog).
        const std::size_t before = s.packets.size();
        EXPECT_EQ(server.Command("stall 400").reply, "OK stall 400");
        ReadUntil(
            fd, s, [&](const Stream& x) { return x.packets.size() > before + 200; }, 3000);
        ::close(fd);
        std::int64_t gap = 0, stamp_gap = 0;
        for (std::size_t k = before; k < s.packets.size(); ++k) {
            if (s.arrival_mono[k] - s.arrival_mono[k - 1] > gap) {
                gap = s.arrival_mono[k] - s.arrival_mono[k - 1];
                stamp_gap = Decode(s.packets[k]).stamp_ns - Decode(s.packets[k - 1]).stamp_ns;
            }
        }
        EXPECT_GT(gap, 300'000'000);
        EXPECT_NEAR(static_cast<double>(stamp_gap) * 1e-9, 0.4, 0.05);
        EXPECT_GT(server.Stats().packets_unsent, 300U);
    }
    {
        // reboot: the connection goes and the sensor clock restarts from a boot epoch.
        Stream s;
        const int fd = OpenStream(server.m8_port(), s, 5);
        ASSERT_GE(s.packets.size(), 5U);
        EXPECT_GT(Decode(s.packets.back()).stamp_ns, 1'000'000'000'000'000'000);  // UNIX (GPS)
        EXPECT_EQ(server.Command("reboot 200").reply, "OK reboot 200");
        ReadUntil(
            fd, s, [](const Stream&) { return false; }, 3000);
        ::close(fd);
        EXPECT_TRUE(s.eof);
        // Connections during the boot are refused (accepted and closed); then it streams.
        int fd2 = -1;
        Stream s2;
        ASSERT_TRUE(WaitFor(
            [&] {
                if (fd2 < 0) {
                    fd2 = Connect(server.m8_port());
                    s2 = Stream{};
                }
                ReadUntil(
                    fd2, s2, [](const Stream& x) { return !x.packets.empty(); }, 100);
                if (s2.eof) {
                    ::close(fd2);
                    fd2 = -1;
                }
                return !s2.packets.empty();
            },
            3000));
        ::close(fd2);
        const double stamp_s = static_cast<double>(Decode(s2.packets[0]).stamp_ns) * 1e-9;
        EXPECT_GE(stamp_s, 20.0);
        EXPECT_LT(stamp_s, 22.0);
    }
}

TEST(SimLive, PtFaults) {
    LiveServer server(CleanScene(), EphemeralConfig());
    server.Start();
    Master m(server.pt_port());
    ASSERT_TRUE(m.connected);
    double pan = 0.0, tilt = 0.0;
    ASSERT_TRUE(m.Read(pan, tilt));
    // pt-exceptions N CODE: the next N requests get the exception.
    EXPECT_EQ(server.Command("pt-exceptions 2 4").reply, "OK pt-exceptions 2 4");
    EXPECT_FALSE(m.Read(pan, tilt));
    EXPECT_EQ(errno, EMBXSFAIL);
    EXPECT_FALSE(m.Read(pan, tilt));
    EXPECT_TRUE(m.Read(pan, tilt));
    // pt-wrong N DEG: the next reply's pan is off by DEG.
    EXPECT_EQ(server.Command("pt-wrong 1 10").reply, "OK pt-wrong 1 10");
    ASSERT_TRUE(m.Read(pan, tilt));
    EXPECT_NEAR(pan, 10.0, 0.01);
    ASSERT_TRUE(m.Read(pan, tilt));
    EXPECT_NEAR(pan, 0.0, 0.01);
    // pt-late N MS: the next reply comes MS late.
    EXPECT_EQ(server.Command("pt-late 1 300").reply, "OK pt-late 1 300");
    std::int64_t t0 = Mono();
    ASSERT_TRUE(m.Read(pan, tilt));
    EXPECT_GE(Mono() - t0, 290'000'000);
    // pt-freeze on|off: the reported pose stops while the PT moves.
    ASSERT_TRUE(m.MoveTilt(40.0, 30.0));
    EXPECT_EQ(server.Command("pt-freeze on").reply, "OK pt-freeze on");
    double tilt_a = 0.0, tilt_b = 0.0;
    ASSERT_TRUE(m.Read(pan, tilt_a));
    t0 = Mono();
    ASSERT_TRUE(WaitFor([&] { return Mono() - t0 > 500'000'000; }, 2000));
    ASSERT_TRUE(m.Read(pan, tilt_b));
    EXPECT_EQ(tilt_a, tilt_b);
    EXPECT_GT(server.TiltAt(Mono()).pos, tilt_b + 3.0);  // the truth moved on
    EXPECT_EQ(server.Command("pt-freeze off").reply, "OK pt-freeze off");
    ASSERT_TRUE(m.Read(pan, tilt_b));
    EXPECT_GT(tilt_b, tilt_a + 3.0);
    // pt-drop: the server closes the connection; a new one works.
    EXPECT_EQ(server.Command("pt-drop").reply, "OK pt-drop");
    ASSERT_TRUE(WaitFor([&] { return !m.Read(pan, tilt); }, 2000));
    Master m2(server.pt_port());
    ASSERT_TRUE(m2.connected);
    EXPECT_TRUE(m2.Read(pan, tilt));
    EXPECT_GE(server.Stats().pt.connections, 2U);
    EXPECT_EQ(server.Stats().faults, 6U);
}

TEST(SimLive, BadCommandsAndConfigAreRefused) {
    LiveServer server(CleanScene(), EphemeralConfig());
    for (const char* bad :
         {"", "dorp", "garbage", "garbage 0", "garbage 70000", "stall -1", "stall x",
          "pt-freeze maybe", "pt-exceptions 1 12", "pt-late 1", "pt-wrong 1 inf", "drop now"}) {
        const LiveCommandResult r = server.Command(bad);
        EXPECT_FALSE(r.ok) << bad;
        EXPECT_EQ(r.reply.rfind("ERR ", 0), 0U) << bad << " → " << r.reply;
    }
    LiveConfig c = EphemeralConfig();
    c.chunk_ms = 0.0;
    EXPECT_THROW(LiveServer(CleanScene(), c), std::invalid_argument);
    c = EphemeralConfig();
    c.live_motion_period_s = 0.5;  // shorter than a sweep and its return
    EXPECT_THROW(LiveServer(CleanScene(), c), std::invalid_argument);
    std::string host;
    int port = 0;
    EXPECT_THROW(ParseLoopbackEndpoint("10.0.0.1:4141", host, port), std::invalid_argument);
    EXPECT_THROW(ParseLoopbackEndpoint("127.0.0.1:0", host, port), std::invalid_argument);
    ParseLoopbackEndpoint("localhost:4141", host, port);
    EXPECT_EQ(host, "127.0.0.1");
    EXPECT_EQ(port, 4141);
}

TEST(SimLive, TruthOfAStaticAndAMovingHatch) {
    Scene scene = CleanScene();
    scene.cycles.count = 3;
    scene.cycles.motion.drift_xy_m_per_cycle = {0.5, 0.0};
    {
        LiveServer server(scene, EphemeralConfig());
        const nlohmann::json j = server.TruthJson();
        ASSERT_EQ(j["cycles"].size(), 1U);
        const nlohmann::json& c0 = j["cycles"][0];
        EXPECT_NEAR(c0["hatch_centre_xy_m"][0].get<double>(), scene.hatch.centre_xy_m.x(), 1e-12);
        EXPECT_NEAR(c0["size_m"][0].get<double>(), scene.hatch.length_m, 1e-9);
        EXPECT_NEAR(c0["effective_from_unix_s"].get<double>(), static_cast<double>(UnixNs()) * 1e-9,
                    5.0);
        EXPECT_FALSE(c0.contains("scan"));
        EXPECT_GT(j["live"]["end_unix_s"].get<double>() - j["live"]["start_unix_s"].get<double>(),
                  5.0 * 86400.0);
    }
    {
        LiveConfig c = EphemeralConfig();
        c.live_motion_period_s = 10.0;
        LiveServer server(scene, c);
        const nlohmann::json j = server.TruthJson();
        ASSERT_EQ(j["cycles"].size(), 3U);
        const double t0 = j["cycles"][0]["effective_from_unix_s"].get<double>();
        const double sweep_s = SweepDurationS(scene.pt);
        for (int i = 1; i < 3; ++i) {
            const nlohmann::json& ci = j["cycles"][static_cast<std::size_t>(i)];
            EXPECT_NEAR(ci["effective_from_unix_s"].get<double>() - t0, sweep_s + 10.0 * (i - 1),
                        1e-6);
            EXPECT_NEAR(ci["hatch_centre_xy_m"][0].get<double>(),
                        scene.hatch.centre_xy_m.x() + 0.5 * i, 1e-9);
        }
    }
}

TEST(SimLive, MovingHatchIsSeenWhereItsTruthSays) {
    Scene scene = CleanScene();
    scene.cycles.count = 2;
    scene.cycles.motion.step_at_cycle = 1;
    scene.cycles.motion.step_xy_m = {1.0, 0.5};
    scene.pt.sweep_from_deg = 0.0;  // the PT rests looking straight into the car
    LiveConfig c = EphemeralConfig();
    c.live_motion_period_s = SweepDurationS(scene.pt) + ReturnDurationS(scene.pt);
    LiveServer server(scene, c);
    const nlohmann::json j = server.TruthJson();
    ASSERT_EQ(j["cycles"].size(), 2U);
    const auto from_ns =
        static_cast<std::int64_t>(j["cycles"][1]["effective_from_unix_s"].get<double>() * 1e9);
    server.Start();
    // Cycle 1's pose takes effect one sweep's duration (1 s) after the start.
    ASSERT_TRUE(WaitFor([&] { return UnixNs() > from_ns + 50'000'000; }, 5000));
    const Stream s = ReadPackets(server.m8_port(), 300, 3000);
    ASSERT_GE(s.packets.size(), 300U);
    Scene moved = scene;
    moved.hatch.centre_xy_m = {j["cycles"][1]["hatch_centre_xy_m"][0].get<double>(),
                               j["cycles"][1]["hatch_centre_xy_m"][1].get<double>()};
    EXPECT_NEAR(moved.hatch.centre_xy_m.x(), scene.hatch.centre_xy_m.x() + 1.0, 1e-12);
    int echoes = 0;
    EXPECT_LT(MaxRangeError(moved, s.packets, 0.0, scene.pt.sweep_from_deg, echoes), 2e-4);
    EXPECT_GT(echoes, 1000);
    EXPECT_GT(MaxRangeError(scene, s.packets, 0.0, scene.pt.sweep_from_deg, echoes), 0.3);
}

/// The command as a process: READY, a fault acknowledged on stdout, SUMMARY after SIGTERM.
TEST(SimLive, BinaryServesUntilSigterm) {
    const fs::path dir = fs::temp_directory_path() / ("sim_live_bin_" + std::to_string(::getpid()));
    fs::create_directories(dir);
    const std::string scene_path = (dir / "scene.yaml").string();
    std::ofstream(scene_path) << "name: live-test\n"
                                 "hatch: {length_m: 14, width_m: 2.9, depth_m: 7, "
                                 "wall_depth_m: 3, deck_depth_m: 8, floor_depth_m: 10}\n"
                                 "surround: {depth_m: 8}\ncargo: {level_depth_m: 9}\n"
                                 "pt: {sweep_from_deg: -20, sweep_to_deg: 20, speed_deg_s: 20, "
                                 "return_speed_deg_s: 40}\n"
                                 "cycles: {count: 1, period_s: 10}\n";
    int in_pipe[2], out_pipe[2];
    ASSERT_EQ(::pipe2(in_pipe, O_CLOEXEC), 0);
    ASSERT_EQ(::pipe2(out_pipe, O_CLOEXEC), 0);
    const std::string truth = (dir / "truth.json").string(), cfg = (dir / "hatchd.yaml").string();
    const pid_t pid = ::fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
        ::dup2(in_pipe[0], 0);
        ::dup2(out_pipe[1], 1);
        ::execl(HATCH_SIM_BIN, HATCH_SIM_BIN, scene_path.c_str(), "--live", "--m8-port", "0",
                "--device-info-port", "0", "--pt-port", "0", "--truth-out", truth.c_str(),
                "--config-out", cfg.c_str(), "--duration-s", "60", static_cast<char*>(nullptr));
        ::_exit(127);
    }
    ::close(in_pipe[0]);
    ::close(out_pipe[1]);
    std::string out;
    auto read_line = [&](std::int64_t timeout_ms) {
        const std::int64_t end = Mono() + timeout_ms * 1'000'000;
        while (out.find('\n') == std::string::npos && Mono() < end) {
            pollfd p{out_pipe[0], POLLIN, 0};
            if (::poll(&p, 1, 50) <= 0) {
                continue;
            }
            std::array<char, 4096> b{};
            const ssize_t n = ::read(out_pipe[0], b.data(), b.size());
            if (n <= 0) {
                break;
            }
            out.append(b.data(), static_cast<std::size_t>(n));
        }
        const std::size_t eol = out.find('\n');
        std::string line = out.substr(0, eol);
        out.erase(0, eol == std::string::npos ? out.size() : eol + 1);
        return line;
    };
    const std::string ready = read_line(10000);
    EXPECT_EQ(ready.rfind("READY m8_tcp=", 0), 0U) << ready;
    const std::string cmd = "stall 10\n";
    ASSERT_EQ(::write(in_pipe[1], cmd.data(), cmd.size()), static_cast<ssize_t>(cmd.size()));
    EXPECT_EQ(read_line(5000), "OK stall 10");
    EXPECT_TRUE(fs::exists(truth));
    const nlohmann::json j = nlohmann::json::parse(std::ifstream(truth));
    EXPECT_EQ(j["cycles"][0]["corners_p"].size(), 4U);
    std::ifstream cfg_in(cfg);
    const std::string yaml((std::istreambuf_iterator<char>(cfg_in)),
                           std::istreambuf_iterator<char>());
    EXPECT_NE(yaml.find("pt:"), std::string::npos);
    EXPECT_EQ(RunCheckConfig(yaml, "bin"), 0);
    ASSERT_EQ(::kill(pid, SIGTERM), 0);
    const std::string summary = read_line(5000);
    EXPECT_EQ(summary.rfind("SUMMARY ", 0), 0U) << summary;
    EXPECT_NE(summary.find(" faults=1"), std::string::npos) << summary;
    int status = 0;
    ASSERT_EQ(::waitpid(pid, &status, 0), pid);
    EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << status;
    ::close(in_pipe[1]);
    ::close(out_pipe[0]);
    fs::remove_all(dir);
}

}  // namespace
}  // namespace hatch::sim
