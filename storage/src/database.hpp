#pragma once
// The storage interface over both backends: a connection, cached prepared
// statements, and transactions that roll back unless committed. SQLite's
// implementation is here; PostgreSQL's is pg_database.hpp. Database::open
// chooses by the value it is given: a postgresql:// (or postgres://) URL is
// PostgreSQL, anything else a SQLite path. Private to storage.
//
// The calls are virtual: beside a SQLite step (a B-tree walk) or a
// PostgreSQL round trip an indirect call is not measurable.

#include <sqlite3.h>

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <type_traits>
#include <unordered_map>
#include <unordered_set>
#include <utility>
#include <vector>

#include "ta/core/result.hpp"

namespace ta::storage {

// Which SQL a connection speaks, for the few statements no form of which
// both accept (Atlas::Impl::dialect).
enum class Dialect { kSqlite, kPostgres };

// True for a value that names a PostgreSQL database ("postgresql://..." or
// "postgres://...").
bool isPostgresUrl(std::string_view where);

// Maps a SQLite result code to our error codes (busy, corrupt, io...).
Error sqliteError(sqlite3* db, int rc, std::string_view where);

class Statement {
 public:
  virtual ~Statement() = default;
  Statement(const Statement&) = delete;
  Statement& operator=(const Statement&) = delete;

  // Binding indexes are 1-based, as in SQLite; an unbound parameter is NULL.
  virtual Statement& bind(int i, std::int64_t v) = 0;
  virtual Statement& bind(int i, double v) = 0;
  virtual Statement& bind(int i, std::string_view text) = 0;
  virtual Statement& bindBlob(int i, std::string_view bytes) = 0;
  virtual Statement& bindNull(int i) = 0;
  // A value, or NULL when absent.
  template <typename T>
  Statement& bindOptional(int i, const std::optional<T>& v) {
    return v ? bind(i, *v) : bindNull(i);
  }

  // One step: true when a row is ready, false when done.
  virtual Result<bool> step() = 0;
  // Executes to the end, for statements that return no rows.
  virtual Status run() = 0;
  // Drops the execution and the bindings.
  virtual void reset() = 0;
  // Rows the last INSERT, UPDATE or DELETE run by this statement changed.
  virtual std::int64_t changes() const = 0;

  // Columns are 0-based.
  virtual std::int64_t columnInt(int i) const = 0;
  virtual double columnDouble(int i) const = 0;
  virtual std::string columnText(int i) const = 0;
  // Valid until the next step or reset.
  virtual std::string_view columnBlob(int i) const = 0;
  virtual bool columnIsNull(int i) const = 0;

 protected:
  Statement() = default;
};

// A cached statement in use: reset (and its bindings cleared) when it goes
// out of scope, so no read snapshot outlives the code that reads.
class Query {
 public:
  explicit Query(Statement* st) : st_(st) {}
  ~Query() {
    if (st_) st_->reset();
  }
  Query(Query&& other) noexcept : st_(std::exchange(other.st_, nullptr)) {}
  Query& operator=(Query&&) = delete;
  Query(const Query&) = delete;
  Statement* operator->() const { return st_; }
  Statement& operator*() const { return *st_; }

 private:
  Statement* st_;
};

// Steps through the rows of `q`, calling f(statement) for each (until one
// returns an error, when f returns a Status).
template <typename F>
Status forEachRow(Query& q, F&& f) {
  while (true) {
    TA_ASSIGN_OR_RETURN(const bool row, q->step());
    if (!row) return {};
    // f may refuse a row (a Status): the walk stops with its error.
    if constexpr (std::is_same_v<decltype(f(*q)), Status>) {
      TA_RETURN_IF_ERROR(f(*q));
    } else {
      f(*q);
    }
  }
}

// The rows of `q`, each made into a T by f(statement).
template <typename T, typename F>
Result<std::vector<T>> collectRows(Query& q, F&& f) {
  std::vector<T> out;
  // f makes a T, or a Result<T> whose error stops the walk.
  TA_RETURN_IF_ERROR(forEachRow(q, [&](Statement& st) -> Status {
    if constexpr (std::is_same_v<std::decay_t<decltype(f(st))>, Result<T>>) {
      TA_ASSIGN_OR_RETURN(T value, f(st));
      out.push_back(std::move(value));
    } else {
      out.push_back(f(st));
    }
    return {};
  }));
  return out;
}

// Runs an INSERT ... RETURNING id to its end: the id it returned (the form
// both backends accept for a new row's id).
inline Result<std::int64_t> insertedId(Query& q) {
  TA_ASSIGN_OR_RETURN(const bool row, q->step());
  if (!row) return Error::internal("atlas", "an insert returned no id");
  const std::int64_t id = q->columnInt(0);
  TA_RETURN_IF_ERROR(q->run());
  return id;
}

// The kinds of transaction (Transaction::Kind).
enum class TransactionKind { kDeferred, kImmediate, kRowLocks };

class Database {
 public:
  // kReadWriteCreate creates a SQLite file; a PostgreSQL database must
  // exist, and it reads as kReadWrite there.
  enum class Mode { kReadWriteCreate, kReadWrite, kReadOnly };

  // Opens `where`: a postgresql:// URL (pg::Database::open) or a SQLite path
  // (SqliteDatabase::open). fsync_each_commit false trades the last commits
  // before a crash for speed, never integrity.
  static Result<std::unique_ptr<Database>> open(const std::string& where, Mode mode,
                                                bool fsync_each_commit = true);
  virtual ~Database() = default;
  Database(const Database&) = delete;
  Database& operator=(const Database&) = delete;

