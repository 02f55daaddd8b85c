#pragma once
// The site maps a scenario's "world": {"map": "<name>"} can name, and how a name resolves: first
// the maps stored in the database (a lookup the station installs at start), then the map_server
// files <dir>/<name>.yaml of the catalog's folders in the order they were added (a scenario
// file's own maps/ folder is added when the file is loaded). A resolved map is kept, shared, until
// forget(name) (a stored map replaced over REST). One catalog per process (map_catalog()); it is
// thread-safe.
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "server/core/result.hpp"
#include "sim/site_map.hpp"

namespace agv {

/// A map name: 1 to 64 characters of A-Z, a-z, 0-9, '_' and '-' (a file name and a URL segment
/// as it is: no dots, no slashes).
bool valid_map_name(std::string_view name);

class MapCatalog {
 public:
  /// A stored map by name: the map, or nullopt when none is stored under it; a Problem when the
  /// store fails.
  using StoredLookup =
      std::function<Result<std::optional<std::shared_ptr<const SiteMap>>>(const std::string&)>;

  /// Adds a folder of <name>.yaml files (searched after the ones added before; added once).
  void add_directory(const std::filesystem::path& dir);
  /// Installs the lookup of stored maps (searched before the folders); empty = none.
  void set_stored_lookup(StoredLookup lookup);
  /// The map named `name`: not_found naming it when no source has it; invalid when the name is
  /// not a map name or its files are not a map (the MapError's sentence). A failing stored
  /// lookup falls through to the folders, and is the answer only when no folder has the name.
  Result<std::shared_ptr<const SiteMap>> find(const std::string& name);
  /// Drops the kept copy of `name` (the next find reads it again).
  void forget(const std::string& name);
  /// The folders' map names (file stems of valid names), sorted.
  std::vector<std::string> file_map_names() const;

 private:
  Result<std::shared_ptr<const SiteMap>> read(const std::string& name);

  mutable std::mutex mutex_;
  std::vector<std::filesystem::path> dirs_;
  StoredLookup stored_;
  std::map<std::string, std::shared_ptr<const SiteMap>, std::less<>> kept_;
};

/// The process's catalog.
MapCatalog& map_catalog();

}  // namespace agv
