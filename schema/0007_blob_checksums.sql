-- 0007: a checksum on every stored blob, and the schema version kept twice.
--
-- Mesh blobs carry one since 0003 (submap_meshes.mesh_sha256) and raw scans
-- since 0002 (scans.payload_sha256, over sidecar and points). DEM tiles did
-- not: a flipped bit in one was served as an elevation (finding 4 of issue
-- 20). Their heights now carry a SHA-256, written with every tile and checked
-- before a tile is used. This migration computes it over the tiles already
-- stored (ta_sha256() is the program's own SQL function, storage/src/
-- database.cpp): damage done to a tile before it ran is of the bytes it
-- hashes, so it cannot be detected.
--
-- SQLite adds a NOT NULL column only with a default, which no CHECK on a
-- digest's length would pass: the table is rebuilt instead.
CREATE TABLE dem_tiles_0007 (
  col0            INTEGER NOT NULL,     -- first column and row (row 0 = south)
  row0            INTEGER NOT NULL,
  cols            INTEGER NOT NULL,
  rows            INTEGER NOT NULL,
  heights         BLOB NOT NULL,        -- float32 LE, row-major, NaN = nodata
  heights_sha256  BLOB NOT NULL CHECK (length(heights_sha256) = 32),
                                        -- SHA-256 of heights: checked before every read
  PRIMARY KEY (col0, row0)
) STRICT, WITHOUT ROWID;
INSERT INTO dem_tiles_0007 (col0, row0, cols, rows, heights, heights_sha256)
  SELECT col0, row0, cols, rows, heights, ta_sha256(heights) FROM dem_tiles;
DROP TABLE dem_tiles;
ALTER TABLE dem_tiles_0007 RENAME TO dem_tiles;

-- The schema version lived only in the file header (PRAGMA user_version,
-- four bytes at offset 60): a damaged header read as a newer atlas and the
-- user was told to upgrade (finding 8). From this version on the migration
-- runner also keeps it in atlas_info under 'schema_version', in the same
-- transaction, and an atlas is opened only when the two agree and its tables
-- are those of that version (storage/src/atlas.cpp, verifySchemaVersion).
-- The row is written by the runner, not here, so every later migration
-- moves it too.
