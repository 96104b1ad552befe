// The push outbox (schema/outbox/, ta/storage/outbox.hpp).
#include "ta/storage/outbox.hpp"

#include <filesystem>
#include <string_view>
#include <system_error>

#include "database.hpp"
#include "migrations.hpp"
#include "ta/core/time.hpp"

namespace ta::storage {
namespace {

constexpr const char* kEntryColumns =
    "scan_id, points_path, meta, state, attempts, next_try_at_ms, last_error, queued_at_ms, "
    "updated_at_ms";

int latestOutboxVersion() {
  return outboxMigrations().empty() ? 0 : outboxMigrations().back().version;
}

OutboxState stateOf(const std::string& text) {
  if (text == "accepted") return OutboxState::kAccepted;
  if (text == "failed") return OutboxState::kFailed;
  return OutboxState::kQueued;  // the schema's CHECK admits only the three
}

OutboxEntry entryFromRow(Statement& st) {
  OutboxEntry e;
  auto id = ScanId::parse(st.columnText(0));
  if (id.ok()) e.scan_id = *id;  // the schema's CHECK keeps the length; a bad one reads as nil
  e.points_path = st.columnText(1);
  e.meta = st.columnText(2);
  e.state = stateOf(st.columnText(3));
  e.attempts = static_cast<int>(st.columnInt(4));
  e.next_try_at_ms = st.columnInt(5);
  e.last_error = st.columnText(6);
  e.queued_at_ms = st.columnInt(7);
  e.updated_at_ms = st.columnInt(8);
  return e;
}

Result<int> userVersion(Database& db) {
  TA_ASSIGN_OR_RETURN(Query st, db.prepare("PRAGMA user_version"));
  TA_ASSIGN_OR_RETURN(const bool row, st->step());
  return row ? static_cast<int>(st->columnInt(0)) : 0;
}

Status migrate(Database& db, const std::string& path) {
  Transaction tx(db, Transaction::kImmediate);
  TA_RETURN_IF_ERROR(tx.begun());
  TA_ASSIGN_OR_RETURN(const int current, userVersion(db));
  {
    // A file that holds tables but not ours (an atlas, say) is not ours to change.
    TA_ASSIGN_OR_RETURN(Query st, db.prepare("SELECT count(*), count(*) FILTER (WHERE name = "
                                             "'outbox') FROM sqlite_schema WHERE type = 'table'"));
    TA_ASSIGN_OR_RETURN(const bool row, st->step());
    const bool ours = row && (current == 0 ? st->columnInt(0) == 0 : st->columnInt(1) == 1);
    if (!ours) return Error::corrupt("outbox", path + " is a SQLite file but not an outbox");
  }
  if (current > latestOutboxVersion()) {
    return Error::corrupt("outbox", path + " is outbox version " + std::to_string(current) +
                                        ", newer than this program's " +
                                        std::to_string(latestOutboxVersion()) +
                                        ": upgrade terrain-atlas");
  }
  for (const auto& m : outboxMigrations()) {
    if (m.version <= current) continue;
    TA_RETURN_IF_ERROR(db.exec(m.sql, std::string("schema/outbox/") + m.name));
    TA_RETURN_IF_ERROR(db.exec("PRAGMA user_version = " + std::to_string(m.version)));
  }
  return tx.commit();
}

}  // namespace

const char* outboxStateName(OutboxState state) {
  switch (state) {
    case OutboxState::kQueued:
      return "queued";
    case OutboxState::kAccepted:
      return "accepted";
    case OutboxState::kFailed:
      return "failed";
  }
  return "failed";
}

Outbox::Outbox(std::string path, std::optional<ProcessLock> lock, std::unique_ptr<Database> db)
    : path_(std::move(path)), lock_(std::move(lock)), db_(std::move(db)) {}

Outbox::~Outbox() = default;

Result<std::unique_ptr<Outbox>> Outbox::open(const std::string& path) {
  TA_ASSIGN_OR_RETURN(ProcessLock lock, ProcessLock::acquire(path, "atlas push", "outbox"));
  auto db = Database::open(path, Database::Mode::kReadWriteCreate);
  if (!db.ok()) {
    Error e = std::move(db).takeError();
    e.where = "outbox";
    return e;
  }
  std::unique_ptr<Outbox> outbox(new Outbox(path, std::move(lock), std::move(db).value()));
  TA_RETURN_IF_ERROR(migrate(*outbox->db_, path));
  return outbox;
}

Result<std::unique_ptr<Outbox>> Outbox::openForReading(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec))
    return Error::notFound("outbox", "no outbox at " + path);
  auto db = Database::open(path, Database::Mode::kReadOnly);
  if (!db.ok()) {
    Error e = std::move(db).takeError();
    e.where = "outbox";
    return e;
  }
  std::unique_ptr<Outbox> outbox(new Outbox(path, std::nullopt, std::move(db).value()));
  TA_ASSIGN_OR_RETURN(const int version, userVersion(*outbox->db_));
  if (version < 1 || version > latestOutboxVersion())
    return Error::corrupt("outbox", path + " is not an outbox this program reads");
  return outbox;
}

