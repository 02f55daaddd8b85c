-- 0002_maps: site maps uploaded over REST (PUT /api/v1/maps/{name}), by name, as uploaded: the
-- map_server YAML text and the image bytes it names, plus what a list shows without decoding.
-- A scenario's "world": {"map": "<name>"} finds these before the files in sim/scenarios/maps/.

CREATE TABLE maps (
  name          TEXT PRIMARY KEY NOT NULL CHECK (length(name) BETWEEN 1 AND 64),
  yaml          TEXT NOT NULL,
  image         BLOB NOT NULL,
  width         INTEGER NOT NULL CHECK (width > 0),   -- cells along x
  height        INTEGER NOT NULL CHECK (height > 0),  -- cells along y
  resolution_m  REAL NOT NULL CHECK (resolution_m > 0),
  origin_x_m    REAL NOT NULL,
  origin_y_m    REAL NOT NULL,
  updated_at_ms INTEGER NOT NULL
) WITHOUT ROWID;
