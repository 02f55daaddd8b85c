#pragma once
// The site maps table (migrations/0002_maps.sql), by name, as uploaded: the map_server YAML text,
// the image bytes it names, and the facts a list shows without decoding. Each call opens its own
// short-lived connection to the store's file (as SampleWriter keeps its own), so the table needs
// nothing of RunStore but its path; a PUT is one statement, so nothing is ever half-stored.
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "server/core/result.hpp"

namespace agv {

struct MapRecord {
  std::string name;
  std::string yaml;                 ///< empty in a list
  std::vector<std::uint8_t> image;  ///< empty in a list
  std::size_t image_bytes = 0;      ///< the image's size, also in a list
  int width = 0;                    ///< cells along x
  int height = 0;                   ///< cells along y
  double resolution_m = 0.0;
  double origin_x_m = 0.0;  ///< world x of the lower-left corner of cell (0, 0)
  double origin_y_m = 0.0;
  std::int64_t updated_at_ms = 0;
};

/// Inserts or replaces the map `m.name`; true when it was new. Problems: invalid (an empty name
/// or image, a size that is not positive), unavailable (the database failed).
Result<bool> put_stored_map(const std::string& db_path, const MapRecord& m);
/// The map with its YAML and image; nullopt when none is stored under `name`.
Result<std::optional<MapRecord>> get_stored_map(const std::string& db_path,
                                                const std::string& name);
/// Every stored map without its YAML and image, by name.
Result<std::vector<MapRecord>> list_stored_maps(const std::string& db_path);

}  // namespace agv
