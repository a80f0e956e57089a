// Scene YAML → Scene (config/scenes/README.md), hatch-sim's one reader of YAML. It reads with
// the layer hatchd's config is read by (src/yaml/strict_yaml.hpp): the same walk of each map
// (yaml::MapKeys: a key nobody reads is refused), the same duplicate-key check and the same
// value rules, so a scene and a config agree on what a number, an integer or a boolean is. A
// key given with no value is refused here, where the config takes its default. The line of
// every value is kept so that a validation error can point at it.
#include <cstddef>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <optional>
#include <set>
#include <sstream>
#include <string>

#include <yaml-cpp/yaml.h>

#include "hatch/sim/scene.hpp"
#include "scene_error.hpp"
#include "strict_yaml.hpp"

namespace hatch::sim {

namespace {

using LineMap = std::map<std::string, int>;

using yaml::LineOf;

[[noreturn]] void Fail(const std::string& source,
                       const std::string& field,
                       int line,
                       const std::string& what) {
    throw std::invalid_argument(source + ": '" + field + "' (line " + std::to_string(line) +
                                "): " + what);
}

/// Reads one YAML map into struct fields; Finish() rejects the keys nobody asked for.
class MapReader {
  public:
    MapReader(const YAML::Node& node, std::string path, const std::string& source, LineMap& lines)
        : keys_(node, yaml::MapKeys::Empty::kValue),
          path_(std::move(path)),
          source_(source),
          lines_(lines) {
        if (!keys_.IsMapOrNone()) {
            Fail(source_, path_.empty() ? "<root>" : path_, LineOf(node), "expected a map");
        }
    }

    // A key given with no value is read as one and refused, not taken as the default as hatchd's
    // config takes it.
    void Num(const char* key, double& out) {
        if (const YAML::Node n = Take(key)) {
            out = Checked(n, key, yaml::Number);
        }
    }
    void Int(const char* key, int& out) {
        if (const YAML::Node n = Take(key)) {
            out = static_cast<int>(Checked(n, key, [](const YAML::Node& v) {
                return yaml::Integer(v, std::numeric_limits<int>::min(),
                                     std::numeric_limits<int>::max());
            }));
        }
    }
    void U64(const char* key, std::uint64_t& out) {
        if (const YAML::Node n = Take(key)) {
            out = Checked(n, key, yaml::Unsigned64);
        }
    }
    void Bool(const char* key, bool& out) {
        if (const YAML::Node n = Take(key)) {
            out = Checked(n, key, yaml::Bool);
        }
    }
    void Str(const char* key, std::string& out) {
        if (const YAML::Node n = Take(key)) {
            out = Checked(n, key, yaml::Text);
        }
    }
    template <class E, std::size_t N>
    void Enum(const char* key, E& out, const EnumTable<E, N>& names) {
        if (const YAML::Node n = Take(key)) {
            const std::string v = Checked(n, key, yaml::Text);
            const std::optional<E> value = ValueOf(names, v);
            if (!value) {
                // Alphabetical, whatever the table's order.
                std::set<std::string> sorted;
                for (const EnumName<E>& entry : names) {
                    sorted.insert(entry.name);
                }
                std::string all;
                for (const std::string& name : sorted) {
                    all += (all.empty() ? "" : ", ") + name;
                }
                Fail(source_, Path(key), LineOf(n),
                     "unknown value '" + v + "' (one of: " + all + ")");
            }
            out = *value;
        }
    }
    template <int N>
    void Vec(const char* key, Eigen::Matrix<double, N, 1>& out) {
        if (const YAML::Node n = Take(key)) {
            const std::vector<double> v = List(n, key, N);
            for (int k = 0; k < N; ++k) {
                out[k] = v[static_cast<std::size_t>(k)];
            }
        }
    }
    template <std::size_t N>
    void Array(const char* key, std::array<double, N>& out) {
        if (const YAML::Node n = Take(key)) {
            const std::vector<double> v = List(n, key, static_cast<int>(N));
            std::copy(v.begin(), v.end(), out.begin());
        }
    }
    /// A nested map, or an undefined node when the key is absent.
    YAML::Node Sub(const char* key) { return Take(key); }
    std::string Path(const std::string& key) const {
        return path_.empty() ? key : path_ + "." + key;
    }
    const std::string& source() const { return source_; }
    LineMap& lines() { return lines_; }

    void Finish() const {
        if (const std::optional<YAML::Node> k = keys_.FirstUnread()) {
            Fail(source_, Path(k->Scalar()), LineOf(*k), "unknown key");
        }
    }

