#pragma once
// RAII over libpq, the PostgreSQL twin of database.hpp (issue 24): a
// connection from a postgresql:// URL, cached prepared statements, and
// transactions that roll back unless committed. Private to storage.
//
// The same API as database.hpp's, name for name (bind by 1-based index,
// step, run, reset, columnInt/Double/Text/Blob/IsNull by 0-based index,
// Query, forEachRow, collectRows, Transaction), so that storage code written
// against one runs on the other; SQL keeps SQLite's `?` and `?NNN`
// placeholders, rewritten to `$n` when a statement is prepared.
//
// How the Atlas chooses its backend: Atlas::open (and Database::open) reads
// its `--db` value; "postgresql://" or "postgres://" opens PostgreSQL,
// anything else is a SQLite path (the default, unchanged). Above both sits
// one interface, database.hpp's Database, Statement and Transaction (the
// SQLite classes there and the PostgreSQL ones here implement it), and
// Atlas::Impl keeps a dialect tag for the statements that differ. Those
// differences, from grepping storage/src (each needs one statement per
// dialect, or a form both accept):
//   - R*Tree: submap_rtree (a virtual table filled by triggers, queried with
//     `FROM submap_rtree r CROSS JOIN submaps s ON ...`, rebuilt by compact,
//     checked with rtreecheck()) is, on PostgreSQL, two generated columns of
//     submaps (footprint_w, box_w) with GiST indexes, queried with && and
//     &&& (schema/pg/0003). `CROSS JOIN ... ON` is SQLite's planner hint;
//     PostgreSQL wants JOIN ... ON.
//   - Upserts: INSERT OR REPLACE (atlas_info, site) becomes INSERT ...
//     ON CONFLICT (key) DO UPDATE SET value = excluded.value (SQLite 3.24+
//     accepts that form too); INSERT OR IGNORE becomes ON CONFLICT DO
//     NOTHING.
//   - Row ids: sqlite3_last_insert_rowid() becomes INSERT ... RETURNING id
//     (both accept it); sqlite3_changes() becomes Statement::changes().
//     INTEGER PRIMARY KEY assigns an id for an explicit NULL (submaps.cpp
//     binds NULL or the replaced id); an identity column refuses NULL, so
//     the insert names DEFAULT or leaves the column out, and an explicit id
//     (`atlas copy`) needs setval() on its sequence after.
//   - Schema version: PRAGMA user_version does not exist; the version is
//     atlas_info's 'schema_version' row from version 1 on (pg_schema.hpp).
//     sqlite_schema and pragma_table_info (schemaShape) become
//     information_schema / pg_catalog queries.
//   - Types: INTEGER is bigint, REAL double precision, TEXT text, BLOB
//     bytea; STRICT and WITHOUT ROWID have no counterpart (PostgreSQL's
//     types are strict and tables have no rowid). count(*) and sums come
//     back as bigint or numeric, which columnInt and columnDouble read.
//   - Functions: ta_sha256() and ta_sha256_fields() are C++ callbacks in
//     SQLite and PL/pgSQL functions on PostgreSQL (schema/pg/0007, 0008),
//     hashing the same bytes; length(blob) is length(bytea) on both;
//     group_concat is string_agg.
//   - Triggers: SQLite's AFTER triggers that UPDATE their own row (the
//     checksum columns, the R*Tree) are BEFORE triggers setting NEW's
//     columns, or generated columns.
//   - Transactions: BEGIN IMMEDIATE (take the write lock now) has no
//     counterpart; kImmediate is SERIALIZABLE here, so a conflicting writer
//     fails with a serialization failure (kBusy: retry) instead of waiting.
//   - Maintenance: VACUUM, PRAGMA integrity_check, PRAGMA wal_checkpoint,
//     busy_timeout, journal_mode and synchronous are SQLite's own: `atlas
//     compact` and `atlas check` need a PostgreSQL version of their own
//     steps (VACUUM exists but outside a transaction; no integrity_check).
//   - Parameters: an untyped `?` whose type PostgreSQL cannot infer (a
//     bare `SELECT ?`, `? IS NULL` alone) needs CAST(? AS bigint) etc.; one
//     `?1` used at two types (`VALUES (?1, 'n' || ?1)`) is refused, as SQLite
//     is typed by value and PostgreSQL by parameter; a `?` outside quotes and
//     comments is always a parameter (no jsonb `?` operators).
//   - Errors inside a transaction: any failed statement aborts a PostgreSQL
//     transaction (every later one fails with 25P02 until ROLLBACK), where
//     SQLite carries on; code that tries a write and handles its constraint
//     error in the same transaction needs ON CONFLICT or a SAVEPOINT.

#include <libpq-fe.h>

#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <type_traits>
#include <unordered_map>
#include <utility>
#include <vector>

#include "database.hpp"
#include "ta/core/result.hpp"

