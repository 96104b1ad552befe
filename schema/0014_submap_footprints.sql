-- 0014: submap_footprints, the submaps as a GIS client reads them (issue 24):
-- one row per submap with its identity, its scalar statistics as plain
-- typed columns (one per row of meshing's kStatisticFields; the histograms
-- stay in submaps as blobs), its counts, errors and terrain class, and its
-- footprint. The PostgreSQL twin carries the footprint as a PostGIS polygon
-- in the site's projected CRS (its own SRID in spatial_ref_sys), which QGIS
-- and GDAL draw in place. SQLite has no geometry type a GIS client reads
-- without SpatiaLite, so here the footprint is WKT text in W (metres, the
-- site's orthographic frame), the same column name and the same polygon:
-- a reader that parses WKT gets the same shape from either backend.
-- tests/storage/footprints_view_test.cpp fails when a statistic is missing.
-- A later migration that changes the view (a new statistic's column, or a
-- column named here dropped or retyped) drops it and creates it anew, here
-- and in the PostgreSQL twin (which says how there).
CREATE VIEW submap_footprints AS SELECT
  s.id,                                       -- SubmapId
  lower(substr(hex(s.scan_id), 1, 8) || '-' || substr(hex(s.scan_id), 9, 4) || '-' ||
        substr(hex(s.scan_id), 13, 4) || '-' || substr(hex(s.scan_id), 17, 4) || '-' ||
        substr(hex(s.scan_id), 21)) AS scan_id,
                                              -- the scan's UUID, as the API writes it
  s.rover_id,
  s.captured_at_ms,                           -- Unix epoch ms (UTC)
  strftime('%Y-%m-%dT%H:%M:%fZ', s.captured_at_ms / 1000.0, 'unixepoch') AS captured_at,
                                              -- the same as RFC 3339 text (PostgreSQL:
                                              -- timestamptz)
  s.version,                                  -- bumped on every change (ETag)
  s.created_at_ms,
  s.updated_at_ms,
  s.sensor_model,
  -- Statistics (DESIGN.md), in W at the current pose.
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
  -- Counts and decimation.
  s.input_points,
  s.retained_points,
  s.vertices_full,
  s.triangles_full,
  s.vertices,
  s.triangles,
  s.achieved_ratio,
  s.max_error_m,                              -- the bound asked for
  s.point_error_m,                            -- direction (a), schema/0006
  s.surface_error_m,                          -- direction (b); NULL: one-way only
  -- Heights of the W box (the footprint is its xy).
  s.min_z_m,
  s.max_z_m,
  -- Terrain class, NULL until a model has given one.
  s.class,
  s.p_flat,
  s.p_hill,
  s.p_obstacles,
  s.class_model_version,
  printf('POLYGON((%!.17g %!.17g, %!.17g %!.17g, %!.17g %!.17g, %!.17g %!.17g, %!.17g %!.17g))',
         s.min_x_m, s.min_y_m, s.min_x_m, s.max_y_m, s.max_x_m, s.max_y_m, s.max_x_m, s.min_y_m,
         s.min_x_m, s.min_y_m) AS footprint
                                              -- the W box's xy rectangle as WKT, the ring of
                                              -- PostGIS's ST_MakeEnvelope (digits enough to
                                              -- give back every double)
FROM submaps s;
