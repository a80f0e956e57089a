// The randomized suite (suite.hpp): reading the manifest and the files it names, and pooling the
// per-cycle evaluations into groups.
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <functional>
#include <set>
#include <sstream>

#include "format.hpp"
#include "hatch/eval/suite.hpp"

namespace hatch::eval {

namespace {

using nlohmann::json;

/// Which cycles a group pools: by the scene and the truth of the cycle.
using CyclePredicate = std::function<bool(const SuiteScene&, const CycleEval&)>;

bool AllWhole(const CycleEval& c) {
    return c.walls_visible_fraction &&
           std::all_of(c.walls_visible_fraction->begin(), c.walls_visible_fraction->end(),
                       [](double f) { return f >= 1.0 - 1e-9; });
}

/// A wall in view whose longest visible stretch is shorter than the config's minimum edge
/// length for it: only an acceptance relative to what is expected can take it.
bool ShorterThanMinimum(const SuiteScene& s, const CycleEval& c) {
    if (!s.min_edge_length_m || !c.walls_visible_longest_m) {
        return false;
    }
    for (std::size_t side = 0; side < kSides; ++side) {
        // x_min/x_max are lines along y (min_edge_length_y_m); y_min/y_max along x.
        const double min_m = side < 2 ? (*s.min_edge_length_m)[1] : (*s.min_edge_length_m)[0];
        if ((*c.walls_visible_longest_m)[side] < min_m) {
            return true;
        }
    }
    return false;
}

/// A wall whose inner face stands less than b_e above the cargo: no pillar of the paper's kind.
bool ShallowFace(const SuiteScene& s, const CycleEval& c) {
    if (!s.b_e_m || !c.walls_face_m) {
        return false;
    }
    return std::any_of(c.walls_face_m->begin(), c.walls_face_m->end(),
                       [&](double f) { return f < *s.b_e_m; });
}

/// The named views of the walls, in report order.
const std::vector<std::pair<std::string, CyclePredicate>>& Views() {
    static const std::vector<std::pair<std::string, CyclePredicate>> views = {
        {"four walls whole in view",
         [](const SuiteScene&, const CycleEval& c) { return c.all_walls_visible && AllWhole(c); }},
        {"four in view, some partly hidden",
         [](const SuiteScene&, const CycleEval& c) {
             return c.all_walls_visible && c.walls_visible_fraction && !AllWhole(c);
         }},
        {"four in view, one shorter than the minimum edge length",
         [](const SuiteScene& s, const CycleEval& c) {
             return c.all_walls_visible && ShorterThanMinimum(s, c);
         }},
        {"four in view, one face less than b_e above the cargo",
         [](const SuiteScene& s, const CycleEval& c) {
             return c.all_walls_visible && ShallowFace(s, c);
         }},
        {"four in view, none short or shallow",
         [](const SuiteScene& s, const CycleEval& c) {
             return c.all_walls_visible && !ShorterThanMinimum(s, c) && !ShallowFace(s, c);
         }},
        {"a wall out of view",
         [](const SuiteScene&, const CycleEval& c) { return !c.all_walls_visible; }},
    };
    return views;
}

// A cycle's figures into a group's: `errors` and `z` collect its valid answer's corners.
void Add(SuiteMethodStats& m,
         const CycleEval& c,
         double limit_m,
         std::vector<double>& errors,
         std::vector<double>& z) {
    ++m.cycles;
    m.in_view += c.all_walls_visible ? 1U : 0U;
    m.valid_in_view += c.all_walls_visible && c.valid ? 1U : 0U;
    if (!c.valid) {
        return;
    }
    ++m.valid;
    bool wrong = false;
    for (std::size_t i = 0; i < c.result_corner_error_m.size(); ++i) {
        const std::optional<double>& e = c.result_corner_error_m[i];
        if (!e) {
            continue;
        }
        errors.push_back(*e);
        wrong = wrong || *e > limit_m;
        const std::optional<double> sigma =
            i < c.result_corner_sigma_m.size() ? c.result_corner_sigma_m[i] : std::nullopt;
        if (sigma && *sigma > 0.0) {
            z.push_back(*e / *sigma);
            m.corners_over_3_sigma += *e > 3.0 * *sigma ? 1U : 0U;
        }
    }
    m.wrong += wrong ? 1U : 0U;
}

SuiteGroup Pool(const std::vector<SuiteScene>& scenes,
                const std::vector<SuiteMethod>& methods,
                const SuiteTargets& targets,
                const std::string& kind,
                const std::string& name,
                const CyclePredicate& take) {
    SuiteGroup g;
    g.kind = kind;
    g.name = name;
    std::set<const SuiteScene*> seen;
    for (const SuiteMethod& method : methods) {
        SuiteMethodStats& m = g.methods[method.key];
        std::vector<double> errors, z;
        for (const SuiteScene& s : scenes) {
            const auto it = s.methods.find(method.key);
            if (it == s.methods.end()) {
                continue;
            }
            for (const CycleEval& c : it->second.cycles) {
                if (take(s, c)) {
                    Add(m, c, targets.wrong_limit_m, errors, z);
                    seen.insert(&s);
                }
            }
        }
        if (m.in_view > 0) {
            m.valid_fraction =
                static_cast<double>(m.valid_in_view) / static_cast<double>(m.in_view);
        }
        m.corner_error_m = Summarise(errors, 0.95);
        m.corner_z = Summarise(z, 0.99);
    }
    g.scenes = seen.size();
    return g;
}

std::string ReadFile(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    if (!in) {
        throw InputError(path + ": cannot open");
    }
    std::ostringstream s;
    s << in.rdbuf();
    return s.str();
}

[[noreturn]] void Fail(const std::string& source,
                       const std::string& path,
                       const std::string& what) {
    throw InputError(source + ": " + path + ": " + what);
}

/// A file holding one JSON object.
json ReadObject(const std::string& path) {
    json j;
    try {
        j = json::parse(ReadFile(path));
    } catch (const json::parse_error& e) {
        throw InputError(path + ": not JSON: " + e.what());
    }
    if (!j.is_object()) {
        Fail(path, "<root>", "expected an object");
    }
    return j;
}

std::string StringAt(const json& j,
                     const char* key,
                     const std::string& path,
                     const std::string& source) {
    const auto it = j.find(key);
    if (it == j.end() || !it->is_string() || it->get<std::string>().empty()) {
        Fail(source, path + "." + key, "expected a non-empty string");
    }
    return it->get<std::string>();
}

/// tags.json of a generated scene: {"class": "...", "conditions": ["...", ...],
/// "min_edge_length_x_m": m, "min_edge_length_y_m": m, ...}; other keys are the generator's.
void ReadTags(const std::string& path, SuiteScene& s) {
    const json t = ReadObject(path);
    s.carrier_class = StringAt(t, "class", "tags", path);
    const auto conditions = t.find("conditions");
    if (conditions != t.end()) {
        if (!conditions->is_array()) {
            Fail(path, "tags.conditions", "expected a list of strings");
        }
        for (const json& c : *conditions) {
            if (!c.is_string()) {
                Fail(path, "tags.conditions", "expected a list of strings");
            }
            s.conditions.push_back(c.get<std::string>());
        }
    }
    const auto x = t.find("min_edge_length_x_m");
    const auto y = t.find("min_edge_length_y_m");
    if (x != t.end() && y != t.end()) {
        if (!x->is_number() || !y->is_number()) {
            Fail(path, "tags.min_edge_length_x_m", "expected numbers");
        }
        s.min_edge_length_m = std::array<double, 2>{x->get<double>(), y->get<double>()};
    }
    const auto b_e = t.find("b_e_m");
    if (b_e != t.end()) {
        if (!b_e->is_number()) {
            Fail(path, "tags.b_e_m", "expected a number");
        }
        s.b_e_m = b_e->get<double>();
    }
}

}  // namespace

SuiteReport EvaluateSuite(const std::vector<SuiteScene>& scenes,
                          const std::vector<SuiteMethod>& methods,
                          const SuiteTargets& targets) {
    SuiteReport r;
    r.methods = methods;
    r.targets = targets;
    r.scenes = scenes.size();
    r.groups.push_back(Pool(scenes, methods, targets, "all", "all scenes",
                            [](const SuiteScene&, const CycleEval&) { return true; }));
    std::set<std::string> classes, conditions;
    for (const SuiteScene& s : scenes) {
        classes.insert(s.carrier_class);
        conditions.insert(s.conditions.begin(), s.conditions.end());
    }
    for (const std::string& c : classes) {
        r.groups.push_back(
            Pool(scenes, methods, targets, "class", c,
                 [c](const SuiteScene& s, const CycleEval&) { return s.carrier_class == c; }));
    }
    for (const std::string& c : conditions) {
        r.groups.push_back(Pool(
            scenes, methods, targets, "condition", c, [c](const SuiteScene& s, const CycleEval&) {
                return std::find(s.conditions.begin(), s.conditions.end(), c) != s.conditions.end();
            }));
    }
    for (const auto& [name, take] : Views()) {
        r.groups.push_back(Pool(scenes, methods, targets, "view", name, take));
    }
    // The cycles worth a line: every wrong valid answer, every in-view cycle without one.
    for (const SuiteMethod& method : methods) {
        for (const SuiteScene& s : scenes) {
            const auto it = s.methods.find(method.key);
            if (it == s.methods.end()) {
                continue;
            }
            for (const CycleEval& c : it->second.cycles) {
                SuiteCase k;
                k.scene = s.name;
                k.method = method.key;
                k.truth_index = c.truth_index;
                if (c.matched) {
                    k.seq = c.seq;
                }
                if (c.valid) {
                    for (std::size_t i = 0; i < c.result_corner_error_m.size(); ++i) {
                        const auto& e = c.result_corner_error_m[i];
                        if (e && *e > k.error_m) {
                            k.error_m = *e;
                            k.corner = CornerName(c.corner_keys[i]);
                        }
                    }
                    if (k.error_m > targets.wrong_limit_m) {
                        r.wrong.push_back(k);
                    }
                } else if (c.all_walls_visible) {
                    k.reason =
                        c.valid_reason.empty() ? "not valid, no reason given" : c.valid_reason;
                    r.not_valid_in_view.push_back(k);
                }
            }
        }
    }
    return r;
}

SuiteInput LoadSuite(const std::string& manifest_path, const EvalConfig& config) {
    const json m = ReadObject(manifest_path);
    const std::filesystem::path dir = std::filesystem::path(manifest_path).parent_path();
    const auto rel = [&](const std::string& p) {
        return std::filesystem::path(p).is_absolute() ? p : (dir / p).string();
    };
    SuiteInput in;
    in.title = m.contains("title") ? StringAt(m, "title", "manifest", manifest_path) : "";
    in.info = m.value("info", json::object());
    const auto methods = m.find("methods");
    if (methods == m.end() || !methods->is_array() || methods->empty()) {
        Fail(manifest_path, "methods", "expected a non-empty list");
    }
    for (std::size_t i = 0; i < methods->size(); ++i) {
        const std::string p = "methods[" + std::to_string(i) + "]";
        const json& j = (*methods)[i];
        if (!j.is_object()) {
            Fail(manifest_path, p, "expected {\"key\": ..., \"label\": ...}");
        }
        SuiteMethod sm{StringAt(j, "key", p, manifest_path),
                       StringAt(j, "label", p, manifest_path)};
        for (const SuiteMethod& o : in.methods) {
            if (o.key == sm.key) {
                Fail(manifest_path, p + ".key", "repeated method '" + sm.key + "'");
            }
        }
        in.methods.push_back(sm);
    }
    const auto scenes = m.find("scenes");
    if (scenes == m.end() || !scenes->is_array()) {
        Fail(manifest_path, "scenes", "expected a list");
    }
    for (std::size_t i = 0; i < scenes->size(); ++i) {
        const std::string p = "scenes[" + std::to_string(i) + "]";
        const json& j = (*scenes)[i];
        if (!j.is_object()) {
            Fail(manifest_path, p, "expected an object");
        }
        SuiteScene s;
        s.name = StringAt(j, "name", p, manifest_path);
        ReadTags(rel(StringAt(j, "tags", p, manifest_path)), s);
        const std::string truth_path = rel(StringAt(j, "truth", p, manifest_path));
        const TruthDataset truth = ParseTruth(ReadFile(truth_path), truth_path);
        const auto results = j.find("results");
        if (results == j.end() || !results->is_object()) {
            Fail(manifest_path, p + ".results", "expected {method key: results file}");
        }
        for (const auto& item : results->items()) {
            // Named copies, not a structured binding: clang 14 (Debian 12's, which builds the
            // sanitizer trees) cannot capture a binding in the lambda below.
            const std::string key = item.key();
            const auto& file = item.value();
            const bool known = std::any_of(in.methods.begin(), in.methods.end(),
                                           [&](const SuiteMethod& sm) { return sm.key == key; });
            if (!known || !file.is_string()) {
                Fail(manifest_path, p + ".results." + key,
                     known ? "expected a file name" : "no such method");
            }
            const std::string path = rel(file.get<std::string>());
            std::ifstream r(path);
            if (!r) {
                throw InputError(path + ": cannot open");
            }
            s.methods.emplace(key, Evaluate(truth, ParseResults(r, path), config, s.name));
        }
        in.scenes.push_back(std::move(s));
    }
    return in;
}

}  // namespace hatch::eval
