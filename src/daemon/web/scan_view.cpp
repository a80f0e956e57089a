#include "scan_view.hpp"

#include "png_encode.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <vector>

namespace hatch::daemon::web {
using nlohmann::json;

namespace {

constexpr double kRadToDeg = 180.0 / 3.14159265358979323846;
constexpr uint16_t kEmpty = std::numeric_limits<uint16_t>::max();

// The smallest k for which ceil(a / k) · ceil(b / k) stays within `budget`.
uint32_t DecimationFor(uint32_t a, uint32_t b, std::size_t budget) {
    uint32_t k = 1;
    const auto cells = [&](uint32_t f) {
        return static_cast<std::size_t>((a + f - 1) / f) * ((b + f - 1) / f);
    };
    while (cells(k) > std::max<std::size_t>(budget, 1)) {
        ++k;
    }
    return k;
}

uint32_t CeilDiv(uint32_t a, uint32_t k) {
    return (a + k - 1) / k;
}

double Round(double v, double step) {
    return std::round(v / step) * step;
}

json Point(const Eigen::Vector2d& p) {
    return json::array({p.x(), p.y()});
}

const char* SideOfLine(Family family, const Line& line) {
    if (family == Family::kAlongY) {
        return SideName(line.rho_m < 0.0 ? Side::kXMin : Side::kXMax);
    }
    return SideName(line.rho_m < 0.0 ? Side::kYMin : Side::kYMax);
}

json Raster(const std::vector<uint8_t>& px, uint32_t w, uint32_t h, int bit_depth) {
    return {{"width", w}, {"height", h}, {"png", Base64(EncodeGrayPng(px, w, h, bit_depth))}};
}

// One pass over G: the top raster (shallowest cell) and both side views (counts), each at its
// own decimation.
struct Projections {
    uint32_t kt = 1, ks_x = 1, ks_y = 1;
    uint32_t top_w = 0, top_h = 0;
    std::vector<uint16_t> top;  // shallowest q, kEmpty when nothing
    uint32_t sx_w = 0, sx_h = 0, sy_w = 0, sy_h = 0;
    std::vector<uint32_t> side_x, side_y;  // row-major, rows = depth
    uint64_t occupied_pillars = 0;
};

Projections Project(const PillarBitGrid& g, std::size_t max_top, std::size_t max_side) {
    Projections p;
    const uint32_t nx = g.nx(), ny = g.ny(), nz = g.nz();
    p.kt = DecimationFor(nx, ny, max_top);
    p.ks_x = DecimationFor(nx, nz, max_side);
    p.ks_y = DecimationFor(ny, nz, max_side);
    p.top_w = CeilDiv(nx, p.kt);
    p.top_h = CeilDiv(ny, p.kt);
    p.top.assign(static_cast<std::size_t>(p.top_w) * p.top_h, kEmpty);
    p.sx_w = CeilDiv(nx, p.ks_x);
    p.sx_h = CeilDiv(nz, p.ks_x);
    p.sy_w = CeilDiv(ny, p.ks_y);
    p.sy_h = CeilDiv(nz, p.ks_y);
    p.side_x.assign(static_cast<std::size_t>(p.sx_w) * p.sx_h, 0);
    p.side_y.assign(static_cast<std::size_t>(p.sy_w) * p.sy_h, 0);
    const uint32_t wpp = g.words_per_pillar();
    for (uint32_t m = 0; m < nx; ++m) {
        for (uint32_t n = 0; n < ny; ++n) {
            const uint64_t* words = g.Pillar(g.PillarIndex(m, n));
            bool any = false;
            for (uint32_t w = 0; w < wpp; ++w) {
                uint64_t bits = words[w];
                if (bits == 0) {
                    continue;
                }
                if (!any) {
                    any = true;
                    ++p.occupied_pillars;
                    const auto q = static_cast<uint16_t>(
                        w * 64 + static_cast<uint32_t>(std::countr_zero(bits)));
                    uint16_t& t = p.top[static_cast<std::size_t>(n / p.kt) * p.top_w + m / p.kt];
                    t = std::min(t, q);
                }
                while (bits != 0) {
                    const uint32_t q = w * 64 + static_cast<uint32_t>(std::countr_zero(bits));
                    bits &= bits - 1;
                    ++p.side_x[static_cast<std::size_t>(q / p.ks_x) * p.sx_w + m / p.ks_x];
                    ++p.side_y[static_cast<std::size_t>(q / p.ks_y) * p.sy_w + n / p.ks_y];
                }
            }
        }
    }
    return p;
}

// Counts as grey levels 1..255 on a log scale (a wall face and a single grazing cell both show).
std::vector<uint8_t> CountsToGrey(const std::vector<uint32_t>& counts) {
    const uint32_t top = counts.empty() ? 0 : *std::max_element(counts.begin(), counts.end());
    std::vector<uint8_t> px(counts.size(), 0);
    const double scale = top > 0 ? 254.0 / std::log1p(static_cast<double>(top)) : 0.0;
    for (std::size_t i = 0; i < counts.size(); ++i) {
        if (counts[i] > 0) {
            const double level = 1.0 + std::round(scale * std::log1p(counts[i]));
            px[i] = static_cast<uint8_t>(std::clamp(level, 1.0, 255.0));
        }
    }
    return px;
}

json TopJson(const Projections& p, uint32_t nz, double cell_m, const Geofence& gf) {
    std::vector<uint8_t> px(p.top.size(), 0);
    const double span = std::max<double>(nz - 1, 1);
    for (std::size_t i = 0; i < p.top.size(); ++i) {
        if (p.top[i] != kEmpty) {
            px[i] = static_cast<uint8_t>(1.0 + std::round(254.0 * p.top[i] / span));
        }
    }
    json j = Raster(px, p.top_w, p.top_h, 8);
    j["decimation"] = p.kt;
    j["pixel_m"] = p.kt * cell_m;
    j["x0_m"] = gf.x_min_m;  // the left edge of column 0
    j["y0_m"] = gf.y_min_m;  // the top edge of row 0
    j["depth_of_level_1_m"] = gf.z_min_m + 0.5 * cell_m;
    j["depth_of_level_255_m"] = gf.z_min_m + (span + 0.5) * cell_m;
    j["occupied_pillars"] = p.occupied_pillars;
    return j;
}

json SideJson(const std::vector<uint32_t>& counts,
              uint32_t w,
              uint32_t h,
              uint32_t k,
              double cell_m,
              double across0_m,
              const Geofence& gf) {
    json j = Raster(CountsToGrey(counts), w, h, 8);
    j["decimation"] = k;
    j["pixel_m"] = k * cell_m;
    j["across0_m"] = across0_m;  // the left edge of column 0 (x for side_x, y for side_y)
    j["z0_m"] = gf.z_min_m;      // the top edge of row 0
    return j;
}

json ImageJson(const BitImage& img, std::size_t max_pixels) {
    const uint32_t k = DecimationFor(img.nx(), img.ny(), max_pixels);
    const uint32_t w = CeilDiv(img.nx(), k), h = CeilDiv(img.ny(), k);
    std::vector<uint8_t> px(static_cast<std::size_t>(w) * h, 0);
    uint64_t set = 0;
    for (uint32_t m = 0; m < img.nx(); ++m) {
        for (uint32_t n = 0; n < img.ny(); ++n) {
            if (img.Test(m, n)) {
                ++set;
                px[static_cast<std::size_t>(n / k) * w + m / k] = 1;
            }
        }
    }
    json j = Raster(px, w, h, 1);
    j["decimation"] = k;
    j["pixels_set"] = set;
    return j;
}

json CandidateJson(const LineCandidate& c) {
    json j = {{"side", SideOfLine(c.family, c.line)},
              {"rho_m", c.line.rho_m},
              {"theta_deg", c.line.theta_rad * kRadToDeg},
              {"votes", c.votes},
              {"length_m", Round(c.segment_length_m, 0.001)},
              {"start", Point(c.segment_start_m)},
              {"end", Point(c.segment_end_m)},
              {"accepted", c.accepted},
              {"duplicate", c.duplicate},
              {"top_mismatch", c.top_mismatch},
              {"acceptance", AcceptanceName(c.acceptance)}};
    j["top_depth_m"] = c.top_depth_m ? json(Round(*c.top_depth_m, 0.001)) : json();
    return j;
}

json CornersJson(const std::array<Corner, 4>& corners) {
    json pts = json::array(), names = json::array();
    for (const Corner& c : corners) {
        pts.push_back(Point(c.p_m));
        names.push_back(std::string(SideName(c.a)) + "/" + SideName(c.b));
    }
    return {{"points", pts}, {"edges", names}};
}

json ChosenJson(const CycleResult& r) {
    json chosen = json::object();
    for (std::size_t s = 0; s < 4; ++s) {
        const Edge& e = r.edges[s];
        if (!e.valid) {
            continue;
        }
        const EdgeFit& f = r.edge_fits[s];
        json j = {{"rho_m", e.line.rho_m},
                  {"theta_deg", e.line.theta_rad * kRadToDeg},
                  {"votes", e.votes},
                  {"length_m", Round(e.length_m, 0.001)},
                  {"hough_rho_m", f.hough_line.rho_m},
                  {"hough_theta_deg", f.hough_line.theta_rad * kRadToDeg},
                  {"own_theta_deg", f.own_line.theta_rad * kRadToDeg},
                  {"sigma_rho_m", f.sigma_rho_m},
                  {"acceptance", AcceptanceName(f.acceptance)}};
        j["top_depth_m"] = f.top_depth_m ? json(*f.top_depth_m) : json();
        // The segment that carried it: the candidate whose Hough line Eq. (7) chose.
        for (const LineCandidate& c : r.candidates) {
            if (c.accepted && c.line.rho_m == f.hough_line.rho_m &&
                c.line.theta_rad == f.hough_line.theta_rad) {
                j["start"] = Point(c.segment_start_m);
                j["end"] = Point(c.segment_end_m);
                break;
            }
        }
        chosen[SideName(static_cast<Side>(s))] = j;
    }
    return chosen;
}

json MeasuredJson(const CycleResult& r) {
    json j = {{"found", r.found}, {"reason", r.found ? json() : json(r.reason)}};
    if (r.found) {
        const json c = CornersJson(r.corners);
        j["corners_p"] = c["points"];
        j["corner_edges"] = c["edges"];
        j["size_m"] = Point(r.size_m);
        j["yaw_deg"] = r.yaw_rad * kRadToDeg;
        if (r.safe_valid) {
            j["corners_safe_p"] = CornersJson(r.corners_safe)["points"];
        }
    }
    return j;
}

json AnswerJson(const HatchResult& r) {
    json j = {{"valid", r.valid},
              {"reason", r.valid ? json() : json(r.reason)},
              {"source", ResultSourceName(r.source)},
              {"track_id", r.track_id},
              {"walls_seen", r.walls_seen}};
    if (r.has_corners) {
        const json c = CornersJson(r.corners);
        j["corners_p"] = c["points"];
        j["corner_edges"] = c["edges"];
        j["corner_sigma_m"] = r.corner_sigma_m;
        j["size_m"] = Point(r.size_m);
        j["yaw_deg"] = r.yaw_rad * kRadToDeg;
        if (r.safe_valid) {
            j["corners_safe_p"] = CornersJson(r.corners_safe)["points"];
        }
        json walls = json::object();
        for (std::size_t s = 0; s < 4; ++s) {
            const ResultWall& w = r.walls[s];
            walls[SideName(static_cast<Side>(s))] = {{"state", WallStateName(w.state)},
                                                     {"cycles_since_seen", w.cycles_since_seen},
                                                     {"rho_m", w.line.rho_m},
                                                     {"theta_deg", w.line.theta_rad * kRadToDeg},
                                                     {"sigma_m", w.sigma_m}};
        }
        j["walls"] = walls;
    }
    return j;
}

json TrackJson(const TrackedHatch& t) {
    json j = {{"valid", t.valid},           {"status", TrackStatusName(t.status)},
              {"track_id", t.track_id},     {"track_cycles", t.track_cycles},
              {"confidence", t.confidence}, {"rejected", t.rejected}};
    if (t.valid) {
        j["centre_m"] = Point(t.centre_m);
        j["size_m"] = Point(t.size_m);
        j["yaw_deg"] = t.yaw_rad * kRadToDeg;
        j["velocity_m_s"] = Point(t.velocity_m_s);
    }
    if (t.corners_valid) {
        const json c = CornersJson(t.corners);
        j["corners_p"] = c["points"];
        j["corner_edges"] = c["edges"];
    }
    return j;
}

json BuildView(const ScanViewInput& in,
               std::size_t max_top,
               std::size_t max_side,
               std::size_t max_image,
               bool rasters) {
    const HatchPipeline& pl = *in.pipeline;
    const CycleResult& r = *in.measurement;
    const PipelineConfig& cfg = pl.config();
    const Geofence& gf = cfg.geofence;
    const PillarBitGrid& g = pl.occupancy();
    json v = {{"type", "view"}, {"seq", in.seq}, {"scan_end", in.scan_end_unix_s}};
    v["frame"] = {{"cell_m", cfg.cell_size_m}, {"nx", g.nx()}, {"ny", g.ny()}, {"nz", g.nz()}};
    v["geofence"] = {{"x_min_m", gf.x_min_m}, {"x_max_m", gf.x_max_m}, {"y_min_m", gf.y_min_m},
                     {"y_max_m", gf.y_max_m}, {"z_min_m", gf.z_min_m}, {"z_max_m", gf.z_max_m}};
    if (rasters) {
        const Projections p = Project(g, max_top, max_side);
        v["top"] = TopJson(p, g.nz(), cfg.cell_size_m, gf);
        v["side_x"] = SideJson(p.side_x, p.sx_w, p.sx_h, p.ks_x, cfg.cell_size_m, gf.x_min_m, gf);
        v["side_y"] = SideJson(p.side_y, p.sy_w, p.sy_h, p.ks_y, cfg.cell_size_m, gf.y_min_m, gf);
        // The images the walls were traced in (the shallow pair when the deep one had no hatch).
        v["pmx"] = ImageJson(pl.image_x(r.wall_tier), max_image);
        v["pmy"] = ImageJson(pl.image_y(r.wall_tier), max_image);
        v["wall_tier"] = WallTierName(r.wall_tier);
    } else {
        v["truncated"] = true;  // over the byte budget even at the coarsest rasters
    }
    json candidates = json::array();
    for (const LineCandidate& c : r.candidates) {
        candidates.push_back(CandidateJson(c));
    }
    v["candidates"] = candidates;
    v["chosen"] = ChosenJson(r);
    v["measured"] = MeasuredJson(r);
    v["answer"] = in.result ? AnswerJson(*in.result) : json();
    v["track"] = in.tracked ? TrackJson(*in.tracked) : json();
    json tops = json::object();
    for (std::size_t s = 0; s < 4; ++s) {
        const std::optional<double>& t = r.edge_fits[s].top_depth_m;
        if (r.edges[s].valid && t) {
            tops[SideName(static_cast<Side>(s))] = *t;
        }
    }
    v["depth_band"] = {{"z_min_m", gf.z_min_m},
                       {"z_max_m", gf.z_max_m},
                       {"wall_depth_m", cfg.wall_depth_m},
                       {"wall_tops_m", tops}};
    v["counters"] = {{"points_offered", r.counters.points_offered},
                     {"points_outside", r.counters.points_outside},
                     {"voxels_set", r.counters.voxels_set},
                     {"pixels_x", r.counters.pixels_x},
                     {"pixels_y", r.counters.pixels_y}};
    return v;
}

}  // namespace

void ScanViewConfig::Validate() const {
    if (max_top_pixels < 100 || max_side_pixels < 100 || max_image_pixels < 100) {
        throw std::invalid_argument("http.view: raster budgets must be >= 100 pixels");
    }
    if (max_bytes < 16 * 1024) {
        throw std::invalid_argument("http.view.max_bytes: must be >= 16384");
    }
}

json MakeScanView(const ScanViewInput& in, const ScanViewConfig& config) {
    if (in.pipeline == nullptr || in.measurement == nullptr) {
        return {{"type", "view"}, {"seq", in.seq}, {"empty", true}};
    }
    // Coarser rasters until the whole update fits its budget; the lines and answers are small
    // and always go whole.
    std::size_t top = config.max_top_pixels, side = config.max_side_pixels,
                image = config.max_image_pixels;
    for (int attempt = 0; attempt < 6; ++attempt) {
        json v = BuildView(in, top, side, image, true);
        if (v.dump().size() <= config.max_bytes) {
            return v;
        }
        top /= 4;
        side /= 4;
        image /= 4;
    }
    return BuildView(in, top, side, image, false);
}

}  // namespace hatch::daemon::web
