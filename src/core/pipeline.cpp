#include "hatch/pipeline.hpp"

#include "hatch/rectangle.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace hatch {

namespace {

constexpr double kDegToRad = std::numbers::pi / 180.0;

[[noreturn]] void Invalid(const std::string& field, const std::string& why) {
    throw std::invalid_argument("hatch." + field + ": " + why);
}

uint32_t Cells(double extent_m, double cell_m) {
    // Eq. (3): N = ⌈(L̄_S − L_S) / c⌉.
    return static_cast<uint32_t>(std::ceil(extent_m / cell_m - 1e-9));
}

// Eq. (6)'s b_e / c, whole cells, at least one.
uint32_t RunThresholdCells(double depth_m, double cell_m) {
    return std::max<uint32_t>(1U, static_cast<uint32_t>(std::ceil(depth_m / cell_m - 1e-9)));
}

// The shallow pair adds something only a whole cell below b_e: a config whose b_e is itself
// that low (an old config with wall_depth_m 0.2) runs with the deep pair alone.
bool HasShallowPair(const PipelineConfig& c) {
    return c.shallow_wall_depth_m > 0.0 &&
           RunThresholdCells(c.shallow_wall_depth_m, c.cell_size_m) <
               RunThresholdCells(c.wall_depth_m, c.cell_size_m);
}

uint32_t CandidateVotes(double min_length_m, double fill, double cell_m) {
    return static_cast<uint32_t>(std::max(2.0, std::floor(fill * min_length_m / cell_m)));
}

// The ρ range a family's lines can take over pixel centres inside the geofence, for every θ of
// the window, plus one cell of margin on each side.
HoughConfig MakeHough(const PipelineConfig& c, double theta_center_rad, double min_length_m) {
    // ρ bins sit on the pixel centres of the axis the family measures (y for PM^x, x for PM^y),
    // so an axis-aligned wall's row of pixels falls into one bin instead of straddling two.
    const bool along_x = theta_center_rad != 0.0;
    const double centre0 =
        (along_x ? c.geofence.y_min_m : c.geofence.x_min_m) + 0.5 * c.cell_size_m;
    HoughConfig h;
    h.theta_center_rad = theta_center_rad;
    h.half_range_rad = c.hough_half_range_deg * kDegToRad;
    h.theta_step_rad = c.theta_step_rad;
    h.rho_step_m = c.cell_size_m;
    h.candidate_votes = CandidateVotes(min_length_m, c.hough_min_fill, c.cell_size_m);
    const Geofence& g = c.geofence;
    const double xs[2] = {g.x_min_m, g.x_max_m};
    const double ys[2] = {g.y_min_m, g.y_max_m};
    const HoughAccumulator probe(h);
    double lo = 1e300, hi = -1e300;
    for (uint32_t k = 0; k < probe.theta_bins(); ++k) {
        const double t = probe.Theta(k);
        for (double x : xs) {
            for (double y : ys) {
                const double rho = x * std::cos(t) + y * std::sin(t);
                lo = std::min(lo, rho);
                hi = std::max(hi, rho);
            }
        }
    }
    h.rho_min_m = centre0 + (std::floor((lo - centre0) / c.cell_size_m) - 1.0) * c.cell_size_m;
    h.rho_max_m = centre0 + (std::ceil((hi - centre0) / c.cell_size_m) + 1.0) * c.cell_size_m;
    return h;
}

// A wall's box in metres and radians as accumulator cells, clamped to the accumulator; false when
// nothing of it lies inside.
bool CellWindow(const HoughAccumulator& h, const LineWindow& w, HoughCellWindow& out) {
    const double step_t = h.config().theta_step_rad, step_r = h.config().rho_step_m;
    const double k_lo = std::ceil((w.theta_lo_rad - h.Theta(0)) / step_t - 1e-9);
    const double k_hi = std::floor((w.theta_hi_rad - h.Theta(0)) / step_t + 1e-9);
    const double r_lo = std::ceil((w.rho_lo_m - h.Rho(0)) / step_r - 1e-9);
    const double r_hi = std::floor((w.rho_hi_m - h.Rho(0)) / step_r + 1e-9);
    const double nt = static_cast<double>(h.theta_bins()) - 1.0;
    const double nr = static_cast<double>(h.rho_bins()) - 1.0;
    // Written so that NaN fails: a window from a broken prediction selects nothing.
    if (!(k_lo <= k_hi && r_lo <= r_hi && k_hi >= 0.0 && k_lo <= nt && r_hi >= 0.0 && r_lo <= nr)) {
        return false;
    }
    out.theta_lo = static_cast<uint32_t>(std::max(0.0, k_lo));
    out.theta_hi = static_cast<uint32_t>(std::min(nt, k_hi));
    out.rho_lo = static_cast<uint32_t>(std::max(0.0, r_lo));
    out.rho_hi = static_cast<uint32_t>(std::min(nr, r_hi));
    return true;
}

}  // namespace

void TrackWindowConfig::Validate() const {
    if (!(min_confidence >= 0.0 && min_confidence <= 1.0)) {
        Invalid("track_window.min_confidence", "must be in [0, 1]");
    }
    if (!(sigma_factor >= 0.0 && sigma_factor <= 100.0)) {
        Invalid("track_window.sigma_factor", "must be in [0, 100]");
    }
    if (floor_rho_cells < 1 || floor_rho_cells > 1000) {
        Invalid("track_window.floor_rho_cells", "must be in [1, 1000]");
    }
    if (!(floor_theta_rad > 0.0 && floor_theta_rad <= 1.0)) {
        Invalid("track_window.floor_theta_rad", "must be in (0, 1] rad");
    }
    if (!(size_tolerance_m > 0.0 && size_tolerance_m <= 10.0)) {
        Invalid("track_window.size_tolerance_m", "must be in (0, 10] m");
    }
}

