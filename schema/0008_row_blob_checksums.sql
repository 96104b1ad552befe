-- 0008: a checksum on the blobs that 0007 left without one: the small blobs
-- inside submap rows (pose covariance, slope histograms), a graph edge's
-- covariance and a classification model's parameters. A flipped bit in any
-- of them was read back as data: a covariance, a histogram whose sums still
-- held, a model weight that re-labels the atlas (issue 20, "checksums on
-- every stored blob").
--
-- Each is written by a trigger below from the bytes the row holds, in the
-- statement that writes them, so every writer (a new submap, a pose edit, a
-- compaction's rewrite, an edge, a model) keeps it without knowing of it, and
-- is compared on every read (storage/src/submaps.cpp, graph.cpp, atlas.cpp,
-- classification.cpp) and by `atlas check`. ta_sha256_fields(a, b, ...) is
-- the program's own SQL function (storage/src/database.cpp): the SHA-256 of
-- its arguments, each framed with its length, NULL as a field of its own, so
-- a covariance set to NULL fails its checksum as a changed one does. A
-- connection without the function (the sqlite3 shell) cannot write those
-- columns: its write fails rather than leave a row that fails its checksum.
--
-- The columns are added, not rebuilt into the tables (submaps has triggers,
-- an R*Tree and foreign keys pointing at it): SQLite adds a column only
-- nullable or with a default, so NULL is allowed here and read as damage
-- (every row has its checksum from this migration on). The UPDATEs compute
-- them over the rows stored before: damage done to those bytes before this
-- migration ran cannot be detected.
ALTER TABLE submaps ADD COLUMN blobs_sha256 BLOB
  CHECK (blobs_sha256 IS NULL OR length(blobs_sha256) = 32);
                                        -- ta_sha256_fields(pose_covariance, slope_counts,
                                        -- slope_area_fraction, slope_counts_full,
                                        -- slope_area_fraction_full): checked before every read
UPDATE submaps SET blobs_sha256 = ta_sha256_fields(pose_covariance, slope_counts,
  slope_area_fraction, slope_counts_full, slope_area_fraction_full);
CREATE TRIGGER submaps_blobs_sha256_insert AFTER INSERT ON submaps BEGIN
  UPDATE submaps SET blobs_sha256 = ta_sha256_fields(new.pose_covariance, new.slope_counts,
    new.slope_area_fraction, new.slope_counts_full, new.slope_area_fraction_full)
   WHERE id = new.id;
END;
CREATE TRIGGER submaps_blobs_sha256_update
AFTER UPDATE OF pose_covariance, slope_counts, slope_area_fraction, slope_counts_full,
                slope_area_fraction_full ON submaps BEGIN
  UPDATE submaps SET blobs_sha256 = ta_sha256_fields(new.pose_covariance, new.slope_counts,
    new.slope_area_fraction, new.slope_counts_full, new.slope_area_fraction_full)
   WHERE id = new.id;
END;

ALTER TABLE graph_edges ADD COLUMN covariance_sha256 BLOB
  CHECK (covariance_sha256 IS NULL OR length(covariance_sha256) = 32);
                                        -- ta_sha256_fields(covariance), NULL one included
UPDATE graph_edges SET covariance_sha256 = ta_sha256_fields(covariance);
CREATE TRIGGER graph_edges_covariance_sha256_insert AFTER INSERT ON graph_edges BEGIN
  UPDATE graph_edges SET covariance_sha256 = ta_sha256_fields(new.covariance) WHERE id = new.id;
END;
CREATE TRIGGER graph_edges_covariance_sha256_update AFTER UPDATE OF covariance ON graph_edges
BEGIN
  UPDATE graph_edges SET covariance_sha256 = ta_sha256_fields(new.covariance) WHERE id = new.id;
END;

ALTER TABLE class_models ADD COLUMN params_sha256 BLOB
  CHECK (params_sha256 IS NULL OR length(params_sha256) = 32);
                                        -- ta_sha256(params): checked before a model is used
UPDATE class_models SET params_sha256 = ta_sha256(params);
CREATE TRIGGER class_models_params_sha256_insert AFTER INSERT ON class_models BEGIN
  UPDATE class_models SET params_sha256 = ta_sha256(new.params) WHERE version = new.version;
END;
CREATE TRIGGER class_models_params_sha256_update AFTER UPDATE OF params ON class_models BEGIN
  UPDATE class_models SET params_sha256 = ta_sha256(new.params) WHERE version = new.version;
END;
