// Parsing truth.json (hatch-sim, tools/hatch-sim/src/truth.cpp) and results.ndjson (hatchd
// replay, src/daemon/cycle_json.cpp). Every error names the file and the line or JSON path.
#include <algorithm>
#include <cmath>
#include <string_view>

#include "hatch/eval/eval.hpp"

namespace hatch::eval {

namespace {

using nlohmann::json;

/// 1-based line of byte offset `byte` in `text` (nlohmann reports parse errors by byte).
std::size_t LineOfByte(const std::string& text, std::size_t byte) {
    const std::size_t end = std::min(byte, text.size());
    return 1U + static_cast<std::size_t>(std::count(
                    text.begin(), text.begin() + static_cast<std::ptrdiff_t>(end), '\n'));
}

/// Where a value sits, for messages: "file:line: path" or "file: path".
struct Where {
    const std::string& source;
    std::size_t line;  ///< 0 when the file is one JSON document
    [[noreturn]] void Fail(const std::string& path, const std::string& what) const {
        std::string m = source;
        if (line > 0) {
            m += ":" + std::to_string(line);
        }
        throw InputError(m + ": " + path + ": " + what);
    }
};

const json& Member(const json& j, const char* key, const std::string& path, const Where& w) {
    if (!j.is_object()) {
        w.Fail(path, "expected an object");
    }
    const auto it = j.find(key);
    if (it == j.end()) {
        w.Fail(path.empty() ? std::string(key) : path + "." + key, "missing");
    }
    return *it;
}

double Number(const json& j, const std::string& path, const Where& w) {
    if (!j.is_number()) {
        w.Fail(path, "expected a number");
    }
    const double v = j.get<double>();
    if (!std::isfinite(v)) {
        w.Fail(path, "not finite");
    }
    return v;
}

double NumberAt(const json& j, const char* key, const std::string& path, const Where& w) {
    return Number(Member(j, key, path, w), path + "." + key, w);
}

std::array<double, 2> Xy(const json& j, const std::string& path, const Where& w) {
    if (!j.is_array() || j.size() != 2) {
        w.Fail(path, "expected [x, y]");
    }
    return {Number(j[0], path + "[0]", w), Number(j[1], path + "[1]", w)};
}

std::size_t SideOf(std::string_view name, const std::string& path, const Where& w) {
    for (std::size_t s = 0; s < kSides; ++s) {
        if (name == kSideNames[s]) {
            return s;
        }
    }
    w.Fail(path, "unknown edge name '" + std::string(name) + "'");
}

/// The key of edges `a` and `b` (CornerKeyOf, the one rule); a name that is not a corner fails
/// with what is wrong with it.
CornerKey Key(std::string_view a, std::string_view b, const std::string& path, const Where& w) {
    if (const auto key = CornerKeyOf(std::string(a) + "/" + std::string(b))) {
        return *key;
    }
    (void)SideOf(a, path, w);
    (void)SideOf(b, path, w);
    w.Fail(path, "a corner joins an x edge and a y edge");
}

Line LineAt(const json& j, const std::string& path, const Where& w) {
    return Line{NumberAt(j, "rho_m", path, w), NumberAt(j, "theta_deg", path, w)};
}

void ScanTimes(
    const json& scan, const std::string& path, const Where& w, double& start, double& end) {
    start = NumberAt(scan, "start", path, w);
    end = NumberAt(scan, "end", path, w);
    if (end < start) {
        w.Fail(path, "scan ends before it starts");
    }
}

/// An optional {"x_min": number, ...} with all four sides, each ≥ 0.
std::optional<std::array<double, kSides>> SideNumbers(const json& c,
                                                      const char* key,
                                                      const std::string& path,
                                                      const Where& w) {
    const auto it = c.find(key);
    if (it == c.end() || it->is_null()) {
        return std::nullopt;
    }
    const std::string p = path + "." + key;
    if (!it->is_object()) {
        w.Fail(p, "expected an object of edge name: number");
    }
    std::array<double, kSides> v{};
    for (std::size_t s = 0; s < kSides; ++s) {
        v[s] = Number(Member(*it, kSideNames[s], p, w), p + "." + kSideNames[s], w);
        if (v[s] < 0.0) {
            w.Fail(p + "." + kSideNames[s], "must be >= 0");
        }
    }
    for (const auto& [name, value] : it->items()) {
        (void)value;
        (void)SideOf(name, p + "." + name, w);
    }
    return v;
}

/// truth.json's four corners, each naming its two edges.
std::vector<TruthCorner> TruthCorners(const json& corners,
                                      const std::string& path,
                                      const Where& w) {
    if (!corners.is_array() || corners.size() != 4) {
        w.Fail(path, "expected four corners");
    }
    std::vector<TruthCorner> out;
    for (std::size_t i = 0; i < corners.size(); ++i) {
        const std::string p = path + "[" + std::to_string(i) + "]";
        const json& names = Member(corners[i], "edges", p, w);
        if (!names.is_array() || names.size() != 2 || !names[0].is_string() ||
            !names[1].is_string()) {
            w.Fail(p + ".edges", "expected two edge names");
        }
        TruthCorner k;
        k.key = Key(names[0].get<std::string>(), names[1].get<std::string>(), p + ".edges", w);
        // Four corners of a rectangle use each pair once; a repeated pair is a broken file.
        for (const TruthCorner& o : out) {
            if (o.key == k.key) {
                w.Fail(p + ".edges", "corner repeated");
            }
        }
        k.xy_m = Xy(Member(corners[i], "xy_m", p, w), p + ".xy_m", w);
        out.push_back(k);
    }
    return out;
}

/// A scanned cycle (`scan`), or with `live` a pose (`effective_from_unix_s`).
TruthCycle ParseTruthCycle(const json& c, const std::string& path, const Where& w, bool live) {
    TruthCycle t;
    const json& index = Member(c, "index", path, w);
    if (!index.is_number_unsigned()) {
        w.Fail(path + ".index", "expected a non-negative integer");
    }
    t.index = index.get<std::size_t>();
    if (live) {
        t.effective_from_s = NumberAt(c, "effective_from_unix_s", path, w);
    } else {
        ScanTimes(Member(c, "scan", path, w), path + ".scan", w, t.scan_start_s, t.scan_end_s);
    }
    const json& edges = Member(c, "edges", path, w);
    for (std::size_t s = 0; s < kSides; ++s) {
        t.edges[s] = LineAt(Member(edges, kSideNames[s], path + ".edges", w),
                            path + ".edges." + kSideNames[s], w);
    }
    t.corners = TruthCorners(Member(c, "corners_p", path, w), path + ".corners_p", w);
    t.size_m = Xy(Member(c, "size_m", path, w), path + ".size_m", w);
    // Optional: {"x_min": true, ...}; a side left out counts as visible (for detection).
    const auto vis = c.find("walls_visible");
    if (vis != c.end() && !vis->is_null()) {
        if (!vis->is_object()) {
            w.Fail(path + ".walls_visible", "expected an object of edge name: true|false");
        }
        std::array<bool, kSides> v{true, true, true, true};
        for (const auto& [name, value] : vis->items()) {
            const std::string p = path + ".walls_visible." + name;
            if (!value.is_boolean()) {
                w.Fail(p, "expected true or false");
            }
            v[SideOf(name, p, w)] = value.get<bool>();
        }
        t.walls_visible = v;
    }
    t.walls_visible_fraction = SideNumbers(c, "walls_visible_fraction", path, w);
    t.walls_visible_longest_m = SideNumbers(c, "walls_visible_longest_m", path, w);
    t.walls_face_m = SideNumbers(c, "walls_face_m", path, w);
    return t;
}

/// Table 1 column 3 from the scene: the shallowest cargo (flat level or a pile's apex) minus
/// the coaming-top depth h_e. Empty when the scene lacks any of these.
std::optional<double> HatchCargoGap(const json& root) {
    const auto scene = root.find("scene");
    if (scene == root.end() || !scene->is_object()) {
        return std::nullopt;
    }
    const auto hatch = scene->find("hatch");
    const auto cargo = scene->find("cargo");
    if (hatch == scene->end() || cargo == scene->end() || !hatch->is_object() ||
        !cargo->is_object()) {
        return std::nullopt;
    }
    const auto he = hatch->find("depth_m");
    const auto level = cargo->find("level_depth_m");
    if (he == hatch->end() || level == cargo->end() || !he->is_number() || !level->is_number()) {
        return std::nullopt;
    }
    double top = level->get<double>();
    const auto piles = cargo->find("piles");
    if (piles != cargo->end() && piles->is_array()) {
        for (const json& p : *piles) {
            const auto peak = p.is_object() ? p.find("peak_depth_m") : p.end();
            if (p.is_object() && peak != p.end() && peak->is_number()) {
                top = std::min(top, peak->get<double>());
            }
        }
    }
    return top - he->get<double>();
}

// "corner_edges" (["x_min/y_min", ...]) and "corners_p" ([[x, y], ...]) as keyed corners.
std::vector<ResultCorner> KeyedCorners(const json& corners,
                                       const json& names,
                                       const std::string& at,
                                       const Where& w) {
    if (!corners.is_array() || !names.is_array() || corners.size() != names.size() ||
        corners.size() > 4) {
        w.Fail(at + "corners_p", "expected up to four corners with as many corner_edges");
    }
    std::vector<ResultCorner> out;
    for (std::size_t i = 0; i < corners.size(); ++i) {
        const std::string p = at + "corner_edges[" + std::to_string(i) + "]";
        if (!names[i].is_string()) {
            w.Fail(p, "expected \"a/b\"");
        }
        const std::string n = names[i].get<std::string>();
        const std::size_t slash = n.find('/');
        if (slash == std::string::npos) {
            w.Fail(p, "expected \"a/b\", got '" + n + "'");
        }
        ResultCorner k;
        k.key =
            Key(std::string_view(n).substr(0, slash), std::string_view(n).substr(slash + 1), p, w);
        k.xy_m = Xy(corners[i], at + "corners_p[" + std::to_string(i) + "]", w);
        out.push_back(k);
    }
    return out;
}

// hatchd's "full_hatch": found, used, reason, walls by side, keyed corners.
ResultFullHatch ParseFullHatch(const json& j, const Where& w) {
    if (!j.is_object()) {
        w.Fail("full_hatch", "expected an object");
    }
    ResultFullHatch f;
    const json& found = Member(j, "found", "full_hatch", w);
    if (!found.is_boolean()) {
        w.Fail("full_hatch.found", "expected true or false");
    }
    f.found = found.get<bool>();
    const auto used = j.find("used");
    if (used != j.end() && used->is_boolean()) {
        f.used = used->get<bool>();
    }
    const auto reason = j.find("reason");
    if (reason != j.end() && reason->is_string()) {
        f.reason = reason->get<std::string>();
    }
    const json& walls = Member(j, "walls", "full_hatch", w);
    if (!walls.is_object()) {
        w.Fail("full_hatch.walls", "expected an object");
    }
    for (std::size_t s = 0; s < kSides; ++s) {
        const auto wall = walls.find(kSideNames[s]);
        if (wall == walls.end() || wall->is_null()) {
            continue;
        }
        const std::string p = std::string("full_hatch.walls.") + kSideNames[s];
        ResultFullHatchWall& rw = f.walls[s];
        rw.present = true;
        rw.line = LineAt(*wall, p, w);
        const json& observed = Member(*wall, "observed", p, w);
        if (!observed.is_boolean()) {
            w.Fail(p + ".observed", "expected true or false");
        }
        rw.observed = observed.get<bool>();
        const auto source = wall->find("source");
        if (source != wall->end() && source->is_string()) {
            rw.source = source->get<std::string>();
        }
    }
    if (f.found) {
        f.corners = KeyedCorners(Member(j, "corners_p", "full_hatch", w),
                                 Member(j, "corner_edges", "full_hatch", w), "full_hatch.", w);
    }
    return f;
}

// hatchd's "result" (docs/cycle-object.md): valid, reason, source, keyed corners with their σ,
// the state of each wall.
ResultAnswer ParseAnswer(const json& j, const Where& w) {
    if (!j.is_object()) {
        w.Fail("result", "expected an object");
    }
    ResultAnswer a;
    const json& valid = Member(j, "valid", "result", w);
    if (!valid.is_boolean()) {
        w.Fail("result.valid", "expected true or false");
    }
    a.valid = valid.get<bool>();
    const auto reason = j.find("reason");
    if (reason != j.end() && reason->is_string()) {
        a.reason = reason->get<std::string>();
    }
    const auto source = j.find("source");
    if (source != j.end() && source->is_string()) {
        a.source = source->get<std::string>();
    }
    const auto corners = j.find("corners_p");
    if (corners != j.end() && !corners->is_null()) {
        a.corners = KeyedCorners(*corners, Member(j, "corner_edges", "result", w), "result.", w);
        const auto sigma = j.find("corner_sigma_m");
        a.corner_sigma_m.assign(a.corners.size(), std::nullopt);
        if (sigma != j.end() && !sigma->is_null()) {
            if (!sigma->is_array() || sigma->size() != a.corners.size()) {
                w.Fail("result.corner_sigma_m", "expected one number per corner");
            }
            for (std::size_t i = 0; i < a.corners.size(); ++i) {
                if (!(*sigma)[i].is_null()) {
                    a.corner_sigma_m[i] = Number((*sigma)[i], "result.corner_sigma_m", w);
                }
            }
        }
    }
    const auto size = j.find("size_m");
    if (size != j.end() && !size->is_null()) {
        a.size_m = Xy(*size, "result.size_m", w);
    }
    // An answer the PLC may act on must say where the corners are.
    if (a.valid && a.corners.size() != 4) {
        w.Fail("result.corners_p", "a valid result needs four corners");
    }
    const auto walls = j.find("walls");
    if (walls != j.end() && !walls->is_null()) {
        if (!walls->is_object()) {
            w.Fail("result.walls", "expected an object");
        }
        for (std::size_t s = 0; s < kSides; ++s) {
            const auto wall = walls->find(kSideNames[s]);
            if (wall == walls->end() || wall->is_null()) {
                continue;
            }
            const std::string p = std::string("result.walls.") + kSideNames[s];
            const json& state = Member(*wall, "state", p, w);
            if (!state.is_string()) {
                w.Fail(p + ".state", "expected a string");
            }
            a.wall_state[s] = state.get<std::string>();
        }
    }
    return a;
}

ResultCycle ParseResultCycle(const json& j, const Where& w) {
    ResultCycle r;
    r.line = w.line;
    const json& seq = Member(j, "seq", "", w);
    if (!seq.is_number_integer()) {
        w.Fail("seq", "expected an integer");
    }
    r.seq = seq.get<long long>();
    ScanTimes(Member(j, "scan", "", w), "scan", w, r.scan_start_s, r.scan_end_s);
    const json& found = Member(j, "found", "", w);
    if (!found.is_boolean()) {
        w.Fail("found", "expected true or false");
    }
    r.found = found.get<bool>();
    const auto reason = j.find("reason");
    if (reason != j.end() && reason->is_string()) {
        r.reason = reason->get<std::string>();
    }
    const auto edges = j.find("edges");
    if (edges != j.end() && !edges->is_null()) {
        if (!edges->is_object()) {
            w.Fail("edges", "expected an object");
        }
        for (std::size_t s = 0; s < kSides; ++s) {
            const auto e = edges->find(kSideNames[s]);
            if (e != edges->end() && !e->is_null()) {
                const std::string p = std::string("edges.") + kSideNames[s];
                r.edges[s] = LineAt(*e, p, w);
                const auto votes = e->find("votes");
                if (votes != e->end() && !votes->is_null()) {
                    r.edge_votes[s] = Number(*votes, p + ".votes", w);
                }
                const auto length = e->find("length_m");
                if (length != e->end() && !length->is_null()) {
                    r.edge_length_m[s] = Number(*length, p + ".length_m", w);
                }
            }
        }
    }
    const auto t2 = j.find("t2_ms");
    if (t2 != j.end() && !t2->is_null()) {
        r.t2_ms = Number(*t2, "t2_ms", w);
    }
    const auto fh = j.find("full_hatch");
    if (fh != j.end() && !fh->is_null()) {
        r.full_hatch = ParseFullHatch(*fh, w);
    }
    const auto answer = j.find("result");
    if (answer != j.end() && !answer->is_null()) {
        r.result = ParseAnswer(*answer, w);
    }
    if (!r.found) {
        return r;
    }
    // A found cycle must carry its corners with their edge pairs, and its size.
    r.corners =
        KeyedCorners(Member(j, "corners_p", "", w), Member(j, "corner_edges", "", w), "", w);
    r.size_m = Xy(Member(j, "size_m", "", w), "size_m", w);
    return r;
}

}  // namespace

TruthDataset ParseTruth(const std::string& text, const std::string& source) {
    json root;
    try {
        root = json::parse(text);
    } catch (const json::parse_error& e) {
        throw InputError(source + ":" + std::to_string(LineOfByte(text, e.byte)) +
                         ": not JSON: " + e.what());
    }
    const Where w{source, 0};
    const json& cycles = Member(root, "cycles", "", w);
    if (!cycles.is_array()) {
        w.Fail("cycles", "expected an array");
    }
    TruthDataset d;
    // hatch-sim --live says so in "live"; its poses carry no scan times.
    const auto live = root.find("live");
    d.live = live != root.end() && !live->is_null();
    for (std::size_t i = 0; i < cycles.size(); ++i) {
        const std::string path = "cycles[" + std::to_string(i) + "]";
        d.cycles.push_back(ParseTruthCycle(cycles[i], path, w, d.live));
        if (d.live && i > 0 && d.cycles[i].effective_from_s < d.cycles[i - 1].effective_from_s) {
            w.Fail(path + ".effective_from_unix_s", "poses out of time order");
        }
    }
    d.hatch_cargo_gap_m = HatchCargoGap(root);
    return d;
}

ResultCycle ParseCycle(const nlohmann::json& cycle, const std::string& source) {
    const Where w{source, 0};
    if (!cycle.is_object()) {
        w.Fail("cycle", "expected a JSON object");
    }
    return ParseResultCycle(cycle, w);
}

std::vector<KeyedCorner> ParseCorners(const nlohmann::json& object, const std::string& source) {
    const Where w{source, 0};
    const json& corners = Member(object, "corners_p", "", w);
    if (corners.is_null()) {
        return {};
    }
    return KeyedCorners(corners, Member(object, "corner_edges", "", w), "", w);
}

std::vector<TruthCorner> ParseTruthCorners(const nlohmann::json& corners_p,
                                           const std::string& source) {
    return TruthCorners(corners_p, "corners_p", Where{source, 0});
}

std::vector<ResultCycle> ParseResults(std::istream& in, const std::string& source) {
    std::vector<ResultCycle> out;
    std::string line;
    std::size_t n = 0;
    while (std::getline(in, line)) {
        ++n;
        if (line.find_first_not_of(" \t\r") == std::string::npos) {
            continue;
        }
        const Where w{source, n};
        json j;
        try {
            j = json::parse(line);
        } catch (const json::parse_error& e) {
            w.Fail("line", std::string("not JSON: ") + e.what());
        }
        if (!j.is_object()) {
            w.Fail("line", "expected a JSON object");
        }
        const auto type = j.find("type");
        if (type != j.end() && !(type->is_string() && type->get<std::string>() == "cycle")) {
            continue;
        }
        out.push_back(ParseResultCycle(j, w));
    }
    return out;
}

}  // namespace hatch::eval