Result<bool> Outbox::enqueue(const ScanId& id, const std::string& points_path,
                             const std::string& meta, std::int64_t now_ms) {
  TA_ASSIGN_OR_RETURN(
      Query st, db_->prepare("INSERT INTO outbox (scan_id, points_path, meta, state, attempts, "
                             "next_try_at_ms, queued_at_ms, updated_at_ms) VALUES (?1, ?2, ?3, "
                             "'queued', 0, ?4, ?4, ?4) ON CONFLICT (scan_id) DO NOTHING"));
  TA_ASSIGN_OR_RETURN(Query known, db_->prepare("SELECT 1 FROM stored WHERE scan_id = ?"));
  known->bind(1, id.str());
  TA_ASSIGN_OR_RETURN(const bool stored, known->step());
  if (stored) return false;
  st->bind(1, id.str()).bind(2, points_path).bind(3, meta).bind(4, now_ms);
  TA_RETURN_IF_ERROR(st->run());
  return st->changes() > 0;
}

Result<std::optional<OutboxEntry>> Outbox::nextDue(OutboxState state, std::int64_t now_ms) {
  TA_ASSIGN_OR_RETURN(Query st, db_->prepare(std::string("SELECT ") + kEntryColumns +
                                             " FROM outbox WHERE state = ?1 AND next_try_at_ms "
                                             "<= ?2 ORDER BY next_try_at_ms, id LIMIT 1"));
  st->bind(1, std::string_view(outboxStateName(state))).bind(2, now_ms);
  TA_ASSIGN_OR_RETURN(const bool row, st->step());
  if (!row) return std::optional<OutboxEntry>();
  return std::optional<OutboxEntry>(entryFromRow(*st));
}

Result<std::optional<std::int64_t>> Outbox::earliestTry(std::optional<OutboxState> state) {
  TA_ASSIGN_OR_RETURN(Query st, db_->prepare("SELECT min(next_try_at_ms) FROM outbox WHERE "
                                             "state IN ('queued', 'accepted') AND "
                                             "(state = ?1 OR ?1 IS NULL)"));
  st->bindOptional(1,
                   state ? std::optional<std::string_view>(outboxStateName(*state)) : std::nullopt);
  TA_ASSIGN_OR_RETURN(const bool row, st->step());
  if (!row || st->columnIsNull(0)) return std::optional<std::int64_t>();
  return std::optional<std::int64_t>(st->columnInt(0));
}

Status Outbox::changeOne(const std::string& sql, const ScanId& id, std::int64_t at_ms,
                         const std::string& why, std::int64_t now_ms) {
  TA_ASSIGN_OR_RETURN(Query st, db_->prepare(sql));
  st->bind(1, at_ms).bind(2, why.substr(0, 4000)).bind(3, now_ms).bind(4, id.str());
  TA_RETURN_IF_ERROR(st->run());
  if (st->changes() == 0)
    return Error::notFound("scan_id", "no scan " + id.str() + " in the outbox");
  return {};
}

