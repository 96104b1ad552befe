-- 0009 (PostgreSQL twin of schema/0009_scan_remesh.sql): re-meshing a kept
-- raw scan (POST /v1/scans/{id}/remesh) through the queue, like a push: the
-- parameters it was asked with travel with the queue row, so a remesh
-- interrupted by a crash resumes with them. NULL is the meshing pool's own
-- value of the day; a plain push leaves all NULL.
ALTER TABLE scans ADD COLUMN remesh_target_ratio double precision;
                                        -- decimation.target_ratio asked for, or NULL
ALTER TABLE scans ADD COLUMN remesh_max_error_m double precision;
                                        -- decimation.max_error_m asked for (m), or NULL
ALTER TABLE scans ADD COLUMN remesh_max_range_m double precision;
                                        -- crop.max_range_m asked for (m), or NULL