  private:
    // A key given with no value is returned as it is (null), for the value's rule to refuse.
    YAML::Node Take(const char* key) {
        YAML::Node n = keys_.Take(key);
        if (n) {
            lines_[Path(key)] = LineOf(n);
        }
        return n;
    }
    /// One of the shared rules applied to `n`; what it refuses names the key and the line.
    template <class Convert>
    auto Checked(const YAML::Node& n, const std::string& key, Convert convert) const
        -> decltype(convert(n)) {
        try {
            return convert(n);
        } catch (const yaml::ValueError& e) {
            Fail(source_, Path(key), LineOf(n), e.what());
        }
    }
    std::vector<double> List(const YAML::Node& n, const std::string& key, int count) const {
        if (!n.IsSequence() || static_cast<int>(n.size()) != count) {
            Fail(source_, Path(key), LineOf(n),
                 "expected a list of " + std::to_string(count) + " numbers");
        }
        std::vector<double> v;
        for (const YAML::Node& e : n) {
            v.push_back(Checked(e, key, yaml::Number));
        }
        return v;
    }

    yaml::MapKeys keys_;
    std::string path_;
    const std::string& source_;
    LineMap& lines_;
};

MapReader Child(MapReader& parent, const char* key) {
    return MapReader(parent.Sub(key), parent.Path(key), parent.source(), parent.lines());
}

/// A list of maps (piles, craters), each read by `read`.
template <class T, class Read>
void ReadList(MapReader& parent, const char* key, std::vector<T>& out, Read read) {
    const YAML::Node n = parent.Sub(key);
    if (!n || n.IsNull()) {
        return;
    }
    if (!n.IsSequence()) {
        Fail(parent.source(), parent.Path(key), LineOf(n), "expected a list");
    }
    out.clear();
    for (std::size_t i = 0; i < n.size(); ++i) {
        MapReader r(n[i], parent.Path(key) + "[" + std::to_string(i) + "]", parent.source(),
                    parent.lines());
        T item;
        read(r, item);
        r.Finish();
        out.push_back(item);
    }
}

void ReadHatch(MapReader r, HatchConfig& h) {
    r.Num("length_m", h.length_m);
    r.Num("width_m", h.width_m);
    r.Vec("centre_xy_m", h.centre_xy_m);
    r.Num("yaw_deg", h.yaw_deg);
    r.Num("depth_m", h.depth_m);
    r.Num("wall_thickness_m", h.wall_thickness_m);
    r.Num("wall_depth_m", h.wall_depth_m);
    r.Num("deck_depth_m", h.deck_depth_m);
    r.Num("floor_depth_m", h.floor_depth_m);
    r.Finish();
}

void ReadSurround(MapReader r, SurroundConfig& o) {
    r.Num("depth_m", o.depth_m);
    r.Num("gap_m", o.gap_m);
    r.Vec("depth_slope_xy", o.depth_slope_xy);
    r.Finish();
}

void ReadCargo(MapReader r, CargoConfig& c) {
    r.Num("level_depth_m", c.level_depth_m);
    r.Num("cell_m", c.cell_m);
    ReadList(r, "piles", c.piles, [](MapReader& p, PileConfig& pile) {
        p.Vec("centre_xy_m", pile.centre_xy_m);
        p.Num("peak_depth_m", pile.peak_depth_m);
        p.Num("repose_deg", pile.repose_deg);
    });
    ReadList(r, "craters", c.craters, [](MapReader& p, CraterConfig& crater) {
        p.Vec("centre_xy_m", crater.centre_xy_m);
        p.Num("radius_m", crater.radius_m);
        p.Num("depth_m", crater.depth_m);
    });
    r.Finish();
}

void ReadSensor(MapReader r, SensorConfig& m) {
    r.Array("vertical_angles_deg", m.vertical_angles_deg);
    r.Num("firing_rate_hz", m.firing_rate_hz);
    r.Num("spin_rate_hz", m.spin_rate_hz);
    r.Int("start_position", m.start_position);
    r.Int("packet_type", m.packet_type);
    r.Int("body_version", m.body_version);
    r.Int("return_id", m.return_id);
    r.Num("range_noise_m", m.range_noise_m);
    r.Num("dropout_probability", m.dropout_probability);
    r.Num("dust_probability", m.dust_probability);
    r.Vec("dust_range_m", m.dust_range_m);
    r.Int("dust_intensity", m.dust_intensity);
    r.Num("min_range_m", m.min_range_m);
    r.Num("max_range_m", m.max_range_m);
    r.Enum("clock", m.clock, kClockSourceNames);
    r.Num("uptime_at_start_s", m.uptime_at_start_s);
    r.Num("drift_ppm", m.drift_ppm);
    r.Finish();
}

void ReadPt(MapReader r, PtConfig& p) {
    {
        MapReader mount = Child(r, "mount");
        mount.Vec("xyz_m", p.mount_xyz_m);
        mount.Vec("rpy_deg", p.mount_rpy_deg);
        mount.Finish();
    }
    r.Vec("tilt_axis_offset_m", p.tilt_axis_offset_m);
    r.Enum("pattern", p.pattern, kScanPatternNames);
    r.Num("sweep_from_deg", p.sweep_from_deg);
    r.Num("sweep_to_deg", p.sweep_to_deg);
    r.Num("speed_deg_s", p.speed_deg_s);
    r.Num("return_speed_deg_s", p.return_speed_deg_s);
    r.Bool("bidirectional", p.bidirectional);
    r.Num("accel_deg_s2", p.accel_deg_s2);
    r.Num("fixed_deg", p.fixed_deg);
    r.Num("poll_rate_hz", p.poll_rate_hz);
    r.Num("latency_s", p.latency_s);
    r.Vec("reply_delay_ms", p.reply_delay_ms);
    r.Enum("sample_point", p.sample_point, kSamplePointNames);
    r.Finish();
}

void ReadCycles(MapReader r, CyclesConfig& c) {
    r.Int("count", c.count);
    r.Num("period_s", c.period_s);
    r.Num("lead_in_s", c.lead_in_s);
    r.Num("lead_out_s", c.lead_out_s);
    {
        MapReader m = Child(r, "motion");
        m.Int("step_at_cycle", c.motion.step_at_cycle);
        m.Vec("step_xy_m", c.motion.step_xy_m);
        m.Vec("drift_xy_m_per_cycle", c.motion.drift_xy_m_per_cycle);
        m.Finish();
    }
    {
        MapReader g = Child(r, "grab");
        g.Bool("enabled", c.grab.enabled);
        g.Vec("size_m", c.grab.size_m);
        g.Vec("centre_xy_m", c.grab.centre_xy_m);
        g.Num("bottom_depth_m", c.grab.bottom_depth_m);
        g.Num("visible_from_s", c.grab.visible_from_s);
        g.Num("visible_to_s", c.grab.visible_to_s);
        g.Finish();
    }
    r.Finish();
}

void ReadCapture(MapReader r, CaptureLossConfig& c) {
    r.Num("tcp_segment_loss_probability", c.tcp_segment_loss_probability);
    r.Num("udp_datagram_loss_probability", c.udp_datagram_loss_probability);
    r.Num("ip_fragment_loss_probability", c.ip_fragment_loss_probability);
    r.Finish();
}

void ReadConfigError(MapReader r, ConfigErrorConfig& e) {
    r.Num("pt_latency_ms", e.pt_latency_ms);
    r.Vec("mount_rpy_deg", e.mount_rpy_deg);
    r.Finish();
}

}  // namespace

Scene ParseSceneYaml(const std::string& text, const std::string& source_name) {
    YAML::Node root;
    try {
        root = YAML::Load(text);
    } catch (const YAML::Exception& e) {
        throw std::invalid_argument(source_name + ": YAML error at line " +
                                    std::to_string(e.mark.line + 1) + ": " + e.msg);
    }
    // yaml-cpp keeps the first of two equal keys without a word: a scene that sets a value
    // twice would run with the one the author did not mean.
    try {
        yaml::RejectDuplicateKeys(root);
    } catch (const yaml::DuplicateKeyError& e) {
        throw std::invalid_argument(source_name + ": " + e.what());
    }
    LineMap lines;
    Scene s;
    MapReader r(root, "", source_name, lines);
    r.Str("name", s.name);
    r.U64("seed", s.seed);
    r.Num("start_unix_s", s.start_unix_s);
    ReadHatch(Child(r, "hatch"), s.hatch);
    ReadSurround(Child(r, "surround"), s.surround);
    ReadCargo(Child(r, "cargo"), s.cargo);
    ReadSensor(Child(r, "sensor"), s.sensor);
    ReadPt(Child(r, "pt"), s.pt);
    ReadCycles(Child(r, "cycles"), s.cycles);
    ReadCapture(Child(r, "capture"), s.capture);
    ReadConfigError(Child(r, "config_error"), s.config_error);
    r.Finish();

    try {
        Validate(s);
    } catch (const SceneFieldError& e) {
        // Point at the offending value, or at its nearest enclosing key that the file has.
        std::string field = e.field();
        while (!field.empty() && lines.count(field) == 0) {
            const std::size_t cut = field.find_last_of(".[");
            field = cut == std::string::npos ? std::string() : field.substr(0, cut);
        }
        const std::string where =
            field.empty() ? " (default value)" : " (line " + std::to_string(lines[field]) + ")";
        throw std::invalid_argument(source_name + ": '" + e.field() + "'" + where + ": " +
                                    e.detail());
    }
    return s;
}

Scene LoadSceneFile(const std::string& path) {
    // An ifstream opens a directory and reads nothing from it: that would be the default scene.
    std::error_code ec;
    if (std::filesystem::is_directory(path, ec)) {
        throw std::runtime_error("scene file '" + path + "' is a directory");
    }
    std::ifstream in(path);
    if (!in) {
        throw std::runtime_error("cannot read scene file '" + path + "'");
    }
    std::ostringstream text;
    text << in.rdbuf();
    return ParseSceneYaml(text.str(), path);
}

}  // namespace hatch::sim