void PipelineConfig::Validate() const {
    if (!(cell_size_m > 0.0) || !std::isfinite(cell_size_m)) {
        Invalid("cell_size_m", "must be > 0");
    }
    const Geofence& g = geofence;
    if (g.Empty() ||
        !std::isfinite(g.x_min_m + g.x_max_m + g.y_min_m + g.y_max_m + g.z_min_m + g.z_max_m)) {
        Invalid("geofence", "is empty: every max must exceed its min (x_m, y_m, z_m)");
    }
    if (blur_cells < 0 || blur_cells > 16) {
        Invalid("blur_cells", "must be in [0, 16]");
    }
    if (gap_cells < 0 || gap_cells > 63) {
        Invalid("gap_cells", "must be in [0, 63]");
    }
    if (!(wall_depth_m > 0.0)) {
        Invalid("wall_depth_m", "must be > 0");
    }
    if (!(shallow_wall_depth_m >= 0.0 && std::isfinite(shallow_wall_depth_m))) {
        Invalid("shallow_wall_depth_m", "must be ≥ 0 (0: off)");
    }
    if (!(hough_half_range_deg > 0.0 && hough_half_range_deg < 45.0)) {
        Invalid("hough_half_range_deg", "δ must be in (0, 45) degrees");
    }
    if (!(theta_step_rad > 0.0) || theta_step_rad >= hough_half_range_deg * kDegToRad) {
        Invalid("theta_step_rad", "must be > 0 and smaller than δ");
    }
    if (!(min_edge_length_x_m > 0.0)) {
        Invalid("min_edge_length_x_m", "must be > 0");
    }
    if (!(min_edge_length_y_m > 0.0)) {
        Invalid("min_edge_length_y_m", "must be > 0");
    }
    if (!(max_edge_gap_m >= 0.0)) {
        Invalid("max_edge_gap_m", "must be >= 0");
    }
    if (!(max_length_x_m > 0.0)) {
        Invalid("max_length_x_m", "must be > 0");
    }
    if (!(max_width_y_m > 0.0)) {
        Invalid("max_width_y_m", "must be > 0");
    }
    if (!(min_length_x_m >= 0.0 && min_length_x_m < max_length_x_m)) {
        Invalid("min_length_x_m", "must be in [0, max_length_x_m)");
    }
    if (!(min_width_y_m >= 0.0 && min_width_y_m < max_width_y_m)) {
        Invalid("min_width_y_m", "must be in [0, max_width_y_m)");
    }
    if (!(wall_straightness_m >= 0.0 && wall_straightness_m <= 1.0)) {
        Invalid("wall_straightness_m", "must be in [0, 1] m");
    }
    if (!(hough_min_fill > 0.0 && hough_min_fill <= 1.0)) {
        Invalid("hough_min_fill", "must be in (0, 1]");
    }
    if (nms_theta_bins < 0 || nms_rho_cells < 0) {
        Invalid("nms_theta_bins/nms_rho_cells", "must be >= 0");
    }
    if (max_candidates < 1) {
        Invalid("max_candidates", "must be >= 1");
    }
    if (edge_method != EdgeMethod::kNearest && edge_method != EdgeMethod::kRefined) {
        Invalid("edge_method", "must be nearest or refined");
    }
    if (refine_band_cells < 1 || refine_band_cells > 16) {
        Invalid("refine_band_cells", "must be in [1, 16]");
    }
    if (!(safety_margin_m >= 0.0 && safety_margin_m <= 5.0)) {
        Invalid("safety_margin_m", "must be in [0, 5] m");
    }
    if (!(margin_sigma_factor >= 0.0 && margin_sigma_factor <= 10.0)) {
        Invalid("margin_sigma_factor", "must be in [0, 10]");
    }
    track_window.Validate();
    if (!(known_length_x_m >= 0.0 && known_length_x_m <= max_length_x_m && known_width_y_m >= 0.0 &&
          known_width_y_m <= max_width_y_m) ||
        (known_length_x_m > 0.0) != (known_width_y_m > 0.0)) {
        Invalid("known_length_x_m/known_width_y_m",
                "both 0 (not known) or both > 0 and within max_length_x_m × max_width_y_m");
    }
    const double cells = (g.x_max_m - g.x_min_m) / cell_size_m * (g.y_max_m - g.y_min_m) /
                         cell_size_m * (g.z_max_m - g.z_min_m) / cell_size_m;
    if (cells > 4.0e9) {
        Invalid("cell_size_m", "the geofence holds more than 4e9 cells at this size");
    }
    const std::size_t bytes = HatchPipeline::MemoryFor(*this);
    if (bytes > memory_budget_bytes) {
        std::ostringstream os;
        os << "the grids for this geofence and cell size need " << (bytes >> 20)
           << " MiB, over the budget of " << (memory_budget_bytes >> 20)
           << " MiB (memory_budget_bytes); enlarge cell_size_m or shrink the geofence";
        Invalid("cell_size_m", os.str());
    }
}