namespace ta::storage::pg {

using ta::storage::Dialect;
using ta::storage::TransactionKind;

// SQL with SQLite's placeholders (`?`, `?NNN`) made PostgreSQL's (`$n`): a
// bare `?` is one more than the largest index before it, as in SQLite.
// Quotes ('...', "..."), comments and dollar-quoted bodies are left alone.
// `params` is set to the number of parameters (the largest index).
std::string rewritePlaceholders(std::string_view sql, int* params);
// The same, setting used[n - 1] for every parameter n the SQL names.
std::string rewritePlaceholders(std::string_view sql, int* params, std::vector<bool>* used);

// A postgresql:// URL with its password (if any) replaced by "***", for
// messages and logs.
std::string redactedUrl(std::string_view url);

// Our error for a failed result (by its SQLSTATE) or, without one, for the
// connection's state: serialization failures, deadlocks, lock timeouts and
// too many connections are kBusy; constraint violations kConflict; a lost or
// refused connection, a full disk and read-only refusals kIo; data
// corruption kCorrupt; program limits kTooLarge; the rest kInternal. The
// detail is the server's message, with its SQLSTATE.
Error pgError(PGconn* conn, const PGresult* result, std::string_view where);

using ta::storage::collectRows;
using ta::storage::forEachRow;
using ta::storage::Query;
using ta::storage::Transaction;

class Statement final : public ta::storage::Statement {
 public:
  Statement(PGconn* conn, std::string name, std::string sql, int params)
      : conn_(conn), name_(std::move(name)), sql_(std::move(sql)), params_(params) {}

  // Binding indexes are 1-based, as in SQLite; an unbound parameter is
  // NULL. Integers and reals travel as text (the server parses them into the
  // parameter's type, whatever width it inferred), blobs as binary bytea.
  Statement& bind(int i, std::int64_t v) override;
  Statement& bind(int i, double v) override;
  Statement& bind(int i, std::string_view text) override;
  Statement& bindBlob(int i, std::string_view bytes) override;
  Statement& bindNull(int i) override;

  // The first step executes the statement and holds its whole result (so
  // other statements may run on the connection while its rows are read);
  // each step then moves to the next row: true when a row is ready.
  Result<bool> step() override;
  // Executes to the end, for statements that return no rows.
  Status run() override;
  // Drops the result and the bindings.
  void reset() override;
  // Rows the last execution inserted, updated or deleted.
  std::int64_t changes() const override;

  // Columns are 0-based. Integers, reals, numerics, booleans, text and
  // bytea are read in the form asked for (an integer column as text, a
  // numeric sum as an integer), as SQLite converts; other types (geometry)
  // are their binary form, which the SQL should cast (ST_AsText, ::text).
  std::int64_t columnInt(int i) const override;
  double columnDouble(int i) const override;
  std::string columnText(int i) const override;
  // Valid until the next step or reset.
  std::string_view columnBlob(int i) const override;
  bool columnIsNull(int i) const override;

 private:
  struct Param {
    bool null = true;
    bool binary = false;
    std::string bytes;
  };
  Param* param(int i);
  Status execute();
  std::string_view raw(int i) const;

  PGconn* conn_;
  std::string name_;  // of the server-side prepared statement
  std::string sql_;   // with $n placeholders
  int params_;
  std::vector<Param> values_ = std::vector<Param>(static_cast<std::size_t>(params_));
  std::optional<Error> bind_error_;  // an index out of range, told at step
  std::unique_ptr<PGresult, void (*)(PGresult*)> result_{nullptr, PQclear};
  int row_ = -1;
};

class Database final : public ta::storage::Database {
 public:
  // Connects to `url` (postgresql://user@host:port/dbname?..., libpq's URI
  // form; host may be a Unix socket folder). kReadOnly makes every
  // transaction read-only (kReadWriteCreate is kReadWrite: the database
  // must exist); !fsync_each_commit turns synchronous_commit off (a crash
  // may lose the last commits, never corrupt: SQLite's synchronous=NORMAL).
  // Errors: kInvalid for a value that is not such a URL, kIo when the server
  // cannot be reached or refuses us, kBusy when it has no connection slot
  // left.
  static Result<std::unique_ptr<Database>> open(const std::string& url, Mode mode,
                                                bool fsync_each_commit = true);
  ~Database() override;

  Dialect dialect() const override { return Dialect::kPostgres; }
  // Runs one or more statements (separated by ';') that take no parameters.
  using ta::storage::Database::exec;
  Status exec(const std::string& sql, std::string_view where) override;

  // A statement prepared once per connection and reused. Errors: the
  // server's, for SQL it refuses (kInternal for a syntax error).
  Result<Query> prepare(const std::string& sql) override;

  // kDeferred reads one snapshot (REPEATABLE READ, as a SQLite read
  // transaction in WAL mode); kImmediate is SERIALIZABLE: a writer whose
  // work conflicts with another's fails (kBusy) at a statement or at commit.
  // A transaction in which a statement failed is rolled back, and commit
  // says so (PostgreSQL answers COMMIT with ROLLBACK then).
  Status beginTransaction(TransactionKind kind) override;
  Status commitTransaction() override;
  void rollbackTransaction() override;

  PGconn* handle() { return conn_; }
  // The URL, its password redacted.
  const std::string& url() const { return url_; }

 private:
  Database(PGconn* conn, std::string url) : conn_(conn), url_(std::move(url)) {}
  PGconn* conn_;
  std::string url_;
  std::unordered_map<std::string, std::unique_ptr<Statement>> cache_;
};

}  // namespace ta::storage::pg
