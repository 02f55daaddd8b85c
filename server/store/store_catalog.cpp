// The saved catalog beside the runs: missions (id, name, definition), scenarios (by name) and
// each run's final occupancy grid.
#include <limits>

#include "server/core/clock.hpp"
#include "server/store/run_store.hpp"
#include "server/store/store_detail.hpp"

namespace agv {

using namespace store_detail;

// --- missions -----------------------------------------------------------------------------------

namespace {

constexpr const char* kMissionColumns = "id, name, definition_json, created_at_ms, updated_at_ms";

MissionRecord read_mission(const SQLite::Statement& st) {
  return {st.getColumn(0).getString(), st.getColumn(1).getString(), parse_json(st, 2),
          st.getColumn(3).getInt64(), st.getColumn(4).getInt64()};
}

}  // namespace

std::optional<MissionRecord> RunStore::create_mission(const std::string& name,
                                                      const nlohmann::json& definition) {
  return guarded(
      "create_mission", std::optional<MissionRecord>{}, [&]() -> std::optional<MissionRecord> {
        MissionRecord m{{}, name, definition, wall_ms(), 0};
        m.updated_at_ms = m.created_at_ms;
        const std::string text = definition.dump();
        std::lock_guard lock(mutex_);
        m.id = new_id('m');
        exec(*db_,
             std::string("INSERT INTO missions (") + kMissionColumns + ") VALUES (?, ?, ?, ?, ?)",
             m.id, m.name, text, m.created_at_ms, m.updated_at_ms);
        return m;
      });
}

std::optional<MissionRecord> RunStore::get_mission(const std::string& id) {
  return guarded("get_mission", std::optional<MissionRecord>{}, [&] {
    std::lock_guard lock(mutex_);
    return select_one(*db_,
                      std::string("SELECT ") + kMissionColumns + " FROM missions WHERE id = ?", id,
                      read_mission);
  });
}

std::vector<MissionRecord> RunStore::list_missions() {
  return guarded("list_missions", std::vector<MissionRecord>{}, [&] {
    std::lock_guard lock(mutex_);
    return select_all(*db_,
                      std::string("SELECT ") + kMissionColumns + " FROM missions ORDER BY id DESC",
                      read_mission);
  });
}

bool RunStore::update_mission(const std::string& id, const std::string& name,
                              const nlohmann::json& definition) {
  return guarded("update_mission", false, [&] {
    const std::string text = definition.dump();
    std::lock_guard lock(mutex_);
    return exec(*db_,
                "UPDATE missions SET name = ?, definition_json = ?, updated_at_ms = ? "
                "WHERE id = ?",
                name, text, wall_ms(), id) == 1;
  });
}

bool RunStore::delete_mission(const std::string& id) {
  return guarded("delete_mission", false, [&] {
    std::lock_guard lock(mutex_);
    return exec(*db_, "DELETE FROM missions WHERE id = ?", id) == 1;
  });
}

// --- scenarios ----------------------------------------------------------------------------------

namespace {

constexpr const char* kSelectScenarios =
    "SELECT name, definition_json, updated_at_ms FROM scenarios";

ScenarioRecord read_scenario(const SQLite::Statement& st) {
  return {st.getColumn(0).getString(), parse_json(st, 1), st.getColumn(2).getInt64()};
}

}  // namespace

bool RunStore::put_scenario(const std::string& name, const nlohmann::json& definition) {
  if (name.empty()) return false;
  return guarded("put_scenario", false, [&] {
    const std::string text = definition.dump();
    std::lock_guard lock(mutex_);
    return exec(*db_,
                "INSERT INTO scenarios (name, definition_json, updated_at_ms) "
                "VALUES (?, ?, ?) ON CONFLICT (name) DO UPDATE SET "
                "definition_json = excluded.definition_json, "
                "updated_at_ms = excluded.updated_at_ms",
                name, text, wall_ms()) == 1;
  });
}

std::optional<ScenarioRecord> RunStore::get_scenario(const std::string& name) {
  return guarded("get_scenario", std::optional<ScenarioRecord>{}, [&] {
    std::lock_guard lock(mutex_);
    return select_one(*db_, std::string(kSelectScenarios) + " WHERE name = ?", name, read_scenario);
  });
}

std::vector<ScenarioRecord> RunStore::list_scenarios() {
  return guarded("list_scenarios", std::vector<ScenarioRecord>{}, [&] {
    std::lock_guard lock(mutex_);
    return select_all(*db_, std::string(kSelectScenarios) + " ORDER BY name", read_scenario);
  });
}

bool RunStore::delete_scenario(const std::string& name) {
  return guarded("delete_scenario", false, [&] {
    std::lock_guard lock(mutex_);
    return exec(*db_, "DELETE FROM scenarios WHERE name = ?", name) == 1;
  });
}

// --- grids --------------------------------------------------------------------------------------

bool RunStore::store_grid(const GridRecord& g) {
  if (!(g.resolution_m > 0.0) || g.width <= 0 || g.height <= 0 || g.encoding.empty() ||
      g.cells.size() > static_cast<std::size_t>(std::numeric_limits<int>::max())) {
    return false;
  }
  return guarded("store_grid", false, [&] {
    std::lock_guard lock(mutex_);
    // One IMMEDIATE transaction: the write lock is taken first (waiting up to busy_timeout for the
    // sample writer's connection). A read (the check) followed by a write in autocommit mode
    // would upgrade a WAL read snapshot, which fails at once with SQLITE_BUSY, busy handler or
    // not, whenever the writer committed in between (seen under ASan: "database is locked").
    SQLite::Transaction txn(*db_, SQLite::TransactionBehavior::IMMEDIATE);
    SQLite::Statement chk(*db_, "SELECT 1 FROM runs WHERE id = ?");
    chk.bind(1, g.run_id);
    if (!chk.executeStep()) return false;  // unknown run: a caller error, not a database error
    chk.reset();
    SQLite::Statement st(*db_,
                         "INSERT INTO run_grids (run_id, resolution_m, origin_x_m, origin_y_m, "
                         "width, height, encoding, cells, stored_at_ms) "
                         "VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?) ON CONFLICT (run_id) DO UPDATE SET "
                         "resolution_m = excluded.resolution_m, origin_x_m = excluded.origin_x_m, "
                         "origin_y_m = excluded.origin_y_m, width = excluded.width, "
                         "height = excluded.height, encoding = excluded.encoding, "
                         "cells = excluded.cells, stored_at_ms = excluded.stored_at_ms");
    bind_all(st, g.run_id, g.resolution_m, g.origin_x_m, g.origin_y_m, g.width, g.height,
             g.encoding);
    // An empty vector's data() may be null, which SQLite would store as NULL, not an empty blob.
    static const std::uint8_t kEmpty = 0;
    st.bindNoCopy(8, g.cells.empty() ? &kEmpty : g.cells.data(), static_cast<int>(g.cells.size()));
    st.bind(9, wall_ms());
    const bool ok = st.exec() == 1;
    txn.commit();
    return ok;
  });
}

std::optional<GridRecord> RunStore::get_grid(const std::string& run_id) {
  return guarded("get_grid", std::optional<GridRecord>{}, [&]() -> std::optional<GridRecord> {
    std::lock_guard lock(mutex_);
    SQLite::Statement st(*db_,
                         "SELECT resolution_m, origin_x_m, origin_y_m, width, height, encoding, "
                         "cells, stored_at_ms FROM run_grids WHERE run_id = ?");
    st.bind(1, run_id);
    if (!st.executeStep()) return std::nullopt;
    GridRecord g;
    g.run_id = run_id;
    g.resolution_m = st.getColumn(0).getDouble();
    g.origin_x_m = st.getColumn(1).getDouble();
    g.origin_y_m = st.getColumn(2).getDouble();
    g.width = st.getColumn(3).getInt();
    g.height = st.getColumn(4).getInt();
    g.encoding = st.getColumn(5).getString();
    g.cells = read_blob(st, 6);
    g.stored_at_ms = st.getColumn(7).getInt64();
    return g;
  });
}
}  // namespace agv