std::size_t HatchPipeline::MemoryFor(const PipelineConfig& c) {
    const Geofence& g = c.geofence;
    const uint32_t nx = Cells(g.x_max_m - g.x_min_m, c.cell_size_m);
    const uint32_t ny = Cells(g.y_max_m - g.y_min_m, c.cell_size_m);
    const uint32_t nz = Cells(g.z_max_m - g.z_min_m, c.cell_size_m);
    const std::size_t pixels = static_cast<std::size_t>(nx) * ny;
    const std::size_t tiers = HasShallowPair(c) ? 2 : 1;
    // G, B^x, B^y; per tier PM^x, its transpose, PM^y and two accumulators; the touched map.
    return 3 * PillarBitGrid::BytesFor(nx, ny, nz) + (3 * tiers + 1) * ((pixels + 63) / 64) * 8 +
           tiers * (HoughAccumulator::BytesFor(
                        MakeHough(c, std::numbers::pi / 2, c.min_edge_length_x_m)) +
                    HoughAccumulator::BytesFor(MakeHough(c, 0.0, c.min_edge_length_y_m)));
}

HatchPipeline::HatchPipeline(const PipelineConfig& config) : config_(config) {
    config_.Validate();
    const Geofence& g = config_.geofence;
    const double c = config_.cell_size_m;
    nx_ = Cells(g.x_max_m - g.x_min_m, c);
    ny_ = Cells(g.y_max_m - g.y_min_m, c);
    nz_ = Cells(g.z_max_m - g.z_min_m, c);
    lo_x_ = static_cast<float>(g.x_min_m);
    lo_y_ = static_cast<float>(g.y_min_m);
    lo_z_ = static_cast<float>(g.z_min_m);
    inv_c_ = static_cast<float>(1.0 / c);
    ext_x_ = static_cast<float>((g.x_max_m - g.x_min_m) / c);
    ext_y_ = static_cast<float>((g.y_max_m - g.y_min_m) / c);
    ext_z_ = static_cast<float>((g.z_max_m - g.z_min_m) / c);
    blur_ = static_cast<uint32_t>(config_.blur_cells);
    gap_ = static_cast<uint32_t>(config_.gap_cells);

    g_ = PillarBitGrid(nx_, ny_, nz_);
    // B^x is blurred along m, so its pillars are stored n-major: (m − b_b … m + b_b, n) are
    // neighbours in memory, as (m, n − b_b … n + b_b) are in G and B^y.
    bx_ = PillarBitGrid(ny_, nx_, nz_);
    by_ = PillarBitGrid(nx_, ny_, nz_);
    touched_ = BitImage(nx_, ny_);
    touched_list_.reserve(static_cast<std::size_t>(nx_) * ny_ / 4);
    // Eq. (6): a pixel is set when l ≥ b_e / c; the shallow pair at its own b_e.
    const std::array<double, 2> depths = {config_.wall_depth_m, config_.shallow_wall_depth_m};
    for (std::size_t t = 0; t < tiers_.size(); ++t) {
        if (t == 1 && !HasShallowPair(config_)) {
            continue;  // threshold_cells stays 0: the pair is not kept
        }
        TierImages& tier = tiers_[t];
        tier.threshold_cells = RunThresholdCells(depths[t], c);
        tier.pmx = BitImage(nx_, ny_);
        tier.pmy = BitImage(nx_, ny_);
        tier.pmx_rows = BitImage(ny_, nx_);
        tier.hough_x =
            HoughAccumulator(MakeHough(config_, std::numbers::pi / 2, config_.min_edge_length_x_m));
        tier.hough_y = HoughAccumulator(MakeHough(config_, 0.0, config_.min_edge_length_y_m));
    }
    RefineConfig rc;
    rc.band_half_width_cells = config_.refine_band_cells;
    refiner_ = EdgeRefiner(rc, std::max(nx_, ny_));
}

std::size_t HatchPipeline::memory_bytes() const {
    std::size_t bytes = g_.memory_bytes() + bx_.memory_bytes() + by_.memory_bytes() +
                        touched_.memory_bytes() + touched_list_.capacity() * sizeof(uint32_t);
    for (const TierImages& t : tiers_) {
        bytes += t.pmx.memory_bytes() + t.pmy.memory_bytes() + t.pmx_rows.memory_bytes() +
                 t.hough_x.memory_bytes() + t.hough_y.memory_bytes();
    }
    return bytes;
}

ImageFrame HatchPipeline::image_frame() const {
    return {config_.geofence.x_min_m, config_.geofence.y_min_m, config_.cell_size_m};
}

void HatchPipeline::Reset() {
    const std::size_t pillars = static_cast<std::size_t>(nx_) * ny_;
    if (touched_list_.size() * 2 > pillars) {
        g_.ClearAll();
        bx_.ClearAll();
        by_.ClearAll();
    } else {
        // B^x and B^y were written up to b_b pillars away from every touched G pillar.
        for (const uint32_t p : touched_list_) {
            const uint32_t m = p / ny_, n = p % ny_;
            g_.ClearPillar(p);
            const uint32_t m0 = m >= blur_ ? m - blur_ : 0U, m1 = std::min(nx_ - 1U, m + blur_);
            const uint32_t n0 = n >= blur_ ? n - blur_ : 0U, n1 = std::min(ny_ - 1U, n + blur_);
            for (uint32_t j = m0; j <= m1; ++j) {
                bx_.ClearPillar(bx_.PillarIndex(n, j));
            }
            for (uint32_t j = n0; j <= n1; ++j) {
                by_.ClearPillar(by_.PillarIndex(m, j));
            }
        }
    }
    touched_list_.clear();
    touched_.Clear();
    for (TierImages& t : tiers_) {
        if (t.threshold_cells > 0) {
            t.pmx.Clear();
            t.pmx_rows.Clear();
            t.pmy.Clear();
            t.hough_x.Clear();
            t.hough_y.Clear();
        }
    }
    counters_ = {};
}

