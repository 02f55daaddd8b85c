// The site maps table (migrations/0003_maps.sql): RunStore's maps, by name.
#include <limits>

#include "server/core/clock.hpp"
#include "server/store/run_store.hpp"
#include "server/store/store_detail.hpp"

namespace agv {

using namespace store_detail;

namespace {

constexpr const char* kMapInfoColumns =
    "name, width, height, resolution_m, origin_x_m, origin_y_m, updated_at_ms, length(image)";

MapRecord read_map_info(const SQLite::Statement& st) {
  MapRecord m;
  m.name = st.getColumn(0).getString();
  m.width = st.getColumn(1).getInt();
  m.height = st.getColumn(2).getInt();
  m.resolution_m = st.getColumn(3).getDouble();
  m.origin_x_m = st.getColumn(4).getDouble();
  m.origin_y_m = st.getColumn(5).getDouble();
  m.updated_at_ms = st.getColumn(6).getInt64();
  m.image_bytes = static_cast<std::size_t>(st.getColumn(7).getInt64());
  return m;
}

MapRecord read_map(const SQLite::Statement& st) {
  MapRecord m = read_map_info(st);
  m.yaml = st.getColumn(8).getString();
  m.image = read_blob(st, 9);
  return m;
}

bool storable(const MapRecord& m) {
  return !m.name.empty() && !m.image.empty() && m.width > 0 && m.height > 0 &&
         m.resolution_m > 0.0 &&
         m.image.size() <= static_cast<std::size_t>(std::numeric_limits<int>::max());
}

}  // namespace

Result<bool> RunStore::put_map(const MapRecord& m) {
  if (!storable(m))
    return Problem::of(Problem::Kind::invalid, "a stored map needs a name, an image and a size");
  return guarded<Result<bool>>("put_map", database_error(), [&]() -> Result<bool> {
    std::lock_guard lock(mutex_);
    // IMMEDIATE: the write lock first, so the check and the write see the same database (see
    // store_grid).
    SQLite::Transaction txn(*db_, SQLite::TransactionBehavior::IMMEDIATE);
    const bool existed =
        select_one(*db_, "SELECT 1 FROM maps WHERE name = ?", m.name, [](const SQLite::Statement&) {
          return true;
        }).has_value();
    SQLite::Statement st(*db_,
                         "INSERT INTO maps (name, yaml, image, width, height, resolution_m, "
                         "origin_x_m, origin_y_m, updated_at_ms) VALUES (?, ?, ?, ?, ?, ?, ?, ?, "
                         "?) ON CONFLICT (name) DO UPDATE SET yaml = excluded.yaml, "
                         "image = excluded.image, width = excluded.width, "
                         "height = excluded.height, resolution_m = excluded.resolution_m, "
                         "origin_x_m = excluded.origin_x_m, origin_y_m = excluded.origin_y_m, "
                         "updated_at_ms = excluded.updated_at_ms");
    st.bind(1, m.name);
    st.bind(2, m.yaml);
    st.bindNoCopy(3, m.image.data(), static_cast<int>(m.image.size()));
    st.bind(4, m.width);
    st.bind(5, m.height);
    st.bind(6, m.resolution_m);
    st.bind(7, m.origin_x_m);
    st.bind(8, m.origin_y_m);
    st.bind(9, wall_ms());
    st.exec();
    txn.commit();
    return !existed;
  });
}

Result<std::optional<MapRecord>> RunStore::get_map(const std::string& name) {
  using Found = Result<std::optional<MapRecord>>;
  return guarded<Found>("get_map", database_error(), [&]() -> Found {
    std::lock_guard lock(mutex_);
    return select_one(
        *db_, std::string("SELECT ") + kMapInfoColumns + ", yaml, image FROM maps WHERE name = ?",
        name, read_map);
  });
}

Result<std::vector<MapRecord>> RunStore::list_maps() {
  using Maps = Result<std::vector<MapRecord>>;
  return guarded<Maps>("list_maps", database_error(), [&]() -> Maps {
    std::lock_guard lock(mutex_);
    return select_all(*db_, std::string("SELECT ") + kMapInfoColumns + " FROM maps ORDER BY name",
                      read_map_info);
  });
}

}  // namespace agv
