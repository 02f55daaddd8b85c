-- 0002_alarms: the alarms an operator sees and acknowledges (server/alarms/alarm.hpp). One row
-- per alarm, rewritten on each of its transitions (raised, acknowledged, cleared). Not tied to the
-- runs table: an alarm stays in the record when its run is deleted.

CREATE TABLE alarms (
  id                 INTEGER PRIMARY KEY NOT NULL CHECK (id > 0),  -- 1, 2, ... per database
  kind               TEXT NOT NULL CHECK (length(kind) > 0),       -- e.g. 'link_lost'
  severity           TEXT NOT NULL CHECK (severity IN ('info', 'warning', 'critical')),
  run_id             TEXT,  -- NULL: not raised by a run
  vehicle_id         TEXT,  -- NULL: not about one vehicle
  message            TEXT NOT NULL,
  raised_at_ms       INTEGER NOT NULL,
  state              TEXT NOT NULL
                     CHECK (state IN ('active', 'acknowledged', 'cleared_unacknowledged', 'cleared')),
  acknowledged_by    TEXT,
  acknowledged_at_ms INTEGER,
  cleared_at_ms      INTEGER
);
-- The open alarms (read at start) and the state filters of GET /alarms.
CREATE INDEX alarms_by_state ON alarms (state, id);