void HatchPipeline::AddPoints(std::span<const Eigen::Vector3f> points_P) {
    counters_.points_offered += points_P.size();
    // Software pipelining: the voxel indices of the next block of points are computed, and the
    // words a new voxel would touch (G, B^x over m ± b_b, B^y over n ± b_b) prefetched, while the
    // current block's bits are updated, so the cache misses of a scan's new voxels overlap.
    constexpr std::size_t kBlock = 32;
    struct Voxel {
        uint32_t m, n, q;
    };
    Voxel blocks[2][kBlock];
    std::size_t counts[2] = {0, 0};
    const std::size_t wpp = g_.words_per_pillar();
    auto fill = [&](std::size_t start, Voxel* block) {
        const std::size_t end = std::min(points_P.size(), start + kBlock);
        std::size_t count = 0;
        for (std::size_t i = start; i < end; ++i) {
            const Eigen::Vector3f& p = points_P[i];
            // Eq. (4): [m, n, q] = ⌊(p − L_S) / c⌋. The strict comparisons are Eq. (1); written
            // so that NaN fails them.
            const float fx = (p.x() - lo_x_) * inv_c_;
            const float fy = (p.y() - lo_y_) * inv_c_;
            const float fz = (p.z() - lo_z_) * inv_c_;
            if (!(fx > 0.0F && fx < ext_x_ && fy > 0.0F && fy < ext_y_ && fz > 0.0F &&
                  fz < ext_z_)) {
                ++counters_.points_outside;
                continue;
            }
            const Voxel v{std::min(static_cast<uint32_t>(fx), nx_ - 1U),
                          std::min(static_cast<uint32_t>(fy), ny_ - 1U),
                          std::min(static_cast<uint32_t>(fz), nz_ - 1U)};
            const std::size_t word = v.q >> 6;
            const std::size_t span = 2 * blur_ * wpp;  // words from the first to the last pillar
            const uint64_t* gx = bx_.Pillar(bx_.PillarIndex(v.n, v.m >= blur_ ? v.m - blur_ : 0U));
            const uint64_t* gy = by_.Pillar(by_.PillarIndex(v.m, v.n >= blur_ ? v.n - blur_ : 0U));
            __builtin_prefetch(g_.Pillar(g_.PillarIndex(v.m, v.n)) + word, 1);
            __builtin_prefetch(gx + word, 1);
            __builtin_prefetch(gx + word + span, 1);
            __builtin_prefetch(gy + word, 1);
            __builtin_prefetch(gy + word + span, 1);
            block[count++] = v;
        }
        return count;
    };
    std::size_t next = 0;
    counts[0] = fill(0, blocks[0]);
    next = kBlock;
    for (int cur = 0; counts[cur] > 0 || next < points_P.size(); cur ^= 1) {
        counts[cur ^ 1] = next < points_P.size() ? fill(next, blocks[cur ^ 1]) : 0;
        next += kBlock;
        for (std::size_t i = 0; i < counts[cur]; ++i) {
            const Voxel& v = blocks[cur][i];
            const std::size_t pillar = g_.PillarIndex(v.m, v.n);
            // Most points of a real scan land in a voxel that is already set: one test, done.
            if (g_.TestAndSet(pillar, v.q)) {
                OnNewVoxel(v.m, v.n, v.q, pillar);
            }
        }
        counts[cur] = 0;
    }
}

void HatchPipeline::OnNewVoxel(uint32_t m, uint32_t n, uint32_t q, std::size_t pillar) {
    ++counters_.voxels_set;
    if (!touched_.Test(pillar)) {
        touched_.Set(pillar);
        touched_list_.push_back(static_cast<uint32_t>(pillar));
        ++counters_.pillars_touched;
    }
    // §5.1: B^x gets the bit at (m + j, n, q), B^y at (m, n + j), for j in [−b_b, b_b].
    const uint32_t m0 = m >= blur_ ? m - blur_ : 0U, m1 = std::min(nx_ - 1U, m + blur_);
    for (uint32_t j = m0; j <= m1; ++j) {
        Rasterise(bx_, bx_.PillarIndex(n, j), Family::kAlongX, j, n, q);
    }
    const uint32_t n0 = n >= blur_ ? n - blur_ : 0U, n1 = std::min(ny_ - 1U, n + blur_);
    for (uint32_t j = n0; j <= n1; ++j) {
        Rasterise(by_, by_.PillarIndex(m, j), Family::kAlongY, m, j, q);
    }
}

