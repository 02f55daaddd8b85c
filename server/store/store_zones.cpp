// Operator zones by name, each scoped to a scenario (migrations/0004_zones.sql): upsert, read,
// list (all, or one scenario's) and delete. The definition is stored as given; the API validates
// it before (server/scenario/zone_json.hpp) and the runs read it back the same way.
#include "server/core/clock.hpp"
#include "server/store/run_store.hpp"
#include "server/store/store_detail.hpp"

namespace agv {

using namespace store_detail;

namespace {

constexpr const char* kSelectZones =
    "SELECT name, scenario, definition_json, updated_at_ms FROM zones";

ZoneRecord read_zone(const SQLite::Statement& st) {
  return {st.getColumn(0).getString(), st.getColumn(1).getString(), parse_json(st, 2),
          st.getColumn(3).getInt64()};
}

}  // namespace

bool RunStore::put_zone(const std::string& name, const std::string& scenario,
                        const nlohmann::json& definition) {
  if (name.empty() || scenario.empty()) return false;
  return guarded("put_zone", false, [&] {
    const std::string text = definition.dump();
    std::lock_guard lock(mutex_);
    return exec(*db_,
                "INSERT INTO zones (name, scenario, definition_json, updated_at_ms) "
                "VALUES (?, ?, ?, ?) ON CONFLICT (name) DO UPDATE SET "
                "scenario = excluded.scenario, definition_json = excluded.definition_json, "
                "updated_at_ms = excluded.updated_at_ms",
                name, scenario, text, wall_ms()) == 1;
  });
}

std::optional<ZoneRecord> RunStore::get_zone(const std::string& name) {
  return guarded("get_zone", std::optional<ZoneRecord>{}, [&] {
    std::lock_guard lock(mutex_);
    return select_one(*db_, std::string(kSelectZones) + " WHERE name = ?", name, read_zone);
  });
}

std::vector<ZoneRecord> RunStore::list_zones() {
  return guarded("list_zones", std::vector<ZoneRecord>{}, [&] {
    std::lock_guard lock(mutex_);
    return select_all(*db_, std::string(kSelectZones) + " ORDER BY name", read_zone);
  });
}

std::vector<ZoneRecord> RunStore::list_zones(const std::string& scenario) {
  return guarded("list_zones", std::vector<ZoneRecord>{}, [&] {
    std::lock_guard lock(mutex_);
    SQLite::Statement st(*db_, std::string(kSelectZones) + " WHERE scenario = ? ORDER BY name");
    st.bind(1, scenario);
    std::vector<ZoneRecord> out;
    while (st.executeStep()) out.push_back(read_zone(st));
    return out;
  });
}

bool RunStore::delete_zone(const std::string& name) {
  return guarded("delete_zone", false, [&] {
    std::lock_guard lock(mutex_);
    return exec(*db_, "DELETE FROM zones WHERE name = ?", name) == 1;
  });
}

}  // namespace agv
