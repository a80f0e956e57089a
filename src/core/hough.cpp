#include "hatch/hough.hpp"

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <limits>
#include <utility>

namespace hatch {

namespace {
// θ_k = θc + (k − K)·step for k = 0..2K, with K·step < δ so the window stays open (§5.3).
uint32_t HalfBins(const HoughConfig& c) {
    const double k = std::ceil(c.half_range_rad / c.theta_step_rad) - 1.0;
    return static_cast<uint32_t>(std::max(0.0, k));
}
uint32_t RhoBins(const HoughConfig& c) {
    return static_cast<uint32_t>(std::ceil((c.rho_max_m - c.rho_min_m) / c.rho_step_m)) + 1U;
}
}  // namespace

HoughAccumulator::HoughAccumulator(const HoughConfig& config) : config_(config) {
    const uint32_t half = HalfBins(config_);
    n_theta_ = 2U * half + 1U;
    n_rho_ = RhoBins(config_);
    theta0_ = config_.theta_center_rad - half * config_.theta_step_rad;
    cos_.resize(n_theta_);
    sin_.resize(n_theta_);
    for (uint32_t k = 0; k < n_theta_; ++k) {
        cos_[k] = static_cast<float>(std::cos(Theta(k)));
        sin_[k] = static_cast<float>(std::sin(Theta(k)));
    }
    votes_.assign(static_cast<std::size_t>(n_theta_) * n_rho_, 0);
    config_.candidate_votes = std::max<uint32_t>(1U, config_.candidate_votes);
    candidates_.reserve(4096);
    in_order_.assign((votes_.size() + 63U) / 64U, 0);
}

std::size_t HoughAccumulator::BytesFor(const HoughConfig& config) {
    return static_cast<std::size_t>(2U * HalfBins(config) + 1U) * RhoBins(config) *
           sizeof(uint16_t);
}

std::size_t HoughAccumulator::memory_bytes() const {
    return votes_.capacity() * sizeof(uint16_t) + candidates_.capacity() * sizeof(uint32_t) +
           in_order_.capacity() * sizeof(uint64_t) +
           (cos_.capacity() + sin_.capacity()) * sizeof(float);
}

void HoughAccumulator::Vote(float x_m, float y_m) {
    const float rho0 = static_cast<float>(config_.rho_min_m);
    const float inv = static_cast<float>(1.0 / config_.rho_step_m);
    const int32_t last = static_cast<int32_t>(n_rho_) - 1;
    const uint16_t cap = std::numeric_limits<uint16_t>::max();
    for (uint32_t k = 0; k < n_theta_; ++k) {
        const float rho = x_m * cos_[k] + y_m * sin_[k];
        // Round to the nearest bin; the range was sized from the geofence, the clamp only
        // guards against rounding at its border.
        const int32_t r =
            std::clamp(static_cast<int32_t>(std::lround((rho - rho0) * inv)), 0, last);
        const std::size_t cell = static_cast<std::size_t>(k) * n_rho_ + static_cast<uint32_t>(r);
        uint16_t& v = votes_[cell];
        if (v == cap) {
            continue;
        }
        ++v;
        if (v == config_.candidate_votes) {
            candidates_.push_back(static_cast<uint32_t>(cell));
        }
    }
    total_votes_ += n_theta_;
}

std::vector<HoughPeak> HoughAccumulator::FindPeaks(uint32_t nms_theta_bins,
                                                   uint32_t nms_rho_bins,
                                                   std::size_t max_peaks,
                                                   std::span<const HoughCellWindow> windows) const {
    std::vector<HoughPeak> peaks;
    // The candidates in cell order, not in the order they crossed the threshold: each maximum
    // test then reads the rows around the last one's, and at scan end, with the accumulator
    // out of cache after the scan's points, that is a sweep the prefetcher follows rather than
    // thousands of scattered misses. The result does not depend on the order (sorted below).
    // The bits live in a buffer of the accumulator's own, cleared word by word as the sweep
    // reads them, so no call allocates or clears it.
    std::vector<uint64_t>& in_order = in_order_;
    in_order.resize((votes_.size() + 63U) / 64U, 0);
    for (const uint32_t cell : candidates_) {
        in_order[cell / 64U] |= uint64_t{1} << (cell % 64U);
    }
    const uint16_t* votes = votes_.data();
    const auto row_of = [&](uint32_t kk) { return votes + static_cast<std::size_t>(kk) * n_rho_; };
    const auto rho_span = [&](uint32_t r) {
        return std::pair<uint32_t, uint32_t>(r >= nms_rho_bins ? r - nms_rho_bins : 0U,
                                             std::min(n_rho_ - 1U, r + nms_rho_bins));
    };
    const auto in_a_box = [&](uint32_t kk, uint32_t r) {
        return std::any_of(windows.begin(), windows.end(), [&](const HoughCellWindow& w) {
            return r >= w.rho_lo && r <= w.rho_hi && kk >= w.theta_lo && kk <= w.theta_hi;
        });
    };
    // Whether the peak a cell at (kk, r) would make can lie in a box, before the maxima test:
    // the peak's ρ is the cell's own and its θ the middle of its plateau (below), k_mid =
    // kk + (k_hi − kk) / 2 ≥ kk. So kk ≤ θ_hi; and where kk < θ_lo, k_mid ≥ θ_lo needs the
    // plateau to reach k_hi ≥ 2·θ_lo − kk, so that cell must hold the same votes. That is one
    // read where the maxima test reads 21 (±3 θ bins × ±1 ρ cell, the defaults), and an inside
    // check's boxes reach from the walls to the PT, so most of its candidates lie below their
    // θ range. A necessary condition only: the boxes are tested again on the plateau's middle.
    const auto may_end_in_a_box = [&](uint32_t kk, uint32_t r) {
        return std::any_of(windows.begin(), windows.end(), [&](const HoughCellWindow& w) {
            if (r < w.rho_lo || r > w.rho_hi || kk > w.theta_hi) {
                return false;
            }
            if (kk >= w.theta_lo) {
                return true;
            }
            const uint32_t reach = 2U * w.theta_lo - kk;
            return reach < n_theta_ && row_of(reach)[r] == row_of(kk)[r];
        });
    };
    // Strictly more votes beats a cell, and on a plateau the lowest cell index wins: a cell is a
    // maximum when every neighbour of lower index holds fewer votes and every one of higher
    // index no more. The cells of each word of the bits are tested in passes, each over the
    // cells the last one left standing: the cell's own row (its ρ neighbours share its cache
    // line), then the rows above and below, then the plateau and the boxes. Whether a cell
    // passes is unpredictable, and a branch per cell on it cost more than the test: each pass
    // writes every cell at the end of the list and advances the end past those that pass.
    std::array<uint64_t, 64> standing{};  // (θ bin << 32) | ρ bin
    uint32_t k = 0, row_start = 0;
    for (std::size_t word = 0; word < in_order.size(); ++word) {
        const uint64_t word_bits = in_order[word];
        if (word_bits == 0) {
            continue;
        }
        in_order[word] = 0;
        std::size_t n = 0;
        for (uint64_t bits = word_bits; bits != 0; bits &= bits - 1U) {
            const auto cell =
                static_cast<uint32_t>(word * 64U + static_cast<unsigned>(std::countr_zero(bits)));
            // The cells come in increasing order, so the θ row is followed rather than divided
            // out of each cell index.
            while (cell - row_start >= n_rho_) {
                ++k;
                row_start += n_rho_;
            }
            const uint32_t r = cell - row_start;
            // The box test comes first. ρ is the cell's own; θ is the middle of the peak's
            // plateau (below: a short wall's plateau spans many θ bins and its lowest cell, the
            // one that wins, may lie outside the box).
            if (!windows.empty() && !may_end_in_a_box(k, r)) {
                continue;
            }
            const uint16_t* own = row_of(k);
            const uint16_t v = own[r];
            const auto [r0, r1] = rho_span(r);
            uint16_t before = 0, after = 0;
            for (uint32_t rr = r0; rr < r; ++rr) {
                before = std::max(before, own[rr]);
            }
            for (uint32_t rr = r + 1U; rr <= r1; ++rr) {
                after = std::max(after, own[rr]);
            }
            standing[n] = (uint64_t{k} << 32U) | r;
            n += static_cast<std::size_t>((before < v) & (after <= v));
        }
        std::size_t n_max = 0;
        for (std::size_t i = 0; i < n; ++i) {
            const auto kk = static_cast<uint32_t>(standing[i] >> 32U);
            const auto r = static_cast<uint32_t>(standing[i]);
            const uint16_t v = row_of(kk)[r];
            const uint32_t k0 = kk >= nms_theta_bins ? kk - nms_theta_bins : 0U;
            const uint32_t k1 = std::min(n_theta_ - 1U, kk + nms_theta_bins);
            const auto [r0, r1] = rho_span(r);
            uint16_t before = 0, after = 0;
            for (uint32_t ka = k0; ka < kk; ++ka) {
                const uint16_t* row = row_of(ka);
                for (uint32_t rr = r0; rr <= r1; ++rr) {
                    before = std::max(before, row[rr]);
                }
            }
            for (uint32_t ka = kk + 1U; ka <= k1; ++ka) {
                const uint16_t* row = row_of(ka);
                for (uint32_t rr = r0; rr <= r1; ++rr) {
                    after = std::max(after, row[rr]);
                }
            }
            standing[n_max] = standing[i];
            n_max += static_cast<std::size_t>((before < v) & (after <= v));
        }
        for (std::size_t i = 0; i < n_max; ++i) {
            const auto kk = static_cast<uint32_t>(standing[i] >> 32U);
            const auto r = static_cast<uint32_t>(standing[i]);
            const uint16_t v = row_of(kk)[r];
            // Lines shorter than ρ-step / θ-step collect the same votes over several θ bins in
            // one ρ row; the lowest of them won above, the middle of the plateau is the estimate.
            uint32_t k_hi = kk;
            while (k_hi + 1U < n_theta_ && row_of(k_hi + 1U)[r] == v) {
                ++k_hi;
            }
            const uint32_t k_mid = kk + (k_hi - kk) / 2U;
            if (!windows.empty() && !in_a_box(k_mid, r)) {
                continue;
            }
            const double theta = Theta(kk) + 0.5 * (k_hi - kk) * config_.theta_step_rad;
            peaks.push_back({kk, r, theta, Rho(r), v});
        }
    }
    // Only the strongest max_peaks are kept: the order is total (no two peaks share a cell), so
    // sorting just those gives the same list as sorting all of them.
    const auto stronger = [](const HoughPeak& a, const HoughPeak& b) {
        return a.votes != b.votes ? a.votes > b.votes
                                  : (a.theta_index != b.theta_index ? a.theta_index < b.theta_index
                                                                    : a.rho_index < b.rho_index);
    };
    if (peaks.size() > max_peaks) {
        std::partial_sort(peaks.begin(), peaks.begin() + static_cast<std::ptrdiff_t>(max_peaks),
                          peaks.end(), stronger);
        peaks.resize(max_peaks);
    } else {
        std::sort(peaks.begin(), peaks.end(), stronger);
    }
    return peaks;
}

void HoughAccumulator::Clear() {
    std::fill(votes_.begin(), votes_.end(), uint16_t{0});
    candidates_.clear();
    total_votes_ = 0;
}

}  // namespace hatch
