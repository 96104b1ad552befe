-- 0012 (PostgreSQL twin of schema/0012_submap_heights.sql): each submap's
-- profile-independent height grid (issue 23): per 0.1 m cell of the site
-- frame W, from the decoded mesh at the submap's current pose, the floor,
-- the ceiling above it and the cell's claim under the per-cell rule.
-- Written in the transaction of every change of a submap's mesh or pose;
-- `atlas check` computes it again from the mesh and compares. Submaps
-- stored before this have no row until the first open for writing fills it.
CREATE TABLE submap_heights (
  submap_id    bigint PRIMARY KEY REFERENCES submaps (id) ON DELETE CASCADE,
  cell_m       double precision NOT NULL CHECK (cell_m > 0),  -- cell size, metres (0.1)
  col0         bigint NOT NULL,    -- global column of the south-west cell: x = col * cell_m
  row0         bigint NOT NULL,    -- global row of the south-west cell: y = row * cell_m
  cols         bigint NOT NULL CHECK (cols >= 0),
  rows         bigint NOT NULL CHECK (rows >= 0),
  seen_cells   bigint NOT NULL CHECK (seen_cells >= 0),  -- cells with a floor
  heights_zstd bytea NOT NULL,     -- zstd of three float32 arrays of cols x rows, byte planes
                                   -- (schema/0012_submap_heights.sql says the layout)
  heights_sha256 bytea NOT NULL CHECK (length(heights_sha256) = 32)
                                   -- SHA-256 of heights_zstd, checked before every decode
);
-- zstd output compresses no further: out of line, without TOAST's compression.
ALTER TABLE submap_heights ALTER COLUMN heights_zstd SET STORAGE EXTERNAL;
