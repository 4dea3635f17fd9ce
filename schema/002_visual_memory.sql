-- vmap visual memory, schema version 2: key images, their features, the topological graph and
-- routes. Every table, column and blob layout is documented in schema/FORMAT.md.

-- A node of the visual memory: a frame of a teach sequence chosen as a key image.
CREATE TABLE key_images (
  key_id      INTEGER PRIMARY KEY,                                           -- persistent id
  sequence_id INTEGER NOT NULL REFERENCES sequences(sequence_id) ON DELETE CASCADE,
  frame_id    INTEGER NOT NULL REFERENCES frames(frame_id) ON DELETE CASCADE, -- the source frame
  key_index   INTEGER NOT NULL CHECK (key_index >= 0),    -- 0, 1, ... in teaching order
  family      TEXT NOT NULL CHECK (family IN ('mi', 'lines', 'lines+points')),  -- the rule that chose it
  encoding    TEXT NOT NULL CHECK (encoding IN ('png', 'jpeg')),
  width       INTEGER NOT NULL CHECK (width > 0),         -- pixels
  height      INTEGER NOT NULL CHECK (height > 0),
  channels    INTEGER NOT NULL CHECK (channels IN (1, 3, 4)),
  image       BLOB NOT NULL,                              -- the encoded key image used at navigation time
  UNIQUE (sequence_id, key_index)
);
CREATE INDEX key_images_by_frame ON key_images (frame_id);

-- Features of a key image, one row per kind ('lines', 'fast', 'orb', ...): a geometry matrix and
-- an optional descriptor matrix, both as matrix blobs (row-major, little-endian).
CREATE TABLE key_features (
  key_id            INTEGER NOT NULL REFERENCES key_images(key_id) ON DELETE CASCADE,
  kind              TEXT NOT NULL CHECK (length(kind) > 0),
  count             INTEGER NOT NULL CHECK (count >= 0),  -- number of features (= geometry_rows)
  geometry          BLOB NOT NULL,
  geometry_rows     INTEGER NOT NULL CHECK (geometry_rows = count),
  geometry_cols     INTEGER NOT NULL CHECK (geometry_cols >= 0),
  geometry_type     TEXT NOT NULL CHECK (geometry_type IN ('u8', 'u16', 'i32', 'f32', 'f64')),
  descriptors       BLOB,                                 -- NULL when the kind has none
  descriptors_rows  INTEGER,
  descriptors_cols  INTEGER,
  descriptors_type  TEXT CHECK (descriptors_type IS NULL OR descriptors_type IN ('u8', 'u16', 'i32', 'f32', 'f64')),
  CHECK (length(geometry) = geometry_rows * geometry_cols *
         (CASE geometry_type WHEN 'u8' THEN 1 WHEN 'u16' THEN 2 WHEN 'f64' THEN 8 ELSE 4 END)),
  CHECK (descriptors IS NULL OR length(descriptors) = descriptors_rows * descriptors_cols *
         (CASE descriptors_type WHEN 'u8' THEN 1 WHEN 'u16' THEN 2 WHEN 'f64' THEN 8 ELSE 4 END)),
  CHECK ((descriptors IS NULL) = (descriptors_rows IS NULL)),
  CHECK (descriptors IS NULL OR descriptors_rows = count),
  PRIMARY KEY (key_id, kind)
) WITHOUT ROWID;

-- Directed edges of the topological graph between key images.
CREATE TABLE edges (
  edge_id         INTEGER PRIMARY KEY,
  from_key        INTEGER NOT NULL REFERENCES key_images(key_id) ON DELETE CASCADE,
  to_key          INTEGER NOT NULL REFERENCES key_images(key_id) ON DELETE CASCADE,
  kind            TEXT NOT NULL CHECK (kind IN ('sequence', 'junction', 'manual')),
  cost            REAL NOT NULL CHECK (cost >= 0),     -- metres of odometry when known, else 1
  shared_features INTEGER NOT NULL DEFAULT 0 CHECK (shared_features >= 0),
  created_at      TEXT NOT NULL,                       -- ISO 8601 UTC
  CHECK (from_key <> to_key),
  UNIQUE (from_key, to_key, kind)
);
CREATE INDEX edges_by_to ON edges (to_key);

-- A named route: key images in driving order.
CREATE TABLE routes (
  route_id    INTEGER PRIMARY KEY,
  name        TEXT NOT NULL UNIQUE CHECK (length(name) > 0),
  family      TEXT NOT NULL CHECK (family IN ('mi', 'lines', 'lines+points')),
  sequence_id INTEGER REFERENCES sequences(sequence_id) ON DELETE CASCADE,  -- the teach run it follows; NULL for planned routes
  created_at  TEXT NOT NULL
);

CREATE TABLE route_keys (
  route_id INTEGER NOT NULL REFERENCES routes(route_id) ON DELETE CASCADE,
  position INTEGER NOT NULL CHECK (position >= 0),   -- 0, 1, ... in driving order
  key_id   INTEGER NOT NULL REFERENCES key_images(key_id) ON DELETE CASCADE,
  PRIMARY KEY (route_id, position)
) WITHOUT ROWID;
CREATE INDEX route_keys_by_key ON route_keys (key_id);

-- A route that lost one of its key images (e.g. its sequence's keys were selected again) can no
-- longer be driven: it goes with it, rather than staying behind with a gap.
CREATE TRIGGER route_loses_key AFTER DELETE ON route_keys
BEGIN
  DELETE FROM routes WHERE route_id = OLD.route_id;
END;
