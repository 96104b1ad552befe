#include "database.hpp"

#include <algorithm>
#include <iterator>
#include <optional>
#include <string_view>
#include <vector>

#include "hash.hpp"
#include "pg_database.hpp"

namespace ta::storage {
namespace {

// ta_sha256(X): the SHA-256 of blob (or text) X as a 32-byte blob, NULL for
// NULL. The migrations' own function (schema/0007 checksums the blobs stored
// before it); SQLite has no digest of its own outside its shell.
void sqlSha256(sqlite3_context* ctx, int /*argc*/, sqlite3_value** argv) {
  if (sqlite3_value_type(argv[0]) == SQLITE_NULL) return sqlite3_result_null(ctx);
  const void* p = sqlite3_value_blob(argv[0]);
  const auto n = static_cast<std::size_t>(sqlite3_value_bytes(argv[0]));
  const Sha256Digest d =
      sha256(p ? std::string_view(static_cast<const char*>(p), n) : std::string_view());
  sqlite3_result_blob(ctx, d.data(), static_cast<int>(d.size()), SQLITE_TRANSIENT);
}

// ta_sha256_fields(A, B, ...): fieldsSha256 of its arguments (NULL among
// them is a missing field) as a 32-byte blob: the checksums of a row's small
// blobs (schema/0008), written by triggers and compared on every read.
void sqlSha256Fields(sqlite3_context* ctx, int argc, sqlite3_value** argv) {
  std::vector<std::optional<std::string_view>> fields;
  fields.reserve(static_cast<std::size_t>(argc));
  for (int i = 0; i < argc; ++i) {
    if (sqlite3_value_type(argv[i]) == SQLITE_NULL) {
      fields.emplace_back();
      continue;
    }
    const void* p = sqlite3_value_blob(argv[i]);
    const auto n = static_cast<std::size_t>(sqlite3_value_bytes(argv[i]));
    fields.emplace_back(p ? std::string_view(static_cast<const char*>(p), n) : std::string_view());
  }
  const Sha256Digest d = fieldsSha256(fields);
  sqlite3_result_blob(ctx, d.data(), static_cast<int>(d.size()), SQLITE_TRANSIENT);
}

}  // namespace

Error sqliteError(sqlite3* db, int rc, std::string_view where) {
  const std::string detail = db ? sqlite3_errmsg(db) : sqlite3_errstr(rc);
  const std::string w(where);
  switch (rc & 0xff) {
    case SQLITE_BUSY:
    case SQLITE_LOCKED:
      return Error::busy(w, detail);
    case SQLITE_CORRUPT:
    case SQLITE_NOTADB:
      return Error::corrupt(w, detail);
    case SQLITE_CONSTRAINT:
      return Error::conflict(w, detail);
    case SQLITE_TOOBIG:
      return Error::tooLarge(w, detail);
    case SQLITE_CANTOPEN:
    case SQLITE_IOERR:
    case SQLITE_FULL:
    case SQLITE_READONLY:
    case SQLITE_PERM:
      return Error::io(w, detail);
    default:
      return Error::internal(w, detail);
  }
}

SqliteStatement& SqliteStatement::bind(int i, std::int64_t v) {
  sqlite3_bind_int64(stmt_, i, v);
  return *this;
}
SqliteStatement& SqliteStatement::bind(int i, double v) {
  sqlite3_bind_double(stmt_, i, v);
  return *this;
}
SqliteStatement& SqliteStatement::bind(int i, std::string_view text) {
  sqlite3_bind_text64(stmt_, i, text.data(), text.size(), SQLITE_TRANSIENT, SQLITE_UTF8);
  return *this;
}
SqliteStatement& SqliteStatement::bindBlob(int i, std::string_view bytes) {
  sqlite3_bind_blob64(stmt_, i, bytes.data(), bytes.size(), SQLITE_TRANSIENT);
  return *this;
}
SqliteStatement& SqliteStatement::bindNull(int i) {
  sqlite3_bind_null(stmt_, i);
  return *this;
}

Result<bool> SqliteStatement::step() {
  const int rc = sqlite3_step(stmt_);
  if (rc == SQLITE_ROW) return true;
  // A write outside an explicit transaction has committed (or rolled back,
  // which the rollback hook has told) once it is done.
  owner_->deliverIfCommitted();
  if (rc == SQLITE_DONE) return false;
  return sqliteError(db_, rc, "sqlite");
}

Status SqliteStatement::run() {
  while (true) {
    TA_ASSIGN_OR_RETURN(const bool row, step());
    if (!row) return {};
  }
}

void SqliteStatement::reset() {
  sqlite3_reset(stmt_);
  sqlite3_clear_bindings(stmt_);
}

std::string SqliteStatement::columnText(int i) const {
  const auto* p = reinterpret_cast<const char*>(sqlite3_column_text(stmt_, i));
  return p ? std::string(p, static_cast<std::size_t>(sqlite3_column_bytes(stmt_, i)))
           : std::string();
}

std::string_view SqliteStatement::columnBlob(int i) const {
  const void* p = sqlite3_column_blob(stmt_, i);
  const auto n = static_cast<std::size_t>(sqlite3_column_bytes(stmt_, i));
  return p ? std::string_view(static_cast<const char*>(p), n) : std::string_view();
}

bool isPostgresUrl(std::string_view where) {
  return where.rfind("postgresql://", 0) == 0 || where.rfind("postgres://", 0) == 0;
}

Result<std::unique_ptr<Database>> Database::open(const std::string& where, Mode mode,
                                                 bool fsync_each_commit) {
  if (isPostgresUrl(where)) {
    auto db = pg::Database::open(where, mode, fsync_each_commit);
    if (!db.ok()) return db.error();
    return std::unique_ptr<Database>(std::move(db).value());
  }
  auto db = SqliteDatabase::open(where, mode, fsync_each_commit);
  if (!db.ok()) return db.error();
  return std::unique_ptr<Database>(std::move(db).value());
}

Result<std::unique_ptr<SqliteDatabase>> SqliteDatabase::open(const std::string& path, Mode mode,
                                                             bool fsync_each_commit) {
  int flags = SQLITE_OPEN_NOMUTEX;
  switch (mode) {
    case Mode::kReadWriteCreate:
      flags |= SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE;
      break;
    case Mode::kReadWrite:
      flags |= SQLITE_OPEN_READWRITE;
      break;
    case Mode::kReadOnly:
      flags |= SQLITE_OPEN_READONLY;
      break;
  }
  sqlite3* raw = nullptr;
  const int rc = sqlite3_open_v2(path.c_str(), &raw, flags, nullptr);
  if (rc != SQLITE_OK) {
    Error e = sqliteError(raw, rc, "atlas");
    e.detail = "cannot open '" + path + "': " + e.detail;
    sqlite3_close_v2(raw);
    return e;
  }
  std::unique_ptr<SqliteDatabase> db(new SqliteDatabase(raw, path));
  sqlite3_extended_result_codes(raw, 1);
  sqlite3_busy_timeout(raw, 5000);
  if (const int fn =
          sqlite3_create_function_v2(raw, "ta_sha256", 1, SQLITE_UTF8 | SQLITE_DETERMINISTIC,
                                     nullptr, sqlSha256, nullptr, nullptr, nullptr);
      fn != SQLITE_OK) {
    return sqliteError(raw, fn, "atlas");
  }
  if (const int fn = sqlite3_create_function_v2(raw, "ta_sha256_fields", -1,
                                                SQLITE_UTF8 | SQLITE_DETERMINISTIC, nullptr,
                                                sqlSha256Fields, nullptr, nullptr, nullptr);
      fn != SQLITE_OK) {
    return sqliteError(raw, fn, "atlas");
  }
  // Durability as promised: a reported commit survives power loss.
  std::string pragmas = std::string("PRAGMA foreign_keys = ON; PRAGMA synchronous = ") +
                        (fsync_each_commit ? "FULL;" : "NORMAL;");
  if (mode != Mode::kReadOnly && path != ":memory:") pragmas += " PRAGMA journal_mode = WAL;";
  // A reader keeps the pages of region queries (R*Tree nodes, submap rows)
  // in memory rather than reading them again from the OS at every query:
  // 32 MiB holds those of about 15,000 submaps. SQLite drops them when
  // another connection commits, so they are never stale.
  if (mode == Mode::kReadOnly) pragmas += " PRAGMA cache_size = -32768;";
  // SQLite reads the header lazily: read it (and the schema) now, so that a
  // damaged one is told apart from a failing statement. A header field out
  // of what SQLite knows (a schema format number past 4, say) is a plain
  // SQLITE_ERROR ("unsupported file format"), which would read as an
  // internal error, while it means the file is not an atlas this program
  // can read.
  for (const std::string& sql : {pragmas, std::string("SELECT count(*) FROM sqlite_schema")}) {
    if (Status s = db->exec(sql, "atlas"); !s.ok()) {
      Error e = std::move(s).takeError();
      if (e.code == ErrorCode::kInternal) e.code = ErrorCode::kCorrupt;
      e.detail = "cannot read '" + path + "' as an atlas: " + e.detail;
      return e;
    }
  }
  return db;
}

SqliteDatabase::~SqliteDatabase() {
  cache_.clear();  // statements must be finalized before the connection closes
  sqlite3_close_v2(db_);
}

Status SqliteDatabase::exec(const std::string& sql, std::string_view where) {
  char* message = nullptr;
  const int rc = sqlite3_exec(db_, sql.c_str(), nullptr, nullptr, &message);
  // A COMMIT, or a write outside BEGIN ... COMMIT, has made its notices true.
  deliverIfCommitted();
  if (rc != SQLITE_OK) {
    Error e = sqliteError(db_, rc, where);
    if (message) e.detail = message;
    sqlite3_free(message);
    return e;
  }
  return {};
}

Result<Query> SqliteDatabase::prepare(const std::string& sql) {
  if (const auto it = cache_.find(sql); it != cache_.end()) {
    it->second->reset();
    return Query(it->second.get());
  }
  sqlite3_stmt* stmt = nullptr;
  const int rc = sqlite3_prepare_v3(db_, sql.c_str(), static_cast<int>(sql.size()),
                                    SQLITE_PREPARE_PERSISTENT, &stmt, nullptr);
  if (rc != SQLITE_OK) return sqliteError(db_, rc, "sqlite");
  auto [it, inserted] = cache_.emplace(sql, std::make_unique<SqliteStatement>(this, db_, stmt));
  return Query(it->second.get());
}

Status SqliteDatabase::beginTransaction(TransactionKind kind) {
  return exec(kind == TransactionKind::kDeferred ? "BEGIN DEFERRED" : "BEGIN IMMEDIATE");
}

Status SqliteDatabase::commitTransaction() {
  auto s = exec("COMMIT");
  if (!s.ok()) static_cast<void>(exec("ROLLBACK"));
  return s;
}

void SqliteDatabase::rollbackTransaction() {
  static_cast<void>(exec("ROLLBACK"));
  pending_.clear();
  pending_set_.clear();
}

void SqliteDatabase::setNoticeSink(NoticeSink sink) {
  sink_ = std::move(sink);
  pending_.clear();
  pending_set_.clear();
  sqlite3_update_hook(db_, sink_ ? &SqliteDatabase::onRowChange : nullptr, this);
  sqlite3_rollback_hook(db_, sink_ ? &SqliteDatabase::onRollback : nullptr, this);
}

void SqliteDatabase::onRowChange(void* self, int, const char*, const char* table,
                                 sqlite3_int64 rowid) {
  // The tables schema/pg/0015 puts triggers on, named alike: rows of scans
  // and submaps by id (their rowid), the others as a whole.
  static constexpr std::string_view kByRow[] = {"scans", "submaps"};
  static constexpr std::string_view kWhole[] = {
      "scan_points", "submap_meshes", "submap_levels", "submap_heights", "graph_edges",   "site",
      "dem",         "dem_tiles",     "api_tokens",    "class_models",   "rover_profiles"};
  auto& db = *static_cast<SqliteDatabase*>(self);
  const std::string_view name(table);
  std::string notice;
  if (std::find(std::begin(kByRow), std::end(kByRow), name) != std::end(kByRow)) {
    notice = std::string(name) + ":" + std::to_string(rowid);
  } else if (std::find(std::begin(kWhole), std::end(kWhole), name) != std::end(kWhole)) {
    notice = std::string(name);
  } else {
    return;
  }
  if (db.pending_set_.insert(notice).second) db.pending_.push_back(std::move(notice));
}

void SqliteDatabase::onRollback(void* self) {
  auto& db = *static_cast<SqliteDatabase*>(self);
  db.pending_.clear();
  db.pending_set_.clear();
}

void SqliteDatabase::deliverIfCommitted() {
  if (pending_.empty() || !sink_ || sqlite3_get_autocommit(db_) == 0) return;
  const auto notices = std::exchange(pending_, {});
  pending_set_.clear();
  sink_(notices);
}

Transaction::Transaction(Database& db, Kind kind) : db_(db) {
  begun_ = db_.beginTransaction(kind == kImmediate  ? TransactionKind::kImmediate
                                : kind == kRowLocks ? TransactionKind::kRowLocks
                                                    : TransactionKind::kDeferred);
  open_ = begun_.ok();
}

Transaction::~Transaction() {
  if (open_) db_.rollbackTransaction();
}

Status Transaction::commit() {
  if (!open_) return Error::internal("transaction", "commit without an open transaction");
  open_ = false;
  return db_.commitTransaction();
}

}  // namespace ta::storage