  virtual Dialect dialect() const = 0;

  // Runs one or more statements that take no parameters and return no rows.
  virtual Status exec(const std::string& sql, std::string_view where) = 0;
  Status exec(const std::string& sql) {
    return exec(sql, dialect() == Dialect::kSqlite ? "sqlite" : "postgresql");
  }

  // A statement prepared once per connection and reused.
  virtual Result<Query> prepare(const std::string& sql) = 0;

  // What Transaction calls: begin, commit (rolling back when it cannot),
  // roll back.
  virtual Status beginTransaction(TransactionKind kind) = 0;
  virtual Status commitTransaction() = 0;
  virtual void rollbackTransaction() = 0;

  // What a committed write changed, as change notices ("scans:12",
  // "submaps:3", "site": change_feed.hpp), for this process's listeners.
  // SQLite's connection collects them while a transaction runs and calls
  // `sink` once it has committed (never for one rolled back), on the
  // committing thread. PostgreSQL's triggers send them to every listening
  // connection (schema/pg/0015), so there this does nothing.
  using NoticeSink = std::function<void(const std::vector<std::string>&)>;
  virtual void setNoticeSink(NoticeSink sink) { static_cast<void>(sink); }

 protected:
  Database() = default;
};

class Transaction {
 public:
  // kDeferred reads one snapshot; kImmediate writes (SQLite: BEGIN IMMEDIATE,
  // the write lock now; PostgreSQL: SERIALIZABLE, a conflicting writer
  // fails with kBusy at a statement or at commit).
  // kRowLocks writes rows it locked itself (SELECT ... FOR UPDATE SKIP
  // LOCKED, the queue's claims): SQLite's BEGIN IMMEDIATE, PostgreSQL's READ
  // COMMITTED, where row locks, not a serializable snapshot, keep concurrent
  // claimants apart.
  enum Kind { kDeferred, kImmediate, kRowLocks };
  // Begins; check begun() before use.
  Transaction(Database& db, Kind kind);
  ~Transaction();
  Transaction(const Transaction&) = delete;
  Transaction& operator=(const Transaction&) = delete;

  const Status& begun() const { return begun_; }
  Status commit();

 private:
  Database& db_;
  Status begun_;
  bool open_ = false;
};

class SqliteDatabase;

class SqliteStatement final : public Statement {
 public:
  SqliteStatement(SqliteDatabase* owner, sqlite3* db, sqlite3_stmt* stmt)
      : owner_(owner), db_(db), stmt_(stmt) {}
  ~SqliteStatement() override { sqlite3_finalize(stmt_); }

  SqliteStatement& bind(int i, std::int64_t v) override;
  SqliteStatement& bind(int i, double v) override;
  SqliteStatement& bind(int i, std::string_view text) override;
  SqliteStatement& bindBlob(int i, std::string_view bytes) override;
  SqliteStatement& bindNull(int i) override;

  Result<bool> step() override;
  Status run() override;
  void reset() override;
  // Rows the connection's last INSERT, UPDATE or DELETE changed.
  std::int64_t changes() const override { return sqlite3_changes64(db_); }

  std::int64_t columnInt(int i) const override { return sqlite3_column_int64(stmt_, i); }
  double columnDouble(int i) const override { return sqlite3_column_double(stmt_, i); }
  std::string columnText(int i) const override;
  std::string_view columnBlob(int i) const override;
  bool columnIsNull(int i) const override { return sqlite3_column_type(stmt_, i) == SQLITE_NULL; }

 private:
  SqliteDatabase* owner_;
  sqlite3* db_;
  sqlite3_stmt* stmt_;
};

class SqliteDatabase final : public Database {
 public:
  // Opens with WAL, synchronous=FULL (NORMAL if !fsync_each_commit), foreign
  // keys on and a busy timeout.
  static Result<std::unique_ptr<SqliteDatabase>> open(const std::string& path, Mode mode,
                                                      bool fsync_each_commit = true);
  ~SqliteDatabase() override;

  Dialect dialect() const override { return Dialect::kSqlite; }
  using Database::exec;
  Status exec(const std::string& sql, std::string_view where) override;
  Result<Query> prepare(const std::string& sql) override;
  Status beginTransaction(TransactionKind kind) override;
  Status commitTransaction() override;
  void rollbackTransaction() override;
  // Collects the notices through sqlite3's update hook (the rows of the
  // tables schema/pg/0015 watches), dropped by a rollback.
  void setNoticeSink(NoticeSink sink) override;

  sqlite3* handle() { return db_; }
  const std::string& path() const { return path_; }

 private:
  friend class SqliteStatement;
  SqliteDatabase(sqlite3* db, std::string path) : db_(db), path_(std::move(path)) {}
  // Delivers the collected notices when no transaction is open any more
  // (after a COMMIT, or a write outside BEGIN ... COMMIT).
  void deliverIfCommitted();
  static void onRowChange(void* self, int op, const char* db, const char* table,
                          sqlite3_int64 rowid);
  static void onRollback(void* self);
  sqlite3* db_;
  std::string path_;
  std::unordered_map<std::string, std::unique_ptr<SqliteStatement>> cache_;
  NoticeSink sink_;
  std::vector<std::string> pending_;             // this transaction's notices, each once
  std::unordered_set<std::string> pending_set_;  // the same, to find one
};

}  // namespace ta::storage
