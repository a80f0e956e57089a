// A cycle object as the daemon publishes it (docs/cycle-object.md), for the PLC tests: every
// field the register block carries set to a value of its own, the corners out of slot order.
#pragma once

#include <nlohmann/json.hpp>

#include <cstdint>

namespace hatch::test {

inline nlohmann::json SampleCycle(uint64_t seq, bool with_w) {
    nlohmann::json r = {
        {"valid", true},
        {"reason", nullptr},
        {"source", "track"},
        {"corners_p", {{10.0, -5.0}, {-10.0, -5.0}, {-10.0, 5.0}, {10.0, 5.0}}},
        {"corner_edges", {"x_max/y_min", "x_min/y_min", "x_min/y_max", "x_max/y_max"}},
        {"corner_sigma_m", {0.004, 0.001, 0.002, 0.003}},
        {"corners_safe_p", {{9.9, -4.9}, {-9.9, -4.9}, {-9.9, 4.9}, {9.9, 4.9}}},
        {"size_m", {20.0, 10.0}},
        {"size_sigma_m", {0.0025, 0.0015}},
        {"yaw_deg", -1.25},
        {"walls",
         {{"x_min", {{"state", "seen"}}},
          {"x_max", {{"state", "carried"}}},
          {"y_min", {{"state", "inferred"}}},
          {"y_max", {{"state", "seen"}}}}},
        {"walls_seen", 2},
        {"age_s", 4.5},
        {"age_cycles", 1},
        {"track_id", 3}};
    if (with_w) {
        r["corners_w"] = {{110.0, 195.0}, {90.0, 195.0}, {90.0, 205.0}, {110.0, 205.0}};
        r["corners_safe_w"] = {{109.9, 195.1}, {90.1, 195.1}, {90.1, 204.9}, {109.9, 204.9}};
    } else {
        r["corners_w"] = nullptr;
        r["corners_safe_w"] = nullptr;
    }
    return {{"type", "cycle"},
            {"seq", seq},
            {"run_id", 77},
            {"found", true},
            {"scan", {{"end", 1766000000.25}}},
            {"loss", {{"evaluated", true}}},
            {"result", r}};
}

}  // namespace hatch::test
