-- 0001 (PostgreSQL twin of schema/0001_atlas_info.sql): the atlas's
-- identity. PostgreSQL has no PRAGMA user_version: the schema version is
-- this table's 'schema_version' row, written by the migration runner
-- (storage/src/pg_schema.cpp) in the migration's transaction from this
-- version on.
--
-- The twins keep SQLite's tables, columns, keys and indexes, name for name
-- (tests/storage/pg_schema_test.cpp holds them to it): INTEGER is bigint,
-- REAL double precision, TEXT text, BLOB bytea; STRICT needs no
-- counterpart, since PostgreSQL's columns are typed.
CREATE TABLE atlas_info (
  key   text PRIMARY KEY,  -- e.g. 'created_at_ms', 'created_by'
  value text NOT NULL      -- free text; numbers in decimal
);
