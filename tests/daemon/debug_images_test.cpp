// The debug images of one cycle, decoded back with libpng and read pixel by pixel: PM^x and
// PM^y one pixel per cell with y up, the candidate lines and the chosen edges in their colours,
// the P origin's cross, the Hough heat maps against the accumulators' votes, the voxel cloud of
// G as a PLY, the file names, and the errors for a place that cannot be written. The pipeline
// is fed voxel centres of a small grid whose cells are known, so every expected pixel follows
// from the cells set here.
#include "debug_images.hpp"

#include "hatch/pipeline.hpp"

#include "../core/synthetic_hatch.hpp"
#include "test_dir.hpp"

#include <gtest/gtest.h>
#include <png.h>

#include <unistd.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <set>
#include <stdexcept>
#include <string>
#include <tuple>
#include <vector>

namespace hatch::daemon {
namespace {

namespace fs = std::filesystem;
using Rgb = std::array<uint8_t, 3>;

// The colours of the drawing: cells black on white, accepted lines green, rejected red, the
// chosen edges blue (debug_images.hpp), the P origin magenta; the values are debug_images.cpp's.
constexpr Rgb kWhite{255, 255, 255}, kBlack{0, 0, 0}, kGreen{0, 170, 0}, kRed{220, 0, 0},
    kBlue{0, 60, 255}, kMagenta{255, 0, 255};

// A folder of the test's own (test_dir.hpp).
struct TestDir : ::hatch::test::TestDir {
    TestDir() : ::hatch::test::TestDir("hatchd_debug_images_") {}
};

struct Image {
    uint32_t w = 0, h = 0;
    std::vector<uint8_t> rgb;  // top row first
    Rgb At(uint32_t x, uint32_t y) const {
        const std::size_t i = 3 * (static_cast<std::size_t>(y) * w + x);
        return {rgb[i], rgb[i + 1], rgb[i + 2]};
    }
};

// Decodes a PNG; fails the test unless it is 8-bit RGB without alpha, as written.
Image ReadPng(const fs::path& path) {
    Image img;
    png_image png{};
    png.version = PNG_IMAGE_VERSION;
    if (!png_image_begin_read_from_file(&png, path.c_str())) {
        ADD_FAILURE() << path << ": " << png.message;
        return img;
    }
    EXPECT_TRUE(png.format & PNG_FORMAT_FLAG_COLOR) << path;
    EXPECT_FALSE(png.format & PNG_FORMAT_FLAG_ALPHA) << path;
    EXPECT_FALSE(png.format & PNG_FORMAT_FLAG_LINEAR) << path;  // 8 bits a channel
    png.format = PNG_FORMAT_RGB;
    img.w = png.width;
    img.h = png.height;
    img.rgb.resize(PNG_IMAGE_SIZE(png));
    if (!png_image_finish_read(&png, nullptr, img.rgb.data(), 0, nullptr)) {
        ADD_FAILURE() << path << ": " << png.message;
    }
    png_image_free(&png);
    return img;
}

std::string Show(Rgb c) {
    return "(" + std::to_string(c[0]) + "," + std::to_string(c[1]) + "," + std::to_string(c[2]) +
           ")";
}

// Every pixel as expected; the first few differences are named.
void ExpectImage(const Image& got, const Image& want, const std::string& what) {
    ASSERT_EQ(got.w, want.w) << what;
    ASSERT_EQ(got.h, want.h) << what;
    int reported = 0;
    for (uint32_t y = 0; y < want.h; ++y) {
        for (uint32_t x = 0; x < want.w; ++x) {
            if (got.At(x, y) != want.At(x, y) && reported++ < 8) {
                ADD_FAILURE() << what << " pixel (" << x << ", " << y << "): " << Show(got.At(x, y))
                              << ", expected " << Show(want.At(x, y));
            }
        }
    }
}

// ---------------------------------------------------------------- a small grid of known cells

// Cells of 0.25 m and a geofence on quarter metres: every centre and every pixel position below
// is exact in binary, so the hand-computed pixels are exact too.
constexpr double kCell = 0.25;
constexpr double kXMin = -2.125, kYMin = -3.125, kZMin = 0.0;
constexpr uint32_t kNx = 32, kNy = 24, kNz = 16;  // 8 m × 6 m × 4 m in cells

PipelineConfig GridConfig() {
    PipelineConfig c;
    c.geofence = {kXMin, kXMin + kNx * kCell, kYMin, kYMin + kNy * kCell,
                  kZMin, kZMin + kNz * kCell};
    c.cell_size_m = kCell;
    c.blur_cells = 0;  // B^x = B^y = G: a pixel is set exactly where a column of G is
    c.gap_cells = 0;
    c.wall_depth_m = 1.0;          // 4 cells
    c.shallow_wall_depth_m = 0.5;  // 2 cells
    return c;
}

struct Cell {
    uint32_t m, n;
};

Eigen::Vector3f Centre(uint32_t m, uint32_t n, uint32_t q) {
    return {static_cast<float>(kXMin + (m + 0.5) * kCell),
            static_cast<float>(kYMin + (n + 0.5) * kCell),
            static_cast<float>(kZMin + (q + 0.5) * kCell)};
}

// The cells of the grid: columns 4 cells tall (in both pairs of images), one 2 cells tall (in
// the shallow pair only) and a lone voxel (in neither). Two of the columns are in image
// corners; three stand in a row along x and two in a row along y, so that some Hough bins get
// more than one vote.
const std::vector<Cell> kDeepColumns = {{3, 4},   {20, 17}, {kNx - 1, 0}, {0, kNy - 1}, {22, 10},
                                        {23, 10}, {24, 10}, {5, 19},      {5, 20}};
const Cell kShallowColumn{10, 5};
const Cell kLoneVoxel{12, 20};

std::vector<Eigen::Vector3f> GridPoints() {
    std::vector<Eigen::Vector3f> pts;
    for (const Cell& c : kDeepColumns) {
        for (uint32_t q = 2; q < 6; ++q) {
            pts.push_back(Centre(c.m, c.n, q));
        }
    }
    pts.push_back(Centre(kShallowColumn.m, kShallowColumn.n, 8));
    pts.push_back(Centre(kShallowColumn.m, kShallowColumn.n, 9));
    pts.push_back(Centre(kLoneVoxel.m, kLoneVoxel.n, 12));
    return pts;
}

// Row of the PNG for cell row n: y up, so the top row is n = ny − 1.
uint32_t Row(uint32_t n) {
    return kNy - 1 - n;
}

// The P origin (0, 0) is at pixel ((0 − x_min) / c − 0.5, (0 − y_min) / c − 0.5) = (8, 12): a
// cross of ±6 pixels there, drawn last.
constexpr uint32_t kOriginM = 8, kOriginN = 12;

Image Blank(Rgb fill) {
    Image img;
    img.w = kNx;
    img.h = kNy;
    for (std::size_t i = 0; i < std::size_t{kNx} * kNy; ++i) {
        img.rgb.insert(img.rgb.end(), fill.begin(), fill.end());
    }
    return img;
}

void Paint(Image& img, uint32_t x, uint32_t y, Rgb c) {
    std::copy(c.begin(), c.end(),
              img.rgb.begin() + 3 * (static_cast<std::ptrdiff_t>(y) * img.w + x));
}

// The cells as they must appear, without any line.
Image ExpectedCells(const std::vector<Cell>& set) {
    Image img = Blank(kWhite);
    for (const Cell& c : set) {
        Paint(img, c.m, Row(c.n), kBlack);
    }
    return img;
}

void PaintOrigin(Image& img) {
    for (uint32_t d = 0; d <= 12; ++d) {
        Paint(img, kOriginM - 6 + d, Row(kOriginN), kMagenta);
        Paint(img, kOriginM, Row(kOriginN) - 6 + d, kMagenta);
    }
}

struct Written {
    fs::path pmx, pmy, hough_x, hough_y, ply;
};

Written Write(const HatchPipeline& p, const CycleResult& r, const fs::path& dir) {
    const std::vector<fs::path> files = WriteDebugImages(p, r, dir, "c1");
    EXPECT_EQ(files.size(), 5U);
    if (files.size() != 5U) {
        return {};
    }
    return {files[0], files[1], files[2], files[3], files[4]};
}

class GridImages : public ::testing::Test {
  protected:
    GridImages() : pipeline_(GridConfig()) {
        pipeline_.Reset();
        pipeline_.AddPoints(GridPoints());
    }
    TestDir tmp_;
    HatchPipeline pipeline_;
};

TEST_F(GridImages, EveryCellOfTheDeepImagesIsOnePixelWithYUpAndTheOriginCross) {
    ASSERT_EQ(pipeline_.counters().pixels_x, kDeepColumns.size());  // the grid is as planned
    const CycleResult r;  // no lines: the cells and the cross only
    const Written w = Write(pipeline_, r, tmp_.dir);
    Image want = ExpectedCells(kDeepColumns);
    PaintOrigin(want);
    ExpectImage(ReadPng(w.pmx), want, "pmx");
    ExpectImage(ReadPng(w.pmy), want, "pmy");
}

TEST_F(GridImages, TheShallowTierDrawsTheShallowPair) {
    ASSERT_EQ(pipeline_.counters().pixels_shallow_x, kDeepColumns.size() + 1);
    CycleResult r;
    r.wall_tier = WallTier::kShallow;  // the walls were traced in the shallow pair
    const Written w = Write(pipeline_, r, tmp_.dir);
    std::vector<Cell> cells = kDeepColumns;
    cells.push_back(kShallowColumn);
    Image want = ExpectedCells(cells);
    PaintOrigin(want);
    ExpectImage(ReadPng(w.pmx), want, "pmx");
    ExpectImage(ReadPng(w.pmy), want, "pmy");
}

TEST_F(GridImages, PmxShowsPmXAndPmyShowsPmY) {
    // With a blur of one cell, §5.1 spreads each column along m in B^x and along n in B^y,
    // so the two images differ: each PNG must be its own image, pixel for pixel.
    PipelineConfig c = GridConfig();
    c.blur_cells = 1;
    HatchPipeline p(c);
    p.Reset();
    p.AddPoints(GridPoints());
    const Written w = Write(p, CycleResult{}, tmp_.dir);
    bool differ = false;
    for (const Family family : {Family::kAlongX, Family::kAlongY}) {
        const BitImage& bits = family == Family::kAlongX ? p.image_x() : p.image_y();
        const BitImage& other = family == Family::kAlongX ? p.image_y() : p.image_x();
        Image want = Blank(kWhite);
        for (uint32_t m = 0; m < kNx; ++m) {
            for (uint32_t n = 0; n < kNy; ++n) {
                if (bits.Test(m, n)) {
                    Paint(want, m, Row(n), kBlack);
                }
                differ = differ || bits.Test(m, n) != other.Test(m, n);
            }
        }
        PaintOrigin(want);
        ExpectImage(ReadPng(family == Family::kAlongX ? w.pmx : w.pmy), want,
                    family == Family::kAlongX ? "pmx" : "pmy");
    }
    EXPECT_TRUE(differ) << "PM^x and PM^y are alike: the test cannot tell them apart";
}

// Candidate lines in P on cell centres, so that their pixels are known by hand: a cell centre
// (x_min + (m + 0.5) c, y_min + (n + 0.5) c) is pixel (m, n).
double X(uint32_t m) {
    return kXMin + (m + 0.5) * kCell;
}
double Y(uint32_t n) {
    return kYMin + (n + 0.5) * kCell;
}

LineCandidate Candidate(
    Family f, bool accepted, uint32_t hits, Eigen::Vector2d a, Eigen::Vector2d b) {
    LineCandidate k;
    k.family = f;
    k.accepted = accepted;
    k.segment_hits = hits;
    k.segment_start_m = a;
    k.segment_end_m = b;
    k.segment_length_m = (b - a).norm();
    // Eq. (2): ρ = x cos θ + y sin θ; a line along x has θ = π/2, one along y θ = 0.
    k.line = f == Family::kAlongX ? Line{a.y(), std::numbers::pi / 2} : Line{a.x(), 0.0};
    return k;
}

// What the lines test draws, and where (pixels by hand from the cells the ends are on).
struct Lines {
    // PM^x: y_min's wall along row n = 2 from m = 14 to 26, accepted and chosen (blue);
    // a rejected one along n = 21 from m = 14 to 20 (red); an accepted one without a
    // segment (segment_hits 0) along n = 8, m = 2 to 6: not drawn.
    LineCandidate y_min = Candidate(Family::kAlongX, true, 13, {X(14), Y(2)}, {X(26), Y(2)});
    LineCandidate rejected = Candidate(Family::kAlongX, false, 7, {X(14), Y(21)}, {X(20), Y(21)});
    LineCandidate no_segment = Candidate(Family::kAlongX, true, 0, {X(2), Y(8)}, {X(6), Y(8)});
    // PM^y: an accepted line along m = 28 from n = 6 to 16, not chosen (green).
    LineCandidate along_y = Candidate(Family::kAlongY, true, 11, {X(28), Y(6)}, {X(28), Y(16)});

