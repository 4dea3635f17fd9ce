-- vmap visual memory, schema version 3: the graph with intersections. Junction and manual edges
-- keep the evidence they were made on, pairs a user unlinked are remembered so that
-- `mapctl link --auto` never brings them back, key images can be given place names, and a
-- planned route remembers how it was planned. Every table and column is documented in
-- schema/FORMAT.md.

-- Why a junction or manual edge exists: one row per such edge (sequence edges have none).
CREATE TABLE link_evidence (
  edge_id          INTEGER PRIMARY KEY REFERENCES edges(edge_id) ON DELETE CASCADE,
  method           TEXT NOT NULL CHECK (method IN ('auto', 'manual')),   -- link --auto, or by hand
  role             TEXT NOT NULL CHECK (role IN ('merge', 'diverge', 'manual')),  -- end of the shared stretch it was made at
  verification     TEXT NOT NULL CHECK (verification IN ('essential', 'homography', 'lines', 'mi', 'none')),
  matches          INTEGER NOT NULL DEFAULT 0 CHECK (matches >= 0),      -- features matched between the two key images
  inliers          INTEGER NOT NULL DEFAULT 0 CHECK (inliers >= 0),      -- matches surviving geometric verification
  consistent_pairs INTEGER NOT NULL DEFAULT 0 CHECK (consistent_pairs >= 0),  -- verified pairs (i+k, j+k) of the stretch
  slope            REAL NOT NULL DEFAULT 1,                              -- key indices of the other run per key of this one, over the stretch
  score            REAL NOT NULL DEFAULT 0 CHECK (score >= 0 AND score <= 1),  -- the pair's verified overlap, 0..1
  created_at       TEXT NOT NULL                                         -- ISO 8601 UTC
);

-- Pairs of key images a user unlinked (mapctl unlink): link --auto never joins them again.
CREATE TABLE rejected_links (
  from_key   INTEGER NOT NULL REFERENCES key_images(key_id) ON DELETE CASCADE,
  to_key     INTEGER NOT NULL REFERENCES key_images(key_id) ON DELETE CASCADE,
  created_at TEXT NOT NULL,
  CHECK (from_key <> to_key),
  PRIMARY KEY (from_key, to_key)
) WITHOUT ROWID;

-- A name given to a key image (mapctl place MAP kitchen hall:12).
CREATE TABLE places (
  name       TEXT PRIMARY KEY NOT NULL CHECK (length(name) > 0),
  key_id     INTEGER NOT NULL REFERENCES key_images(key_id) ON DELETE CASCADE,
  created_at TEXT NOT NULL
) WITHOUT ROWID;
CREATE INDEX places_by_key ON places (key_id);

-- How a planned route (routes.sequence_id NULL) was planned.
CREATE TABLE planned_routes (
  route_id       INTEGER PRIMARY KEY REFERENCES routes(route_id) ON DELETE CASCADE,
  from_node      TEXT NOT NULL,              -- the start as the user named it
  to_node        TEXT NOT NULL,              -- the goal as the user named it
  via            TEXT NOT NULL DEFAULT '',   -- the stops in between, separated by ','
  cost_m         REAL NOT NULL CHECK (cost_m >= 0),  -- the path's cost, metres
  graph_revision INTEGER NOT NULL            -- map_info 'graph_revision' when it was planned
);

-- map_info 'graph_revision' counts the changes of the edges table, so that a planned route can
-- tell whether the graph changed since it was planned.
INSERT OR IGNORE INTO map_info(key, value) VALUES ('graph_revision', '0');
CREATE TRIGGER graph_revision_on_insert AFTER INSERT ON edges
BEGIN
  UPDATE map_info SET value = CAST(value AS INTEGER) + 1 WHERE key = 'graph_revision';
END;
CREATE TRIGGER graph_revision_on_delete AFTER DELETE ON edges
BEGIN
  UPDATE map_info SET value = CAST(value AS INTEGER) + 1 WHERE key = 'graph_revision';
END;
CREATE TRIGGER graph_revision_on_update AFTER UPDATE ON edges
BEGIN
  UPDATE map_info SET value = CAST(value AS INTEGER) + 1 WHERE key = 'graph_revision';
END;
