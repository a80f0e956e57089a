#include "debug_images.hpp"

#include <png.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <memory>
#include <stdexcept>

namespace hatch::daemon {

namespace {

using Rgb = std::array<uint8_t, 3>;

struct Canvas {
    uint32_t w = 0, h = 0;
    std::vector<uint8_t> rgb;  // row-major, top row first
    Canvas(uint32_t width, uint32_t height, Rgb fill) : w(width), h(height), rgb(3ULL * w * h) {
        for (std::size_t i = 0; i < rgb.size(); i += 3) {
            std::copy(fill.begin(), fill.end(), rgb.begin() + static_cast<std::ptrdiff_t>(i));
        }
    }
    void Put(int64_t x, int64_t y, Rgb c) {
        if (x < 0 || y < 0 || x >= static_cast<int64_t>(w) || y >= static_cast<int64_t>(h)) {
            return;
        }
        const std::size_t i = 3 * (static_cast<std::size_t>(y) * w + static_cast<std::size_t>(x));
        std::copy(c.begin(), c.end(), rgb.begin() + static_cast<std::ptrdiff_t>(i));
    }
};

void WritePng(const std::filesystem::path& path, const Canvas& c) {
    std::unique_ptr<FILE, int (*)(FILE*)> f(std::fopen(path.c_str(), "wb"), &std::fclose);
    if (!f) {
        throw std::runtime_error("cannot write '" + path.string() + "'");
    }
    png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
    png_infop info = png ? png_create_info_struct(png) : nullptr;
    if (png == nullptr || info == nullptr) {
        png_destroy_write_struct(&png, &info);
        throw std::runtime_error("libpng: cannot start '" + path.string() + "'");
    }
    // libpng reports errors by longjmp; nothing here owns resources across it but png/info.
    if (setjmp(png_jmpbuf(png))) {
        png_destroy_write_struct(&png, &info);
        throw std::runtime_error("libpng: error while writing '" + path.string() + "'");
    }
    png_init_io(png, f.get());
    png_set_IHDR(png, info, c.w, c.h, 8, PNG_COLOR_TYPE_RGB, PNG_INTERLACE_NONE,
                 PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
    png_write_info(png, info);
    for (uint32_t y = 0; y < c.h; ++y) {
        png_write_row(png, const_cast<png_bytep>(&c.rgb[3ULL * y * c.w]));
    }
    png_write_end(png, nullptr);
    png_destroy_write_struct(&png, &info);
}

// PM^x or PM^y with x to the right and y up, one pixel per cell, lines and origin drawn over.
Canvas DrawImage(const BitImage& img,
                 const ImageFrame& frame,
                 const CycleResult& r,
                 Family family) {
    Canvas c(img.nx(), img.ny(), {255, 255, 255});
    const auto row = [&](int64_t n) { return static_cast<int64_t>(img.ny()) - 1 - n; };
    for (uint32_t m = 0; m < img.nx(); ++m) {
        for (uint32_t n = 0; n < img.ny(); ++n) {
            if (img.Test(m, n)) {
                c.Put(m, row(n), {0, 0, 0});
            }
        }
    }
    auto to_px = [&](const Eigen::Vector2d& p) {
        return Eigen::Vector2d((p.x() - frame.origin_x_m) / frame.cell_m - 0.5,
                               (p.y() - frame.origin_y_m) / frame.cell_m - 0.5);
    };
    auto segment = [&](const Eigen::Vector2d& a, const Eigen::Vector2d& b, Rgb col) {
        const Eigen::Vector2d pa = to_px(a), pb = to_px(b);
        const int steps = static_cast<int>(std::ceil((pb - pa).norm())) + 1;
        for (int i = 0; i <= steps; ++i) {
            const Eigen::Vector2d p = pa + (pb - pa) * (static_cast<double>(i) / steps);
            c.Put(std::llround(p.x()), row(std::llround(p.y())), col);
        }
    };
    for (const LineCandidate& k : r.candidates) {
        if (k.family == family && k.segment_hits > 0) {
            segment(k.segment_start_m, k.segment_end_m,
                    k.accepted ? Rgb{0, 170, 0} : Rgb{220, 0, 0});
        }
    }
    const bool along_x = family == Family::kAlongX;
    for (Side s :
         along_x ? std::array{Side::kYMin, Side::kYMax} : std::array{Side::kXMin, Side::kXMax}) {
        const Edge& e = r.edges[static_cast<std::size_t>(s)];
        // The candidate the edge was chosen from has the Eq. (7) line: Edge::line once the
        // refinement and the rectangle fit have moved it (edge_method refined, the default) is
        // on no candidate, so the line to look for is then the one kept in edge_fits.
        const EdgeFit& fit = r.edge_fits[static_cast<std::size_t>(s)];
        const Line& chosen = fit.status == RefineStatus::kNotRun ? e.line : fit.hough_line;
        for (const LineCandidate& k : r.candidates) {
            if (e.valid && k.family == family && k.line.rho_m == chosen.rho_m &&
                k.line.theta_rad == chosen.theta_rad) {
                segment(k.segment_start_m, k.segment_end_m, {0, 60, 255});
            }
        }
    }
    const Eigen::Vector2d o = to_px({0.0, 0.0});  // the P origin (the PT) as a cross
    for (int d = -6; d <= 6; ++d) {
        c.Put(std::llround(o.x()) + d, row(std::llround(o.y())), {255, 0, 255});
        c.Put(std::llround(o.x()), row(std::llround(o.y())) + d, {255, 0, 255});
    }
    return c;
}

// Votes per (θ bin, ρ bin), θ down the rows, ρ along the columns, on a dark-to-hot scale.
Canvas DrawHough(const HoughAccumulator& h) {
    Canvas c(h.rho_bins(), h.theta_bins(), {0, 0, 0});
    uint32_t max_votes = 1;
    for (uint32_t k = 0; k < h.theta_bins(); ++k) {
        for (uint32_t r = 0; r < h.rho_bins(); ++r) {
            max_votes = std::max(max_votes, h.Votes(k, r));
        }
    }
    for (uint32_t k = 0; k < h.theta_bins(); ++k) {
        for (uint32_t r = 0; r < h.rho_bins(); ++r) {
            const double v = std::sqrt(static_cast<double>(h.Votes(k, r)) / max_votes);
            const auto a = static_cast<uint8_t>(std::lround(255.0 * std::min(1.0, 3.0 * v)));
            const auto b =
                static_cast<uint8_t>(std::lround(255.0 * std::clamp(3.0 * v - 1.0, 0.0, 1.0)));
            const auto d =
                static_cast<uint8_t>(std::lround(255.0 * std::clamp(3.0 * v - 2.0, 0.0, 1.0)));
            c.Put(r, k, {a, b, d});
        }
    }
    return c;
}

// Occupied voxel centres of G (the paper's Eq. (5)) as a binary little-endian PLY.
void WritePly(const std::filesystem::path& path, const HatchPipeline& p) {
    const PillarBitGrid& g = p.occupancy();
    const Geofence& fence = p.config().geofence;
    const double c = p.config().cell_size_m;
    std::vector<float> xyz;
    for (uint32_t m = 0; m < g.nx(); ++m) {
        for (uint32_t n = 0; n < g.ny(); ++n) {
            const uint64_t* words = g.Pillar(g.PillarIndex(m, n));
            for (uint32_t q = 0; q < g.nz(); ++q) {
                if ((words[q >> 6] >> (q & 63U)) & 1U) {
                    xyz.push_back(static_cast<float>(fence.x_min_m + (m + 0.5) * c));
                    xyz.push_back(static_cast<float>(fence.y_min_m + (n + 0.5) * c));
                    xyz.push_back(static_cast<float>(fence.z_min_m + (q + 0.5) * c));
                }
            }
        }
    }
    std::ofstream out(path, std::ios::binary);
    out << "ply\nformat binary_little_endian 1.0\ncomment hatchd voxel cloud of G, P frame, "
           "z down\nelement vertex "
        << xyz.size() / 3 << "\nproperty float x\nproperty float y\nproperty float z\nend_header\n";
    out.write(reinterpret_cast<const char*>(xyz.data()),
              static_cast<std::streamsize>(xyz.size() * sizeof(float)));
    if (!out) {
        throw std::runtime_error("cannot write '" + path.string() + "'");
    }
}

}  // namespace

std::vector<std::filesystem::path> WriteDebugImages(const HatchPipeline& pipeline,
                                                    const CycleResult& result,
                                                    const std::filesystem::path& dir,
                                                    const std::string& prefix) {
    std::filesystem::create_directories(dir);
    std::vector<std::filesystem::path> files;
    const ImageFrame frame = pipeline.image_frame();
    const auto file = [&](const char* suffix) {
        files.push_back(dir / (prefix + suffix));
        return files.back();
    };
    // The images the walls were traced in (the shallow pair when the deep one had no hatch).
    const WallTier t = result.wall_tier;
    WritePng(file("_pmx.png"), DrawImage(pipeline.image_x(t), frame, result, Family::kAlongX));
    WritePng(file("_pmy.png"), DrawImage(pipeline.image_y(t), frame, result, Family::kAlongY));
    WritePng(file("_hough_x.png"), DrawHough(pipeline.hough_x(t)));
    WritePng(file("_hough_y.png"), DrawHough(pipeline.hough_y(t)));
    WritePly(file("_g.ply"), pipeline);
    return files;
}

}  // namespace hatch::daemon
