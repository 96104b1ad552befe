#include "ta/storage/atlas.hpp"

#include "database.hpp"
#include "migrations.hpp"

namespace ta::storage {
namespace {

Result<int> userVersion(Database& db) {
  TA_ASSIGN_OR_RETURN(Statement * st, db.prepare("PRAGMA user_version"));
  TA_ASSIGN_OR_RETURN(const bool row, st->step());
  if (!row) return Error::internal("atlas", "PRAGMA user_version returned no row");
  const auto v = static_cast<int>(st->columnInt(0));
  st->reset();
  return v;
}

Status migrate(Database& db) {
  Transaction tx(db, Transaction::kImmediate);
  TA_RETURN_IF_ERROR(tx.begun());
  TA_ASSIGN_OR_RETURN(const int current, userVersion(db));
  const int latest = Atlas::latestSchemaVersion();
  if (current > latest) {
    return Error::unsupported("atlas", "schema version " + std::to_string(current) +
                                           " is newer than this program's " +
                                           std::to_string(latest) + "; upgrade terrain-atlas");
  }
  if (current == latest) return {};
  for (const auto& m : migrations()) {
    if (m.version <= current) continue;
    auto s = db.exec(m.sql, std::string("schema/") + m.name);
    if (!s.ok()) return s;
    TA_RETURN_IF_ERROR(db.exec("PRAGMA user_version = " + std::to_string(m.version)));
  }
  return tx.commit();
}

}  // namespace

struct Atlas::Impl {
  std::unique_ptr<Database> db;
};

Atlas::Atlas(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Atlas::~Atlas() = default;

int Atlas::latestSchemaVersion() { return migrations().empty() ? 0 : migrations().back().version; }

const std::string& Atlas::path() const { return impl_->db->path(); }

Result<int> Atlas::schemaVersion() { return userVersion(*impl_->db); }

Result<std::unique_ptr<Atlas>> Atlas::open(const std::string& path, const OpenOptions& options) {
  const auto mode = options.read_only ? Database::Mode::kReadOnly
                    : options.create  ? Database::Mode::kReadWriteCreate
                                      : Database::Mode::kReadWrite;
  TA_ASSIGN_OR_RETURN(auto db, Database::open(path, mode));
  if (options.read_only) {
    TA_ASSIGN_OR_RETURN(const int v, userVersion(*db));
    if (v != latestSchemaVersion()) {
      return Error::unsupported("atlas", "read-only atlas is at schema version " +
                                             std::to_string(v) + ", this program needs " +
                                             std::to_string(latestSchemaVersion()));
    }
  } else {
    TA_RETURN_IF_ERROR(migrate(*db));
  }
  auto impl = std::make_unique<Impl>();
  impl->db = std::move(db);
  return std::unique_ptr<Atlas>(new Atlas(std::move(impl)));
}

}  // namespace ta::storage
