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
-- A GIS client filters the view by its footprint (QGIS sends footprint &&
-- its map's box at every pan), which footprint_w's GiST index cannot answer
-- under another SRID: with a site, an expression index of the view's very
-- expression, submaps_footprint_site, does (a box query then reads the
-- index, not every row), remade with the view. Without a site the view's
-- footprint is footprint_w itself and its index serves.
--
-- Remaking the view keeps the grants made on it. An object of someone
-- else's that depends on the view makes the remaking (a site change) fail,
-- naming it.
--
-- A later migration that changes the view (a new statistic's column, or a
-- submaps column named here dropped or retyped) replaces this function
-- (CREATE OR REPLACE FUNCTION, the new column list), then in one DO block
-- reads the view's SRID from geometry_columns, drops the view and calls the
-- function with that SRID (0 where there was none); the function remakes
-- whatever is missing.
CREATE FUNCTION ta_submap_footprints_srid(new_srid integer) RETURNS void
LANGUAGE plpgsql AS $fn$
DECLARE
  geom text := CASE WHEN new_srid = 0 THEN 'footprint_w'
                    ELSE format('ST_SetSRID(footprint_w, %1$s)::geometry(Polygon, %1$s)',
                                new_srid) END;
  acl aclitem[];
  g record;
BEGIN
  IF new_srid <> 0 AND (new_srid < 900000 OR new_srid > 998999) THEN
    RAISE EXCEPTION 'submap_footprints: SRID % is outside 0 and 900000-998999', new_srid;
  END IF;
  -- Nothing to do when the view already carries it (every open asks).
  IF EXISTS (SELECT 1 FROM geometry_columns c WHERE c.f_table_schema = current_schema()
             AND c.f_table_name = 'submap_footprints' AND c.f_geometry_column = 'footprint'
             AND c.srid = new_srid)
     AND (new_srid = 0) = (to_regclass('submaps_footprint_site') IS NULL) THEN
    RETURN;
  END IF;
  SELECT relacl INTO acl FROM pg_class WHERE oid = to_regclass('submap_footprints');
  -- (IF EXISTS would send a NOTICE where they do not.)
  IF to_regclass('submap_footprints') IS NOT NULL THEN DROP VIEW submap_footprints; END IF;
  IF to_regclass('submaps_footprint_site') IS NOT NULL THEN
    DROP INDEX submaps_footprint_site;
  END IF;
  IF new_srid <> 0 THEN
    EXECUTE format('CREATE INDEX submaps_footprint_site ON submaps USING gist ((%s))', geom);
  END IF;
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
      %s AS footprint
    FROM submaps s$view$, geom);
  FOR g IN SELECT a.grantee, a.privilege_type, a.is_grantable FROM aclexplode(acl) a
           WHERE a.grantee <> a.grantor LOOP
    EXECUTE format('GRANT %s ON submap_footprints TO %s%s', g.privilege_type,
                   CASE WHEN g.grantee = 0 THEN 'PUBLIC'
                        ELSE quote_ident(pg_get_userbyid(g.grantee)) END,
                   CASE WHEN g.is_grantable THEN ' WITH GRANT OPTION' ELSE '' END);
  END LOOP;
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
