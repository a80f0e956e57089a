// A JSON Schema (draft 2020-12) validator for the subset docs/json-schema/ uses, written for the
// tests: type, enum, const, properties, required, additionalProperties, items, minItems,
// maxItems, minimum, maximum, oneOf, anyOf, allOf, $ref (within a file and across the files of
// the folder) and $defs. A keyword it does not know is an error of the schema, so a schema can
// never rely on a check that silently does not happen here.
#pragma once

#include <nlohmann/json.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

namespace hatch::daemon::test {

class SchemaSet {
  public:
    /// Every *.schema.json of `dir`. @throw std::runtime_error for a file that is not JSON.
    explicit SchemaSet(const std::filesystem::path& dir) {
        for (const auto& e : std::filesystem::directory_iterator(dir)) {
            const std::string name = e.path().filename().string();
            if (name.size() > 12 && name.ends_with(".schema.json")) {
                std::ifstream in(e.path());
                nlohmann::json j = nlohmann::json::parse(in, nullptr, false);
                if (j.is_discarded()) {
                    throw std::runtime_error(name + ": not JSON");
                }
                docs_[name] = std::move(j);
            }
        }
    }

    std::vector<std::string> names() const {
        std::vector<std::string> out;
        for (const auto& [k, v] : docs_) {
            out.push_back(k);
        }
        return out;
    }

    /// Errors of `instance` against `ref` ("file.schema.json" or "file.schema.json#/$defs/x"),
    /// one line each with the instance's JSON pointer; empty when it is valid.
    std::vector<std::string> Validate(const nlohmann::json& instance,
                                      const std::string& ref) const {
        std::vector<std::string> errors;
        const auto [schema, doc] = Resolve(ref, "");
        Check(*schema, doc, instance, "", errors);
        return errors;
    }

    /// Walks every schema: unknown keywords and $refs that lead nowhere, as errors.
    std::vector<std::string> Lint() const {
        std::vector<std::string> errors;
        for (const auto& [name, doc] : docs_) {
            Walk(doc, name, name, errors);
        }
        return errors;
    }

  private:
    using Json = nlohmann::json;

    std::pair<const Json*, std::string> Resolve(const std::string& ref,
                                                const std::string& current) const {
        const auto hash = ref.find('#');
        const std::string file = ref.substr(0, hash);
        const std::string doc = file.empty() ? current : file;
        const auto it = docs_.find(doc);
        if (it == docs_.end()) {
            throw std::runtime_error("$ref to an unknown schema file: " + ref);
        }
        const Json* node = &it->second;
        if (hash != std::string::npos && hash + 1 < ref.size()) {
            const Json::json_pointer ptr(ref.substr(hash + 1));
            if (!node->contains(ptr)) {
                throw std::runtime_error("$ref that leads nowhere: " + ref + " in " + doc);
            }
            node = &node->at(ptr);
        }
        return {node, doc};
    }

    static bool IsType(const Json& v, const std::string& t) {
        if (t == "object")
            return v.is_object();
        if (t == "array")
            return v.is_array();
        if (t == "string")
            return v.is_string();
        if (t == "boolean")
            return v.is_boolean();
        if (t == "null")
            return v.is_null();
        if (t == "number")
            return v.is_number();
        if (t == "integer") {
            return v.is_number_integer() ||
                   (v.is_number_float() && std::floor(v.get<double>()) == v.get<double>());
        }
        throw std::runtime_error("unknown type in a schema: " + t);
    }

