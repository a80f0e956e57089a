// The last cycles in brief, for the page's history (the paper's Figure 12: each wall's position
// and the size over cycles) and its timing histograms: a bounded ring of small summaries taken
// from the cycle objects (docs/cycle-object.md), so a page opened late draws the past at once.
#pragma once

#include <nlohmann/json.hpp>

#include <cstddef>
#include <deque>

namespace hatch::daemon::web {

class CycleHistory {
  public:
    /// Keeps the last `capacity` cycles (at least 1).
    explicit CycleHistory(std::size_t capacity = 500);

    /// The summary of a cycle object ({"seq", "end", "found", "valid", "reason", "size_m",
    /// "measured_size_m", "walls": {side: {"rho_m", "state"}}, "corners_p", "corner_edges",
    /// "t2_ms", "end_known_after_ms"}); non-objects are ignored.
    static nlohmann::json Summary(const nlohmann::json& cycle);
    /// Adds a cycle and returns its summary (what the page appends live).
    nlohmann::json Add(const nlohmann::json& cycle);
    /// Oldest first.
    nlohmann::json Json() const;
    std::size_t size() const { return items_.size(); }

  private:
    std::size_t capacity_;
    std::deque<nlohmann::json> items_;
};

}  // namespace hatch::daemon::web
