#pragma once
// RAII over SQLite: a connection, cached prepared statements, and
// transactions that roll back unless committed. Private to storage.

#include <sqlite3.h>

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <type_traits>
#include <unordered_map>
#include <utility>
#include <vector>

#include "ta/core/result.hpp"

namespace ta::storage {

// Maps a SQLite result code to our error codes (busy, corrupt, io...).
Error sqliteError(sqlite3* db, int rc, std::string_view where);

class Statement {
 public:
  Statement(sqlite3* db, sqlite3_stmt* stmt) : db_(db), stmt_(stmt) {}
  ~Statement() { sqlite3_finalize(stmt_); }
  Statement(const Statement&) = delete;
  Statement& operator=(const Statement&) = delete;

  // Binding indexes are 1-based, as in SQLite.
  Statement& bind(int i, std::int64_t v);
  Statement& bind(int i, double v);
  Statement& bind(int i, std::string_view text);
  Statement& bindBlob(int i, std::string_view bytes);
  Statement& bindNull(int i);
  // A value, or NULL when absent.
  template <typename T>
  Statement& bindOptional(int i, const std::optional<T>& v) {
    return v ? bind(i, *v) : bindNull(i);
  }

  // One step: true when a row is ready, false when done.
  Result<bool> step();
  // Steps to the end, for statements that return no rows.
  Status run();
  void reset();
  // Rows the connection's last INSERT, UPDATE or DELETE changed (the same
  // call as on pg::Statement, pg_database.hpp).
  std::int64_t changes() const { return sqlite3_changes64(db_); }

  std::int64_t columnInt(int i) const { return sqlite3_column_int64(stmt_, i); }
  double columnDouble(int i) const { return sqlite3_column_double(stmt_, i); }
  std::string columnText(int i) const;
  // Valid until the next step or reset.
  std::string_view columnBlob(int i) const;
  bool columnIsNull(int i) const { return sqlite3_column_type(stmt_, i) == SQLITE_NULL; }

 private:
  sqlite3* db_;
  sqlite3_stmt* stmt_;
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

class Database {
 public:
  enum class Mode { kReadWriteCreate, kReadWrite, kReadOnly };

  // Opens with WAL, synchronous=FULL (NORMAL if !fsync_each_commit), foreign
  // keys on and a busy timeout.
  static Result<std::unique_ptr<Database>> open(const std::string& path, Mode mode,
                                                bool fsync_each_commit = true);
  ~Database();
  Database(const Database&) = delete;
  Database& operator=(const Database&) = delete;

  // Runs one or more statements that return no rows.
  Status exec(const std::string& sql, std::string_view where = "sqlite");

  // A statement prepared once per connection and reused.
  Result<Query> prepare(const std::string& sql);

  sqlite3* handle() { return db_; }
  const std::string& path() const { return path_; }

 private:
  Database(sqlite3* db, std::string path) : db_(db), path_(std::move(path)) {}
  sqlite3* db_;
  std::string path_;
  std::unordered_map<std::string, std::unique_ptr<Statement>> cache_;
};

class Transaction {
 public:
  enum Kind { kDeferred, kImmediate };
  // Begins; check ok() before use.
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

}  // namespace ta::storage