void HatchPipeline::Rasterise(PillarBitGrid& grid,
                              std::size_t grid_pillar,
                              Family family,
                              uint32_t m,
                              uint32_t n,
                              uint32_t q) {
    const std::size_t p = static_cast<std::size_t>(m) * ny_ + n;  // pixel index
    const bool along_x = family == Family::kAlongX;
    TierImages& deep = tiers_[0];
    // A deep pixel implies the shallow one (its threshold is lower): nothing left to set.
    if (!grid.TestAndSet(grid_pillar, q) || (along_x ? deep.pmx : deep.pmy).Test(p)) {
        return;  // nothing changed, or the pixel is already 1 (runs only grow during a scan)
    }
    // §5.2: only the block that contains q can have grown; Eq. (6) against b_e / c.
    const uint32_t run = RunThrough(grid.Pillar(grid_pillar), nz_, q, gap_, deep.threshold_cells);
    TierImages& shallow = tiers_[1];
    if (shallow.threshold_cells > 0 && run >= shallow.threshold_cells &&
        !(along_x ? shallow.pmx : shallow.pmy).Test(p)) {
        SetPixel(shallow, family, m, n,
                 along_x ? counters_.pixels_shallow_x : counters_.pixels_shallow_y);
    }
    if (run >= deep.threshold_cells) {
        SetPixel(deep, family, m, n, along_x ? counters_.pixels_x : counters_.pixels_y);
    }
}

void HatchPipeline::SetPixel(
    TierImages& tier, Family family, uint32_t m, uint32_t n, uint64_t& counter) {
    const std::size_t p = static_cast<std::size_t>(m) * ny_ + n;
    HoughAccumulator* hough = &tier.hough_y;
    if (family == Family::kAlongX) {
        tier.pmx.Set(p);
        tier.pmx_rows.Set(static_cast<std::size_t>(n) * nx_ + m);
        hough = &tier.hough_x;
    } else {
        tier.pmy.Set(p);
    }
    ++counter;
    // §5.3: the pixel votes as soon as it is set, at its centre in P.
    const float x = lo_x_ + (static_cast<float>(m) + 0.5F) / inv_c_;
    const float y = lo_y_ + (static_cast<float>(n) + 0.5F) / inv_c_;
    hough->Vote(x, y);
}

std::vector<LineCandidate> HatchPipeline::FindLines(const HoughWindow* window,
                                                    WallTier tier) const {
    std::vector<LineCandidate> candidates;
    const TierImages& images = Tier(tier);
    if (counters_.voxels_set == 0 || images.threshold_cells == 0) {
        return candidates;
    }
    const ImageFrame frame = image_frame();
    const auto nms_t = static_cast<uint32_t>(config_.nms_theta_bins);
    const auto nms_r = static_cast<uint32_t>(config_.nms_rho_cells);
    const auto max_peaks = static_cast<std::size_t>(config_.max_candidates);
    const SegmentCheck check_x{config_.min_edge_length_x_m, config_.max_edge_gap_m};
    const SegmentCheck check_y{config_.min_edge_length_y_m, config_.max_edge_gap_m};
    candidates.reserve(2 * max_peaks);  // one allocation, not a doubling per family
    auto check_family = [&](const HoughAccumulator& hough, const BitImage& image, Family family,
                            const SegmentCheck& check) {
        // The track's boxes for this family's two walls; none inside: no peaks.
        std::array<HoughCellWindow, 2> boxes{};
        std::size_t n_boxes = 0;
        if (window) {
            const bool along_x = family == Family::kAlongX;
            for (const Side s :
                 {along_x ? Side::kYMin : Side::kXMin, along_x ? Side::kYMax : Side::kXMax}) {
                n_boxes +=
                    CellWindow(hough, window->sides[static_cast<std::size_t>(s)], boxes[n_boxes])
                        ? 1U
                        : 0U;
            }
            if (n_boxes == 0) {
                return;
            }
        }
        for (const HoughPeak& pk :
             hough.FindPeaks(nms_t, nms_r, max_peaks, {boxes.data(), n_boxes})) {
            LineCandidate c = TraceLine(image, frame, family, {pk.rho_m, pk.theta_rad}, check);
            c.votes = pk.votes;
            c.tier = tier;
            candidates.push_back(c);
        }
    };
    check_family(images.hough_x, images.pmx_rows, Family::kAlongX, check_x);
    check_family(images.hough_y, images.pmy, Family::kAlongY, check_y);
    if (config_.suppress_duplicate_lines) {
        SuppressDuplicates(candidates, (config_.nms_rho_cells + 1) * config_.cell_size_m);
    }
    return candidates;
}

CycleResult HatchPipeline::EdgesFromLines(std::vector<LineCandidate> candidates,
                                          bool explain) const {
    CycleResult r;
    r.counters = counters_;
    if (counters_.voxels_set == 0) {
        r.reason_code = NotFound::kNoPoints;
        r.reason = "no points inside the geofence";
        return r;
    }
    r.candidates = std::move(candidates);
    if (!r.candidates.empty()) {
        r.wall_tier = r.candidates.front().tier;  // one search, one pair of images
    }
    for (const LineCandidate& c : r.candidates) {
        const bool along_x = c.family == Family::kAlongX;
        (along_x ? r.counters.candidates_x : r.counters.candidates_y) += 1U;
        (along_x ? r.counters.accepted_x : r.counters.accepted_y) += c.accepted ? 1U : 0U;
    }
    std::array<std::size_t, 4> chosen{};
    if (!SelectEdges(r, chosen, explain)) {
        return r;
    }
    RefineEdges(r, chosen);
    FitRectangleToEdges(r);
    if (!OutlineFromEdges(r)) {
        return r;
    }
    r.found = true;
    SafeOutline(r);
    return r;
}

