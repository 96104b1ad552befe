-- 0008 (PostgreSQL twin of schema/0008_row_blob_checksums.sql): a checksum
-- on the blobs that 0007 left without one: the small blobs inside submap
-- rows (pose covariance, slope histograms), a graph edge's covariance and a
-- classification model's parameters. Each is written by a trigger from the
-- bytes the row holds, in the statement that writes them, so every writer
-- keeps it without knowing of it, and is compared on every read
-- (storage/src/submaps.cpp, graph.cpp, atlas.cpp, classification.cpp) and
-- by `atlas check`.
--
-- ta_sha256_fields(a, b, ...) hashes exactly what the program's
-- fieldsSha256 (storage/src/hash.hpp) and SQLite's function of that name
-- hash: per field, the byte 0 for NULL, else the byte 1, the length as 8
-- bytes little-endian, then the bytes.
CREATE FUNCTION ta_sha256_fields(VARIADIC fields bytea[]) RETURNS bytea
  LANGUAGE plpgsql IMMUTABLE PARALLEL SAFE
AS $body$
DECLARE
  framed bytea := '';
  field bytea;
  n bigint;
  len bytea;
BEGIN
  FOREACH field IN ARRAY fields LOOP
    IF field IS NULL THEN
      framed := framed || '\x00'::bytea;
    ELSE
      n := length(field);
      len := '\x0000000000000000'::bytea;
      FOR k IN 0..7 LOOP
        len := set_byte(len, k, ((n >> (8 * k)) & 255)::int);
      END LOOP;
      framed := framed || '\x01'::bytea || len || field;
    END IF;
  END LOOP;
  RETURN sha256(framed);
END
$body$;

-- Nullable, as on SQLite (which adds a column only nullable or with a
-- default): NULL is read as damage, since every row has its checksum from
-- this migration on.
ALTER TABLE submaps ADD COLUMN blobs_sha256 bytea
  CHECK (blobs_sha256 IS NULL OR length(blobs_sha256) = 32);
                                        -- ta_sha256_fields(pose_covariance, slope_counts,
                                        -- slope_area_fraction, slope_counts_full,
                                        -- slope_area_fraction_full): checked before every read
UPDATE submaps SET blobs_sha256 = ta_sha256_fields(pose_covariance, slope_counts,
  slope_area_fraction, slope_counts_full, slope_area_fraction_full);

-- SQLite's AFTER triggers update their own row; here BEFORE triggers set
-- the new row's checksum, on the same columns' inserts and updates.
CREATE FUNCTION submaps_blobs_sha256() RETURNS trigger LANGUAGE plpgsql AS $body$
BEGIN
  NEW.blobs_sha256 := ta_sha256_fields(NEW.pose_covariance, NEW.slope_counts,
    NEW.slope_area_fraction, NEW.slope_counts_full, NEW.slope_area_fraction_full);
  RETURN NEW;
END
$body$;
CREATE TRIGGER submaps_blobs_sha256_insert BEFORE INSERT ON submaps
  FOR EACH ROW EXECUTE FUNCTION submaps_blobs_sha256();
CREATE TRIGGER submaps_blobs_sha256_update
  BEFORE UPDATE OF pose_covariance, slope_counts, slope_area_fraction, slope_counts_full,
                   slope_area_fraction_full ON submaps
  FOR EACH ROW EXECUTE FUNCTION submaps_blobs_sha256();

ALTER TABLE graph_edges ADD COLUMN covariance_sha256 bytea
  CHECK (covariance_sha256 IS NULL OR length(covariance_sha256) = 32);
                                        -- ta_sha256_fields(covariance), NULL one included
UPDATE graph_edges SET covariance_sha256 = ta_sha256_fields(covariance);
CREATE FUNCTION graph_edges_covariance_sha256() RETURNS trigger LANGUAGE plpgsql AS $body$
BEGIN
  NEW.covariance_sha256 := ta_sha256_fields(NEW.covariance);
  RETURN NEW;
END
$body$;
CREATE TRIGGER graph_edges_covariance_sha256_insert BEFORE INSERT ON graph_edges
  FOR EACH ROW EXECUTE FUNCTION graph_edges_covariance_sha256();
CREATE TRIGGER graph_edges_covariance_sha256_update BEFORE UPDATE OF covariance ON graph_edges
  FOR EACH ROW EXECUTE FUNCTION graph_edges_covariance_sha256();

ALTER TABLE class_models ADD COLUMN params_sha256 bytea
  CHECK (params_sha256 IS NULL OR length(params_sha256) = 32);
                                        -- ta_sha256(params): checked before a model is used
UPDATE class_models SET params_sha256 = ta_sha256(params);
CREATE FUNCTION class_models_params_sha256() RETURNS trigger LANGUAGE plpgsql AS $body$
BEGIN
  NEW.params_sha256 := ta_sha256(NEW.params);
  RETURN NEW;
END
$body$;
CREATE TRIGGER class_models_params_sha256_insert BEFORE INSERT ON class_models
  FOR EACH ROW EXECUTE FUNCTION class_models_params_sha256();
CREATE TRIGGER class_models_params_sha256_update BEFORE UPDATE OF params ON class_models
  FOR EACH ROW EXECUTE FUNCTION class_models_params_sha256();
