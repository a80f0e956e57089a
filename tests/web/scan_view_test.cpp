// The scan view against the analytic hatch of tests/core/synthetic_hatch.hpp, whose corners,
// depths and walls are the truth: the rasters are decoded back (libpng) and read at known places.
#include "scan_view.hpp"

#include "../core/synthetic_hatch.hpp"
#include "../core/truth_corners.hpp"

#include <gtest/gtest.h>
#include <png.h>

#include <cstdio>
#include <random>
#include <string>
#include <vector>

namespace hatch::daemon::web {
namespace {

using nlohmann::json;
using test::SyntheticHatch;

std::string FromBase64(const std::string& s) {
    static const std::string kAlphabet =
        "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    std::string out;
    uint32_t acc = 0;
    int bits = 0;
    for (const char c : s) {
        if (c == '=') {
            break;
        }
        acc = (acc << 6) | static_cast<uint32_t>(kAlphabet.find(c));
        bits += 6;
        if (bits >= 8) {
            bits -= 8;
            out += static_cast<char>((acc >> bits) & 0xFFU);
        }
    }
    return out;
}

struct Gray {
    uint32_t w = 0, h = 0;
    std::vector<uint8_t> px;
    uint8_t At(uint32_t x, uint32_t y) const { return px[static_cast<std::size_t>(y) * w + x]; }
};

Gray Decode(const json& raster) {
    const std::string bytes = FromBase64(raster.at("png").get<std::string>());
    png_image img{};
    img.version = PNG_IMAGE_VERSION;
    EXPECT_TRUE(png_image_begin_read_from_memory(&img, bytes.data(), bytes.size()));
    img.format = PNG_FORMAT_GRAY;
    Gray g;
    g.w = img.width;
    g.h = img.height;
    g.px.resize(PNG_IMAGE_SIZE(img));
    EXPECT_TRUE(png_image_finish_read(&img, nullptr, g.px.data(), 0, nullptr));
    EXPECT_EQ(g.w, raster.at("width").get<uint32_t>());
    EXPECT_EQ(g.h, raster.at("height").get<uint32_t>());
    return g;
}

struct Scanned {
    std::unique_ptr<HatchPipeline> pipeline;
    std::unique_ptr<HatchEstimator> estimator;
    HatchEstimate estimate;
    json view;
};

// Three scans of the same hatch (so the track is confident), the view of the last.
Scanned ScanThree(const SyntheticHatch& h, const ScanViewConfig& vc = {}) {
    Scanned s;
    PipelineConfig pc;
    s.pipeline = std::make_unique<HatchPipeline>(pc);
    s.estimator = std::make_unique<HatchEstimator>(EstimatorConfig{}, pc);
    for (int i = 0; i < 3; ++i) {
        s.pipeline->Reset();
        s.pipeline->AddPoints(h.Points(static_cast<uint32_t>(i + 1)));
        ScanEvidence ev;
        ev.time_s = 30.0 * i;
        s.estimate = s.estimator->Estimate(*s.pipeline, ev);
    }
    ScanViewInput in;
    in.pipeline = s.pipeline.get();
    in.measurement = &s.estimate.measurement;
    in.result = &s.estimate.result;
    in.tracked = s.estimate.tracked ? &*s.estimate.tracked : nullptr;
    in.seq = 3;
    in.scan_end_unix_s = 1.7e9;
    s.view = MakeScanView(in, vc);
    return s;
}

SyntheticHatch PaperShip() {
    SyntheticHatch h;  // 23.75 × 15.3 m, centre (4.1, 2.2), coaming top 25 m, cargo 33 m
    h.noise_m = 0.01;
    return h;
}

// Whether PM^y (undecimated, default geofence) has a pixel within a cell of the x_max wall at
// the hatch's middle row.
bool XMaxWallIsSet(const Gray& pmy, const SyntheticHatch& h) {
    const double c = 0.05;
    const auto col = [&](double x) { return static_cast<uint32_t>((x + 20.0) / c); };
    const auto row = static_cast<uint32_t>((h.centre_m.y() + 15.0) / c);
    const double x_wall = h.centre_m.x() + h.length_x_m / 2;
    for (const double dx : {-c, 0.0, c}) {
        if (pmy.At(col(x_wall + dx), row) != 0) {
            return true;
        }
    }
    return false;
}

TEST(ScanViewTest, TheTopViewShowsEachSurfaceAtItsDepth) {
    const SyntheticHatch h = PaperShip();
    const Scanned s = ScanThree(h);
    const json& v = s.view;
    ASSERT_TRUE(v.contains("top")) << v.dump().substr(0, 400);
    const json& top = v["top"];
    const Gray g = Decode(top);
    const double px_m = top["pixel_m"].get<double>();
    const double d1 = top["depth_of_level_1_m"].get<double>();
    const double d255 = top["depth_of_level_255_m"].get<double>();
    // The depth a pixel says at P's (x, y), and whether anything is there.
    const auto depth_at = [&](double x, double y) -> double {
        const auto col = static_cast<uint32_t>((x - top["x0_m"].get<double>()) / px_m);
        const auto row = static_cast<uint32_t>((y - top["y0_m"].get<double>()) / px_m);
        const uint8_t level = g.At(col, row);
        return level == 0 ? -1.0 : d1 + (level - 1) * (d255 - d1) / 254.0;
    };
    // Cargo inside (33 m), the coaming top (25 m), the deck around (26.5 m), nothing beyond.
    // A pixel spans k cells, so it shows the shallowest of them: away from the walls.
    EXPECT_NEAR(depth_at(h.centre_m.x(), h.centre_m.y()), h.cargo_m, 0.1);
    EXPECT_NEAR(depth_at(h.centre_m.x() + 2.0, h.centre_m.y() - 3.0), h.cargo_m, 0.1);
    const double coaming_x = h.centre_m.x() + h.length_x_m / 2 + h.coaming_width_m / 2;
    EXPECT_NEAR(depth_at(coaming_x, h.centre_m.y()), h.coaming_top_m, 0.1);
    EXPECT_NEAR(depth_at(h.centre_m.x(), h.centre_m.y() + h.width_y_m / 2 + 2.0), h.outer_m, 0.1);
    EXPECT_EQ(depth_at(-19.5, -14.5), -1.0);
    EXPECT_LE(static_cast<std::size_t>(g.w) * g.h, ScanViewConfig{}.max_top_pixels);
    EXPECT_EQ(top["decimation"], 4);  // 800 × 600 cells into at most 40 000 pixels
}

TEST(ScanViewTest, LinesAnswerAndTrackAreTheEstimatorsWithTheirSides) {
    const SyntheticHatch h = PaperShip();
    const Scanned s = ScanThree(h);
    const json& v = s.view;
    const HatchResult& r = s.estimate.result;
    ASSERT_TRUE(r.valid) << r.reason;
    // The answer is the estimator's, number for number, and near the truth.
    const json& a = v["answer"];
    EXPECT_TRUE(a["valid"]);
    ASSERT_EQ(a["corners_p"].size(), 4U);
    for (std::size_t i = 0; i < 4; ++i) {
        EXPECT_EQ(a["corners_p"][i][0].get<double>(), r.corners[i].p_m.x());
        EXPECT_EQ(a["corners_p"][i][1].get<double>(), r.corners[i].p_m.y());
        EXPECT_EQ(a["corner_edges"][i],
                  std::string(SideName(r.corners[i].a)) + "/" + SideName(r.corners[i].b));
    }
    EXPECT_LT(test::WorstCornerError(r.corners, h), 0.05);  // by edge pair, as hatch-eval
    EXPECT_EQ(a["corners_safe_p"].size(), 4U);
    EXPECT_EQ(a["walls"]["x_min"]["state"], "seen");
    // Chosen edges sit on the walls: x_min at x = 4.1 − 11.875, y_max at y = 2.2 + 7.65.
    EXPECT_NEAR(v["chosen"]["x_min"]["rho_m"].get<double>(), 4.1 - 11.875, 0.05);
    EXPECT_NEAR(v["chosen"]["y_max"]["rho_m"].get<double>(), 2.2 + 7.65, 0.05);
    EXPECT_NEAR(v["chosen"]["y_max"]["theta_deg"].get<double>(), 90.0, 0.2);
    EXPECT_TRUE(v["chosen"]["x_max"].contains("start"));
    // Every candidate is listed with its side by ρ's sign and its verdict.
    ASSERT_EQ(v["candidates"].size(), s.estimate.measurement.candidates.size());
    int accepted = 0;
    for (const json& c : v["candidates"]) {
        const double theta = c["theta_deg"];
        const std::string side = c["side"];
        EXPECT_EQ(side[0], std::abs(theta) < 45.0 ? 'x' : 'y') << c.dump();
        EXPECT_EQ(side.substr(2), c["rho_m"].get<double>() < 0 ? "min" : "max") << c.dump();
        accepted += c["accepted"].get<bool>() ? 1 : 0;
    }
    EXPECT_GE(accepted, 4);
    EXPECT_TRUE(v["measured"]["found"]);
    EXPECT_NEAR(v["measured"]["size_m"][0].get<double>(), h.length_x_m, 0.05);
    EXPECT_TRUE(v["track"]["valid"]);
    EXPECT_EQ(v["track"]["track_cycles"], 3);
    EXPECT_NEAR(v["track"]["size_m"][1].get<double>(), h.width_y_m, 0.05);
    EXPECT_NEAR(v["depth_band"]["wall_tops_m"]["y_min"].get<double>(), h.coaming_top_m, 0.1);
    EXPECT_EQ(v["geofence"]["z_max_m"], 36.0);
    EXPECT_EQ(v["seq"], 3);
}

TEST(ScanViewTest, WallImagesAndSideViewsHoldTheWalls) {
    const SyntheticHatch h = PaperShip();
    const Scanned s = ScanThree(h);
    const json& v = s.view;
    // PM^y (x edges): the pixel column of the x_max wall is set; the hatch's middle is not.
    const Gray pmy = Decode(v["pmy"]);
    ASSERT_EQ(v["pmy"]["decimation"], 1);
    const double c = 0.05;
    const auto col = [&](double x) { return static_cast<uint32_t>((x + 20.0) / c); };
    const auto row = [&](double y) { return static_cast<uint32_t>((y + 15.0) / c); };
    const double x_wall = h.centre_m.x() + h.length_x_m / 2;
    EXPECT_TRUE(XMaxWallIsSet(pmy, h));
    EXPECT_EQ(pmy.At(col(h.centre_m.x()), row(h.centre_m.y())), 0);
    EXPECT_EQ(v["pmy"]["pixels_set"].get<uint64_t>(), s.estimate.measurement.counters.pixels_y);
    // Seen along y, the walls run from the coaming top (25 m) to the cargo (33 m) at x_wall.
    const json& sx = v["side_x"];
    const Gray side = Decode(sx);
    const double k_m = sx["pixel_m"].get<double>();
    const auto scol = static_cast<uint32_t>((x_wall - sx["across0_m"].get<double>()) / k_m);
    const auto srow = [&](double z) {
        return static_cast<uint32_t>((z - sx["z0_m"].get<double>()) / k_m);
    };
    EXPECT_NE(side.At(scol, srow(29.0)), 0);
    EXPECT_EQ(side.At(scol, srow(22.0)), 0);  // nothing above the coaming
    const auto mid = static_cast<uint32_t>((h.centre_m.x() - sx["across0_m"].get<double>()) / k_m);
    EXPECT_NE(side.At(mid, srow(33.0)), 0);  // the cargo
    // Beyond the hatch's end only the deck (26.5 m) lies under the beam; the y walls, seen
    // along y, fill the hold's depth between the ends.
    const auto beyond = static_cast<uint32_t>((x_wall + 2.0 - sx["across0_m"].get<double>()) / k_m);
    EXPECT_NE(side.At(beyond, srow(h.outer_m)), 0);
    EXPECT_EQ(side.At(beyond, srow(30.0)), 0);
    EXPECT_NE(side.At(mid, srow(30.0)), 0);
}

// A hold filled to 0.35 m below its coaming: no wall reaches b_e (0.5 m; at 0.4 m, a run of
// cells with the coaming top's cell and the noise reaches it in some pillars), the walls come
// from the shallow images, and the view shows those (with the wall in them), not the empty deep
// ones.
TEST(ScanViewTest, AShallowCycleShowsTheImagesItsWallsCameFrom) {
    SyntheticHatch h = PaperShip();
    h.cargo_m = h.coaming_top_m + 0.35;
    const Scanned s = ScanThree(h);
    const json& v = s.view;
    ASSERT_TRUE(s.estimate.measurement.found) << s.estimate.measurement.reason;
    ASSERT_EQ(s.estimate.measurement.wall_tier, WallTier::kShallow);
    EXPECT_EQ(v["wall_tier"], "shallow");
    EXPECT_EQ(v["pmy"]["pixels_set"].get<uint64_t>(),
              s.estimate.measurement.counters.pixels_shallow_y);
    EXPECT_GT(s.estimate.measurement.counters.pixels_shallow_y,
              s.estimate.measurement.counters.pixels_y);
    const Gray pmy = Decode(v["pmy"]);
    ASSERT_EQ(v["pmy"]["decimation"], 1);
    EXPECT_TRUE(XMaxWallIsSet(pmy, h));
}

TEST(ScanViewTest, AnUpdateStaysUnderItsByteBudgetEvenForAGridFullOfNoise) {
    // The paper's hatch, densely sampled: well under the budget.
    SyntheticHatch dense = PaperShip();
    dense.spacing_m = 0.02;
    const Scanned s = ScanThree(dense);
    const std::size_t size = s.view.dump().size();
    EXPECT_LT(size, 100U * 1024U) << size;
    std::printf("view of the densely sampled ship: %zu bytes\n", size);
    RecordProperty("view_bytes_dense_ship", static_cast<int>(size));

    // A grid filled with random points (no hatch): the rasters decimate until it fits.
    PipelineConfig pc;
    HatchPipeline pipeline(pc);
    std::mt19937 rng(7);
    std::uniform_real_distribution<float> ux(-19.9F, 19.9F), uy(-14.9F, 14.9F), uz(20.1F, 35.9F);
    std::vector<Eigen::Vector3f> noise;
    for (int i = 0; i < 1'500'000; ++i) {
        noise.emplace_back(ux(rng), uy(rng), uz(rng));
    }
    pipeline.AddPoints(noise);
    HatchEstimator estimator(EstimatorConfig{}, pc);
    const HatchEstimate e = estimator.Estimate(pipeline, ScanEvidence{});
    ScanViewInput in;
    in.pipeline = &pipeline;
    in.measurement = &e.measurement;
    in.result = &e.result;
    // Random depths do not compress: at the default budget the top raster alone is ~53 KB of
    // base64, so a tighter budget shows the decimation at work.
    ScanViewConfig tight;
    tight.max_bytes = 32 * 1024;
    const json v = MakeScanView(in, tight);
    EXPECT_LE(v.dump().size(), tight.max_bytes);
    EXPECT_LE(MakeScanView(in).dump().size(), ScanViewConfig{}.max_bytes);
    EXPECT_TRUE(v.contains("top"));  // decimated, not dropped
    EXPECT_GT(v["top"]["decimation"].get<int>(), 4);
}

TEST(ScanViewTest, NoPipelineGivesAnEmptyView) {
    ScanViewInput in;
    in.seq = 5;
    EXPECT_EQ(MakeScanView(in), (json{{"type", "view"}, {"seq", 5}, {"empty", true}}));
    // A pipeline without a point: empty rasters, no lines, no crash.
    HatchPipeline pipeline(PipelineConfig{});
    const CycleResult r = pipeline.Finish();
    in.pipeline = &pipeline;
    in.measurement = &r;
    const json v = MakeScanView(in);
    EXPECT_EQ(v["top"]["occupied_pillars"], 0);
    EXPECT_TRUE(v["candidates"].empty());
    EXPECT_FALSE(v["measured"]["found"]);
    EXPECT_TRUE(v["answer"].is_null());
    ScanViewConfig bad;
    bad.max_bytes = 10;
    EXPECT_THROW(bad.Validate(), std::invalid_argument);
}

}  // namespace
}  // namespace hatch::daemon::web
