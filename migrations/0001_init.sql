-- 0001_init: runs and everything recorded about them, saved missions and scenarios.
-- Conventions (docs/storage.md): wall-clock times are unix epoch milliseconds, UTC, INTEGER
-- (*_at_ms); simulation times are seconds since the start of the run, REAL (t_s); every other
-- number carries its unit in the column name. JSON columns hold the text of one JSON value.

CREATE TABLE runs (
  -- "r-" + 13-digit zero-padded creation time in ms + "-" + 8 hex random: sorts by creation.
  id              TEXT PRIMARY KEY NOT NULL CHECK (length(id) > 0),
  status          TEXT NOT NULL
                  CHECK (status IN ('queued', 'running', 'succeeded', 'failed', 'canceled', 'aborted')),
  created_at_ms   INTEGER NOT NULL,
  started_at_ms   INTEGER,
  ended_at_ms     INTEGER,
  -- The full snapshot the run was started from: scenario, mission, every parameter, seed, code
  -- version. A run is a pure function of it, so it can be re-simulated.
  config_json     TEXT NOT NULL CHECK (json_valid(config_json)),
  summary_json    TEXT CHECK (summary_json IS NULL OR json_valid(summary_json)),
  rerun_of        TEXT REFERENCES runs (id) ON DELETE SET NULL,
  idempotency_key TEXT UNIQUE,  -- NULL for runs created without one (NULLs never collide)
  state_hash      TEXT,
  error           TEXT
);
CREATE INDEX runs_by_status ON runs (status, id);
CREATE INDEX runs_by_rerun_of ON runs (rerun_of) WHERE rerun_of IS NOT NULL;

CREATE TABLE run_vehicles (
  run_id     TEXT NOT NULL REFERENCES runs (id) ON DELETE CASCADE,
  vehicle_id TEXT NOT NULL,
  role       TEXT NOT NULL,  -- e.g. 'leader', 'follower'
  source     TEXT NOT NULL,  -- e.g. 'sim', 'udp'
  PRIMARY KEY (run_id, vehicle_id)
) WITHOUT ROWID;

-- One row per vehicle per recorded simulation step.
CREATE TABLE samples (
  run_id              TEXT NOT NULL REFERENCES runs (id) ON DELETE CASCADE,
  t_s                 REAL NOT NULL,
  vehicle_id          TEXT NOT NULL,
  x_m                 REAL NOT NULL,
  y_m                 REAL NOT NULL,
  theta_rad           REAL NOT NULL,
  v_mps               REAL NOT NULL,
  omega_radps         REAL NOT NULL,
  wheel_right_radps   REAL NOT NULL,
  wheel_left_radps    REAL NOT NULL,
  vfh_target_rad      REAL NOT NULL,
  vfh_steering_rad    REAL,          -- NULL when VFH+ found no free sector
  repulsion_x         REAL NOT NULL,
  repulsion_y         REAL NOT NULL,
  repulsion_magnitude REAL NOT NULL,
  formation_error_m   REAL NOT NULL,
  slot_x_m            REAL NOT NULL,
  slot_y_m            REAL NOT NULL,
  nearest_obstacle_m  REAL NOT NULL,
  mode                TEXT NOT NULL
);
CREATE INDEX samples_by_vehicle ON samples (run_id, vehicle_id, t_s);
CREATE INDEX samples_by_time ON samples (run_id, t_s);

CREATE TABLE events (
  run_id     TEXT NOT NULL REFERENCES runs (id) ON DELETE CASCADE,
  seq        INTEGER NOT NULL CHECK (seq > 0),  -- 1, 2, 3, ... per run, in the order written
  t_s        REAL NOT NULL,
  kind       TEXT NOT NULL,
  vehicle_id TEXT,
  other      TEXT,  -- the other party (vehicle or obstacle id), if any
  detail     TEXT,
  PRIMARY KEY (run_id, seq)
) WITHOUT ROWID;

CREATE TABLE missions (
  id              TEXT PRIMARY KEY NOT NULL,  -- "m-" + creation ms + "-" + random, like runs
  name            TEXT NOT NULL,
  definition_json TEXT NOT NULL CHECK (json_valid(definition_json)),
  created_at_ms   INTEGER NOT NULL,
  updated_at_ms   INTEGER NOT NULL
);

CREATE TABLE scenarios (
  name            TEXT PRIMARY KEY NOT NULL CHECK (length(name) > 0),
  definition_json TEXT NOT NULL CHECK (json_valid(definition_json)),
  updated_at_ms   INTEGER NOT NULL
);

-- The final occupancy grid of a run. Cells are row-major (row = y index) starting at the cell
-- whose lower-left corner is (origin_x_m, origin_y_m); `encoding` names the byte format.
CREATE TABLE run_grids (
  run_id        TEXT PRIMARY KEY NOT NULL REFERENCES runs (id) ON DELETE CASCADE,
  resolution_m  REAL NOT NULL CHECK (resolution_m > 0),
  origin_x_m    REAL NOT NULL,
  origin_y_m    REAL NOT NULL,
  width         INTEGER NOT NULL CHECK (width > 0),
  height        INTEGER NOT NULL CHECK (height > 0),
  encoding      TEXT NOT NULL,
  cells         BLOB NOT NULL,
  stored_at_ms  INTEGER NOT NULL
);
