-- 0010 (PostgreSQL twin of schema/0010_submap_levels.sql): levels of detail
-- with a guaranteed error (issue 22). Beside its mesh at max_error_m
-- (submap_meshes), a submap keeps coarser meshes, each with its own promise
-- (e.g. 0.05, 0.20 and 1.00 m) and both directions of the bound measured on
-- the decoded level against the full-resolution scan:
-- checkpoints of one decimation continued past the submap's bound
-- (ta/meshing/pipeline.hpp, LevelParams). Readers ask for the coarsest
-- level within an error (Atlas::submapLevelFor). A submap stored before
-- this has no levels: its own mesh serves every request.
CREATE TABLE submap_levels (
  submap_id       bigint NOT NULL REFERENCES submaps (id) ON DELETE CASCADE,
  max_error_m     double precision NOT NULL CHECK (max_error_m > 0),
                                        -- the level's promise, metres: both errors are within it
  point_error_m   double precision NOT NULL
                  CHECK (point_error_m >= 0 AND point_error_m <= max_error_m),
                                        -- direction (a): largest distance of a retained point
                                        -- to the decoded level, exact (after a mesh-only
                                        -- compaction: a proven upper bound)
  surface_error_m double precision NOT NULL
                  CHECK (surface_error_m >= 0 AND surface_error_m <= max_error_m),
                                        -- direction (b): proven upper bound of the distance from
                                        -- any point of the decoded level to the full-resolution
                                        -- surface, Draco quantization included
  vertices        bigint NOT NULL CHECK (vertices >= 0),   -- of the decoded level
  triangles       bigint NOT NULL CHECK (triangles >= 0),  -- of the decoded level
  position_bits   bigint NOT NULL,     -- Draco position quantization of the level
  quantization_error_m double precision NOT NULL,
                                        -- bound on how far quantization moved a vertex, metres
  mesh_draco      bytea NOT NULL,        -- Draco mesh, sensor frame S
  mesh_sha256     bytea NOT NULL CHECK (length(mesh_sha256) = 32),
                                        -- checked before every decode
  PRIMARY KEY (submap_id, max_error_m)
);
-- Draco meshes compress no further: out of line, without TOAST's compression.
ALTER TABLE submap_levels ALTER COLUMN mesh_draco SET STORAGE EXTERNAL;

-- The levels ingest makes, per atlas: promises in metres, ascending,
-- separated by spaces; empty: none, the default while a level's proof costs
-- several times the scan's own (docs/BENCHMARKS.md). Changed by `atlas
-- levels set` (e.g. --max-errors-m 0.05,0.2,1).
INSERT INTO atlas_info (key, value) VALUES ('level_max_errors_m', '');
