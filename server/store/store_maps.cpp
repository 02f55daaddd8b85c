// The site maps table over a connection of its own (map_store.hpp).
#include "server/store/map_store.hpp"

#include <SQLiteCpp/SQLiteCpp.h>

#include <chrono>
#include <limits>
#include <utility>

namespace agv {

namespace {

constexpr int kBusyTimeoutMs = 5000;  // as StoreOptions::busy_timeout_ms: wait for the other lock

constexpr const char* kInfoColumns =
    "name, width, height, resolution_m, origin_x_m, origin_y_m, updated_at_ms, length(image)";

SQLite::Database connect(const std::string& db_path, int flags) {
  SQLite::Database db(db_path, flags);
  db.setBusyTimeout(kBusyTimeoutMs);
  return db;
}

MapRecord read_info(const SQLite::Statement& st) {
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

Problem failed(const char* what, const std::exception& e) {
  return Problem::of(Problem::Kind::unavailable, std::string(what) + ": " + e.what());
}

std::int64_t now_ms() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

}  // namespace

Result<bool> put_stored_map(const std::string& db_path, const MapRecord& m) {
  if (m.name.empty() || m.image.empty() || m.width <= 0 || m.height <= 0 ||
      !(m.resolution_m > 0.0) ||
      m.image.size() > static_cast<std::size_t>(std::numeric_limits<int>::max()))
    return Problem::of(Problem::Kind::invalid, "a stored map needs a name, an image and a size");
  try {
    SQLite::Database db = connect(db_path, SQLite::OPEN_READWRITE);
    SQLite::Transaction txn(db, SQLite::TransactionBehavior::IMMEDIATE);
    SQLite::Statement chk(db, "SELECT 1 FROM maps WHERE name = ?");
    chk.bind(1, m.name);
    const bool existed = chk.executeStep();
    chk.reset();
    SQLite::Statement st(db,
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
    st.bind(9, now_ms());
    st.exec();
    txn.commit();
    return !existed;
  } catch (const std::exception& e) {
    return failed("put_stored_map", e);
  }
}

Result<std::optional<MapRecord>> get_stored_map(const std::string& db_path,
                                                const std::string& name) {
  try {
    SQLite::Database db = connect(db_path, SQLite::OPEN_READONLY);
    SQLite::Statement st(
        db, std::string("SELECT ") + kInfoColumns + ", yaml, image FROM maps WHERE name = ?");
    st.bind(1, name);
    if (!st.executeStep()) return std::optional<MapRecord>{};
    MapRecord m = read_info(st);
    m.yaml = st.getColumn(8).getString();
    const SQLite::Column image = st.getColumn(9);
    const auto* p = static_cast<const std::uint8_t*>(image.getBlob());
    if (p != nullptr && image.getBytes() > 0) m.image.assign(p, p + image.getBytes());
    return std::optional<MapRecord>{std::move(m)};
  } catch (const std::exception& e) {
    return failed("get_stored_map", e);
  }
}

Result<std::vector<MapRecord>> list_stored_maps(const std::string& db_path) {
  try {
    SQLite::Database db = connect(db_path, SQLite::OPEN_READONLY);
    SQLite::Statement st(db, std::string("SELECT ") + kInfoColumns + " FROM maps ORDER BY name");
    std::vector<MapRecord> out;
    while (st.executeStep()) out.push_back(read_info(st));
    return out;
  } catch (const std::exception& e) {
    return failed("list_stored_maps", e);
  }
}

}  // namespace agv
