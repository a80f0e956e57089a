// deviceInfo parsing (docs/m8-wire.md "deviceInfo", with a unit's own vertical angles).
#include "hatch/m8/device_info.hpp"

#include <gtest/gtest.h>

namespace hatch::m8 {
namespace {

constexpr const char* kXml = R"(<?xml version="1.0" encoding="UTF-8"?>
<DeviceInfo version="1.0" xmlns="urn:psialliance-org">
  <model>M8-1</model>
  <SerialNumber>12345</SerialNumber>
  <calibration>
    <encoder><amplitude>0.0012</amplitude><phase>-1.5</phase></encoder>
    <lasers number="8">
      <laser id="7"><v>0.056</v></laser>
      <laser id="0"><v>-0.3185</v></laser>
      <laser id="1"><v>-0.27</v></laser>
      <laser id="2"><v>-0.218</v></laser>
      <laser id="3"><v>-0.165</v></laser>
      <laser id="4"><v>-0.111</v></laser>
      <laser id='5'><v> -0.0558 </v></laser>
      <laser id="6"><v>0.001</v></laser>
    </lasers>
  </calibration>
  <encoderTicks>10400</encoderTicks>
</DeviceInfo>)";

TEST(M8DeviceInfo, ParsesModelLasersEncoder) {
    const auto r = ParseDeviceInfoXml(kXml);
    ASSERT_TRUE(r.ok) << r.error;
    EXPECT_EQ(r.info.model, "M8-1");
    ASSERT_TRUE(r.info.vertical_angles_rad.has_value());
    EXPECT_DOUBLE_EQ((*r.info.vertical_angles_rad)[0], -0.3185);
    EXPECT_DOUBLE_EQ((*r.info.vertical_angles_rad)[5], -0.0558);
    EXPECT_DOUBLE_EQ((*r.info.vertical_angles_rad)[6], 0.001);
    EXPECT_DOUBLE_EQ((*r.info.vertical_angles_rad)[7], 0.056);
    EXPECT_DOUBLE_EQ(r.info.encoder_amplitude_rad.value(), 0.0012);
    EXPECT_DOUBLE_EQ(r.info.encoder_phase_rad.value(), -1.5);
    EXPECT_EQ(r.info.encoder_ticks.value(), 10400);
    EXPECT_EQ(VerticalAnglesFor(r.info), r.info.vertical_angles_rad);
}

TEST(M8DeviceInfo, IncompleteLaserTableFallsBackToDefaults) {
    std::string xml = kXml;
    xml.erase(xml.find(R"(<laser id="3">)"),
              std::string(R"(<laser id="3"><v>-0.165</v></laser>)").size());
    const auto r = ParseDeviceInfoXml(xml);
    ASSERT_TRUE(r.ok);
    EXPECT_FALSE(r.info.vertical_angles_rad.has_value());
    EXPECT_EQ(VerticalAnglesFor(r.info), kDefaultVerticalAnglesRad);  // model M8…
    DeviceInfo mq;
    mq.model = "MQ-8";
    EXPECT_FALSE(VerticalAnglesFor(mq).has_value());  // no defaults for MQ without a table
}

TEST(M8DeviceInfo, InsaneAngleIgnored) {
    std::string xml = kXml;
    xml.replace(xml.find("0.056"), 5, "3.000");
    const auto r = ParseDeviceInfoXml(xml);
    ASSERT_TRUE(r.ok);
    EXPECT_FALSE(r.info.vertical_angles_rad.has_value());
}

TEST(M8DeviceInfo, ErrorsNamed) {
    EXPECT_FALSE(ParseDeviceInfoXml("").ok);
    EXPECT_FALSE(ParseDeviceInfoXml("<DeviceInfo><serial>1</serial></DeviceInfo>").ok);
    const auto r = ParseDeviceInfoXml("<DeviceInfo><model> </model></DeviceInfo>");
    EXPECT_FALSE(r.ok);
    EXPECT_NE(r.error.find("model"), std::string::npos);
    EXPECT_FALSE(ParseDeviceInfoXml("<DeviceInfo><model>M8").ok);  // truncated
    EXPECT_FALSE(ParseDeviceInfoXml("<<<>>></").ok);
}

TEST(M8DeviceInfo, HttpReply) {
    const std::string ok = std::string("HTTP/1.0 200 OK\r\nContent-Type: text/xml\r\n\r\n") + kXml;
    EXPECT_TRUE(ParseDeviceInfoHttp(ok).ok);
    const auto nf = ParseDeviceInfoHttp("HTTP/1.1 404 Not Found\r\n\r\n");
    EXPECT_FALSE(nf.ok);
    EXPECT_NE(nf.error.find("404"), std::string::npos);
    EXPECT_FALSE(ParseDeviceInfoHttp("garbage").ok);
    EXPECT_FALSE(ParseDeviceInfoHttp("HTTP/1.0 200 OK\r\n").ok);  // headers never end
}

}  // namespace
}  // namespace hatch::m8
