// parse_octomap_slice / load_octomap_slice: a site map from a horizontal slice of an OctoMap
// OcTree (.bt binary or .ot full file), by liboctomap's own readers.
#include <octomap/OcTree.h>

#include <cmath>
#include <memory>
#include <sstream>
#include <string>

#include "sim/site_map.hpp"

namespace agv {
namespace {

/// The first line of a .bt file (OctoMap's writeBinary); a .ot file starts "# Octomap OcTree file".
constexpr std::string_view kBinaryHeader = "# Octomap OcTree binary file";

std::string str(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

/// The tree in a .bt or .ot file's bytes (told apart by the first line), or why not.
MapResult<std::shared_ptr<octomap::OcTree>> read_tree(std::span<const std::uint8_t> bytes) {
  const std::string text(reinterpret_cast<const char*>(bytes.data()), bytes.size());
  std::istringstream in(text, std::ios::binary);
  if (text.starts_with(kBinaryHeader)) {
    auto tree = std::make_shared<octomap::OcTree>(0.1);  // readBinary sets the file's resolution
    if (tree->readBinary(in)) return tree;
    return MapError{"", "not a readable OctoMap binary (.bt) file"};
  }
  std::shared_ptr<octomap::AbstractOcTree> any(octomap::AbstractOcTree::read(in));
  if (!any) return MapError{"", "not a readable OctoMap .bt or .ot file"};
  auto tree = std::dynamic_pointer_cast<octomap::OcTree>(any);
  if (!tree)
    return MapError{"", "the OctoMap file holds a " + any->getTreeType() + ", not an OcTree"};
  return tree;
}

}  // namespace

MapResult<SiteMap> parse_octomap_slice(std::span<const std::uint8_t> bytes, double z_m) {
  MapResult<std::shared_ptr<octomap::OcTree>> read = read_tree(bytes);
  if (!read.ok()) return read.error();
  const octomap::OcTree& tree = *read.value();
  if (tree.size() == 0) return MapError{"", "the OctoMap has no voxels"};
  double min_x = 0, min_y = 0, min_z = 0, max_x = 0, max_y = 0, max_z = 0;
  tree.getMetricMin(min_x, min_y, min_z);
  tree.getMetricMax(max_x, max_y, max_z);
  if (!(z_m >= min_z && z_m < max_z)) {
    return MapError{"/z", "z = " + str(z_m) + " m is outside the OctoMap's heights [" + str(min_z) +
                              ", " + str(max_z) + ") m"};
  }
  const double res = tree.getResolution();
  const double nx = std::round((max_x - min_x) / res), ny = std::round((max_y - min_y) / res);
  if (nx * ny > static_cast<double>(kMaxMapCells)) {
    return MapError{"", "the OctoMap's slice has " +
                            std::to_string(static_cast<long long>(nx * ny)) +
                            " cells, more than the limit of " + std::to_string(kMaxMapCells)};
  }
  SiteMap map = blank_site_map(res, min_x, min_y, static_cast<int>(nx), static_cast<int>(ny));
  for (int iy = 0; iy < map.height; ++iy) {
    const double y = min_y + (iy + 0.5) * res;
    for (int ix = 0; ix < map.width; ++ix) {
      const octomap::OcTreeNode* node = tree.search(min_x + (ix + 0.5) * res, y, z_m);
      if (node == nullptr) continue;
      map.cells[map.index(ix, iy)] =
          tree.isNodeOccupied(node) ? SiteCell::occupied : SiteCell::free;
    }
  }
  return map;
}

MapResult<SiteMap> load_octomap_slice(const std::filesystem::path& path, double z_m) {
  MapResult<std::vector<std::uint8_t>> bytes = read_map_file(path, "");
  if (!bytes.ok()) return bytes.error();
  return parse_octomap_slice(bytes.value(), z_m);
}

}  // namespace agv
