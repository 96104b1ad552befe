#include "pg_schema.hpp"

#include <string>

#include "migrations.hpp"

namespace ta::storage::pg {
namespace {

// pg_advisory_lock's key for migrations: "taatlas1" as a big-endian int64,
// a value no other program of ours uses.
constexpr const char* kMigrationLock = "8386091133803000625";

}  // namespace

int latestSchemaVersion() {
  return pgMigrations().empty() ? 0 : pgMigrations().back().version;
}

Result<int> schemaVersion(Database& db) {
  {
    TA_ASSIGN_OR_RETURN(Query st, db.prepare("SELECT count(*) FROM pg_catalog.pg_tables WHERE "
                                             "schemaname = current_schema() AND "
                                             "tablename = 'atlas_info'"));
    TA_ASSIGN_OR_RETURN(const bool row, st->step());
    if (!row || st->columnInt(0) == 0) return 0;
  }
  TA_ASSIGN_OR_RETURN(Query st,
                      db.prepare("SELECT value FROM atlas_info WHERE key = 'schema_version'"));
  TA_ASSIGN_OR_RETURN(const bool row, st->step());
  if (!row) {
    return Error::corrupt("atlas",
                          "atlas_info has no schema_version row; restore the atlas "
                          "from a backup");
  }
  const std::string text = st->columnText(0);
  if (text.empty() || text.size() > 6 ||
      text.find_first_not_of("0123456789") != std::string::npos) {
    return Error::corrupt("atlas", "the schema_version row says '" + text.substr(0, 32) +
                                       "', not a version; restore the atlas from a backup");
  }
  return std::stoi(text);
}

Status migrate(Database& db) {
  TA_RETURN_IF_ERROR(
      db.exec(std::string("SELECT pg_advisory_lock(") + kMigrationLock + ")", "atlas"));
  const auto migrated = [&]() -> Status {
    Transaction tx(db, Transaction::kImmediate);
    TA_RETURN_IF_ERROR(tx.begun());
    TA_ASSIGN_OR_RETURN(const int current, schemaVersion(db));
    const int latest = latestSchemaVersion();
    if (current > latest) {
      return Error::unsupported("atlas", "schema version " + std::to_string(current) +
                                             " is newer than this program's " +
                                             std::to_string(latest) + "; upgrade terrain-atlas");
    }
    if (current == latest) return {};
    for (const auto& m : pgMigrations()) {
      if (m.version <= current) continue;
      TA_RETURN_IF_ERROR(db.exec(m.sql, std::string("schema/pg/") + m.name));
      TA_RETURN_IF_ERROR(db.exec("INSERT INTO atlas_info (key, value) VALUES ('schema_version', '" +
                                 std::to_string(m.version) +
                                 "') ON CONFLICT (key) DO UPDATE SET value = excluded.value"));
    }
    return tx.commit();
  }();
  // Released in every case (and by the server if the connection drops).
  const Status unlocked =
      db.exec(std::string("SELECT pg_advisory_unlock(") + kMigrationLock + ")", "atlas");
  TA_RETURN_IF_ERROR(migrated);
  return unlocked;
}

}  // namespace ta::storage::pg
