#include "config.hpp"

#include "config_schema.hpp"
#include "hatch/m8/net.hpp"
#include "hatch/pt/poller.hpp"
#include "yaml_reader.hpp"

#include <boost/asio/io_context.hpp>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <sstream>
#include <vector>

namespace hatch::daemon {

namespace {

constexpr double kDegToRad = std::numbers::pi / 180.0;

// Where the keys that set the grids' size are, for the memory-budget message.
struct GridKeys {
    std::string x, y, z, cell, budget;
};
// Where the poses the scan controller commands are ("scan.to_deg (line 12)").
struct ScanKeys {
    std::string from, to, park;
};

// The page's folder when http.static_dir is not set: where the package installs it beside the
// binary (<prefix>/bin/hatchd → <prefix>/share/hatchd/web), so any install prefix works; else,
// for a daemon run from its build tree, the page in the source tree it was built from.
std::string DefaultStaticDir() {
    std::error_code ec;
    const std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe", ec);
    if (!ec) {
        const std::filesystem::path installed =
            exe.parent_path().parent_path() / "share" / "hatchd" / "web";
        if (std::filesystem::is_regular_file(installed / "index.html", ec)) {
            return installed.string();
        }
    }
#ifdef HATCH_WEB_SOURCE_DIR
    if (std::filesystem::is_regular_file(std::filesystem::path(HATCH_WEB_SOURCE_DIR) / "index.html",
                                         ec)) {
        return HATCH_WEB_SOURCE_DIR;
    }
#endif
    return {};
}

// The rules between keys, and what a section's keys resolve to, run once the section's keys are
// read (before its unknown keys are refused): `path` is the section's ("http", "record.ring").
struct SectionRules {
    DaemonConfig& c;
    GridKeys& grid;
    ScanKeys& scan_keys;

    void operator()(const std::string& path, YamlSection& s) const {
        if (path == "pt") {
            Pt();
        } else if (path == "scan") {
            Scan(s);
        } else if (path == "geofence") {
            grid.x = s.Where("x_m");
            grid.y = s.Where("y_m");
            grid.z = s.Where("z_m");
        } else if (path == "hatch") {
            grid.cell = s.Where("cell_size_m");
            grid.budget = s.Where("memory_budget_mib");
        } else if (path == "server") {
            Server(s);
        } else if (path == "http") {
            Http(s);
        } else if (path == "record.ring") {
            if (c.record.ring.enabled && c.record.ring.dir.empty()) {
                s.Invalid("dir", "required when record.ring.enabled is true");
            }
        } else if (path == "log") {
            if (c.log.debug_images && c.log.debug_dir.empty()) {
                s.Invalid("debug_dir", "required when debug_images is true");
            }
        }
    }

    void Pt() const {
        // The pan wrap of the track follows the map's pan signal.
        const pt::SignalSpec& pan = c.pt.registers[pt::Signal::kPanPos];
        pt::AngleTrackConfig& track = c.pt.track;
        track.pan_wrap = pan.wrap;
        if (pan.wrap) {
            track.pan_wrap_min_rad = pan.wrap_min_deg * kDegToRad;
            track.pan_wrap_period_rad = (pan.wrap_max_deg - pan.wrap_min_deg) * kDegToRad;
        }
    }

    void Scan(YamlSection& s) const {
        ScanSection& sc = c.scan;
        scan_keys.from = s.Where("from_deg");
        scan_keys.to = s.Where("to_deg");
        scan_keys.park = s.Where("park_deg");
        sc.segmenter.axis = sc.mode == ScanMode::kSwipe ? ScanAxis::kTilt : ScanAxis::kPan;
        // Only sweeps near the scan speed are scans; the return to the start is travel.
        sc.segmenter.expected_speed_deg_s = sc.speed_deg_s;
        if (sc.from_deg == sc.to_deg) {
            s.Invalid("to_deg", "must differ from from_deg");
        }
    }

    void Server(YamlSection& s) const {
        const ServerSection& sv = c.server;
        if (sv.tcp_keepalive_s > 0.0 && sv.tcp_keepalive_s < 1.0) {
            s.Invalid("tcp_keepalive_s",
                      "0 (off) or at least 1 s (the kernel counts whole seconds)");
        }
        if (sv.control_token.find_first_of("\r\n") != std::string::npos) {
            s.Invalid("control_token", "must not contain a line break");
        }
    }