namespace {
// How far beyond a wall's line its top is also read (cells): the pair of pixels around the line
// and two more outwards reach a top face 0.1 m past the face's pixel whatever the grid's phase.
constexpr std::size_t kTopFaceCells = 2;
}  // namespace

std::optional<double> HatchPipeline::WallTopDepth(const LineCandidate& c) const {
    const double cell = config_.cell_size_m;
    const bool along_x = c.family == Family::kAlongX;  // PM^x: walk m (x), across n (y)
    const BitImage& image = along_x ? Tier(c.tier).pmx : Tier(c.tier).pmy;
    const double cos_t = std::cos(c.line.theta_rad), sin_t = std::sin(c.line.theta_rad);
    const double denom = along_x ? sin_t : cos_t;
    const double coef = along_x ? cos_t : sin_t;
    if (!(std::abs(denom) > 0.5) || !c.segment_start_m.allFinite() ||
        !c.segment_end_m.allFinite()) {
        return std::nullopt;
    }
    const double walk_o = along_x ? config_.geofence.x_min_m : config_.geofence.y_min_m;
    const double across_o = along_x ? config_.geofence.y_min_m : config_.geofence.x_min_m;
    const auto walk_n = static_cast<int64_t>(along_x ? nx_ : ny_);
    const auto across_n = static_cast<int64_t>(along_x ? ny_ : nx_);
    const double w0 = along_x ? c.segment_start_m.x() : c.segment_start_m.y();
    const double w1 = along_x ? c.segment_end_m.x() : c.segment_end_m.y();
    const int64_t first =
        std::clamp(static_cast<int64_t>(std::floor((std::min(w0, w1) - walk_o) / cell)), int64_t{0},
                   walk_n - 1);
    const int64_t last =
        std::clamp(static_cast<int64_t>(std::floor((std::max(w0, w1) - walk_o) / cell)), int64_t{0},
                   walk_n - 1);
    // A median needs no more than ~32 of the segment's steps: every k-th, evenly spread (at most
    // 63 steps, so 64 slots hold them all).
    const int64_t stride = std::max<int64_t>(1, (last - first + 1) / 32);
    // Outward (away from the PT, Assumption 2): the side of the line the wall's top face lies on.
    // With denom > 0 the across coordinate grows with ρ.
    const int64_t outward = c.line.rho_m < 0.0 ? -1 : 1;
    // The steps' pillars are gathered and asked for first, then read: at scan end each is a
    // cache miss, and read one after the other they would cost one memory latency each.
    struct StepPillars {
        std::array<std::size_t, 2 + kTopFaceCells> pillar;
        uint32_t n;
    };
    std::array<StepPillars, 64> steps{};
    std::size_t n_steps = 0;
    for (int64_t w = first; w <= last && n_steps < steps.size(); w += stride) {
        const double walk = walk_o + (static_cast<double>(w) + 0.5) * cell;
        const double across = (c.line.rho_m - walk * coef) / denom;
        const auto a0 = static_cast<int64_t>(std::floor((across - across_o) / cell - 0.5));
        StepPillars& sp = steps[n_steps++];
        sp.n = 0;
        // Pixel (across a, walk w)'s pillar, asked for and kept; `wall_pixel`: only when the
        // image has that pixel.
        auto take = [&](int64_t a, bool wall_pixel) {
            if (a < 0 || a >= across_n) {
                return;
            }
            const auto m = static_cast<uint32_t>(along_x ? w : a);
            const auto n = static_cast<uint32_t>(along_x ? a : w);
            if (!wall_pixel || image.Test(m, n)) {
                sp.pillar[sp.n] = g_.PillarIndex(m, n);
                g_.Prefetch(sp.pillar[sp.n++]);
            }
        };
        take(a0, true);  // the two pixels whose centres bracket the line
        take(a0 + 1, true);
        if (sp.n == 0) {
            continue;  // no wall at this step: what lies beyond the line is not its top
        }
        // The wall's top face, just beyond the line. At a ship's depth the beams cross a face
        // under a metre tall with one or two firings each (0.13° apart at 20 Hz: 7 cm at 30 m,
        // the whole face 0.6 m above full cargo spans about as much), so the face's own pillars
        // top out wherever those firings fell, up to a few tenths below the top; the top face is
        // hit by several firings of every scanline that crosses it and holds the top itself. Its
        // pillars are G's (a horizontal face has runs of one cell: no pixel of the image).
        const int64_t beyond = outward > 0 ? a0 + 2 : a0 - 1;
        for (int64_t k = 0; k < static_cast<int64_t>(kTopFaceCells); ++k) {
            take(beyond + outward * k, false);
        }
    }
    std::array<uint32_t, 48> tops{};
    std::size_t n_tops = 0;
    for (std::size_t i = 0; i < n_steps && n_tops < tops.size(); ++i) {
        uint32_t best = UINT32_MAX;
        for (uint32_t k = 0; k < steps[i].n; ++k) {
            best = std::min(best, g_.TopCell(steps[i].pillar[k]));
        }
        if (best != UINT32_MAX) {
            tops[n_tops++] = best;
        }
    }
    if (n_tops == 0) {
        return std::nullopt;
    }
    const auto begin = tops.begin(), end = tops.begin() + static_cast<std::ptrdiff_t>(n_tops);
    const auto mid = begin + static_cast<std::ptrdiff_t>(n_tops / 2);
    std::nth_element(begin, mid, end);
    return config_.geofence.z_min_m + (static_cast<double>(*mid) + 0.5) * cell;
}