    void Check(const Json& s,
               const std::string& doc,
               const Json& v,
               const std::string& at,
               std::vector<std::string>& errors) const {
        const std::string where = at.empty() ? "/" : at;
        auto fail = [&](const std::string& why) { errors.push_back(where + ": " + why); };
        if (s.is_boolean()) {
            if (!s.get<bool>()) {
                fail("nothing is allowed here");
            }
            return;
        }
        for (const auto& [key, arg] : s.items()) {
            if (key == "$ref") {
                const auto [target, target_doc] = Resolve(arg.get<std::string>(), doc);
                Check(*target, target_doc, v, at, errors);
            } else if (key == "type") {
                bool any = false;
                for (const Json& t : arg.is_array() ? arg : Json::array({arg})) {
                    any = any || IsType(v, t.get<std::string>());
                }
                if (!any) {
                    fail("expected type " + arg.dump() + ", got " + v.type_name());
                }
            } else if (key == "enum") {
                bool any = false;
                for (const Json& e : arg) {
                    any = any || e == v;
                }
                if (!any) {
                    fail(v.dump() + " is not one of " + arg.dump());
                }
            } else if (key == "const") {
                if (arg != v) {
                    fail(v.dump() + " is not " + arg.dump());
                }
            } else if (key == "minimum") {
                if (v.is_number() && v.get<double>() < arg.get<double>()) {
                    fail(v.dump() + " < minimum " + arg.dump());
                }
            } else if (key == "maximum") {
                if (v.is_number() && v.get<double>() > arg.get<double>()) {
                    fail(v.dump() + " > maximum " + arg.dump());
                }
            } else if (key == "minItems") {
                if (v.is_array() && v.size() < arg.get<std::size_t>()) {
                    fail("fewer than " + arg.dump() + " items");
                }
            } else if (key == "maxItems") {
                if (v.is_array() && v.size() > arg.get<std::size_t>()) {
                    fail("more than " + arg.dump() + " items");
                }
            } else if (key == "items") {
                if (v.is_array()) {
                    for (std::size_t i = 0; i < v.size(); ++i) {
                        Check(arg, doc, v[i], at + "/" + std::to_string(i), errors);
                    }
                }
            } else if (key == "required") {
                if (v.is_object()) {
                    for (const Json& k : arg) {
                        if (!v.contains(k.get<std::string>())) {
                            fail("missing member " + k.dump());
                        }
                    }
                }
            } else if (key == "properties") {
                if (v.is_object()) {
                    for (const auto& [name, sub] : arg.items()) {
                        if (v.contains(name)) {
                            Check(sub, doc, v[name], at + "/" + name, errors);
                        }
                    }
                }
            } else if (key == "additionalProperties") {
                if (v.is_object()) {
                    const Json& props = s.contains("properties") ? s["properties"] : Json::object();
                    for (const auto& [name, sub] : v.items()) {
                        if (!props.contains(name)) {
                            Check(arg, doc, sub, at + "/" + name, errors);
                        }
                    }
                }
            } else if (key == "oneOf" || key == "anyOf" || key == "allOf") {
                std::size_t passed = 0;
                std::vector<std::string> why;
                for (const Json& sub : arg) {
                    std::vector<std::string> e;
                    Check(sub, doc, v, at, e);
                    passed += e.empty() ? 1U : 0U;
                    if (!e.empty()) {
                        why.push_back(e.front());
                    }
                }
                const bool ok = key == "oneOf"   ? passed == 1
                                : key == "anyOf" ? passed >= 1
                                                 : passed == arg.size();
                if (!ok) {
                    std::string detail;
                    for (const std::string& w : why) {
                        detail += " [" + w + "]";
                    }
                    fail(key + ": " + std::to_string(passed) + " of " + std::to_string(arg.size()) +
                         " match" + detail);
                }
            } else if (!Annotation(key)) {
                throw std::runtime_error("schema keyword not supported by this validator: " + key);
            }
        }
    }

    static bool Annotation(const std::string& key) {
        static const std::set<std::string> kAnnotations = {"$schema", "$id",         "$defs",
                                                           "title",   "description", "$comment"};
        return kAnnotations.count(key) != 0;
    }

    // Every subschema of `s`: keywords known, $refs resolvable.
    void Walk(const Json& s,
              const std::string& doc,
              const std::string& at,
              std::vector<std::string>& errors) const {
        if (!s.is_object()) {
            if (!s.is_boolean()) {
                errors.push_back(at + ": a schema is an object or a boolean");
            }
            return;
        }
        static const std::set<std::string> kKnown = {
            "$ref",     "type",     "enum",  "const",    "minimum",    "maximum",
            "minItems", "maxItems", "items", "required", "properties", "additionalProperties",
            "oneOf",    "anyOf",    "allOf"};
        for (const auto& [key, arg] : s.items()) {
            if (!kKnown.count(key) && !Annotation(key)) {
                errors.push_back(at + ": unsupported keyword " + key);
            } else if (key == "$ref") {
                try {
                    (void)Resolve(arg.get<std::string>(), doc);
                } catch (const std::exception& e) {
                    errors.push_back(at + ": " + e.what());
                }
            } else if (key == "items" || key == "additionalProperties") {
                Walk(arg, doc, at + "/" + key, errors);
            } else if (key == "properties" || key == "$defs") {
                for (const auto& [name, sub] : arg.items()) {
                    Walk(sub, doc, at + "/" + key + "/" + name, errors);
                }
            } else if (key == "oneOf" || key == "anyOf" || key == "allOf") {
                for (std::size_t i = 0; i < arg.size(); ++i) {
                    Walk(arg[i], doc, at + "/" + key + "/" + std::to_string(i), errors);
                }
            }
        }
    }

    std::map<std::string, Json> docs_;
};

}  // namespace hatch::daemon::test
