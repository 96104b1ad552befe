-- 0006 (PostgreSQL twin of schema/0006_submap_bound_both_ways.sql): the
-- decimation bound both ways (DESIGN.md, "Decimation semantics").
-- measured_error_m (0003) held direction (a) only. A submap now records each
-- direction apart, and measured_error_m becomes the larger of the two when
-- both are known, else point_error_m.
--
-- The default 0 is SQLite's necessity (it adds a NOT NULL column only with
-- one), kept so that both schemas agree; every writer binds point_error_m.
ALTER TABLE submaps ADD COLUMN point_error_m double precision NOT NULL DEFAULT 0;
                                              -- direction (a): largest distance of a retained
                                              -- point to the decoded stored mesh, exact (after a
                                              -- mesh-only compaction: a proven upper bound)
ALTER TABLE submaps ADD COLUMN surface_error_m double precision CHECK (surface_error_m IS NULL OR
                                                                      surface_error_m >= 0);
                                              -- direction (b): proven upper bound of the
                                              -- distance from any point of the decoded surface
                                              -- (inside triangles, on edges) to the
                                              -- full-resolution surface, Draco quantization
                                              -- included; NULL: unknown ("one-way only")

-- Rows stored before this knew direction (a) alone.
UPDATE submaps SET point_error_m = measured_error_m;