Status Outbox::markAccepted(const ScanId& id, std::int64_t now_ms) {
  return changeOne(
      "UPDATE outbox SET state = 'accepted', next_try_at_ms = ?1, last_error = NULLIF(?2, ''), "
      "attempts = 0, updated_at_ms = ?3 WHERE scan_id = ?4",
      id, now_ms, "", now_ms);
}

Status Outbox::requeue(const ScanId& id, const std::string& why, std::int64_t now_ms) {
  return changeOne(
      "UPDATE outbox SET state = 'queued', next_try_at_ms = ?1, last_error = ?2, "
      "updated_at_ms = ?3 WHERE scan_id = ?4",
      id, now_ms, why, now_ms);
}

Status Outbox::retryLater(const ScanId& id, std::int64_t next_try_at_ms, const std::string& why,
                          std::int64_t now_ms) {
  return changeOne(
      "UPDATE outbox SET next_try_at_ms = ?1, last_error = ?2, attempts = attempts + 1, "
      "updated_at_ms = ?3 WHERE scan_id = ?4",
      id, next_try_at_ms, why, now_ms);
}

Status Outbox::deferTo(const ScanId& id, std::int64_t next_try_at_ms, const std::string& why,
                       std::int64_t now_ms) {
  return changeOne(
      "UPDATE outbox SET next_try_at_ms = ?1, last_error = ?2, updated_at_ms = ?3 "
      "WHERE scan_id = ?4",
      id, next_try_at_ms, why, now_ms);
}

Status Outbox::markFailed(const ScanId& id, const std::string& why, std::int64_t now_ms) {
  return changeOne(
      "UPDATE outbox SET state = 'failed', next_try_at_ms = ?1, last_error = ?2, "
      "updated_at_ms = ?3 WHERE scan_id = ?4",
      id, now_ms, why, now_ms);
}

Status Outbox::forget(const ScanId& id, std::int64_t now_ms) {
  Transaction tx(*db_, Transaction::kImmediate);
  TA_RETURN_IF_ERROR(tx.begun());
  {
    TA_ASSIGN_OR_RETURN(Query st, db_->prepare("DELETE FROM outbox WHERE scan_id = ?"));
    st->bind(1, id.str());
    TA_RETURN_IF_ERROR(st->run());
  }
  {
    TA_ASSIGN_OR_RETURN(Query st, db_->prepare("INSERT INTO stored (scan_id, stored_at_ms) VALUES "
                                               "(?, ?) ON CONFLICT (scan_id) DO NOTHING"));
    st->bind(1, id.str()).bind(2, now_ms);
    TA_RETURN_IF_ERROR(st->run());
  }
  return tx.commit();
}

Result<OutboxCounts> Outbox::counts() {
  TA_ASSIGN_OR_RETURN(Query st, db_->prepare("SELECT state, count(*) FROM outbox GROUP BY state"));
  OutboxCounts c;
  TA_RETURN_IF_ERROR(forEachRow(st, [&](Statement& row) {
    const auto n = static_cast<std::size_t>(row.columnInt(1));
    switch (stateOf(row.columnText(0))) {
      case OutboxState::kQueued:
        c.queued = n;
        break;
      case OutboxState::kAccepted:
        c.accepted = n;
        break;
      case OutboxState::kFailed:
        c.failed = n;
        break;
    }
  }));
  return c;
}

Result<std::vector<OutboxEntry>> Outbox::entries() {
  TA_ASSIGN_OR_RETURN(
      Query st, db_->prepare(std::string("SELECT ") + kEntryColumns + " FROM outbox ORDER BY id"));
  return collectRows<OutboxEntry>(st, entryFromRow);
}

}  // namespace ta::storage
