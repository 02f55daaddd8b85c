// The process's site map catalog: stored maps first, then map_server files (map_catalog.hpp).
#include "server/scenario/map_catalog.hpp"

#include <algorithm>
#include <system_error>
#include <utility>

namespace agv {

bool valid_map_name(std::string_view name) {
  if (name.empty() || name.size() > 64) return false;
  return std::all_of(name.begin(), name.end(), [](char c) {
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' ||
           c == '-';
  });
}

void MapCatalog::add_directory(const std::filesystem::path& dir) {
  std::error_code ec;
  std::filesystem::path canonical = std::filesystem::weakly_canonical(dir, ec);
  if (ec) canonical = dir;
  const std::lock_guard lock(mutex_);
  if (std::find(dirs_.begin(), dirs_.end(), canonical) == dirs_.end()) dirs_.push_back(canonical);
}

void MapCatalog::set_stored_lookup(StoredLookup lookup) {
  const std::lock_guard lock(mutex_);
  stored_ = std::move(lookup);
  kept_.clear();
}

void MapCatalog::forget(const std::string& name) {
  const std::lock_guard lock(mutex_);
  kept_.erase(name);
}

Result<std::shared_ptr<const SiteMap>> MapCatalog::find(const std::string& name) {
  if (!valid_map_name(name))
    return Problem::of(Problem::Kind::invalid,
                       "'" + name + "' is not a map name (1 to 64 of A-Z a-z 0-9 _ -)");
  {
    const std::lock_guard lock(mutex_);
    if (const auto it = kept_.find(name); it != kept_.end()) return it->second;
  }
  auto found = read(name);
  if (found) {
    const std::lock_guard lock(mutex_);
    kept_[name] = *found;
  }
  return found;
}

Result<std::shared_ptr<const SiteMap>> MapCatalog::read(const std::string& name) {
  StoredLookup stored;
  std::vector<std::filesystem::path> dirs;
  {
    const std::lock_guard lock(mutex_);
    stored = stored_;
    dirs = dirs_;
  }
  // A failing store does not hide the files; it is the answer only when no file has the name.
  std::optional<Problem> store_problem;
  if (stored) {
    auto hit = stored(name);
    if (!hit)
      store_problem = hit.problem();
    else if (*hit)
      return **hit;
  }
  for (const auto& dir : dirs) {
    const std::filesystem::path yaml = dir / (name + ".yaml");
    std::error_code ec;
    if (!std::filesystem::is_regular_file(yaml, ec)) continue;
    auto map = load_site_map(yaml);
    if (!map.ok())
      return Problem::of(Problem::Kind::invalid, "map '" + name + "' (" + yaml.string() +
                                                     "): " + map.error().field + ": " +
                                                     map.error().message);
    return std::shared_ptr<const SiteMap>(std::make_shared<SiteMap>(std::move(map).value()));
  }
  if (store_problem) return *store_problem;
  return Problem::of(Problem::Kind::not_found, "no map named '" + name + "'");
}

std::vector<std::string> MapCatalog::file_map_names() const {
  std::vector<std::filesystem::path> dirs;
  {
    const std::lock_guard lock(mutex_);
    dirs = dirs_;
  }
  std::vector<std::string> names;
  for (const auto& dir : dirs) {
    std::error_code ec;
    for (std::filesystem::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
      const auto& p = it->path();
      if (p.extension() != ".yaml" || !valid_map_name(p.stem().string())) continue;
      names.push_back(p.stem().string());
    }
  }
  std::sort(names.begin(), names.end());
  names.erase(std::unique(names.begin(), names.end()), names.end());
  return names;
}

MapCatalog& map_catalog() {
  static MapCatalog catalog;
  return catalog;
}

}  // namespace agv
