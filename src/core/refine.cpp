#include "hatch/refine.hpp"

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <stdexcept>

namespace hatch {

void RefineConfig::Validate() const {
    if (band_half_width_cells < 1 || band_half_width_cells > kRefineMaxBand) {
        throw std::invalid_argument("hatch.refine_band_cells: must be in [1, 16]");
    }
    if (!(min_face_fraction > 0.0 && min_face_fraction <= 1.0)) {
        throw std::invalid_argument("hatch.refine.min_face_fraction: must be in (0, 1]");
    }
    if (!(outlier_sigma > 0.0) || !std::isfinite(outlier_sigma)) {
        throw std::invalid_argument("hatch.refine.outlier_sigma: must be > 0");
    }
    if (min_steps < 3) {
        throw std::invalid_argument("hatch.refine.min_steps: must be >= 3");
    }
}

EdgeRefiner::EdgeRefiner(const RefineConfig& config, uint32_t max_steps) : config_(config) {
    config_.Validate();
    // At most the chosen face plus one connected cell on each side per step (Refine, pass 2).
    // resize, not reserve: the pages are touched here, not in the first cycle's Finish() (the
    // first-cycle T2 outliers).
    pixels_.resize(static_cast<std::size_t>(max_steps) *
                   static_cast<std::size_t>(2 * config_.band_half_width_cells + 1));
    pixels_.clear();
    steps_.resize(max_steps);
}

Line OffsetLine(const Line& line, double distance_m, int inward) {
    return {line.rho_m + (inward >= 0 ? distance_m : -distance_m), line.theta_rad};
}

// The chosen line and the part of the image the refinement reads (step 1).
struct EdgeRefiner::Walk {
    double c = 0.0;  // cell size
    int band = 0;
    bool along_x = false;
    uint32_t across = 0, steps = 0;
    double walk_origin = 0.0, across_origin = 0.0;
    // The chosen line as across = a0 + a1·walk (Eq. (2) solved for the across coordinate).
    double a0 = 0.0, a1 = 0.0;
    uint32_t i0 = 0, i1 = 0;  // the walk steps read
};

// The face chosen in the band (step 3), as bits of the per-step masks.
struct EdgeRefiner::FaceBand {
    int lo = 0, hi = -1;
};

// Sums for an ordinary least-squares fit of d = α + β·(w − w̄). The lines are within δ < 45° of
// the walk axis, and the error is in the across coordinate (the pixel grid), so regressing
// across on walk is the right model; total least squares would only differ at large slopes.
struct EdgeRefiner::LsqFit {
    double n = 0, sw = 0, sd = 0, sww = 0, swd = 0, sdd = 0;  // weighted sums
    double pixels = 0;                                        // unweighted count
    void Add(double w, double d, double weight) {
        n += weight;
        sw += weight * w;
        sd += weight * d;
        sww += weight * w * w;
        swd += weight * w * d;
        sdd += weight * d * d;
        pixels += 1;
    }
    double MeanW() const { return sw / n; }
    double Sxx() const { return sww - sw * sw / n; }
    double Alpha() const { return sd / n; }  // at w̄
    double Beta() const { return (swd - sw * sd / n) / Sxx(); }
    double Residual(double w, double d) const { return d - Alpha() - Beta() * (w - MeanW()); }
    // Residual variance per pixel (weighted), with two fitted parameters.
    double S2() const {
        const double syy = sdd - sd * sd / n;
        const double sxy = swd - sw * sd / n;
        return std::max(0.0, (syy - sxy * sxy / Sxx()) / n * pixels / std::max(1.0, pixels - 2));
    }
};

RefinedLine EdgeRefiner::Refine(const BitImage& across_major,
                                const ImageFrame& frame,
                                Family family,
                                const LineCandidate& chosen,
                                int inward,
                                const PillarBitGrid* occupancy) {
    RefinedLine out;
    out.line = chosen.line;
    pixels_.clear();
    Walk walk;
    if (!PrepareWalk(across_major, frame, family, chosen, walk, out)) {
        return out;
    }
    std::array<uint32_t, 2 * kRefineMaxBand + 1> profile{};
    const uint32_t steps_with_pixels = ReadBand(across_major, walk, profile);
    if (steps_with_pixels < static_cast<uint32_t>(config_.min_steps)) {
        return out;
    }
    FaceBand face;
    if (!ChooseFace(profile, steps_with_pixels, walk.band, config_.min_face_fraction, inward, face,
                    out)) {
        return out;
    }
    LsqFit fit;
    CollectFacePixels(walk, face, occupancy, fit);
    if (fit.pixels < 3 || !(fit.Sxx() > 0.0)) {
        out.status = RefineStatus::kDegenerate;
        return out;
    }
    (void)FitWithoutOutliers(walk, fit, out);
    return out;
}

// Step 1: the chosen line across the image and the supporting segment's walk steps
// (TraceLine's pixel centres), less `band` steps at each end: there the perpendicular wall's
// pixels cross the band.
bool EdgeRefiner::PrepareWalk(const BitImage& across_major,
                              const ImageFrame& frame,
                              Family family,
                              const LineCandidate& chosen,
                              Walk& walk,
                              RefinedLine& out) {
    walk.c = frame.cell_m;
    walk.band = config_.band_half_width_cells;
    walk.along_x = family == Family::kAlongX;
    walk.across = across_major.nx();
    walk.steps = across_major.ny();
    const double c = walk.c;
    if (walk.steps == 0 || walk.across == 0 || !(c > 0.0)) {
        return false;
    }
    const double cos_t = std::cos(chosen.line.theta_rad);
    const double sin_t = std::sin(chosen.line.theta_rad);
    const double denom = walk.along_x ? sin_t : cos_t;  // ≥ cos δ > 0.7 inside the Hough window
    const double along_coef = walk.along_x ? cos_t : sin_t;
    if (!(denom > 0.5)) {
        out.status = RefineStatus::kDegenerate;
        return false;
    }
    walk.walk_origin = walk.along_x ? frame.origin_x_m : frame.origin_y_m;
    walk.across_origin = walk.along_x ? frame.origin_y_m : frame.origin_x_m;
    walk.a0 = chosen.line.rho_m / denom;
    walk.a1 = -along_coef / denom;
    auto step_of = [&](const Eigen::Vector2d& p) {
        const double w = walk.along_x ? p.x() : p.y();
        return std::floor((w - walk.walk_origin) / c);
    };
    double s0 = std::min(step_of(chosen.segment_start_m), step_of(chosen.segment_end_m));
    double s1 = std::max(step_of(chosen.segment_start_m), step_of(chosen.segment_end_m));
    if (!std::isfinite(s0) || !std::isfinite(s1)) {
        return false;
    }
    s0 = std::max(0.0, s0);
    s1 = std::min(static_cast<double>(walk.steps) - 1.0, s1);
    if (s1 - s0 > 4.0 * walk.band) {
        s0 += walk.band;
        s1 -= walk.band;
    }
    if (s1 < s0) {
        return false;
    }
    walk.i0 = static_cast<uint32_t>(s0);
    walk.i1 = static_cast<uint32_t>(s1);
    if (static_cast<std::size_t>(walk.i1 - walk.i0) + 1U > steps_.size()) {
        steps_.resize(static_cast<std::size_t>(walk.i1 - walk.i0) + 1U);  // a longer image
    }
    return true;
}

// Step 2 (pass 1): the band's pixels per step as a mask (bit o + band ↔ across-offset o from the
// pixel nearest the line), and how many steps have a pixel at each offset. The image rows the
// band crosses are read 64 walk steps at a time (BitImage::Bits), and the masks are kept for
// pass 2, so every pixel of the band is read from memory once. Returns the steps with a pixel.
uint32_t EdgeRefiner::ReadBand(const BitImage& across_major,
                               const Walk& walk,
                               std::array<uint32_t, 2 * kRefineMaxBand + 1>& profile) {
    const double c = walk.c;
    const int band = walk.band;
    const uint32_t steps = walk.steps;
    uint32_t steps_with_pixels = 0;
    auto centre_of = [&](uint32_t i) {
        const double w = walk.walk_origin + (i + 0.5) * c;
        const double af = (walk.a0 + walk.a1 * w - walk.across_origin) / c - 0.5;  // centres at k
        return std::make_pair(w, af);
    };
    // Rows one block of 64 steps can touch: the line moves < 1 cell per step (δ < 45°).
    constexpr std::size_t kMaxRows = 64 + 2 * kRefineMaxBand + 2;
    std::array<uint64_t, kMaxRows> rows{};
    const auto across_i = static_cast<int64_t>(walk.across);
    for (uint32_t b0 = walk.i0; b0 <= walk.i1; b0 += 64U) {
        const uint32_t len = std::min<uint32_t>(64U, walk.i1 - b0 + 1U);
        int64_t k_lo = INT64_MAX, k_hi = INT64_MIN;
        for (uint32_t j = 0; j < len; ++j) {
            const uint32_t i = b0 + j;
            const auto [w, af] = centre_of(i);
            StepBand& sb = steps_[i - walk.i0];
            sb = {w, af, 0, 0, false};
            if (!(std::abs(af) < 1e9)) {
                continue;  // the band lies far outside the image (and the cast below is defined)
            }
            sb.kc = static_cast<int64_t>(std::floor(af + 0.5));
            sb.valid = true;
            k_lo = std::min(k_lo, sb.kc);
            k_hi = std::max(k_hi, sb.kc);
        }
        if (k_lo > k_hi) {
            continue;
        }
        const int64_t r0 = std::max<int64_t>(0, k_lo - band);
        const int64_t r1 = std::min<int64_t>(across_i - 1, k_hi + band);
        const bool by_words = r1 - r0 + 1 <= static_cast<int64_t>(kMaxRows);
        if (by_words) {
            for (int64_t k = r0; k <= r1; ++k) {
                rows[static_cast<std::size_t>(k - r0)] =
                    across_major.Bits(static_cast<std::size_t>(k) * steps + b0, len);
            }
        }
        for (uint32_t j = 0; j < len; ++j) {
            StepBand& sb = steps_[b0 + j - walk.i0];
            if (!sb.valid) {
                continue;
            }
            uint64_t mask = 0;
            for (int o = -band; o <= band; ++o) {
                const int64_t k = sb.kc + o;
                if (k < r0 || k > r1) {
                    continue;
                }
                const bool set =
                    by_words ? ((rows[static_cast<std::size_t>(k - r0)] >> j) & 1U) != 0
                             : across_major.Test(static_cast<std::size_t>(k) * steps + b0 + j);
                mask |= static_cast<uint64_t>(set) << static_cast<unsigned>(o + band);
            }
            sb.mask = mask;
            if (mask == 0) {
                continue;
            }
            ++steps_with_pixels;
            for (uint64_t m = mask; m != 0; m &= m - 1U) {
                ++profile[static_cast<std::size_t>(std::countr_zero(m))];
            }
        }
    }
    return steps_with_pixels;
}

// Step 3: faces are runs of offsets each supported on ≥ min_face_fraction of the steps. Keep the
// one nearest the interior (largest offsets when inward = +1: across grows with ρ since
// denom > 0): the edge is the inner top edge of the coaming (docs/frames.md "Edges").
bool EdgeRefiner::ChooseFace(const std::array<uint32_t, 2 * kRefineMaxBand + 1>& profile,
                             uint32_t steps_with_pixels,
                             int band,
                             double min_face_fraction,
                             int inward,
                             FaceBand& face,
                             RefinedLine& out) {
    const double need = min_face_fraction * steps_with_pixels;
    for (int b = 0; b <= 2 * band;) {
        if (static_cast<double>(profile[static_cast<std::size_t>(b)]) < need) {
            ++b;
            continue;
        }
        int e = b;
        while (e + 1 <= 2 * band &&
               static_cast<double>(profile[static_cast<std::size_t>(e + 1)]) >= need) {
            ++e;
        }
        ++out.faces;
        if (face.hi < 0 || inward > 0) {
            face.lo = b;  // inward > 0: the later (larger) run wins; otherwise the first one
            face.hi = e;
        }
        b = e + 1;
    }
    if (face.hi < 0) {
        out.status = RefineStatus::kNoFace;
        return false;
    }
    out.face_offset_lo = face.lo - band;
    out.face_offset_hi = face.hi - band;
    return true;
}

// Step 4 (pass 2): per step, the pixels on the face's offsets, and one more on each side when it
// continues the same run of set pixels (the noise spreads a face over the cells it touches).
// `occupancy` (G, unblurred) weights each pixel by the occupied cells of its pillar.
void EdgeRefiner::CollectFacePixels(const Walk& walk,
                                    const FaceBand& face,
                                    const PillarBitGrid* occupancy,
                                    LsqFit& fit) {
    const double c = walk.c;
    const int band = walk.band;
    const bool along_x = walk.along_x;
    // Pixel (across k, walk i) is G's pillar (m, n) = (i, k) along x, (k, i) along y.
    const bool weighted = occupancy != nullptr &&
                          occupancy->nx() == (along_x ? walk.steps : walk.across) &&
                          occupancy->ny() == (along_x ? walk.across : walk.steps);
    auto pillar_of = [&](int64_t k, uint32_t i) {
        const auto kk = static_cast<uint32_t>(k);
        return along_x ? occupancy->PillarIndex(i, kk) : occupancy->PillarIndex(kk, i);
    };
    auto weight_of = [&](int64_t k, uint32_t i) {
        return weighted ? static_cast<double>(occupancy->CellsSet(pillar_of(k, i))) : 1.0;
    };
    const auto face_mask =
        static_cast<uint64_t>(((uint64_t{1} << (face.hi - face.lo + 1)) - 1U) << face.lo);
    const uint64_t lo_bit = uint64_t{1} << face.lo;
    const uint64_t hi_bit = uint64_t{1} << face.hi;
    // The step's pixels on the face, and its neighbours that continue the face's run.
    auto take_of = [&](const StepBand& sb) {
        const uint64_t mask = sb.mask;
        uint64_t take = sb.valid ? mask & face_mask : 0U;
        if ((take & lo_bit) != 0 && face.lo > 0) {
            take |= mask & (lo_bit >> 1U);
        }
        if ((take & hi_bit) != 0 && face.hi < 2 * band) {
            take |= mask & (hi_bit << 1U);
        }
        return take;
    };
    // G's pillars are cache misses at scan end: those a step several steps ahead will weigh are
    // asked for while this one is summed, so their latencies overlap.
    constexpr uint32_t kAhead = 8;
    auto prefetch = [&](uint32_t i) {
        const StepBand& sb = steps_[i - walk.i0];
        const uint64_t take = take_of(sb);
        if (!weighted || (take & (take - 1U)) == 0) {  // none, or a lone pixel
            return;
        }
        for (uint64_t m = take; m != 0; m &= m - 1U) {
            occupancy->Prefetch(pillar_of(sb.kc + std::countr_zero(m) - band, i));
        }
    };
    for (uint32_t i = walk.i0; i <= walk.i1 && i < walk.i0 + kAhead; ++i) {
        prefetch(i);
    }
    for (uint32_t i = walk.i0; i <= walk.i1; ++i) {
        if (i + kAhead <= walk.i1) {
            prefetch(i + kAhead);
        }
        const StepBand& sb = steps_[i - walk.i0];
        const uint64_t take = take_of(sb);
        if (take == 0) {
            continue;
        }
        const double w = sb.walk_m, af = sb.af;
        const int64_t kc = sb.kc;
        // Each step weighs one in the fit (the steps, not the pixels, are the observations);
        // a step spread over several pixels shares that weight by their pillars' occupancy.
        // A lone pixel needs no weight, which saves most of the reads of G.
        // Only the entries of take's bits are written and read: the array is not cleared (a
        // 264-byte fill per step was a quarter of this loop).
        std::array<double, 2 * kRefineMaxBand + 1> weight;
        double total = 0.0;
        // Not std::has_single_bit: without POPCNT in the baseline that is a library call.
        const bool lone = (take & (take - 1U)) == 0;
        for (uint64_t m = take; m != 0; m &= m - 1U) {
            const auto b = static_cast<std::size_t>(std::countr_zero(m));
            weight[b] = lone ? 1.0 : weight_of(kc + static_cast<int>(b) - band, i);
            total += weight[b];
        }
        if (!(total > 0.0)) {
            continue;  // set through B's blur along the walk only: no point of its own
        }
        for (uint64_t m = take; m != 0; m &= m - 1U) {
            const auto b = static_cast<std::size_t>(std::countr_zero(m));
            if (!(weight[b] > 0.0)) {
                continue;
            }
            // Across distance of the pixel centre from the chosen line at this step.
            const double d = (static_cast<double>(kc + static_cast<int>(b) - band) - af) * c;
            pixels_.push_back({w, d, weight[b] / total, i});
            fit.Add(w, d, weight[b] / total);
        }
    }
}

// Step 5: a robust second pass (pixels farther than max(outlier_sigma · s, one cell) from the
// first fit are dropped: a stray blob joined to the face), the refined line in Eq. (2) form, and
// its uncertainty.
bool EdgeRefiner::FitWithoutOutliers(const Walk& walk, const LsqFit& fit, RefinedLine& out) {
    const double c = walk.c;
    const double limit = std::max(config_.outlier_sigma * std::sqrt(fit.S2()), c);
    LsqFit fit2;
    uint32_t used_steps = 0, single_steps = 0;
    uint32_t last_step = 0, last_step_pixels = 0;
    bool any = false;
    double w_lo = 0, w_hi = 0;
    for (const Pixel& p : pixels_) {
        if (std::abs(fit.Residual(p.walk_m, p.across_m)) > limit) {
            continue;
        }
        fit2.Add(p.walk_m, p.across_m, p.weight);
        if (!any || p.step != last_step) {
            single_steps += (any && last_step_pixels == 1) ? 1U : 0U;
            ++used_steps;
            last_step = p.step;
            last_step_pixels = 0;
        }
        ++last_step_pixels;
        w_lo = any ? std::min(w_lo, p.walk_m) : p.walk_m;
        w_hi = any ? std::max(w_hi, p.walk_m) : p.walk_m;
        any = true;
    }
    single_steps += (any && last_step_pixels == 1) ? 1U : 0U;
    if (used_steps < static_cast<uint32_t>(config_.min_steps) || !(fit2.Sxx() > 0.0)) {
        out.status = RefineStatus::kDegenerate;
        return false;
    }

    // The refined line: across = a0 + α − β·w̄ + (a1 + β)·walk, back to Eq. (2) form.
    const double alpha = fit2.Alpha(), beta = fit2.Beta(), wbar = fit2.MeanW();
    const double slope = walk.a1 + beta;
    const double intercept = walk.a0 + alpha - beta * wbar;
    const double norm = std::sqrt(1.0 + slope * slope);
    if (!std::isfinite(intercept) || !(std::abs(slope) < 1.0)) {
        out.status = RefineStatus::kDegenerate;
        return false;
    }
    // along_x: −slope·x + y = intercept; along_y: x − slope·y = intercept.
    out.line.theta_rad = walk.along_x ? std::atan2(1.0, -slope) : std::atan2(-slope, 1.0);
    out.line.rho_m = intercept / norm;

    // Uncertainty. The pixels of one step are not independent observations, so the residual
    // variance is spread over the steps, not the pixels. And the pixels sit on a grid: where a
    // step's evidence is one pixel, its position inside that cell is unknown (±c/2) and a wall
    // parallel to the grid puts the same error on every step, which no residual shows. So a
    // floor of c²/12 is added for the share of single-pixel steps, divided among the K column
    // crossings along the fitted line (each crossing samples another phase of the grid). Where
    // a face spreads over two or more cells the occupancy weights place it inside the cell.
    const double s2 = fit2.S2();
    const double n_steps = used_steps;
    const double length = w_hi - w_lo;
    const double var_alpha = s2 / n_steps;
    const double var_beta = s2 / (fit2.Sxx() / fit2.n * n_steps);
    const double crossings = std::abs(slope) * length / c;
    const double single_share = static_cast<double>(single_steps) / n_steps;
    const double var_q = c * c / 12.0 * single_share / (1.0 + crossings);
    const double var_c = var_alpha + wbar * wbar * var_beta + var_q;
    out.sigma_rho_m = std::sqrt(var_c) / norm;
    const double var_slope = var_beta + (length > 0 ? 8.0 * var_q / (length * length) : 0.0);
    out.sigma_theta_rad = std::sqrt(var_slope) / (norm * norm);
    // At the centroid (walk w̄) the intercept's error is α's alone (and the grid's).
    const double across_bar = intercept + slope * wbar;
    out.centroid_m =
        walk.along_x ? Eigen::Vector2d(wbar, across_bar) : Eigen::Vector2d(across_bar, wbar);
    out.sigma_offset_m = std::sqrt(var_alpha + var_q) / norm;
    out.length_m = length * norm;
    out.pixels = static_cast<uint32_t>(fit2.pixels);
    out.steps = used_steps;
    out.status = RefineStatus::kOk;
    return true;
}

}  // namespace hatch
