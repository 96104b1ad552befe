-- 0003: submaps (one per processed scan), their spatial index and the atlas
-- graph between them.
CREATE TABLE submaps (
  id                    INTEGER PRIMARY KEY,  -- SubmapId
  scan_row              INTEGER NOT NULL UNIQUE REFERENCES scans (id),
                                              -- the scan it was built from
  scan_id               BLOB NOT NULL UNIQUE CHECK (length(scan_id) = 16),
  rover_id              TEXT NOT NULL,
  captured_at_ms        INTEGER NOT NULL,
  -- Pose T_WS: sensor frame S to site frame W (metres; unit quaternion w, x, y, z).
  tx_m REAL NOT NULL, ty_m REAL NOT NULL, tz_m REAL NOT NULL,
  qw REAL NOT NULL, qx REAL NOT NULL, qy REAL NOT NULL, qz REAL NOT NULL,
  pose_covariance       BLOB CHECK (pose_covariance IS NULL OR length(pose_covariance) = 288),
                                              -- 6x6 float64 little-endian, row-major,
                                              -- over (x, y, z, roll, pitch, yaw); NULL if unknown
  -- Sensor info of the scan.
  sensor_model          TEXT NOT NULL,
  mast_height_m         REAL NOT NULL,
  hfov_deg              REAL NOT NULL,
  vfov_deg              REAL NOT NULL,
  max_range_m           REAL NOT NULL,
  -- Bounding box of the mesh in W, exact (the R*Tree copy below is float32,
  -- rounded outward).
  min_x_m REAL NOT NULL, min_y_m REAL NOT NULL, min_z_m REAL NOT NULL,
  max_x_m REAL NOT NULL, max_y_m REAL NOT NULL, max_z_m REAL NOT NULL,
  -- The mesh, in S, Draco-encoded: the blob is in submap_meshes.
  mesh_bytes            INTEGER NOT NULL,     -- size of the blob
  position_bits         INTEGER NOT NULL,     -- Draco position quantization
  quantization_error_m  REAL NOT NULL,        -- bound on a vertex's move by it
  -- Counts and decimation.
  input_points          INTEGER NOT NULL,     -- points in the raw scan
  retained_points       INTEGER NOT NULL,     -- vertices of the full-resolution mesh
  vertices_full         INTEGER NOT NULL,
  triangles_full        INTEGER NOT NULL,
  vertices              INTEGER NOT NULL,     -- of the stored mesh
  triangles             INTEGER NOT NULL,
  target_ratio          REAL NOT NULL,        -- decimation parameters asked for
  max_error_m           REAL NOT NULL,
  achieved_ratio        REAL NOT NULL,        -- 1 - vertices / vertices_full
  measured_error_m      REAL NOT NULL,        -- exact max distance of the retained
                                              -- points to the decoded mesh
  -- Statistics (DESIGN.md), in W at the current pose.
  effective_range_m     REAL NOT NULL,
  total_area_m2         REAL NOT NULL,
  projected_area_m2     REAL NOT NULL,
  coverage_pct          REAL NOT NULL,
  coverage_max_range_pct REAL NOT NULL,
  perimeter_m           REAL NOT NULL,
  max_elevation_m       REAL NOT NULL,
  relief_m              REAL NOT NULL,
  mean_slope_deg        REAL NOT NULL,
  slope_std_deg         REAL NOT NULL,
  mean_slope_area_deg   REAL NOT NULL,
  slope_std_area_deg    REAL NOT NULL,
  slope_bin_deg         REAL NOT NULL,
  slope_counts          BLOB NOT NULL,        -- uint32 LE per bin, final mesh
  slope_area_fraction   BLOB NOT NULL,        -- float64 LE per bin, final mesh
  slope_counts_full     BLOB NOT NULL,        -- the same for the full-resolution
  slope_area_fraction_full BLOB NOT NULL,     -- mesh, at the pose it was built with
  -- Terrain class, once a model has given one.
  class                 TEXT CHECK (class IS NULL OR class IN ('flat', 'hill', 'obstacles')),
  p_flat REAL, p_hill REAL, p_obstacles REAL, -- class probabilities
  class_model_version   INTEGER,              -- class_models.version that gave them
  -- Bookkeeping.
  version               INTEGER NOT NULL DEFAULT 1,  -- bumped on every change (ETag)
  created_at_ms         INTEGER NOT NULL,
  updated_at_ms         INTEGER NOT NULL,
  software              TEXT NOT NULL         -- provenance: the program that built it
) STRICT;

-- Mesh blobs, apart from the submap rows so that region queries read small
-- rows only.
CREATE TABLE submap_meshes (
  submap_id       INTEGER PRIMARY KEY REFERENCES submaps (id) ON DELETE CASCADE,
  mesh_draco      BLOB NOT NULL,        -- Draco mesh, sensor frame S
  mesh_sha256     BLOB NOT NULL CHECK (length(mesh_sha256) = 32)
                                        -- checked before every decode
) STRICT;

CREATE INDEX submaps_by_capture ON submaps (captured_at_ms);
CREATE INDEX submaps_by_rover ON submaps (rover_id, captured_at_ms);

-- The spatial index over the W boxes. Triggers keep it in step with every
-- insert, box change and delete, inside the same transaction.
CREATE VIRTUAL TABLE submap_rtree USING rtree (id, min_x, max_x, min_y, max_y, min_z, max_z);

CREATE TRIGGER submaps_rtree_insert AFTER INSERT ON submaps BEGIN
  INSERT INTO submap_rtree VALUES (new.id, new.min_x_m, new.max_x_m, new.min_y_m, new.max_y_m,
                                   new.min_z_m, new.max_z_m);
END;
CREATE TRIGGER submaps_rtree_update
AFTER UPDATE OF min_x_m, min_y_m, min_z_m, max_x_m, max_y_m, max_z_m ON submaps BEGIN
  UPDATE submap_rtree SET min_x = new.min_x_m, max_x = new.max_x_m, min_y = new.min_y_m,
                          max_y = new.max_y_m, min_z = new.min_z_m, max_z = new.max_z_m
   WHERE id = new.id;
END;
CREATE TRIGGER submaps_rtree_delete AFTER DELETE ON submaps BEGIN
  DELETE FROM submap_rtree WHERE id = old.id;
END;

-- Atlas graph: relative transforms between overlapping submaps, from
-- localization.
CREATE TABLE graph_edges (
  id              INTEGER PRIMARY KEY,
  from_submap     INTEGER NOT NULL REFERENCES submaps (id) ON DELETE CASCADE,
  to_submap       INTEGER NOT NULL REFERENCES submaps (id) ON DELETE CASCADE,
  -- T_from_to: maps points in the 'to' submap's sensor frame into the 'from' one's.
  tx_m REAL NOT NULL, ty_m REAL NOT NULL, tz_m REAL NOT NULL,
  qw REAL NOT NULL, qx REAL NOT NULL, qy REAL NOT NULL, qz REAL NOT NULL,
  covariance      BLOB CHECK (covariance IS NULL OR length(covariance) = 288),
                                        -- 6x6 float64 LE, as submaps.pose_covariance
  source          TEXT NOT NULL,        -- e.g. 'icp', 'visual-odometry', 'operator'
  created_at_ms   INTEGER NOT NULL,
  CHECK (from_submap <> to_submap)
) STRICT;

CREATE INDEX graph_edges_from ON graph_edges (from_submap);
CREATE INDEX graph_edges_to ON graph_edges (to_submap);
