-- vmap visual memory, schema version 1: cameras, teach sequences and their frames.
-- Every table, column and blob layout is documented in schema/FORMAT.md.
-- Applied by libmap inside one transaction; PRAGMA user_version is set to 1 afterwards.

-- Facts about the file itself (who wrote it); key/value text.
CREATE TABLE map_info (
  key   TEXT PRIMARY KEY NOT NULL,  -- e.g. 'created_by', 'created_at'
  value TEXT NOT NULL
) WITHOUT ROWID;

-- Pinhole camera intrinsics with optional radial-tangential distortion.
CREATE TABLE cameras (
  camera_id        INTEGER PRIMARY KEY,                  -- persistent id
  name             TEXT NOT NULL DEFAULT '',             -- free text (camera_name of the YAML)
  width            INTEGER NOT NULL CHECK (width > 0),   -- image width, pixels
  height           INTEGER NOT NULL CHECK (height > 0),  -- image height, pixels
  fx               REAL NOT NULL CHECK (fx > 0),         -- focal length x, pixels
  fy               REAL NOT NULL CHECK (fy > 0),         -- focal length y, pixels
  cx               REAL NOT NULL,                        -- principal point x, pixels
  cy               REAL NOT NULL,                        -- principal point y, pixels
  distortion_count INTEGER NOT NULL DEFAULT 0 CHECK (distortion_count IN (0, 4, 5, 8)),
  distortion       BLOB,  -- float64 LE, 1 x distortion_count (k1 k2 p1 p2 [k3 [k4 k5 k6]]); NULL if 0
  CHECK ((distortion_count = 0) = (distortion IS NULL)),
  CHECK (distortion IS NULL OR length(distortion) = 8 * distortion_count)
);

-- A teach run: the frames recorded while the robot was driven along a path once.
CREATE TABLE sequences (
  sequence_id INTEGER PRIMARY KEY,                          -- persistent id
  name        TEXT NOT NULL UNIQUE CHECK (length(name) > 0),
  source_kind TEXT NOT NULL CHECK (source_kind IN ('images', 'video', 'robot', 'sim')),
  source      TEXT NOT NULL,                                -- folder or video path, as given
  camera_id   INTEGER REFERENCES cameras(camera_id),        -- NULL: intrinsics unknown
  width       INTEGER NOT NULL CHECK (width > 0),           -- every frame has this size, pixels
  height      INTEGER NOT NULL CHECK (height > 0),
  created_at  TEXT NOT NULL                                 -- ISO 8601 UTC, e.g. 2026-12-12T21:00:00Z
);

-- One image of a sequence, as imported.
CREATE TABLE frames (
  frame_id     INTEGER PRIMARY KEY,                                        -- persistent id
  sequence_id  INTEGER NOT NULL REFERENCES sequences(sequence_id) ON DELETE CASCADE,
  frame_index  INTEGER NOT NULL CHECK (frame_index >= 0),  -- 0, 1, 2, ... within the sequence
  source_index INTEGER NOT NULL CHECK (source_index >= 0), -- position in the source (sorted file list or video frame number)
  source_name  TEXT NOT NULL,                              -- file name; '' for video frames
  timestamp    REAL,                                       -- seconds; NULL: unknown
  odom_x       REAL,                                       -- odometry pose, metres; NULL: unknown
  odom_y       REAL,                                       -- metres
  odom_theta   REAL,                                       -- radians, counter-clockwise
  encoding     TEXT NOT NULL CHECK (encoding IN ('png', 'jpeg')),
  width        INTEGER NOT NULL CHECK (width > 0),         -- decoded size, pixels
  height       INTEGER NOT NULL CHECK (height > 0),
  channels     INTEGER NOT NULL CHECK (channels IN (1, 3, 4)),
  byte_size    INTEGER NOT NULL CHECK (byte_size > 0),     -- size of the encoded image, bytes
  sha256       TEXT NOT NULL CHECK (length(sha256) = 64),  -- lower-case hex SHA-256 of the encoded image
  image_path   TEXT,  -- absolute path of the image file when imported with --reference; else NULL
  image        BLOB,  -- the encoded file exactly as imported (PNG/JPEG bytes); NULL with image_path
  CHECK ((image IS NULL) <> (image_path IS NULL)),
  CHECK (image IS NULL OR length(image) = byte_size),
  CHECK ((odom_x IS NULL) = (odom_y IS NULL) AND (odom_y IS NULL) = (odom_theta IS NULL)),
  UNIQUE (sequence_id, frame_index)
);
CREATE INDEX frames_by_source_index ON frames (sequence_id, source_index);