    CycleResult Result() const {
        CycleResult r;
        r.candidates = {rejected, y_min, no_segment, along_y};
        r.edges[static_cast<std::size_t>(Side::kYMin)] = {true, y_min.line, 13, 3.0};
        // An edge that is not valid draws nothing, even on a candidate's line.
        r.edges[static_cast<std::size_t>(Side::kYMax)] = {false, rejected.line, 7, 1.5};
        // A valid edge of the other family on no candidate's line: nothing either.
        r.edges[static_cast<std::size_t>(Side::kXMin)] = {true, Line{X(1), 0.0}, 5, 2.0};
        return r;
    }
    Image ExpectedPmx() const {
        Image img = ExpectedCells(kDeepColumns);
        for (uint32_t m = 14; m <= 20; ++m) {
            Paint(img, m, Row(21), kRed);
        }
        for (uint32_t m = 14; m <= 26; ++m) {
            Paint(img, m, Row(2), kBlue);
        }
        PaintOrigin(img);
        return img;
    }
    Image ExpectedPmy() const {
        Image img = ExpectedCells(kDeepColumns);
        for (uint32_t n = 6; n <= 16; ++n) {
            Paint(img, 28, Row(n), kGreen);
        }
        PaintOrigin(img);
        return img;
    }
};

TEST_F(GridImages, CandidatesInTheirFamilysImageAcceptedGreenRejectedRedChosenBlue) {
    const Lines lines;
    const Written w = Write(pipeline_, lines.Result(), tmp_.dir);
    ExpectImage(ReadPng(w.pmx), lines.ExpectedPmx(), "pmx");
    ExpectImage(ReadPng(w.pmy), lines.ExpectedPmy(), "pmy");
}

TEST_F(GridImages, LinesAndCrossOffTheImageAreClippedNotWrapped) {
    // A geofence starting right of P's origin: the cross centre is at pixel
    // (0 − 0.125) / 0.25 − 0.5 = −1, one pixel left of the image, so its vertical bar is off
    // and its arm shows from x = 0 to 5 only.
    PipelineConfig c = GridConfig();
    c.geofence.x_min_m = 0.125;
    c.geofence.x_max_m = 0.125 + kNx * kCell;
    HatchPipeline p(c);
    p.Reset();
    CycleResult r;
    // A line on row n = 3 from x = −5 m to 12 m (pixels −21 to 47): pixels 0 to 31 show, and
    // nothing of it comes out on the rows above or below (a wrapped index would).
    const double y3 = kYMin + 3.5 * kCell;
    r.candidates = {Candidate(Family::kAlongX, true, 4, {-5.0, y3}, {12.0, y3})};
    const Written w = Write(p, r, tmp_.dir);
    Image want = Blank(kWhite);
    for (uint32_t m = 0; m < kNx; ++m) {
        Paint(want, m, Row(3), kGreen);
    }
    for (uint32_t m = 0; m <= 5; ++m) {
        Paint(want, m, Row(kOriginN), kMagenta);
    }
    ExpectImage(ReadPng(w.pmx), want, "pmx");
}

TEST_F(GridImages, ARefinedEdgeIsDrawnBlueOnTheCandidateItWasChosenFrom) {
    // Refinement and the rectangle fit move Edge::line off every candidate's line; the line
    // Eq. (7) chose is kept in edge_fits, and that candidate's segment is the edge's.
    const Lines lines;
    CycleResult r = lines.Result();
    r.edge_method = EdgeMethod::kRefined;
    for (EdgeFit& f : r.edge_fits) {
        f.status = RefineStatus::kNoFace;  // refinement ran (and failed) on every side
    }
    const auto y_min = static_cast<std::size_t>(Side::kYMin);
    r.edges[y_min].line = {lines.y_min.line.rho_m + 0.01, lines.y_min.line.theta_rad + 0.001};
    r.edge_fits[y_min].status = RefineStatus::kOk;
    r.edge_fits[y_min].refined = true;
    r.edge_fits[y_min].hough_line = lines.y_min.line;
    // y_max is invalid, x_min on no candidate: as in the unrefined case.
    r.edge_fits[static_cast<std::size_t>(Side::kYMax)].hough_line = lines.rejected.line;
    const Written w = Write(pipeline_, r, tmp_.dir);
    ExpectImage(ReadPng(w.pmx), lines.ExpectedPmx(), "pmx");
    ExpectImage(ReadPng(w.pmy), lines.ExpectedPmy(), "pmy");
}

// ---------------------------------------------------------------- Hough heat maps

// The accumulator's bins as a heat map: θ down the rows, ρ along the columns; no votes black,
// the most votes white, and more votes never darker in any channel, red rising first (the
// documented dark-to-hot scale).
void ExpectHeatMap(const Image& img, const HoughAccumulator& h, const std::string& what) {
    ASSERT_EQ(img.w, h.rho_bins()) << what;
    ASSERT_EQ(img.h, h.theta_bins()) << what;
    uint32_t max_votes = 0;
    std::vector<std::tuple<uint32_t, Rgb>> bins;
    for (uint32_t k = 0; k < h.theta_bins(); ++k) {
        for (uint32_t r = 0; r < h.rho_bins(); ++r) {
            max_votes = std::max(max_votes, h.Votes(k, r));
        }
    }
    ASSERT_GT(max_votes, 1U) << what;
    uint64_t between = 0;
    for (uint32_t k = 0; k < h.theta_bins(); ++k) {
        for (uint32_t r = 0; r < h.rho_bins(); ++r) {
            const uint32_t v = h.Votes(k, r);
            const Rgb c = img.At(r, k);
            if (v == 0) {
                ASSERT_EQ(c, kBlack) << what << " bin (" << k << ", " << r << ")";
            } else if (v == max_votes) {
                ASSERT_EQ(c, kWhite) << what << " bin (" << k << ", " << r << ")";
            } else {
                ++between;
                ASSERT_NE(c, kBlack) << what << " bin (" << k << ", " << r << ") has " << v;
            }
            ASSERT_GE(c[0], c[1]) << what;
            ASSERT_GE(c[1], c[2]) << what;
            bins.emplace_back(v, c);
        }
    }
    EXPECT_GT(between, 0U) << what << ": the scale between the ends is not tested";
    std::sort(bins.begin(), bins.end(),
              [](const auto& a, const auto& b) { return std::get<0>(a) < std::get<0>(b); });
    for (std::size_t i = 1; i < bins.size(); ++i) {
        const auto& [v0, c0] = bins[i - 1];
        const auto& [v1, c1] = bins[i];
        for (std::size_t ch = 0; ch < 3; ++ch) {
            ASSERT_LE(c0[ch], c1[ch]) << what << ": " << v0 << " votes brighter than " << v1;
        }
        if (v0 == v1) {
            ASSERT_EQ(c0, c1) << what << ": " << v0 << " votes in two colours";
        }
    }
}

TEST_F(GridImages, HoughHeatMapsAreTheDeepAccumulatorsVotes) {
    const Written w = Write(pipeline_, CycleResult{}, tmp_.dir);
    ExpectHeatMap(ReadPng(w.hough_x), pipeline_.hough_x(WallTier::kDeep), "hough_x");
    ExpectHeatMap(ReadPng(w.hough_y), pipeline_.hough_y(WallTier::kDeep), "hough_y");
}

TEST_F(GridImages, HoughHeatMapsOfTheShallowTierAreTheShallowAccumulatorsVotes) {
    // The shallow column votes in bins the deep accumulator leaves empty, so the two differ.
    const HoughAccumulator& deep = pipeline_.hough_x(WallTier::kDeep);
    const HoughAccumulator& shallow = pipeline_.hough_x(WallTier::kShallow);
    ASSERT_GT(shallow.total_votes(), deep.total_votes());
    CycleResult r;
    r.wall_tier = WallTier::kShallow;
    const Written w = Write(pipeline_, r, tmp_.dir);
    ExpectHeatMap(ReadPng(w.hough_x), shallow, "hough_x");
    ExpectHeatMap(ReadPng(w.hough_y), pipeline_.hough_y(WallTier::kShallow), "hough_y");
}

TEST(DebugImages, HeatMapColoursAtEveryVoteCountComputedByHand) {
    // Ten deep pixels on one row along x, every third cell: ρ bins sit on pixel centres and θ's
    // middle bin is π/2, so all ten meet in one bin of PM^x's accumulator (the most, 10); away
    // from π/2 they spread over the ρ bins, which then hold 1 to 9. On the scale
    // s = √(votes / most), red = 255·min(1, 3s), green = 255·clamp(3s − 1), blue =
    // 255·clamp(3s − 2), rounded; by hand for most = 10:
    //   1: 3s = 0.949 → (241.9, 0, 0)      2: 1.342 → (255, 87.1, 0)
    //   3: 1.643 → (255, 164.0, 0)         4: 1.897 → (255, 228.8, 0)
    //   5: 2.121 → (255, 255, 30.9)        6: 2.324 → (255, 255, 82.6)
    //   7: 2.510 → (255, 255, 130.0)       8: 2.683 → (255, 255, 174.2)
    //   9: 2.846 → (255, 255, 215.7)      10: white
    const std::array<Rgb, 11> want = {kBlack,
                                      Rgb{242, 0, 0},
                                      Rgb{255, 87, 0},
                                      Rgb{255, 164, 0},
                                      Rgb{255, 229, 0},
                                      Rgb{255, 255, 31},
                                      Rgb{255, 255, 83},
                                      Rgb{255, 255, 130},
                                      Rgb{255, 255, 174},
                                      Rgb{255, 255, 216},
                                      kWhite};
    const TestDir tmp;
    HatchPipeline p(GridConfig());
    p.Reset();
    std::vector<Eigen::Vector3f> pts;
    for (uint32_t m = 2; m < kNx; m += 3) {
        for (uint32_t q = 2; q < 6; ++q) {
            pts.push_back(Centre(m, 10, q));
        }
    }
    p.AddPoints(pts);
    ASSERT_EQ(p.counters().pixels_x, 10U);
    const HoughAccumulator& h = p.hough_x();
    const Image img = ReadPng(Write(p, CycleResult{}, tmp.dir).hough_x);
    ASSERT_EQ(img.w, h.rho_bins());
    ASSERT_EQ(img.h, h.theta_bins());
    std::set<uint32_t> seen;
    for (uint32_t k = 0; k < h.theta_bins(); ++k) {
        for (uint32_t r = 0; r < h.rho_bins(); ++r) {
            const uint32_t v = h.Votes(k, r);
            ASSERT_LE(v, 10U);
            seen.insert(v);
            EXPECT_EQ(img.At(r, k), want[v]) << v << " votes at bin (" << k << ", " << r << ")";
        }
    }
    EXPECT_TRUE(seen.count(10U));
    EXPECT_GE(seen.size(), 6U) << "too few vote counts to test the scale";
}

// ---------------------------------------------------------------- the voxel cloud

struct Ply {
    std::vector<std::string> header;
    std::vector<std::array<float, 3>> vertices;
    uint64_t trailing_bytes = 0;
};

Ply ReadPly(const fs::path& path) {
    Ply ply;
    std::ifstream in(path, std::ios::binary);
    std::string line;
    std::size_t vertices = 0;
    while (std::getline(in, line)) {
        ply.header.push_back(line);
        if (line.rfind("element vertex ", 0) == 0) {
            vertices = std::stoul(line.substr(15));
        }
        if (line == "end_header") {
            break;
        }
    }
    for (std::size_t i = 0; i < vertices && in; ++i) {
        std::array<float, 3> v{};
        in.read(reinterpret_cast<char*>(v.data()), sizeof v);  // little-endian, as this host
        if (in) {
            ply.vertices.push_back(v);
        }
    }
    while (in.get() != std::char_traits<char>::eof()) {
        ++ply.trailing_bytes;
    }
    return ply;
}

TEST_F(GridImages, ThePlyHoldsTheCentreOfEveryVoxelOfGAndNothingElse) {
    const Written w = Write(pipeline_, CycleResult{}, tmp_.dir);
    const Ply ply = ReadPly(w.ply);
    ASSERT_GE(ply.header.size(), 7U);
    EXPECT_EQ(ply.header.front(), "ply");
    EXPECT_EQ(ply.header[1], "format binary_little_endian 1.0");
    EXPECT_EQ(ply.header.back(), "end_header");
    const std::vector<std::string> props(ply.header.end() - 4, ply.header.end() - 1);
    EXPECT_EQ(props, (std::vector<std::string>{"property float x", "property float y",
                                               "property float z"}));
    // Every point was put on a voxel centre of its own, so G holds exactly those voxels.
    const std::vector<Eigen::Vector3f> pts = GridPoints();
    std::multiset<std::array<float, 3>> want, got(ply.vertices.begin(), ply.vertices.end());
    for (const Eigen::Vector3f& p : pts) {
        want.insert({p.x(), p.y(), p.z()});
    }
    EXPECT_EQ(got, want);
    EXPECT_EQ(ply.trailing_bytes, 0U);
    EXPECT_NE(std::find(ply.header.begin(), ply.header.end(),
                        "element vertex " + std::to_string(pts.size())),
              ply.header.end());
}

TEST(DebugImages, AnEmptyCycleIsWhiteImagesBlackHeatMapsAndAnEmptyCloud) {
    const TestDir tmp;
    HatchPipeline p(GridConfig());
    p.Reset();
    const Written w = Write(p, CycleResult{}, tmp.dir);
    Image want = Blank(kWhite);
    PaintOrigin(want);
    ExpectImage(ReadPng(w.pmx), want, "pmx");
    ExpectImage(ReadPng(w.pmy), want, "pmy");
    for (const fs::path& f : {w.hough_x, w.hough_y}) {
        const Image h = ReadPng(f);
        ASSERT_GT(h.w * h.h, 0U);
        EXPECT_TRUE(std::all_of(h.rgb.begin(), h.rgb.end(), [](uint8_t b) { return b == 0; })) << f;
    }
    const Ply ply = ReadPly(w.ply);
    EXPECT_NE(std::find(ply.header.begin(), ply.header.end(), "element vertex 0"),
              ply.header.end());
    EXPECT_TRUE(ply.vertices.empty());
    EXPECT_EQ(ply.trailing_bytes, 0U);
}

// ---------------------------------------------------------------- files and errors

TEST(DebugImages, FivefilesNamedByThePrefixInAFolderCreatedForThem) {
    const TestDir tmp;
    HatchPipeline p(GridConfig());
    p.Reset();
    p.AddPoints(GridPoints());
    const fs::path dir = tmp.dir / "not" / "yet";
    const std::vector<fs::path> files = WriteDebugImages(p, CycleResult{}, dir, "cycle_000042");
    const std::vector<fs::path> want = {dir / "cycle_000042_pmx.png", dir / "cycle_000042_pmy.png",
                                        dir / "cycle_000042_hough_x.png",
                                        dir / "cycle_000042_hough_y.png",
                                        dir / "cycle_000042_g.ply"};
    EXPECT_EQ(files, want);
    std::set<fs::path> present;
    for (const auto& e : fs::directory_iterator(dir)) {
        present.insert(e.path());
    }
    EXPECT_EQ(present, std::set<fs::path>(want.begin(), want.end()));
    // Written again with the same prefix: replaced, still five files.
    (void)WriteDebugImages(p, CycleResult{}, dir, "cycle_000042");
    EXPECT_EQ(std::distance(fs::directory_iterator(dir), fs::directory_iterator{}), 5);
}

// A folder where a file must go, or a file where the folder must go, fails for root too (the
// tests may run as root, which writes through permission bits).
TEST(DebugImages, AFolderUnderAFileThrowsNamingIt) {
    const TestDir tmp;
    HatchPipeline p(GridConfig());
    p.Reset();
    const fs::path file = tmp.dir / "plain";
    { std::ofstream(file) << "x"; }
    try {
        (void)WriteDebugImages(p, CycleResult{}, file / "debug", "c1");
        ADD_FAILURE() << "no error";
    } catch (const std::runtime_error& e) {
        EXPECT_NE(std::string(e.what()).find(file.string()), std::string::npos) << e.what();
    }
}

TEST(DebugImages, AFileThatCannotBeWrittenThrowsNamingItAfterTheFilesBeforeIt) {
    for (const char* blocked : {"c1_pmy.png", "c1_hough_y.png", "c1_g.ply"}) {
        const TestDir tmp;
        HatchPipeline p(GridConfig());
        p.Reset();
        p.AddPoints(GridPoints());
        fs::create_directories(tmp.dir / blocked);
        try {
            (void)WriteDebugImages(p, CycleResult{}, tmp.dir, "c1");
            ADD_FAILURE() << blocked << ": no error";
        } catch (const std::runtime_error& e) {
            EXPECT_NE(std::string(e.what()).find((tmp.dir / blocked).string()), std::string::npos)
                << e.what();
        }
        // The files before the one that failed are whole.
        const Image pmx = ReadPng(tmp.dir / "c1_pmx.png");
        EXPECT_EQ(pmx.w, kNx) << blocked;
        EXPECT_EQ(pmx.h, kNy) << blocked;
    }
}

// ---------------------------------------------------------------- a real cycle

TEST(DebugImages, ARealCycleShowsItsImagesBitsAndItsFourChosenEdges) {
    test::SyntheticHatch hatch;
    hatch.length_x_m = 8.0;
    hatch.width_y_m = 6.0;
    hatch.centre_m = {0.6, -0.4};
    hatch.coaming_top_m = 25.0;
    hatch.cargo_m = 27.0;
    hatch.outer_m = 26.5;
    hatch.outer_ring_m = 1.0;
    hatch.spacing_m = 0.05;
    PipelineConfig c;  // the paper's values, with refined edges and the rectangle fit
    c.geofence = {-6.0, 7.0, -5.5, 4.5, 24.0, 28.0};
    HatchPipeline p(c);
    p.Reset();
    p.AddPoints(hatch.Points());
    const CycleResult r = p.Finish();
    ASSERT_TRUE(r.found) << r.reason;

    const TestDir tmp;
    const Written w = Write(p, r, tmp.dir);
    const ImageFrame frame = p.image_frame();
    for (const Family family : {Family::kAlongX, Family::kAlongY}) {
        const bool along_x = family == Family::kAlongX;
        const BitImage& bits = along_x ? p.image_x() : p.image_y();
        const Image img = ReadPng(along_x ? w.pmx : w.pmy);
        ASSERT_EQ(img.w, bits.nx());
        ASSERT_EQ(img.h, bits.ny());
        const std::set<Rgb> palette = {kWhite, kBlack, kGreen, kRed, kBlue, kMagenta};
        for (uint32_t y = 0; y < img.h; ++y) {
            for (uint32_t x = 0; x < img.w; ++x) {
                const Rgb px = img.At(x, y);
                ASSERT_TRUE(palette.count(px)) << "(" << x << ", " << y << ") " << Show(px);
                // Where nothing is drawn over it, a pixel is its cell.
                if (px == kWhite || px == kBlack) {
                    ASSERT_EQ(px == kBlack, bits.Test(x, img.h - 1 - y)) << x << ", " << y;
                }
            }
        }
        // Each chosen edge in blue, end to end along its candidate's segment: the ends of the
        // segment are drawn exactly (the first and last step of the line).
        for (const Side s : along_x ? std::array{Side::kYMin, Side::kYMax}
                                    : std::array{Side::kXMin, Side::kXMax}) {
            const auto i = static_cast<std::size_t>(s);
            const Line chosen = r.edge_fits[i].status == RefineStatus::kNotRun
                                    ? r.edges[i].line
                                    : r.edge_fits[i].hough_line;
            const LineCandidate* k = nullptr;
            for (const LineCandidate& cand : r.candidates) {
                if (cand.family == family && cand.line.rho_m == chosen.rho_m &&
                    cand.line.theta_rad == chosen.theta_rad) {
                    k = &cand;
                }
            }
            ASSERT_NE(k, nullptr) << SideName(s);
            for (const Eigen::Vector2d& end : {k->segment_start_m, k->segment_end_m}) {
                const auto mx = std::llround((end.x() - frame.origin_x_m) / frame.cell_m - 0.5);
                const auto ny = std::llround((end.y() - frame.origin_y_m) / frame.cell_m - 0.5);
                ASSERT_GE(mx, 0);
                ASSERT_GE(ny, 0);
                EXPECT_EQ(img.At(static_cast<uint32_t>(mx), img.h - 1 - static_cast<uint32_t>(ny)),
                          kBlue)
                    << SideName(s) << " at (" << end.x() << ", " << end.y() << ")";
            }
        }
    }
}

}  // namespace
}  // namespace hatch::daemon
