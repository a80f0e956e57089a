// Hough accumulator over a narrow θ window (paper §5.3, Eq. (2): ρ = x cos θ + y sin θ).
// Votes are cast when a pixel is first set, during the scan; cells that reach the candidate
// threshold are remembered as they cross it, so scan end never has to sweep the accumulator.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

namespace hatch {

struct HoughConfig {
    double theta_center_rad = 0.0;   ///< 0 for PM^y (x edges), π/2 for PM^x (y edges)
    double half_range_rad = 0.0873;  ///< δ: θ ∈ (θc − δ, θc + δ), open interval
    double theta_step_rad = 0.002;   ///< the paper's angular resolution
    double rho_step_m = 0.05;        ///< ρ resolution: the cell size c
    double rho_min_m = -1.0;         ///< ρ range covered (computed from the geofence)
    double rho_max_m = 1.0;
    uint32_t candidate_votes = 2;  ///< a cell reaching this many votes becomes a candidate
};

/// A box of accumulator cells, inclusive on both ends (the track's window for one wall).
struct HoughCellWindow {
    uint32_t theta_lo = 0, theta_hi = 0;  ///< θ bin indices
    uint32_t rho_lo = 0, rho_hi = 0;      ///< ρ bin indices
};

struct HoughPeak {
    uint32_t theta_index = 0;
    uint32_t rho_index = 0;
    double theta_rad = 0.0;
    double rho_m = 0.0;
    uint32_t votes = 0;
};

class HoughAccumulator {
  public:
    HoughAccumulator() = default;
    explicit HoughAccumulator(const HoughConfig& config);

    /// One pixel's votes over the whole θ window (Eq. (2) for each θ_k).
    void Vote(float x_m, float y_m);

    /// Local maxima among the candidate cells: a cell survives when no cell within
    /// ±nms_theta_bins × ±nms_rho_bins has more votes (ties go to the lower index). Sorted by
    /// votes, descending; at most max_peaks. With `windows` non-empty only peaks inside one of
    /// them are kept (ρ bin and the middle θ bin of the peak's plateau; the maxima test still
    /// sees every neighbour), so a strong line elsewhere can neither be chosen nor crowd a wall
    /// out of max_peaks. Uses the accumulator's own buffer: not for concurrent calls.
    std::vector<HoughPeak> FindPeaks(uint32_t nms_theta_bins,
                                     uint32_t nms_rho_bins,
                                     std::size_t max_peaks,
                                     std::span<const HoughCellWindow> windows = {}) const;

    void Clear();

    uint32_t theta_bins() const { return n_theta_; }
    uint32_t rho_bins() const { return n_rho_; }
    double Theta(uint32_t k) const { return theta0_ + k * config_.theta_step_rad; }
    double Rho(uint32_t r) const { return config_.rho_min_m + r * config_.rho_step_m; }
    uint32_t Votes(uint32_t k, uint32_t r) const {
        return votes_[static_cast<std::size_t>(k) * n_rho_ + r];
    }
    std::size_t candidate_count() const { return candidates_.size(); }
    uint64_t total_votes() const { return total_votes_; }
    const HoughConfig& config() const { return config_; }
    std::size_t memory_bytes() const;
    static std::size_t BytesFor(const HoughConfig& config);

  private:
    HoughConfig config_;
    double theta0_ = 0.0;
    uint32_t n_theta_ = 0, n_rho_ = 0;
    std::vector<float> cos_, sin_;
    std::vector<uint16_t> votes_;       // [θ][ρ]
    std::vector<uint32_t> candidates_;  // cell indices that reached candidate_votes
    // FindPeaks' candidates as one bit per cell; all zero between calls (FindPeaks clears what
    // it set), so a call neither allocates nor clears it. Not for concurrent FindPeaks calls on
    // one accumulator (the pipeline is single-threaded: it runs on the daemon's one loop thread).
    mutable std::vector<uint64_t> in_order_;
    uint64_t total_votes_ = 0;
};

}  // namespace hatch