std::optional<double> HatchPipeline::MeasuredTop(LineCandidate& c) const {
    if (!c.top_measured) {
        c.top_depth_m = WallTopDepth(c);
        c.top_measured = true;
    }
    return c.top_depth_m;
}

// Eq. (7): the nearest accepted line on each side of the origin.
bool HatchPipeline::SelectEdges(CycleResult& r,
                                std::array<std::size_t, 4>& chosen,
                                bool explain) const {
    const NearestPair px = SelectNearest(r.candidates, Family::kAlongX);
    const NearestPair py = SelectNearest(r.candidates, Family::kAlongY);
    const std::array<std::optional<std::size_t>, 4> pick = {py.negative, py.positive, px.negative,
                                                            px.positive};
    for (std::size_t s = 0; s < 4; ++s) {
        if (pick[s]) {
            LineCandidate& c = r.candidates[*pick[s]];
            r.edges[s] = {true, c.line, c.votes, c.segment_length_m};
            r.edge_fits[s].acceptance = c.acceptance;
            r.edge_fits[s].top_depth_m = MeasuredTop(r.candidates[*pick[s]]);
            r.counters.accepted_expected += c.acceptance == Acceptance::kExpected ? 1U : 0U;
            chosen[s] = *pick[s];
        }
    }
    for (Side s : {Side::kXMin, Side::kXMax, Side::kYMin, Side::kYMax}) {
        if (r.edges[static_cast<std::size_t>(s)].valid) {
            continue;
        }
        r.reason_code = NotFound::kMissingEdge;
        if (!explain) {
            return false;
        }
        const bool along_y = s == Side::kXMin || s == Side::kXMax;
        const Family fam = along_y ? Family::kAlongY : Family::kAlongX;
        const bool negative = s == Side::kXMin || s == Side::kYMin;
        std::size_t n = 0;
        double longest = 0.0;
        for (const LineCandidate& c : r.candidates) {
            if (c.family == fam && (c.line.rho_m < 0.0) == negative) {
                ++n;
                longest = std::max(longest, c.segment_length_m);
            }
        }
        // snprintf, not a stream: the stream's code is cold at scan end and took 15-20 µs
        // where snprintf takes 7-10. %.3g is what a stream of precision 3 writes for a double.
        char buf[256];
        std::snprintf(buf, sizeof buf,
                      "no edge found for %s (%s: %zu candidate line(s) on that side, longest "
                      "segment %.3g m, minimum %.3g m)",
                      SideName(s), along_y ? "PM^y" : "PM^x", n, longest,
                      along_y ? config_.min_edge_length_y_m : config_.min_edge_length_x_m);
        r.reason = buf;
        return false;
    }
    return true;
}

// Each chosen edge refined from its own pixels (refine.hpp); the Eq. (7) line is kept, with the
// Hough cell's resolution as its uncertainty, when a refinement fails.
void HatchPipeline::RefineEdges(CycleResult& r, const std::array<std::size_t, 4>& chosen) const {
    r.edge_method = config_.edge_method;
    r.safety_margin_m = config_.safety_margin_m;
    r.margin_sigma_factor = config_.margin_sigma_factor;
    const ImageFrame frame = image_frame();
    for (std::size_t s = 0; s < 4; ++s) {
        Edge& e = r.edges[s];
        EdgeFit& fit = r.edge_fits[s];
        const LineCandidate& c = r.candidates[chosen[s]];
        fit.hough_line = e.line;
        fit.own_line = e.line;
        fit.pixels = c.segment_hits;
        fit.centroid_m = 0.5 * (c.segment_start_m + c.segment_end_m);
        if (config_.edge_method != EdgeMethod::kRefined) {
            continue;
        }
        const bool along_x = c.family == Family::kAlongX;
        // Eq. (7)'s negative-side line has the interior (the origin) towards larger ρ.
        const int inward = (s == 0 || s == 2) ? 1 : -1;
        const RefinedLine rl = refiner_.Refine(along_x ? Tier(c.tier).pmx_rows : Tier(c.tier).pmy,
                                               frame, c.family, c, inward, &g_);
        fit.status = rl.status;
        // How straight a wall is over its segment limits how well its direction is known, on
        // top of what its pixels say (a bent plate, the grid): a short wall is weak in θ.
        const double length = rl.status == RefineStatus::kOk && rl.length_m > 0.0
                                  ? rl.length_m
                                  : std::max(c.segment_length_m, config_.cell_size_m);
        const double straight = config_.wall_straightness_m / length;
        if (rl.status == RefineStatus::kOk) {
            e.line = rl.line;
            fit.own_line = rl.line;
            fit.refined = true;
            fit.sigma_rho_m = rl.sigma_rho_m;
            fit.sigma_theta_rad = rl.sigma_theta_rad;
            fit.pixels = rl.pixels;
            fit.centroid_m = rl.centroid_m;
            fit.sigma_offset_m = rl.sigma_offset_m;
            fit.sigma_own_theta_rad = std::hypot(rl.sigma_theta_rad, straight);
            ++r.counters.edges_refined;
        } else {
            fit.sigma_rho_m = config_.cell_size_m;
            fit.sigma_theta_rad = config_.theta_step_rad;
            fit.sigma_offset_m = config_.cell_size_m;
            fit.sigma_own_theta_rad = std::hypot(config_.theta_step_rad, straight);
            // The segment's midpoint, projected onto the Eq. (7) line.
            const double off = fit.centroid_m.x() * std::cos(e.line.theta_rad) +
                               fit.centroid_m.y() * std::sin(e.line.theta_rad) - e.line.rho_m;
            fit.centroid_m -=
                off * Eigen::Vector2d(std::cos(e.line.theta_rad), std::sin(e.line.theta_rad));
            ++(rl.status == RefineStatus::kNoFace         ? r.counters.refine_no_face
               : rl.status == RefineStatus::kTooFewPixels ? r.counters.refine_too_few_pixels
                                                          : r.counters.refine_degenerate);
        }
    }
}

