// The sensor's HTTP deviceInfo (GET /PSIA/System/deviceInfo on port 7780; docs/m8-wire.md
// "deviceInfo"): model, optional per-unit vertical angles, optional encoder correction and
// encoder ticks. Pure parsing of the reply; the fetch lives in net.hpp.
#pragma once

#include <array>
#include <cstddef>
#include <optional>
#include <string>
#include <string_view>

#include "hatch/m8/codec.hpp"

namespace hatch::m8 {

struct DeviceInfo {
    std::string model;  ///< required; "M8…", "MQ…" or "M1…" select the M-series path ("deviceInfo")
    /// DeviceInfo.calibration.lasers/laser[@id=i]/v, radians, all 8 present and sane.
    std::optional<std::array<double, kLasers>> vertical_angles_rad;
    std::optional<double> encoder_amplitude_rad;  ///< calibration.encoder.amplitude ("deviceInfo")
    std::optional<double> encoder_phase_rad;      ///< calibration.encoder.phase
    std::optional<int> encoder_ticks;             ///< DeviceInfo.encoderTicks (vendor ROS 2)
};

struct DeviceInfoResult {
    bool ok = false;
    std::string error;  ///< why not, when !ok (names the element)
    DeviceInfo info;
};

/// Parses the XML body. Tolerant of attributes, namespaces prefixes, whitespace and element
/// order; an incomplete or insane laser table is ignored (defaults stay), but a missing model is
/// an error. Never throws; bounded by the input.
DeviceInfoResult ParseDeviceInfoXml(std::string_view xml);

/// Parses a whole HTTP/1.0 reply: the status line must start with "HTTP/" and carry 200.
DeviceInfoResult ParseDeviceInfoHttp(std::string_view reply);

/// The angles a sensor of this model should use ("Geometry"): its own table when it sent one, else
/// the M8 defaults for "M8…" models; nullopt for other models without a table (the vendor throws).
std::optional<std::array<double, kLasers>> VerticalAnglesFor(const DeviceInfo& info);

}  // namespace hatch::m8
