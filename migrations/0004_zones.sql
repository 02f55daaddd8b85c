-- 0004_zones: operator zones (keep-out and slow areas, control/zones.hpp) edited over REST
-- (PUT /api/v1/zones/{name}). A zone belongs to a scenario by name: every run dispatched from that
-- scenario drives with it (docs/zones.md). The definition is the zone's JSON as the API validated
-- it (server/scenario/zone_json.hpp); the store does not interpret it.

CREATE TABLE zones (
  name            TEXT PRIMARY KEY NOT NULL CHECK (length(name) BETWEEN 1 AND 64),
  scenario        TEXT NOT NULL CHECK (length(scenario) > 0),
  definition_json TEXT NOT NULL CHECK (json_valid(definition_json)),
  updated_at_ms   INTEGER NOT NULL
) WITHOUT ROWID;
-- A dispatch reads the zones of its scenario.
CREATE INDEX zones_by_scenario ON zones (scenario, name);
