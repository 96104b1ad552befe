#pragma once
// The atlas's schema on PostgreSQL (issue 24): schema/pg/NNNN_*.sql, the
// twins of schema/'s SQLite migrations (same numbers, names, tables,
// columns, keys and indexes; tests/storage/pg_schema_test.cpp compares
// them), applied in order, forward only. PostgreSQL has no PRAGMA
// user_version: the version is atlas_info's 'schema_version' row, moved by
// the runner in each migration's transaction. Private to storage.

#include "pg_database.hpp"

namespace ta::storage::pg {

// The newest version of the embedded PostgreSQL migrations.
int latestSchemaVersion();

// The schema version of the atlas in `db`: 0 for a database without
// atlas_info (nothing applied yet), else its 'schema_version' row. Errors:
// kCorrupt when atlas_info exists without a version row, or with one that is
// not a number.
Result<int> schemaVersion(Database& db);

// Brings the atlas in `db` to latestSchemaVersion(): the migrations past its
// version, with the version row, in one transaction (DDL is transactional
// here: a failed migration leaves the atlas as it was). A session advisory
// lock makes several processes opening a new atlas at once migrate it once.
// Errors: kUnsupported for an atlas newer than this program; kCorrupt as
// schemaVersion; the server's, naming the migration, for one it refuses.
Status migrate(Database& db);

}  // namespace ta::storage::pg
