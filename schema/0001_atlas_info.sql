-- 0001: the atlas's identity. Later migrations add the scan queue, submaps,
-- the spatial index, the DEM and the graph. The schema version itself is
-- PRAGMA user_version, set by the migration runner in the same transaction.
CREATE TABLE atlas_info (
  key   TEXT PRIMARY KEY,  -- e.g. 'created_at_ms', 'created_by'
  value TEXT NOT NULL      -- free text; numbers in decimal
) STRICT;
