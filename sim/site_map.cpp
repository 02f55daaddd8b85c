// The map_server YAML reader (parse_map_metadata) and the file wrappers of the site map readers:
// every key's type and range check, and the rule that the image path is relative to the YAML's
// folder. The image decoding is in site_map_image.cpp, the OctoMap slice in site_map_octomap.cpp.
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <fstream>
#include <optional>
#include <utility>

#include "sim/site_map.hpp"

namespace agv {
namespace {

MapError key_error(std::string_view key, std::string message) {
  return MapError{"/" + std::string(key), std::move(message)};
}

/// The text of a node as written, for messages ("a sequence", "a mapping" for the others).
std::string shown(const YAML::Node& node) {
  if (node.IsScalar()) return "'" + node.Scalar() + "'";
  if (node.IsSequence()) return "a sequence";
  if (node.IsMap()) return "a mapping";
  return "null";
}

std::optional<double> finite_number(const YAML::Node& node) {
  double v = 0.0;
  if (!node.IsScalar() || !YAML::convert<double>::decode(node, v) || !std::isfinite(v)) {
    return std::nullopt;
  }
  return v;
}

std::optional<MapError> read_image(const YAML::Node& doc, MapMetadata& out) {
  const YAML::Node node = doc["image"];
  if (!node.IsScalar() || node.Scalar().empty()) {
    return key_error("image", "image has to be the image file's path, not " + shown(node));
  }
  out.image = node.Scalar();
  return std::nullopt;
}

std::optional<MapError> read_resolution(const YAML::Node& doc, MapMetadata& out) {
  const std::optional<double> v = finite_number(doc["resolution"]);
  if (!v || *v <= 0.0) {
    return key_error("resolution", "resolution has to be a finite number > 0 (m per pixel), not " +
                                       shown(doc["resolution"]));
  }
  out.resolution_m = *v;
  return std::nullopt;
}

std::optional<MapError> read_origin(const YAML::Node& doc, MapMetadata& out) {
  const YAML::Node node = doc["origin"];
  const std::string rule = "origin has to be [x, y, yaw]: 3 finite numbers (m, m, rad), not ";
  if (!node.IsSequence() || node.size() != 3) return key_error("origin", rule + shown(node));
  double xyz[3] = {};
  for (std::size_t i = 0; i < 3; ++i) {
    const std::optional<double> v = finite_number(node[i]);
    if (!v)
      return key_error("origin", rule + "element " + std::to_string(i) + " " + shown(node[i]));
    xyz[i] = *v;
  }
  out.origin_x_m = xyz[0];
  out.origin_y_m = xyz[1];
  out.origin_yaw_rad = xyz[2];
  return std::nullopt;
}

/// negate is 0 or 1; true and false are accepted too (map_server reads either).
std::optional<MapError> read_negate(const YAML::Node& doc, MapMetadata& out) {
  const YAML::Node node = doc["negate"];
  int i = -1;
  bool b = false;
  if (node.IsScalar() && YAML::convert<int>::decode(node, i) && (i == 0 || i == 1)) {
    out.negate = i == 1;
  } else if (node.IsScalar() && YAML::convert<bool>::decode(node, b)) {
    out.negate = b;
  } else {
    return key_error("negate", "negate has to be 0 or 1, not " + shown(node));
  }
  return std::nullopt;
}

/// Both thresholds are probabilities in [0, 1], and free_thresh < occupied_thresh.
std::optional<MapError> read_thresholds(const YAML::Node& doc, MapMetadata& out) {
  const std::pair<const char*, double MapMetadata::*> keys[] = {
      {"occupied_thresh", &MapMetadata::occupied_thresh},
      {"free_thresh", &MapMetadata::free_thresh}};
  for (const auto& [key, field] : keys) {
    const std::optional<double> v = finite_number(doc[key]);
    if (!v || *v < 0.0 || *v > 1.0) {
      return key_error(key,
                       std::string(key) + " has to be a number in [0, 1], not " + shown(doc[key]));
    }
    out.*field = *v;
  }
  if (out.free_thresh >= out.occupied_thresh) {
    return key_error("free_thresh", "free_thresh (" + std::to_string(out.free_thresh) +
                                        ") has to be below occupied_thresh (" +
                                        std::to_string(out.occupied_thresh) + ")");
  }
  return std::nullopt;
}

/// mode is optional: trinary when absent.
std::optional<MapError> read_mode(const YAML::Node& doc, MapMetadata& out) {
  const YAML::Node node = doc["mode"];
  if (!node.IsDefined()) return std::nullopt;
  const std::string text = node.IsScalar() ? node.Scalar() : "";
  if (text == "trinary") {
    out.mode = MapMode::trinary;
  } else if (text == "scale") {
    out.mode = MapMode::scale;
  } else if (text == "raw") {
    out.mode = MapMode::raw;
  } else {
    return key_error("mode", "mode has to be trinary, scale or raw, not " + shown(node));
  }
  return std::nullopt;
}

}  // namespace

SiteMap blank_site_map(double resolution_m, double origin_x_m, double origin_y_m, int width,
                       int height, MapMode mode, SiteCell fill) {
  SiteMap map;
  map.resolution_m = resolution_m;
  map.origin_x_m = origin_x_m;
  map.origin_y_m = origin_y_m;
  map.width = width;
  map.height = height;
  map.mode = mode;
  map.cells.assign(static_cast<std::size_t>(width) * static_cast<std::size_t>(height), fill);
  if (mode != MapMode::trinary) map.values.assign(map.cells.size(), kNoMapValue);
  return map;
}

MapResult<MapMetadata> parse_map_metadata(std::string_view yaml_text) {
  YAML::Node doc;
  try {
    doc = YAML::Load(std::string(yaml_text));
  } catch (const YAML::Exception& e) {
    return MapError{"", "the map YAML does not parse (line " + std::to_string(e.mark.line + 1) +
                            ", column " + std::to_string(e.mark.column + 1) + "): " + e.msg};
  }
  if (!doc.IsMap()) return MapError{"", "the map YAML has to be a mapping of keys to values"};
  for (const char* key :
       {"image", "resolution", "origin", "negate", "occupied_thresh", "free_thresh"}) {
    if (!doc[key].IsDefined()) return key_error(key, std::string("the key ") + key + " is missing");
  }
  MapMetadata meta;
  using Reader = std::optional<MapError> (*)(const YAML::Node&, MapMetadata&);
  for (const Reader read :
       {read_image, read_resolution, read_origin, read_negate, read_thresholds, read_mode}) {
    if (std::optional<MapError> error = read(doc, meta)) return std::move(*error);
  }
  return meta;
}

MapResult<SiteMap> parse_site_map(std::string_view yaml_text, std::span<const std::uint8_t> image) {
  MapResult<MapMetadata> meta = parse_map_metadata(yaml_text);
  if (!meta.ok()) return meta.error();
  return decode_map_image(meta.value(), image);
}

MapResult<std::vector<std::uint8_t>> read_map_file(const std::filesystem::path& path,
                                                   std::string_view field) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    return MapError{std::string(field), "no file at " + path.string()};
  }
  const std::uintmax_t size = std::filesystem::file_size(path, ec);
  std::ifstream in(path, std::ios::binary);
  std::vector<std::uint8_t> bytes(ec ? 0 : size);
  in.read(reinterpret_cast<char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
  if (ec || !in) return MapError{std::string(field), "cannot read " + path.string()};
  return bytes;
}

MapResult<SiteMap> load_site_map(const std::filesystem::path& yaml_path) {
  MapResult<std::vector<std::uint8_t>> yaml = read_map_file(yaml_path, "");
  if (!yaml.ok()) return yaml.error();
  const std::vector<std::uint8_t>& text = yaml.value();
  MapResult<MapMetadata> meta =
      parse_map_metadata(std::string_view(reinterpret_cast<const char*>(text.data()), text.size()));
  if (!meta.ok()) return meta.error();
  // An absolute image path stays as it is; a relative one is relative to the YAML's folder.
  const std::filesystem::path image_path = yaml_path.parent_path() / meta.value().image;
  MapResult<std::vector<std::uint8_t>> image = read_map_file(image_path, "/image");
  if (!image.ok()) return image.error();
  return decode_map_image(meta.value(), image.value());
}

}  // namespace agv