// The walls as one rectangle (rectangle.hpp): one orientation for all four, each wall turned to
// it about its own centroid. Only for refined edges: kNearest stays the paper's Eq. (7) rule.
void HatchPipeline::FitRectangleToEdges(CycleResult& r) const {
    if (config_.edge_method != EdgeMethod::kRefined || !config_.rectangle_fit) {
        return;
    }
    std::array<WallEvidence, 4> walls;
    for (std::size_t s = 0; s < 4; ++s) {
        const EdgeFit& f = r.edge_fits[s];
        walls[s] = {true, f.own_line, f.centroid_m, f.sigma_offset_m, f.sigma_own_theta_rad};
    }
    const RectangleFit fit = FitRectangle(walls);
    if (!fit.ok) {
        return;
    }
    r.rectangle_fitted = true;
    r.yaw_rad = fit.yaw_rad;
    r.sigma_yaw_rad = fit.sigma_yaw_rad;
    for (std::size_t s = 0; s < 4; ++s) {
        r.edges[s].line = fit.lines[s];
        r.edge_fits[s].sigma_rho_m = fit.sigma_rho_m[s];
        r.edge_fits[s].sigma_theta_rad = fit.sigma_yaw_rad;
    }
}

// Corners (in the order of docs/frames.md "Corners"), size, and the size bounds (Assumption 5
// above, the configured minimum below).
bool HatchPipeline::OutlineFromEdges(CycleResult& r) const {
    const auto corners = CornersFromEdges(r.edges);
    if (!corners) {
        r.reason_code = NotFound::kDegenerate;
        r.reason = "the four edges do not form a hatch outline around the origin";
        return false;
    }
    r.corners = *corners;
    r.size_m = OutlineSize(r.corners);
    if (r.rectangle_fitted) {
        std::array<WallEvidence, 4> walls;
        for (std::size_t s = 0; s < 4; ++s) {
            const EdgeFit& f = r.edge_fits[s];
            walls[s] = {true, f.own_line, f.centroid_m, f.sigma_offset_m, f.sigma_own_theta_rad};
        }
        for (std::size_t i = 0; i < 4; ++i) {
            r.corner_sigma_m[i] =
                CornerSigma(walls, r.yaw_rad, r.sigma_yaw_rad, r.corners[i].a, r.corners[i].b);
        }
    }
    const bool too_large =
        r.size_m.x() > config_.max_length_x_m || r.size_m.y() > config_.max_width_y_m;
    const bool too_small =
        r.size_m.x() < config_.min_length_x_m || r.size_m.y() < config_.min_width_y_m;
    if (too_large || too_small) {
        std::ostringstream os;
        os.precision(4);
        os << "hatch size " << r.size_m.x() << " × " << r.size_m.y() << " m is "
           << (too_large ? "larger than the upper bound " : "smaller than the lower bound ")
           << (too_large ? config_.max_length_x_m : config_.min_length_x_m) << " × "
           << (too_large ? config_.max_width_y_m : config_.min_width_y_m) << " m";
        r.reason_code = NotFound::kSizeOutOfBounds;
        r.reason = os.str();
        return false;
    }
    return true;
}

// The safe outline: every edge moved inward by the stated margin plus k·σ_ρ, intersected
// again, and listed in the estimate's corner order (the same edge pair at each index).
void HatchPipeline::SafeOutline(CycleResult& r) const {
    std::array<Line, 4> lines;
    std::array<double, 4> inward{};
    for (std::size_t s = 0; s < 4; ++s) {
        EdgeFit& fit = r.edge_fits[s];
        fit.safe_offset_m = config_.safety_margin_m + config_.margin_sigma_factor * fit.sigma_rho_m;
        lines[s] = r.edges[s].line;
        inward[s] = fit.safe_offset_m;
    }
    const auto safe = ShrunkOutline(lines, inward, r.corners);
    if (!safe) {
        ++r.counters.safe_degenerate;
        return;
    }
    r.corners_safe = *safe;
    r.safe_valid = true;
}

std::optional<double> MedianWallTop(const CycleResult& r) {
    std::vector<double> tops;
    for (const EdgeFit& f : r.edge_fits) {
        if (f.top_depth_m && std::isfinite(*f.top_depth_m)) {
            tops.push_back(*f.top_depth_m);
        }
    }
    if (tops.empty()) {
        return std::nullopt;
    }
    std::sort(tops.begin(), tops.end());
    const std::size_t n = tops.size();
    return n % 2 == 1 ? tops[n / 2] : 0.5 * (tops[n / 2 - 1] + tops[n / 2]);
}

}  // namespace hatch
