-- 0012: each submap's profile-independent height grid (issue 23), stored
-- so a cost map reads it instead of decoding the mesh and rasterizing it
-- again (ta/traverse/height_grid.hpp, HeightGrid): per 0.1 m cell of the
-- site frame W, from the decoded mesh at the submap's current pose, the
-- floor (lowest surface over the cell centre), the ceiling above it and the
-- cell's claim under the per-cell rule. Written in the transaction of every
-- change of a submap's mesh or pose (ingest, pose edit, compaction), so the
-- row is always that of the submap's geometry; `atlas check` computes it
-- again from the mesh and compares.
--
-- Submaps stored before this migration have no row: the first open for
-- writing fills them (storage/src/heights.cpp, fillHeights), in batches that
-- each commit, so an interrupted fill resumes. Until then, and for a submap
-- whose mesh fails its checksum, a cost map rasterizes the mesh itself.
CREATE TABLE submap_heights (
  submap_id    INTEGER PRIMARY KEY REFERENCES submaps (id) ON DELETE CASCADE,
  cell_m       REAL NOT NULL CHECK (cell_m > 0),  -- cell size, metres (0.1)
  col0         INTEGER NOT NULL,   -- global column of the south-west cell: x = col * cell_m
  row0         INTEGER NOT NULL,   -- global row of the south-west cell: y = row * cell_m
  cols         INTEGER NOT NULL CHECK (cols >= 0),
  rows         INTEGER NOT NULL CHECK (rows >= 0),
  seen_cells   INTEGER NOT NULL CHECK (seen_cells >= 0),  -- cells with a floor
  heights_zstd BLOB NOT NULL,      -- zstd of three float32 arrays of cols x rows, row-major
                                   -- from the south-west, each as byte planes (every value's
                                   -- lowest byte, then the next...): floor_z_m (W, NaN
                                   -- unseen), ceiling_z_m (+inf none, NaN unseen),
                                   -- centre_edge_m (+inf unseen)
  heights_sha256 BLOB NOT NULL CHECK (length(heights_sha256) = 32)
                                   -- SHA-256 of heights_zstd, checked before every decode
) STRICT;
