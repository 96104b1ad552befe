-- 0007 (PostgreSQL twin of schema/0007_blob_checksums.sql): a checksum on
-- every stored blob. DEM tiles' heights now carry a SHA-256, written with
-- every tile and checked before a tile is used; this migration computes it
-- over the tiles already stored.
--
-- ta_sha256(X) is the storage SQL's digest, as on SQLite (where it is a C++
-- function of the program, storage/src/database.cpp): the SHA-256 of blob X,
-- or of text X's UTF-8 bytes, as a 32-byte bytea; NULL for NULL.
CREATE FUNCTION ta_sha256(bytes bytea) RETURNS bytea
  LANGUAGE sql IMMUTABLE STRICT PARALLEL SAFE
  AS 'SELECT sha256(bytes)';
CREATE FUNCTION ta_sha256(chars text) RETURNS bytea
  LANGUAGE sql IMMUTABLE STRICT PARALLEL SAFE
  AS 'SELECT sha256(convert_to(chars, ''UTF8''))';

-- SQLite rebuilds the table (it adds a NOT NULL column only with a
-- default); PostgreSQL adds the column, fills it, then constrains it.
ALTER TABLE dem_tiles ADD COLUMN heights_sha256 bytea;
                                        -- SHA-256 of heights: checked before every read
UPDATE dem_tiles SET heights_sha256 = ta_sha256(heights);
ALTER TABLE dem_tiles ALTER COLUMN heights_sha256 SET NOT NULL;
ALTER TABLE dem_tiles ADD CHECK (length(heights_sha256) = 32);

-- SQLite's 0007 starts keeping the schema version in atlas_info beside the
-- file header; here the row has been the only record since 0001.
