// The map_server reader: metadata, the pixel rule in each mode, negate, colour and alpha images
// (PGM, PPM, PNG, BMP), image row 0 at the top, origin with yaw, the lookups, the file wrapper
// and the shipped warehouse map.
#include "sim/site_map.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>
#include <string>

#include "control/route_planner.hpp"
#include "tests/sim/site_map_fixture.hpp"

namespace agv {
namespace {

using test::Bytes;
using test::map_yaml;
using test::parse;
using test::pgm;

constexpr auto F = SiteCell::free;
constexpr auto O = SiteCell::occupied;
constexpr auto U = SiteCell::unknown;

SiteMap ok(MapResult<SiteMap> r) {
  EXPECT_TRUE(r.ok()) << (r.ok() ? "" : r.error().field + ": " + r.error().message);
  return r.ok() ? std::move(r).value() : SiteMap{};
}

/// A number written with every digit it has (std::to_string keeps 6 decimals).
std::string exact(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

TEST(SiteMapMetadata, ReadsEveryKeyAndDefaultsModeToTrinary) {
  const MapResult<MapMetadata> r = parse_map_metadata(
      map_yaml({{"origin", "[-1.5, 2.0, 0.25]"}, {"negate", "1"}, {"resolution", "0.05"}}));
  ASSERT_TRUE(r.ok()) << r.error().message;
  const MapMetadata& m = r.value();
  EXPECT_EQ(m.image, "map.pgm");
  EXPECT_DOUBLE_EQ(m.resolution_m, 0.05);
  EXPECT_DOUBLE_EQ(m.origin_x_m, -1.5);
  EXPECT_DOUBLE_EQ(m.origin_y_m, 2.0);
  EXPECT_DOUBLE_EQ(m.origin_yaw_rad, 0.25);
  EXPECT_TRUE(m.negate);
  EXPECT_DOUBLE_EQ(m.occupied_thresh, 0.65);
  EXPECT_DOUBLE_EQ(m.free_thresh, 0.25);
  EXPECT_EQ(m.mode, MapMode::trinary);
  EXPECT_EQ(parse_map_metadata(map_yaml({{"mode", "scale"}})).value().mode, MapMode::scale);
  EXPECT_EQ(parse_map_metadata(map_yaml({{"mode", "raw"}})).value().mode, MapMode::raw);
  EXPECT_FALSE(parse_map_metadata(map_yaml({{"negate", "false"}})).value().negate);
}

// Grey values and their occupancy p = (255 − v) / 255 with thresholds 0.65 / 0.25:
// 0 → 1.0 occupied, 10 → 0.96 occupied, 128 → 0.498 unknown, 254 → 0.004 free, 255 → 0 free.
TEST(SiteMapImage, TrinaryGreyCells) {
  const SiteMap m = ok(parse(map_yaml(), pgm({{0, 10, 128, 254, 255}})));
  EXPECT_EQ(m.width, 5);
  EXPECT_EQ(m.height, 1);
  EXPECT_DOUBLE_EQ(m.resolution_m, 0.5);
  EXPECT_EQ(m.cells, (std::vector<SiteCell>{O, O, U, F, F}));
  EXPECT_TRUE(m.values.empty());
}

TEST(SiteMapImage, NegateSwapsBlackAndWhite) {
  const SiteMap m = ok(parse(map_yaml({{"negate", "1"}}), pgm({{0, 10, 128, 254, 255}})));
  EXPECT_EQ(m.cells, (std::vector<SiteCell>{F, F, U, O, O}));
}

TEST(SiteMapImage, ThresholdsAreStrict) {
  // v = 89: p = 166/255 = 0.651 > 0.65 occupied; v = 90: p = 0.647, unknown.
  // v = 192: p = 0.247 < 0.25 free; v = 191: p = 0.251, unknown.
  const SiteMap m = ok(parse(map_yaml(), pgm({{89, 90, 191, 192}})));
  EXPECT_EQ(m.cells, (std::vector<SiteCell>{O, U, U, F}));
}

TEST(SiteMapImage, ImageRowZeroIsTheTopOfTheMap) {
  // 2 × 3 image: the top row black, the others white. origin (10, 20), 0.5 m cells.
  const SiteMap m =
      ok(parse(map_yaml({{"origin", "[10.0, 20.0, 0.0]"}}), pgm({{0, 0}, {255, 255}, {255, 255}})));
  ASSERT_EQ(m.height, 3);
  EXPECT_EQ(m.at(0, 2), O);
  EXPECT_EQ(m.at(1, 2), O);
  EXPECT_EQ(m.at(0, 0), F);
  EXPECT_EQ(m.at(1, 1), F);
  EXPECT_DOUBLE_EQ(m.origin_x_m, 10.0);
  EXPECT_DOUBLE_EQ(m.origin_y_m, 20.0);
  // World lookups: the top row spans y in [21.0, 21.5).
  EXPECT_TRUE(m.occupied_at(10.2, 21.2));
  EXPECT_TRUE(m.occupied_at(10.9, 21.0));
  EXPECT_FALSE(m.occupied_at(10.2, 20.99));
  EXPECT_EQ(m.state_at(10.2, 20.2), F);
}

TEST(SiteMapImage, OutsideTheMapAndNaNAreUnknown) {
  const SiteMap m = ok(parse(map_yaml(), pgm({{0}})));
  EXPECT_TRUE(m.occupied_at(0.25, 0.25));
  EXPECT_EQ(m.state_at(-0.01, 0.25), U);
  EXPECT_EQ(m.state_at(0.25, 0.5), U);
  EXPECT_EQ(m.state_at(std::nan(""), 0.25), U);
  EXPECT_FALSE(m.occupied_at(0.25, std::numeric_limits<double>::infinity()));
}

TEST(SiteMapImage, ScaleKeepsTheInBetweenPercentage) {
  const SiteMap m = ok(parse(map_yaml({{"mode", "scale"}}), pgm({{0, 128, 200, 255}})));
  EXPECT_EQ(m.mode, MapMode::scale);
  EXPECT_EQ(m.cells, (std::vector<SiteCell>{O, U, F, F}));
  // v = 128: p = 127/255; (p − 0.25) / (0.65 − 0.25) · 100 = 62.25 → 62.
  const auto pct = static_cast<std::uint8_t>(std::rint((127.0 / 255.0 - 0.25) / 0.4 * 100.0));
  EXPECT_EQ(pct, 62);
  EXPECT_EQ(m.values, (std::vector<std::uint8_t>{100, pct, 0, 0}));
}

TEST(SiteMapImage, RawKeepsThePixelValue) {
  // raw: value = v; 0..100 is a percentage (thresholded like p), above 100 unknown; no negate.
  const SiteMap m =
      ok(parse(map_yaml({{"mode", "raw"}, {"negate", "1"}}), pgm({{0, 50, 100, 101, 200}})));
  EXPECT_EQ(m.values, (std::vector<std::uint8_t>{0, 50, 100, 101, 200}));
  EXPECT_EQ(m.cells, (std::vector<SiteCell>{F, U, O, U, U}));
}

TEST(SiteMapImage, ColourChannelsAreAveraged) {
  // RGB: red averages to 85 (p = 0.667, occupied), cyan to 170 (p = 0.333, unknown), white free,
  // (64, 64, 65) to 64.33 (occupied).
  const Bytes rgb = {255, 0, 0, 0, 255, 255, 255, 255, 255, 64, 64, 65};
  const std::vector<SiteCell> want = {O, U, F, O};
  EXPECT_EQ(ok(parse(map_yaml(), test::png(4, 1, 3, rgb))).cells, want);
  EXPECT_EQ(ok(parse(map_yaml(), test::bmp(4, 1, 3, rgb))).cells, want);
  // The same as a binary PPM (P6).
  const std::string header = "P6 4 1 255\n";
  Bytes ppm(header.begin(), header.end());
  ppm.insert(ppm.end(), rgb.begin(), rgb.end());
  EXPECT_EQ(ok(parse(map_yaml(), ppm)).cells, want);
}

TEST(SiteMapImage, TrinaryAveragesAlphaIntoTheShade) {
  // map_server (trinary) averages alpha with R, G, B: transparent white = 765 / 4 = 191.25,
  // p = 0.25, unknown; transparent black stays occupied; half-transparent white (alpha 128):
  // 893 / 4, p = 0.125, free.
  const Bytes rgba = {255, 255, 255, 0, 0, 0, 0, 0, 255, 255, 255, 128, 255, 255, 255, 255};
  const std::vector<SiteCell> want = {U, O, F, F};
  EXPECT_EQ(ok(parse(map_yaml(), test::png(4, 1, 4, rgba))).cells, want);
  EXPECT_EQ(ok(parse(map_yaml(), test::bmp(4, 1, 4, rgba))).cells, want);
  // Grey + alpha counts the grey three times: (3·255 + 0) / 4 as for RGBA.
  EXPECT_EQ(ok(parse(map_yaml(), test::png(4, 1, 2, {255, 0, 0, 0, 255, 128, 255, 255}))).cells,
            want);
}

TEST(SiteMapImage, ScaleMakesEveryNotOpaquePixelUnknown) {
  const Bytes ga = {255, 254, 0, 0, 255, 255, 0, 255};
  const SiteMap m = ok(parse(map_yaml({{"mode", "scale"}}), test::png(4, 1, 2, ga)));
  EXPECT_EQ(m.cells, (std::vector<SiteCell>{U, U, F, O}));
  EXPECT_EQ(m.values, (std::vector<std::uint8_t>{kNoMapValue, kNoMapValue, 0, 100}));
}

TEST(SiteMapImage, QuarterTurnYawRotatesAboutTheLowerLeftCorner) {
  // A 2 × 1 image (occupied, free), 1 m cells, lower-left corner at (10, 20), yaw +90°: the
  // map's x axis points along world +y, so it covers x in [9, 10], y in [20, 22].
  const SiteMap m =
      ok(parse(map_yaml({{"resolution", "1.0"},
                         {"origin", "[10.0, 20.0, " + exact(std::numbers::pi / 2) + "]"}}),
               pgm({{0, 255}})));
  EXPECT_EQ(m.width, 1);
  EXPECT_EQ(m.height, 2);
  EXPECT_NEAR(m.origin_x_m, 9.0, 1e-6);
  EXPECT_NEAR(m.origin_y_m, 20.0, 1e-6);
  EXPECT_EQ(m.at(0, 0), O);
  EXPECT_EQ(m.at(0, 1), F);
  EXPECT_TRUE(m.occupied_at(9.5, 20.5));
  EXPECT_FALSE(m.occupied_at(9.5, 21.5));
}

TEST(SiteMapImage, OddYawResamplesIntoTheWorldAlignedGrid) {
  // 10 × 10 occupied cells of 1 m turned 45° about (0, 0): a diamond of width 10·√2 in a 15 × 15
  // grid whose corners are unknown.
  const std::vector<std::vector<std::uint8_t>> black(10, std::vector<std::uint8_t>(10, 0));
  const SiteMap m =
      ok(parse(map_yaml({{"resolution", "1.0"},
                         {"origin", "[0.0, 0.0, " + exact(std::numbers::pi / 4) + "]"}}),
               pgm(black)));
  EXPECT_EQ(m.width, 15);
  EXPECT_EQ(m.height, 15);
  EXPECT_NEAR(m.origin_x_m, -10.0 / std::sqrt(2.0), 1e-6);
  EXPECT_NEAR(m.origin_y_m, 0.0, 1e-6);
  EXPECT_TRUE(m.occupied_at(0.0, 7.07));  // the diamond's centre
  EXPECT_TRUE(m.occupied_at(0.0, 0.8));   // near the bottom corner (the origin)
  EXPECT_EQ(m.state_at(-6.5, 0.5), U);    // lower-left grid corner: outside the source
  EXPECT_EQ(m.state_at(6.5, 13.5), U);    // upper-right grid corner
  // Nearest-centre resampling keeps the area (100 cells) up to the cells along the edges.
  EXPECT_NEAR(static_cast<double>(std::count(m.cells.begin(), m.cells.end(), O)), 100.0, 8.0);
}

TEST(SiteMapImage, YawAsWrittenByHandStillGivesTheQuarterTurnGrid) {
  // 1.5708 is 3.7e-6 rad off a quarter turn: the grid does not grow by a sliver of a cell.
  const SiteMap m = ok(
      parse(map_yaml({{"resolution", "1.0"}, {"origin", "[0, 0, 1.5708]"}}), pgm({{0, 255, 255}})));
  EXPECT_EQ(m.width, 1);
  EXPECT_EQ(m.height, 3);
  EXPECT_EQ(m.at(0, 0), O);
  EXPECT_EQ(m.at(0, 2), F);
}

TEST(SiteMapFile, LoadsTheImageRelativeToTheYaml) {
  const test::ScratchDir dir;
  std::filesystem::create_directories(dir.path / "img");
  dir.write("img/site.pgm", pgm({{0, 255}}));
  const auto yaml = dir.write("site.yaml", map_yaml({{"image", "img/site.pgm"}}));
  const SiteMap m = ok(load_site_map(yaml));
  EXPECT_EQ(m.cells, (std::vector<SiteCell>{O, F}));
  // An absolute path is used as it is.
  const auto abs =
      dir.write("abs.yaml", map_yaml({{"image", (dir.path / "img/site.pgm").string()}}));
  EXPECT_EQ(ok(load_site_map(abs)).cells, (std::vector<SiteCell>{O, F}));
}

TEST(SiteMapFile, ShippedWarehouseMap) {
  const SiteMap m = ok(load_site_map(AGV_SCENARIO_DIR "/maps/warehouse.yaml"));
  EXPECT_EQ(m.width, 1200);  // 60 m × 40 m at 5 cm
  EXPECT_EQ(m.height, 800);
  EXPECT_DOUBLE_EQ(m.resolution_m, 0.05);
  EXPECT_DOUBLE_EQ(m.origin_x_m, 0.0);
  EXPECT_DOUBLE_EQ(m.origin_y_m, 0.0);
  EXPECT_TRUE(m.occupied_at(0.1, 20.0));   // the west wall
  EXPECT_TRUE(m.occupied_at(30.0, 39.9));  // the north wall
  EXPECT_FALSE(m.occupied_at(30.0, 2.5));  // the cross aisle along the south wall
  EXPECT_EQ(m.state_at(-1.0, 20.0), U);
  const auto occupied = std::count(m.cells.begin(), m.cells.end(), O);
  EXPECT_GT(occupied, m.cells.size() / 10);  // walls and racks
  EXPECT_LT(occupied, m.cells.size() / 2);
}

// The reader's grid is what the route planner reads: the shipped map, viewed without a copy,
// plans from the cross aisle along the south wall to the far end of it, clear of every wall.
TEST(SiteMapFile, ShippedWarehouseMapPlansARoute) {
  const SiteMap m = ok(load_site_map(AGV_SCENARIO_DIR "/maps/warehouse.yaml"));
  RouteMapParams params;
  params.footprint_radius_m = 0.6;
  const RouteMap route_map = RouteMap::prepare(m.view(), params);
  ASSERT_EQ(route_map.problem(), "");
  const std::vector<Vec2> goal{{55.0, 2.5}};
  const RouteResult r = plan_route(route_map, RoutePlannerParams{}, Pose2{5.0, 2.5, 0.0}, goal);
  ASSERT_TRUE(r.ok()) << r.message;
  EXPECT_GE(r.route.length_m, 50.0);
  for (const Vec2& p : r.route.points) {
    EXPECT_FALSE(m.occupied_at(p.x, p.y)) << p.x << ", " << p.y;
  }
}

}  // namespace
}  // namespace agv
