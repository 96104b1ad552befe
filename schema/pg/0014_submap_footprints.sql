-- 0014 (PostgreSQL twin of schema/0014_submap_footprints.sql):
-- submap_footprints, the submaps as QGIS and GDAL read them (issue 24): one
-- row per submap with its identity, its scalar statistics as plain typed
-- columns (one per row of meshing's kStatisticFields; the histograms stay
-- in submaps as bytea), its counts, errors and terrain class, and its
-- footprint as a geometry(Polygon, SRID) in the site's projected CRS, so a
-- GIS client draws it in place without being told a CRS.
--
-- W is the site's orthographic frame (geo/site.hpp), so the footprint's
-- coordinates are footprint_w's; only the SRID changes. The SRID is a row of
-- spatial_ref_sys that the program writes from PROJ's WKT of W when the
-- site is set, or at open when an atlas with a site lacks it
-- (storage/src/site_srs.hpp; 900000-998999), and 0 while the atlas has no
-- site. A geometry column's SRID is part of its type (the typmod GDAL and
-- QGIS read from geometry_columns), so the view is remade by
-- ta_submap_footprints_srid below for each new SRID: that function holds
-- the view's DDL, and the program only calls it.
--
-- A later migration that drops or retypes a submaps column named here drops
-- the view first and remakes it (through a new version of the function).
CREATE FUNCTION ta_submap_footprints_srid(new_srid integer) RETURNS void
LANGUAGE plpgsql AS $fn$
BEGIN
  IF new_srid <> 0 AND (new_srid < 900000 OR new_srid > 998999) THEN
    RAISE EXCEPTION 'submap_footprints: SRID % is outside 0 and 900000-998999', new_srid;
  END IF;
  -- Nothing to do when the view already carries it (every open asks).
  IF EXISTS (SELECT 1 FROM geometry_columns g WHERE g.f_table_schema = current_schema()
             AND g.f_table_name = 'submap_footprints' AND g.f_geometry_column = 'footprint'
             AND g.srid = new_srid) THEN
    RETURN;
  END IF;
  DROP VIEW IF EXISTS submap_footprints;
  EXECUTE format($view$
    CREATE VIEW submap_footprints AS SELECT
      s.id,
      encode(s.scan_id, 'hex')::uuid::text AS scan_id,
      s.rover_id,
      s.captured_at_ms,
      to_timestamp(s.captured_at_ms / 1000.0) AS captured_at,
      s.version,
      s.created_at_ms,
      s.updated_at_ms,
      s.sensor_model,
      s.effective_range_m,
      s.total_area_m2,
      s.projected_area_m2,
      s.coverage_pct,
      s.coverage_max_range_pct,
      s.perimeter_m,
      s.max_elevation_m,
      s.relief_m,
      s.mean_slope_deg,
      s.slope_std_deg,
      s.mean_slope_area_deg,
      s.slope_std_area_deg,
      s.input_points,
      s.retained_points,
      s.vertices_full,
      s.triangles_full,
      s.vertices,
      s.triangles,
      s.achieved_ratio,
      s.max_error_m,
      s.point_error_m,
      s.surface_error_m,
      s.min_z_m,
      s.max_z_m,
      s.class,
      s.p_flat,
      s.p_hill,
      s.p_obstacles,
      s.class_model_version,
      ST_SetSRID(s.footprint_w, %1$s)::geometry(Polygon, %1$s) AS footprint
    FROM submaps s$view$, new_srid);
  -- The columns' comments, for QGIS's and psql's \d+ (SQLite's file has them inline).
  COMMENT ON VIEW submap_footprints IS
    'One row per submap for GIS clients: identity, statistics, class and footprint '
    '(schema/pg/0014_submap_footprints.sql)';
  COMMENT ON COLUMN submap_footprints.id IS 'SubmapId';
  COMMENT ON COLUMN submap_footprints.scan_id IS 'the scan''s UUID, as the API writes it';
  COMMENT ON COLUMN submap_footprints.captured_at_ms IS 'Unix epoch ms (UTC)';
  COMMENT ON COLUMN submap_footprints.captured_at IS 'the same as a timestamp';
  COMMENT ON COLUMN submap_footprints.version IS 'bumped on every change (ETag)';
  COMMENT ON COLUMN submap_footprints.max_error_m IS 'the decimation bound asked for';
  COMMENT ON COLUMN submap_footprints.point_error_m IS 'direction (a) of the bound, measured';
  COMMENT ON COLUMN submap_footprints.surface_error_m IS
    'direction (b), a proven bound; NULL: one-way only';
  COMMENT ON COLUMN submap_footprints.class IS 'terrain class, NULL until a model gave one';
  COMMENT ON COLUMN submap_footprints.footprint IS
    'the W box''s xy rectangle in the site''s projected CRS (SRID 0: no site set)';
END
$fn$;

-- No site yet (or one whose row the next open writes): SRID 0.
SELECT ta_submap_footprints_srid(0);
