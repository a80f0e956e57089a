// hatch-sim --live: the parts without a server (live_parts.hpp).
#include "live_parts.hpp"

#include <fcntl.h>
#include <stdlib.h>
#include <termios.h>
#include <unistd.h>

#include <arpa/inet.h>

#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <sstream>
#include <stdexcept>
#include <vector>

namespace hatch::sim {

void ParseLoopbackEndpoint(std::string_view text, std::string& host, int& port) {
    const std::size_t colon = text.rfind(':');
    if (colon == std::string_view::npos || colon == 0 || colon + 1 >= text.size()) {
        throw std::invalid_argument("--m8-udp: expected HOST:PORT, got '" + std::string(text) +
                                    "'");
    }
    std::string h(text.substr(0, colon));
    const std::string_view p = text.substr(colon + 1);
    int value = 0;
    const auto [end, ec] = std::from_chars(p.data(), p.data() + p.size(), value);
    if (ec != std::errc{} || end != p.data() + p.size() || value < 1 || value > 65535) {
        throw std::invalid_argument("--m8-udp: port must be 1..65535, got '" + std::string(p) +
                                    "'");
    }
    if (h == "localhost") {
        h = "127.0.0.1";
    }
    in_addr addr{};
    // Loopback only (live.hpp): the simulator never sends a sensor stream onto a real network.
    if (inet_pton(AF_INET, h.c_str(), &addr) != 1 || (ntohl(addr.s_addr) >> 24) != 127U) {
        throw std::invalid_argument("--m8-udp: host must be a 127.x.y.z loopback address, got '" +
                                    h + "'");
    }
    host = h;
    port = value;
}

namespace live {

namespace {

std::vector<std::string_view> Words(std::string_view line) {
    std::vector<std::string_view> out;
    std::size_t i = 0;
    while (i < line.size() && out.size() < 8) {
        while (i < line.size() && (line[i] == ' ' || line[i] == '\t' || line[i] == '\r')) {
            ++i;
        }
        std::size_t j = i;
        while (j < line.size() && line[j] != ' ' && line[j] != '\t' && line[j] != '\r') {
            ++j;
        }
        if (j > i) {
            out.push_back(line.substr(i, j - i));
        }
        i = j;
    }
    return out;
}

bool ToInt(std::string_view s, int lo, int hi, int& out) {
    int v = 0;
    const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
    if (ec != std::errc{} || end != s.data() + s.size() || v < lo || v > hi) {
        return false;
    }
    out = v;
    return true;
}

bool ToDouble(std::string_view s, double lo, double hi, double& out) {
    // std::from_chars for double is in libstdc++ 11+; strtod needs a terminated copy.
    const std::string copy(s.substr(0, 64));
    char* end = nullptr;
    const double v = std::strtod(copy.c_str(), &end);
    if (end != copy.c_str() + copy.size() || !std::isfinite(v) || v < lo || v > hi) {
        return false;
    }
    out = v;
    return true;
}

}  // namespace

bool ParseFaultCommand(std::string_view line, FaultCommand& out, std::string& error) {
    const std::vector<std::string_view> w = Words(line);
    if (w.empty()) {
        error = "empty command";
        return false;
    }
    const std::string_view c = w[0];
    auto args = [&](std::size_t n) {
        if (w.size() != n + 1) {
            error = std::string(c) + ": expected " + std::to_string(n) + " argument(s)";
            return false;
        }
        return true;
    };
    std::ostringstream text;
    text << c;
    out = FaultCommand{};
    if (c == "drop" || c == "pt-drop") {
        if (!args(0)) {
            return false;
        }
        out.kind = c == "drop" ? FaultKind::kDrop : FaultKind::kPtDrop;
    } else if (c == "garbage") {
        if (!args(1) || !ToInt(w[1], 1, kMaxGarbageBytes, out.count)) {
            error = "garbage N: N in 1.." + std::to_string(kMaxGarbageBytes);
            return false;
        }
        out.kind = FaultKind::kGarbage;
        text << ' ' << out.count;
    } else if (c == "stall") {
        if (!args(1) || !ToDouble(w[1], 1.0, kMaxFaultMs, out.value)) {
            error = "stall MS: MS in 1..600000";
            return false;
        }
        out.kind = FaultKind::kStall;
        text << ' ' << out.value;
    } else if (c == "reboot") {
        if (w.size() > 2 || (w.size() == 2 && !ToDouble(w[1], 0.0, kMaxFaultMs, out.value))) {
            error = "reboot [MS]: MS (time the sensor is down) in 0..600000";
            return false;
        }
        out.kind = FaultKind::kReboot;
        if (w.size() == 2) {
            text << ' ' << out.value;
        }
    } else if (c == "pt-freeze") {
        if (!args(1) || (w[1] != "on" && w[1] != "off")) {
            error = "pt-freeze on|off";
            return false;
        }
        out.kind = FaultKind::kPtFreeze;
        out.flag = w[1] == "on";
        text << ' ' << w[1];
    } else if (c == "pt-exceptions" || c == "pt-late" || c == "pt-wrong") {
        // N then a value: an exception code, a delay in ms, or a pan offset in degrees.
        struct Spec {
            FaultKind kind;
            double lo, hi;
            const char* usage;
        };
        const Spec spec =
            c == "pt-exceptions"
                ? Spec{FaultKind::kPtExceptions, 1.0, 11.0,
                       "pt-exceptions N CODE: N in 0..1000000, CODE a Modbus exception 1..11"}
            : c == "pt-late" ? Spec{FaultKind::kPtLate, 0.0, 60'000.0,
                                    "pt-late N MS: N in 0..1000000, MS in 0..60000"}
                             : Spec{FaultKind::kPtWrong, -360.0, 360.0,
                                    "pt-wrong N DEG: N in 0..1000000, |DEG| <= 360"};
        const bool parsed = args(2) && ToInt(w[1], 0, 1'000'000, out.count) &&
                            ToDouble(w[2], spec.lo, spec.hi, out.value);
        if (!parsed ||
            (spec.kind == FaultKind::kPtExceptions && out.value != std::floor(out.value))) {
            error = spec.usage;
            return false;
        }
        out.kind = spec.kind;
        text << ' ' << out.count << ' ' << out.value;
    } else {
        error = "unknown command '" + std::string(c.substr(0, 40)) +
                "' (drop, garbage N, stall MS, reboot [MS], pt-drop, pt-freeze on|off, "
                "pt-exceptions N CODE, pt-late N MS, pt-wrong N DEG)";
        return false;
    }
    out.text = text.str();
    return true;
}

void LatenessHistogram::Add(std::int64_t ns) {
    ns = std::max<std::int64_t>(ns, 0);
    const auto bin = static_cast<std::size_t>(
        std::min<std::int64_t>(ns / kBinNs, static_cast<std::int64_t>(kBins)));
    ++bins_[bin];
    ++count_;
    max_ns_ = std::max(max_ns_, ns);
}

LatenessStats LatenessHistogram::Summary() const {
    LatenessStats s;
    s.count = count_;
    s.max_ns = max_ns_;
    if (count_ == 0) {
        return s;
    }
    // The upper edge of the bin holding the quantile (the overflow bin reports the maximum).
    auto quantile = [&](double q) {
        const auto want = static_cast<std::uint64_t>(std::ceil(q * static_cast<double>(count_)));
        std::uint64_t seen = 0;
        for (std::size_t i = 0; i <= kBins; ++i) {
            seen += bins_[i];
            if (seen >= want) {
                return i == kBins ? max_ns_
                                  : std::min(max_ns_, static_cast<std::int64_t>(i + 1) * kBinNs);
            }
        }
        return max_ns_;
    };
    s.p50_ns = quantile(0.50);
    s.p99_ns = quantile(0.99);
    return s;
}

std::string DeviceInfoXml(const Scene& scene) {
    std::ostringstream o;
    o.precision(9);
    o << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
      << "<DeviceInfo version=\"1.0\" xmlns=\"urn:psialliance-org\">\n"
      << "  <deviceName>hatch-sim " << scene.name << "</deviceName>\n"
      << "  <model>M8</model>\n"
      << "  <SerialNumber>SIM" << scene.seed << "</SerialNumber>\n"
      << "  <calibration>\n    <lasers number=\"8\">\n";
    for (std::size_t i = 0; i < scene.sensor.vertical_angles_deg.size(); ++i) {
        o << "      <laser id=\"" << i << "\"><v>"
          << scene.sensor.vertical_angles_deg[i] * kDegToRad << "</v></laser>\n";
    }
    o << "    </lasers>\n  </calibration>\n"
      << "  <encoderTicks>" << kEncoderCounts << "</encoderTicks>\n"
      << "</DeviceInfo>\n";
    return o.str();
}

std::string DeviceInfoHttpReply(std::string_view request, const Scene& scene) {
    auto reply = [](std::string_view status, const std::string& type, const std::string& body) {
        std::ostringstream o;
        o << "HTTP/1.0 " << status << "\r\nContent-Type: " << type
          << "\r\nContent-Length: " << body.size() << "\r\nConnection: close\r\n\r\n"
          << body;
        return o.str();
    };
    const std::size_t eol = request.find_first_of("\r\n");
    const std::string_view first = request.substr(0, eol);
    const std::vector<std::string_view> w = Words(first);
    if (w.size() < 2 || w[0] != "GET") {
        return reply("400 Bad Request", "text/plain", "bad request\n");
    }
    if (w[1] != "/PSIA/System/deviceInfo") {
        return reply("404 Not Found", "text/plain", "not found\n");
    }
    return reply("200 OK", "application/xml", DeviceInfoXml(scene));
}

PtyPair OpenPtyPair() {
    PtyPair p;
    p.master_fd = posix_openpt(O_RDWR | O_NOCTTY | O_CLOEXEC);
    if (p.master_fd < 0) {
        const int e = errno;
        // A chroot or container without devpts mounted has /dev/ptmx but no /dev/pts: say so,
        // since "No such device" alone does not point at the mount.
        const bool no_devpts = e == ENODEV || e == ENOENT || ::access("/dev/pts", F_OK) != 0;
        throw std::runtime_error(
            std::string("--pt-rtu-pty: posix_openpt: ") + std::strerror(e) +
            (no_devpts ? " (no /dev/pts: devpts is not mounted; a pseudo-terminal needs it)" : ""));
    }
    std::array<char, 128> name{};
    if (grantpt(p.master_fd) != 0 || unlockpt(p.master_fd) != 0 ||
        ptsname_r(p.master_fd, name.data(), name.size()) != 0) {
        const int e = errno;
        ClosePtyPair(p);
        throw std::runtime_error(std::string("--pt-rtu-pty: grantpt/unlockpt/ptsname: ") +
                                 std::strerror(e));
    }
    p.slave_path = name.data();
    p.slave_fd = ::open(p.slave_path.c_str(), O_RDWR | O_NOCTTY | O_CLOEXEC);
    if (p.slave_fd < 0) {
        const int e = errno;
        ClosePtyPair(p);
        throw std::runtime_error("--pt-rtu-pty: open " + p.slave_path + ": " + std::strerror(e));
    }
    // Raw, so nothing is echoed or line-edited before the peer opens its end.
    termios t{};
    if (tcgetattr(p.slave_fd, &t) == 0) {
        cfmakeraw(&t);
        (void)tcsetattr(p.slave_fd, TCSANOW, &t);
    }
    const int flags = fcntl(p.master_fd, F_GETFL);
    (void)fcntl(p.master_fd, F_SETFL, flags | O_NONBLOCK);
    return p;
}

void ClosePtyPair(PtyPair& p) {
    if (p.slave_fd >= 0) {
        ::close(p.slave_fd);
    }
    if (p.master_fd >= 0) {
        ::close(p.master_fd);
    }
    p = PtyPair{};
}

double RtuCharNs(int baud) {
    return baud > 0 ? 10.0 * 1e9 / baud : 0.0;
}

}  // namespace live
}  // namespace hatch::sim
