// The OctoMap slice reader: a small OcTree made here, written as .bt and .ot, read back and
// sliced; z outside the tree, unreadable files and a tree of the wrong type.
#include <gtest/gtest.h>
#include <octomap/ColorOcTree.h>
#include <octomap/OcTree.h>

#include <string>

#include "sim/site_map.hpp"
#include "tests/sim/site_map_fixture.hpp"

namespace agv {
namespace {

constexpr double kRes = 0.1;

/// 1.0 × 0.5 × 0.3 m of free voxels from (0, 0, 0), except the column of cell (9, 4), which stays
/// unknown, and the occupied voxel of cell (5, 2) at z in [0.1, 0.2).
octomap::OcTree small_tree() {
  octomap::OcTree tree(kRes);
  for (int ix = 0; ix < 10; ++ix) {
    for (int iy = 0; iy < 5; ++iy) {
      for (int iz = 0; iz < 3; ++iz) {
        if (ix == 9 && iy == 4) continue;
        const bool occupied = ix == 5 && iy == 2 && iz == 1;
        tree.updateNode((ix + 0.5) * kRes, (iy + 0.5) * kRes, (iz + 0.5) * kRes, occupied);
      }
    }
  }
  return tree;
}

void expect_small_slice(const MapResult<SiteMap>& r, bool occupied_layer) {
  ASSERT_TRUE(r.ok()) << r.error().field << ": " << r.error().message;
  const SiteMap& m = r.value();
  EXPECT_EQ(m.width, 10);
  EXPECT_EQ(m.height, 5);
  EXPECT_NEAR(m.resolution_m, kRes, 1e-12);
  EXPECT_NEAR(m.origin_x_m, 0.0, 1e-9);
  EXPECT_NEAR(m.origin_y_m, 0.0, 1e-9);
  EXPECT_TRUE(m.values.empty());
  EXPECT_EQ(m.at(5, 2), occupied_layer ? SiteCell::occupied : SiteCell::free);
  EXPECT_EQ(m.at(9, 4), SiteCell::unknown);
  EXPECT_EQ(m.at(0, 0), SiteCell::free);
  EXPECT_EQ(m.at(9, 3), SiteCell::free);
  EXPECT_EQ(std::count(m.cells.begin(), m.cells.end(), SiteCell::free), occupied_layer ? 48 : 49);
  EXPECT_EQ(m.occupied_at(0.55, 0.25), occupied_layer);
}

TEST(SiteMapOctomap, BinaryFileSlices) {
  const test::ScratchDir dir;
  const auto path = dir.path / "small.bt";
  ASSERT_TRUE(small_tree().writeBinary(path.string()));
  expect_small_slice(load_octomap_slice(path, 0.15), true);
  expect_small_slice(load_octomap_slice(path, 0.05), false);
  expect_small_slice(load_octomap_slice(path, 0.0), false);  // the lowest voxel's bottom face
}

TEST(SiteMapOctomap, FullFileSlices) {
  const test::ScratchDir dir;
  const auto path = dir.path / "small.ot";
  ASSERT_TRUE(small_tree().write(path.string()));
  expect_small_slice(load_octomap_slice(path, 0.15), true);
  expect_small_slice(load_octomap_slice(path, 0.25), false);
}

TEST(SiteMapOctomap, HeightOutsideTheTree) {
  const test::ScratchDir dir;
  const auto path = dir.path / "small.bt";
  ASSERT_TRUE(small_tree().writeBinary(path.string()));
  for (const double z : {-0.01, 0.3, 5.0, std::nan("")}) {
    const MapResult<SiteMap> r = load_octomap_slice(path, z);
    ASSERT_FALSE(r.ok()) << z;
    EXPECT_EQ(r.error().field, "/z");
    EXPECT_NE(r.error().message.find("outside the OctoMap's heights [0, 0.3) m"), std::string::npos)
        << r.error().message;
  }
}

TEST(SiteMapOctomap, UnreadableFiles) {
  const test::ScratchDir dir;
  EXPECT_EQ(load_octomap_slice(dir.path / "none.bt", 0.0).error().field, "");
  const MapResult<SiteMap> garbage = load_octomap_slice(dir.write("g.ot", "not a tree"), 0.0);
  ASSERT_FALSE(garbage.ok());
  EXPECT_NE(garbage.error().message.find("not a readable OctoMap"), std::string::npos);
  // A .bt file cut short.
  const auto bt = dir.path / "small.bt";
  ASSERT_TRUE(small_tree().writeBinary(bt.string()));
  std::filesystem::resize_file(bt, std::filesystem::file_size(bt) - 10);
  const MapResult<SiteMap> cut = load_octomap_slice(bt, 0.15);
  ASSERT_FALSE(cut.ok());
  EXPECT_NE(cut.error().message.find("not a readable OctoMap"), std::string::npos);
  EXPECT_FALSE(load_octomap_slice(dir.write("empty.bt", ""), 0.0).ok());
}

TEST(SiteMapOctomap, EmptyTreeAndOtherTreeTypes) {
  const test::ScratchDir dir;
  const auto empty = dir.path / "empty.bt";
  ASSERT_TRUE(octomap::OcTree(kRes).writeBinary(empty.string()));
  EXPECT_EQ(load_octomap_slice(empty, 0.0).error(), (MapError{"", "the OctoMap has no voxels"}));
  octomap::ColorOcTree colour(kRes);
  colour.updateNode(0.05, 0.05, 0.05, true);
  const auto ot = dir.path / "colour.ot";
  ASSERT_TRUE(colour.write(ot.string()));
  const MapResult<SiteMap> r = load_octomap_slice(ot, 0.05);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().message, "the OctoMap file holds a ColorOcTree, not an OcTree");
}

TEST(SiteMapOctomap, SliceOverTheCellLimit) {
  // Two voxels 2 km apart at 0.1 m: a 20000 × 20000 slice, 400 M cells.
  octomap::OcTree tree(kRes);
  tree.updateNode(0.05, 0.05, 0.05, true);
  tree.updateNode(1999.95, 1999.95, 0.05, true);
  const test::ScratchDir dir;
  const auto path = dir.path / "wide.bt";
  ASSERT_TRUE(tree.writeBinary(path.string()));
  const MapResult<SiteMap> r = load_octomap_slice(path, 0.05);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("more than the limit of 100000000"), std::string::npos)
      << r.error().message;
}

}  // namespace
}  // namespace agv