    void Http(YamlSection& s) const {
        web::HttpConfig& h = c.http;
        const std::string& server_token = c.server.control_token;
        // One token for the site: the PLC gateway's unless the page is given its own (an empty
        // value, as the documented file has it, is no token of its own).
        if (h.enabled && h.control_token.empty() && !server_token.empty()) {
            if (server_token.size() < 8) {
                s.Invalid("control_token",
                          "not set, and server.control_token, which the page takes then, is "
                          "shorter than the page's 8 characters: set a longer token");
            }
            h.control_token = server_token;
        }
        if (h.control_token.find_first_of("\r\n") != std::string::npos) {
            s.Invalid("control_token", "must not contain a line break");
        }
        if (h.static_dir.empty()) {
            h.static_dir = DefaultStaticDir();
        }
        if (h.enabled && h.static_dir.empty()) {
            s.Invalid(
                "static_dir",
                "not set, and the page is not installed beside hatchd (<prefix>/share/hatchd/web)");
        }
    }
};

// The grids' memory against hatch.memory_budget_mib, naming every key that sets it.
void CheckMemoryBudget(const DaemonConfig& c, const GridKeys& where) {
    const PipelineConfig& h = c.hatch;
    const Geofence& g = h.geofence;
    if (!(h.cell_size_m > 0.0)) {
        return;  // Validate names cell_size_m itself
    }
    const double cells = (g.x_max_m - g.x_min_m) / h.cell_size_m * (g.y_max_m - g.y_min_m) /
                         h.cell_size_m * (g.z_max_m - g.z_min_m) / h.cell_size_m;
    if (!(cells <= 4.0e9)) {
        return;  // Validate's own message: more cells than the grids can index
    }
    const std::size_t bytes = HatchPipeline::MemoryFor(h);
    if (bytes <= h.memory_budget_bytes) {
        return;
    }
    std::ostringstream os;
    os.precision(4);
    os << c.source << ": " << where.budget << ": the grids need "
       << static_cast<double>(bytes) / (1 << 20) << " MiB for the geofence ("
       << (where.x.empty() ? "geofence.x_m" : where.x) << ", "
       << (where.y.empty() ? "geofence.y_m" : where.y) << ", "
       << (where.z.empty() ? "geofence.z_m" : where.z) << ") at "
       << (where.cell.empty() ? "hatch.cell_size_m" : where.cell) << " = " << h.cell_size_m
       << " m, over the budget of " << static_cast<double>(h.memory_budget_bytes) / (1 << 20)
       << " MiB: raise hatch.memory_budget_mib, enlarge hatch.cell_size_m or shrink the geofence";
    throw ConfigError(os.str());
}

// The line of `path` ("hatch.acceptance.gate_sigmas") in the file, or -1 when it is not there
// (a default was refused).
int LineOf(const YAML::Node& node, const std::string& path) {
    // Recursion, not `n = n[key]`: assigning a YAML::Node writes into the node it refers to.
    const std::size_t dot = path.find('.');
    const std::string key = path.substr(0, dot);
    if (!node.IsMap() || !node[key].IsDefined()) {
        return -1;
    }
    const YAML::Node child = node[key];
    if (dot == std::string::npos) {
        return child.Mark().line >= 0 ? child.Mark().line + 1 : -1;
    }
    return LineOf(child, path.substr(dot + 1));
}

// A module's own message names its key ("hatch.cell_size_m: ..." or "lidar: ... min_range_m"):
// the key's line is added, so every config error says where to look.
std::string WithLine(const YAML::Node& root, const std::string& section, const std::string& what) {
    std::size_t end = 0;
    while (end < what.size() && (std::isalnum(static_cast<unsigned char>(what[end])) != 0 ||
                                 what[end] == '_' || what[end] == '.')) {
        ++end;
    }
    const std::string lead = what.substr(0, end);
    const std::string path = lead.rfind(section + ".", 0) == 0 ? lead : section + "." + lead;
    if (const int line = LineOf(root, path); line > 0 && lead != section) {
        return path + " (line " + std::to_string(line) + ")" + what.substr(end);
    }
    // Else the first key of the section the message names.
    const YAML::Node sec = root.IsMap() ? root[section] : YAML::Node();
    std::size_t best = std::string::npos;
    std::string best_key;
    int best_line = -1;
    if (sec.IsMap()) {
        for (const auto& kv : sec) {
            const std::string k = kv.first.Scalar();
            const std::size_t at = what.find(k);
            if (at != std::string::npos && at < best) {
                best = at;
                best_key = k;
                best_line = kv.first.Mark().line + 1;
            }
        }
    }
    const std::string head =
        lead == section || lead.rfind(section + ".", 0) == 0 ? "" : section + ": ";
    if (best_line > 0) {
        return head + what + " (" + section + "." + best_key + ", line " +
               std::to_string(best_line) + ")";
    }
    return head + what;
}

// Every key the file sets, with its line: mappings are walked, anything else is a value.
void CollectLines(const YAML::Node& node,
                  const std::string& path,
                  std::map<std::string, int>& out) {
    if (!node.IsMap()) {
        return;
    }
    for (const auto& kv : node) {
        if (!kv.first.IsScalar()) {
            continue;
        }
        const std::string key = path.empty() ? kv.first.Scalar() : path + "." + kv.first.Scalar();
        out[key] = kv.first.Mark().line + 1;
        CollectLines(kv.second, key, out);
    }
}

// Constructs what validates itself, so a bad value fails at start-up, not in the data path.
void Validate(const DaemonConfig& c, const YAML::Node& root, const ScanKeys& scan_keys) {
    auto wrap = [&](const char* section, auto&& fn) {
        try {
            fn();
        } catch (const ConfigError&) {
            throw;
        } catch (const std::exception& e) {
            throw ConfigError(c.source + ": " + WithLine(root, section, e.what()));
        }
    };
    wrap("hatch", [&] { c.hatch.Validate(); });
    wrap("scan", [&] { c.scan.segmenter.Validate(); });
    wrap("scan", [&] { c.scan.loss.Validate(); });
    wrap("hatch", [&] { c.estimator.acceptance.Validate(); });
    wrap("result", [&] { c.estimator.result.Validate(); });
    wrap("plc", [&] { c.plc.modbus.Validate(); });
    wrap("http", [&] { c.http.Validate(); });
    wrap("http", [&] { c.http_view.Validate(); });
    wrap("record", [&] { c.record.ring.Validate(); });
    wrap("lidar", [&] { m8::PacketDecoder d(c.lidar.decoder); });
    wrap("lidar", [&] { m8::PointProjector p(c.lidar.points); });
    wrap("lidar", [&] {
        boost::asio::io_context io;
        if (c.lidar.transport == LidarTransport::kTcp) {
            (void)m8::TcpClient::Create(io, c.lidar.tcp, [](auto, auto) {});
        } else {
            (void)m8::UdpReceiver::Create(io, c.lidar.udp, [](auto, auto) {});
        }
    });
    if (c.world.platform_source == PlatformSource::kModbus &&
        !(c.pt.registers[pt::Signal::kPlatformX].enabled &&
          c.pt.registers[pt::Signal::kPlatformY].enabled)) {
        throw ConfigError(c.source +
                          ": world.platform.source: 'modbus' reads the platform position with the "
                          "PT's polls, which needs platform_x and platform_y (platform_z "
                          "optional) in pt.registers.signals");
    }
    wrap("pt", [&] {
        pt::RegisterMap map(c.pt.registers);
        pt::AngleTrack track(c.pt.track);
        pt::Poller poller(map, c.pt.poller, [](const pt::PtSample&, const pt::PtReading&) {});
        const bool can_command =
            map.spec(pt::Signal::kPanTarget).enabled && map.spec(pt::Signal::kTiltTarget).enabled;
        if (c.scan.trigger == ScanTrigger::kAuto && !can_command) {
            throw ConfigError(c.source +
                              ": scan.trigger: 'auto' drives the PT, which needs pan_target and "
                              "tilt_target in pt.registers.signals");
        }
        if (can_command) {
            // The sweep's ends and the park pose, as the scan controller will command them:
            // a pose the PT's limits refuse is a config error now, not a refused sweep later.
            pt::Commander commander(map, c.pt.commander);
            const ScanSection& sc = c.scan;
            const auto pose = [&sc](double axis_deg) {
                return sc.mode == ScanMode::kSwipe ? pt::Pose{sc.hold_pan_deg, axis_deg}
                                                   : pt::Pose{axis_deg, sc.hold_pan_deg};
            };
            const auto check = [&](const pt::Pose& p, const std::string& key,
                                   const std::string& where) {
                const pt::CommandOutcome o =
                    commander.MoveTo(p, c.pt.commander.travel_speed_deg_s, 0);
                if (!o.accepted) {
                    throw ConfigError(c.source + ": " + (where.empty() ? key : where) +
                                      ": the PT's limits refuse it: " + o.reason);
                }
            };
            check(pose(sc.from_deg), "scan.from_deg", scan_keys.from);
            check(pose(sc.to_deg), "scan.to_deg", scan_keys.to);
            check(sc.has_park ? pt::Pose{sc.park_pan_deg, sc.park_tilt_deg} : pose(sc.from_deg),
                  "scan.park_deg", scan_keys.park);
        }
    });
}

}  // namespace

PtMount DaemonConfig::Mount() const {
    return PtMount::FromXyzRpy(lidar.mount_xyz_m, lidar.mount_rpy_deg, pt.tilt_axis_offset_m);
}

TransformWP DaemonConfig::PlatformTransform() const {
    return PlatformPose{world.platform_xyz_m, world.yaw_deg}.Transform();
}

DaemonConfig ParseConfig(const std::string& yaml_text, const std::string& source_name) {
    YAML::Node root;
    try {
        root = YAML::Load(yaml_text);
    } catch (const YAML::Exception& e) {
        throw ConfigError(source_name + ": not valid YAML: " + e.what());
    }
    RejectDuplicateKeys(root, source_name);
    DaemonConfig c;
    c.source = source_name;
    GridKeys grid;
    ScanKeys scan_keys;
    YamlSection top(root, "", source_name);
    ReadConfigKeys(top, c, SectionRules{c, grid, scan_keys});
    CollectLines(root, "", c.source_lines);
    CheckMemoryBudget(c, grid);
    Validate(c, root, scan_keys);
    return c;
}

namespace {

// Each line of the described YAML that sets a key of the table gets its unit, its range and its
// doc line as a comment, from the table itself: check-config's output then explains itself, and
// can never say other than what the reader checks. The emitter writes two spaces per level, one
// key per line, in the table's order.
std::string AnnotateKeys(const std::string& yaml) {
    std::istringstream in(yaml);
    std::ostringstream out;
    std::vector<std::string> stack;
    std::string line;
    while (std::getline(in, line)) {
        const std::size_t indent = line.find_first_not_of(' ');
        const std::size_t colon = line.find(':');
        const bool key_line = indent != std::string::npos && colon != std::string::npos &&
                              line[indent] != '-' && line[indent] != '#' && indent % 2 == 0;
        if (!key_line) {
            out << line << "\n";
            continue;
        }
        stack.resize(std::min(stack.size(), indent / 2));
        stack.push_back(line.substr(indent, colon - indent));
        std::string path;
        for (const std::string& part : stack) {
            path += (path.empty() ? "" : ".") + part;
        }
        const ConfigKey* key = colon + 1 < line.size() ? FindConfigKey(path) : nullptr;
        out << line;
        if (key) {
            out << "  # ";
            if (*key->unit) {
                out << "[" << key->unit << "] ";
            }
            out << key->doc;
            if (const std::string range = key->range.Text(); !range.empty()) {
                out << "; " << range;
            }
        }
        out << "\n";
    }
    return out.str();
}

}  // namespace

std::string DescribeConfig(const DaemonConfig& c) {
    const YAML::Node r = DescribeConfigKeys(c);
    YAML::Emitter out;
    out << r;
    std::ostringstream os;
    os.precision(4);
    os << AnnotateKeys(out.c_str()) << "# the pipeline needs "
       << static_cast<double>(HatchPipeline::MemoryFor(c.hatch)) / (1 << 20)
       << " MiB for this geofence and cell size\n";
    return os.str();
}

DaemonConfig LoadConfig(const std::string& path) {
    std::error_code ec;
    if (std::filesystem::is_directory(path, ec)) {
        // An ifstream opens a directory and then reads nothing: say what is wrong instead of
        // reporting the empty text's missing geofence.
        throw ConfigError(path + ": is a directory; --config takes the YAML file itself (e.g. " +
                          (std::filesystem::path(path) / "hatchd.yaml").string() + ")");
    }
    std::ifstream in(path);
    if (!in) {
        throw ConfigError(path + ": cannot open the config file: " + std::strerror(errno));
    }
    std::stringstream ss;
    ss << in.rdbuf();
    if (in.bad()) {
        throw ConfigError(path + ": cannot read the config file");
    }
    return ParseConfig(ss.str(), path);
}

}  // namespace hatch::daemon
