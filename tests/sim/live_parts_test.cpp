// The parts of hatch-sim --live that need no running server (live_parts.hpp): the fault-command
// language, accepted and refused; the lateness histogram against quantiles computed by hand; the
// deviceInfo reply for the right path, another path and what is not a GET, parsed back by the
// M8 driver's own reader; the RTU character time; and the pty pair carrying bytes both ways.
#include "live_parts.hpp"

#include "hatch/m8/device_info.hpp"

#include <gtest/gtest.h>

#include <unistd.h>

#include <cmath>
#include <string>

namespace hatch::sim::live {
namespace {

FaultCommand Parsed(const std::string& line) {
    FaultCommand c;
    std::string error;
    EXPECT_TRUE(ParseFaultCommand(line, c, error)) << line << ": " << error;
    return c;
}

std::string Refused(const std::string& line) {
    FaultCommand c;
    std::string error;
    EXPECT_FALSE(ParseFaultCommand(line, c, error)) << line;
    return error;
}

TEST(LiveParts, FaultCommandsParseWithTheirArguments) {
    EXPECT_EQ(Parsed("drop").kind, FaultKind::kDrop);
    const FaultCommand g = Parsed("garbage 512");
    EXPECT_EQ(g.kind, FaultKind::kGarbage);
    EXPECT_EQ(g.count, 512);
    EXPECT_DOUBLE_EQ(Parsed("stall 250").value, 250.0);
    EXPECT_DOUBLE_EQ(Parsed("reboot").value, 0.0);
    EXPECT_DOUBLE_EQ(Parsed("reboot 1500").value, 1500.0);
    EXPECT_TRUE(Parsed("pt-freeze on").flag);
    EXPECT_FALSE(Parsed("pt-freeze off").flag);
    const FaultCommand x = Parsed("pt-exceptions 3 2");
    EXPECT_EQ(x.kind, FaultKind::kPtExceptions);
    EXPECT_EQ(x.count, 3);
    EXPECT_DOUBLE_EQ(x.value, 2.0);
    const FaultCommand w = Parsed("pt-wrong 10 -1.5");
    EXPECT_EQ(w.kind, FaultKind::kPtWrong);
    EXPECT_DOUBLE_EQ(w.value, -1.5);
    EXPECT_EQ(Parsed("pt-late 4 30").kind, FaultKind::kPtLate);
}

TEST(LiveParts, FaultCommandsOutOfRangeOrUnknownAreRefusedWithTheirUsage) {
    EXPECT_EQ(Refused(""), "empty command");
    EXPECT_NE(Refused("garbage 0").find("garbage N"), std::string::npos);
    EXPECT_NE(Refused("garbage 65537").find("garbage N"), std::string::npos);
    EXPECT_NE(Refused("stall").find("stall MS"), std::string::npos);
    EXPECT_NE(Refused("stall 600001").find("stall MS"), std::string::npos);
    EXPECT_NE(Refused("pt-freeze maybe").find("on|off"), std::string::npos);
    EXPECT_NE(Refused("pt-exceptions 3 2.5").find("CODE"), std::string::npos);  // not a code
    EXPECT_NE(Refused("pt-exceptions 3 12").find("CODE"), std::string::npos);
    EXPECT_NE(Refused("pt-wrong 1 361").find("DEG"), std::string::npos);
    EXPECT_NE(Refused("drop 3").find("expected 0"), std::string::npos);
    EXPECT_NE(Refused("explode").find("unknown command 'explode'"), std::string::npos);
}

TEST(LiveParts, LatenessQuantilesAreTheUpperEdgeOfTheirBin) {
    LatenessHistogram h;
    EXPECT_EQ(h.Summary().count, 0U);
    // 100 values: 98 at 0.12 ms (bin 2, upper edge 0.15 ms), then 5 ms, then 300 ms (overflow).
    for (int i = 0; i < 98; ++i) {
        h.Add(120'000);
    }
    h.Add(5'000'000);
    h.Add(300'000'000);
    const LatenessStats s = h.Summary();
    EXPECT_EQ(s.count, 100U);
    EXPECT_EQ(s.p50_ns, 150'000);
    EXPECT_EQ(s.p99_ns, 5'050'000);  // the 99th value is 5 ms: bin 100's upper edge
    EXPECT_EQ(s.max_ns, 300'000'000);
    LatenessHistogram one;
    one.Add(-5);  // a value before its deadline counts as on time
    one.Add(10);
    EXPECT_EQ(one.Summary().max_ns, 10);
    EXPECT_EQ(one.Summary().p99_ns, 10) << "never above the maximum";
}

TEST(LiveParts, DeviceInfoAnswersItsPathOnlyAndParsesBackWithTheSceneAngles) {
    Scene scene;
    scene.sensor.vertical_angles_deg[2] = -4.25;
    const std::string ok =
        DeviceInfoHttpReply("GET /PSIA/System/deviceInfo HTTP/1.0\r\nHost: x\r\n\r\n", scene);
    ASSERT_EQ(ok.rfind("HTTP/1.0 200 OK\r\n", 0), 0U) << ok;
    const m8::DeviceInfoResult r = m8::ParseDeviceInfoHttp(ok);
    ASSERT_TRUE(r.ok) << r.error;
    EXPECT_EQ(r.info.model, "M8");
    ASSERT_TRUE(r.info.vertical_angles_rad.has_value());
    EXPECT_NEAR((*r.info.vertical_angles_rad)[2], -4.25 * M_PI / 180.0, 1e-9);
    EXPECT_EQ(DeviceInfoHttpReply("GET /index.html HTTP/1.0\r\n\r\n", scene)
                  .rfind("HTTP/1.0 404 Not Found\r\n", 0),
              0U);
    EXPECT_EQ(DeviceInfoHttpReply("POST /PSIA/System/deviceInfo HTTP/1.0\r\n\r\n", scene)
                  .rfind("HTTP/1.0 400 Bad Request\r\n", 0),
              0U);
    EXPECT_EQ(DeviceInfoHttpReply("", scene).rfind("HTTP/1.0 400", 0), 0U);
}

TEST(LiveParts, AnRtuCharacterIsTenBitsOnTheWire) {
    EXPECT_NEAR(RtuCharNs(9600), 1e10 / 9600.0, 1e-6);
    EXPECT_NEAR(RtuCharNs(115200), 1e10 / 115200.0, 1e-6);
}

TEST(LiveParts, APtyPairCarriesBytesBothWays) {
    PtyPair p;
    try {
        p = OpenPtyPair();
    } catch (const std::exception& e) {
        GTEST_SKIP() << e.what();  // a container without devpts
    }
    ASSERT_GE(p.master_fd, 0);
    ASSERT_GE(p.slave_fd, 0);
    EXPECT_EQ(p.slave_path.rfind("/dev/pts/", 0), 0U) << p.slave_path;
    const char to_slave[] = {0x01, 0x03, 0x00, 0x0A};  // raw mode: bytes pass unchanged
    ASSERT_EQ(::write(p.master_fd, to_slave, sizeof to_slave), 4);
    char got[8] = {};
    ASSERT_EQ(::read(p.slave_fd, got, sizeof got), 4);
    EXPECT_EQ(std::string(got, 4), std::string(to_slave, 4));
    ASSERT_EQ(::write(p.slave_fd, "\x11\x22", 2), 2);
    ASSERT_EQ(::read(p.master_fd, got, sizeof got), 2);
    EXPECT_EQ(std::string(got, 2), "\x11\x22");
    ClosePtyPair(p);
    EXPECT_LT(p.master_fd, 0);
    EXPECT_LT(p.slave_fd, 0);
}

}  // namespace
}  // namespace hatch::sim::live
