#include "cycle_history.hpp"

#include <algorithm>

namespace hatch::daemon::web {
using nlohmann::json;

namespace {

json Field(const json& j, const char* key) {
    const auto it = j.find(key);
    return it == j.end() ? json() : *it;
}

}  // namespace

CycleHistory::CycleHistory(std::size_t capacity) : capacity_(std::max<std::size_t>(capacity, 1)) {}

json CycleHistory::Summary(const json& cycle) {
    if (!cycle.is_object()) {
        return json();
    }
    const json result = Field(cycle, "result");
    const json r = result.is_object() ? result : json::object();
    json walls = json::object();
    const json rw = Field(r, "walls");
    if (rw.is_object()) {
        for (const auto& [side, w] : rw.items()) {
            if (w.is_object()) {
                walls[side] = {{"rho_m", Field(w, "rho_m")}, {"state", Field(w, "state")}};
            }
        }
    }
    const json scan = Field(cycle, "scan");
    return {{"seq", Field(cycle, "seq")},
            {"end", scan.is_object() ? Field(scan, "end") : json()},
            {"found", Field(cycle, "found")},
            {"valid", Field(r, "valid")},
            {"reason", Field(r, "reason")},
            {"size_m", Field(r, "size_m")},
            {"measured_size_m", Field(cycle, "size_m")},
            {"walls", walls},
            {"corners_p", Field(r, "corners_p")},
            {"corner_edges", Field(r, "corner_edges")},
            {"t2_ms", Field(cycle, "t2_ms")},
            {"end_known_after_ms", Field(cycle, "end_known_after_ms")}};
}

json CycleHistory::Add(const json& cycle) {
    json s = Summary(cycle);
    if (s.is_null()) {
        return s;
    }
    items_.push_back(s);
    while (items_.size() > capacity_) {
        items_.pop_front();
    }
    return s;
}

json CycleHistory::Json() const {
    json out = json::array();
    for (const json& s : items_) {
        out.push_back(s);
    }
    return out;
}

}  // namespace hatch::daemon::web
