#pragma once
// A site's map as a dense, world-aligned 2D grid (SiteMap), and its readers: the ROS map_server
// format (a YAML file naming an image: PGM, PNG or BMP) and a z slice of an OctoMap (.bt or .ot).
// Every reader returns a value or a MapError (a sentence and the field it concerns); none throws.
// The file format, the pixel rule and the limits are written down in docs/maps.md.
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <variant>
#include <vector>

#include "control/site_grid.hpp"

namespace agv {

/// How map_server turns a pixel into a cell (the YAML key `mode`).
enum class MapMode : std::uint8_t {
  trinary,  ///< free / occupied / unknown by the two thresholds (map_server's default)
  scale,    ///< as trinary, and the cells between the thresholds keep an occupancy percentage
  raw,      ///< the pixel value itself (0..100 = occupancy percent, above = unknown)
};

/// The largest grid a reader builds: 100 M cells. The site target is 300 m × 200 m at 5 cm
/// (24 M cells); 100 M leaves 4× headroom (e.g. 500 m × 500 m at 5 cm) while the decoded image
/// (at most 4 bytes a pixel, 400 MB) and the grid (2 bytes a cell) stay well inside the memory
/// of a small server. A larger image is refused before it is decoded.
inline constexpr std::size_t kMaxMapCells = 100'000'000;

/// `SiteMap::values` of a cell that has no value (unknown in scale mode, outside the source image
/// after a yaw resampling).
inline constexpr std::uint8_t kNoMapValue = 255;

/// A dense, world-aligned occupancy grid. Cell (ix, iy) covers [origin_x_m + ix·res,
/// origin_x_m + (ix+1)·res) × [origin_y_m + iy·res, ...); row iy = 0 is the lowest y (the image's
/// last row). Cells are row-major: index = iy·width + ix.
struct SiteMap {
  double resolution_m = 0.05;  ///< cell edge (m)
  double origin_x_m = 0.0;     ///< world x of cell (0, 0)'s lower-left corner
  double origin_y_m = 0.0;     ///< world y of cell (0, 0)'s lower-left corner
  int width = 0;               ///< cells along x
  int height = 0;              ///< cells along y
  MapMode mode = MapMode::trinary;
  std::vector<SiteCell> cells;  ///< width·height states
  /// Empty in trinary mode (and for OctoMap slices). scale: the occupancy percentage 0..100 of
  /// every cell (0 free, 100 occupied, kNoMapValue where unknown); raw: the pixel value 0..255.
  std::vector<std::uint8_t> values;

  std::size_t index(int ix, int iy) const {
    return static_cast<std::size_t>(iy) * static_cast<std::size_t>(width) +
           static_cast<std::size_t>(ix);
  }
  SiteCell at(int ix, int iy) const { return cells[index(ix, iy)]; }
  /// The state of the cell holding world point (x, y); unknown outside the map (or for NaN).
  SiteCell state_at(double x, double y) const {
    const double fx = (x - origin_x_m) / resolution_m;
    const double fy = (y - origin_y_m) / resolution_m;
    // Written so that NaN fails every comparison and lands outside.
    if (!(fx >= 0.0 && fy >= 0.0 && fx < width && fy < height)) return SiteCell::unknown;
    return cells[index(static_cast<int>(fx), static_cast<int>(fy))];
  }
  /// True when the cell holding (x, y) is occupied; false outside the map.
  bool occupied_at(double x, double y) const { return state_at(x, y) == SiteCell::occupied; }
  /// The cells as control/ reads them (the route planner); valid while this map lives.
  SiteGridView view() const {
    return SiteGridView{cells, width, height, resolution_m, Vec2{origin_x_m, origin_y_m}};
  }
};

/// A map of width × height cells, every one `fill`; `values` is sized (kNoMapValue) unless the
/// mode is trinary.
SiteMap blank_site_map(double resolution_m, double origin_x_m, double origin_y_m, int width,
                       int height, MapMode mode = MapMode::trinary,
                       SiteCell fill = SiteCell::unknown);

/// Why a map could not be read: `field` is a JSON-Pointer-like name of the YAML key (or reader
/// argument) at fault ("/resolution", "/image", "/z"; "" = the file as a whole).
struct MapError {
  std::string field;
  std::string message;
  bool operator==(const MapError&) const = default;
};

/// A value or the MapError that prevented it.
template <class T>
class [[nodiscard]] MapResult {
 public:
  MapResult(T value) : v_(std::move(value)) {}
  MapResult(MapError error) : v_(std::move(error)) {}
  bool ok() const { return std::holds_alternative<T>(v_); }
  const T& value() const& { return std::get<T>(v_); }
  T&& value() && { return std::get<T>(std::move(v_)); }
  const MapError& error() const { return std::get<MapError>(v_); }

 private:
  std::variant<T, MapError> v_;
};

/// The keys of a map_server YAML file, checked.
struct MapMetadata {
  std::string image;          ///< image path as written (relative to the YAML file's folder)
  double resolution_m = 0.0;  ///< m per pixel, > 0
  double origin_x_m = 0.0;    ///< world pose of the image's lower-left pixel corner
  double origin_y_m = 0.0;
  double origin_yaw_rad = 0.0;  ///< rotation of the image about that corner (counter-clockwise)
  bool negate = false;          ///< true: white is occupied
  double occupied_thresh = 0.65;
  double free_thresh = 0.25;
  MapMode mode = MapMode::trinary;
};

/// Reads and checks the YAML text of a map_server map (no file access).
MapResult<MapMetadata> parse_map_metadata(std::string_view yaml_text);

/// Decodes an image (PGM, PPM, PNG or BMP bytes) into a grid by map_server's pixel rule; a yaw
/// other than 0 is resampled into the world-aligned grid (nearest cell centre).
MapResult<SiteMap> decode_map_image(const MapMetadata& meta, std::span<const std::uint8_t> image);

/// A map_server map from memory: the YAML text and the bytes of the image it names (the YAML's
/// `image` key must be present but is not opened).
MapResult<SiteMap> parse_site_map(std::string_view yaml_text, std::span<const std::uint8_t> image);

/// A map_server map from its YAML file; the image path is taken relative to the YAML's folder.
MapResult<SiteMap> load_site_map(const std::filesystem::path& yaml_path);

/// The slice at height z_m of an OctoMap OcTree, from the bytes of a .bt (binary) or .ot (full)
/// file: occupied / free where the voxel holding (x, y, z_m) is, unknown where no voxel is. The
/// grid covers the tree's bounding box at the tree's resolution.
MapResult<SiteMap> parse_octomap_slice(std::span<const std::uint8_t> bytes, double z_m);

/// parse_octomap_slice of a .bt or .ot file.
MapResult<SiteMap> load_octomap_slice(const std::filesystem::path& path, double z_m);

/// The whole of a file, or a MapError naming `field` when it cannot be read.
MapResult<std::vector<std::uint8_t>> read_map_file(const std::filesystem::path& path,
                                                   std::string_view field);

}  // namespace agv
