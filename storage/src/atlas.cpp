#include "ta/storage/atlas.hpp"

#include <algorithm>
#include <cstring>
#include <filesystem>

#include "atlas_impl.hpp"
#include "hash.hpp"
#include "heights.hpp"
#include "migrations.hpp"
#include "pg_schema.hpp"
#include "site_srs.hpp"

namespace ta::storage {
namespace {

Result<int> userVersion(Database& db) {
  TA_ASSIGN_OR_RETURN(Query st, db.prepare("PRAGMA user_version"));
  TA_ASSIGN_OR_RETURN(const bool row, st->step());
  if (!row) return Error::internal("atlas", "PRAGMA user_version returned no row");
  return static_cast<int>(st->columnInt(0));
}

// From this version on the runner keeps the version in atlas_info too
// (schema/0007_blob_checksums.sql).
constexpr int kSchemaRowSince = 7;
constexpr const char* kRestore = ": the file is damaged; restore the atlas from a backup";

// What a schema looks like, to compare with what the migrations make: one
// line per table, index, trigger and view with its columns, sorted by kind
// and name. Data and the text of the DDL do not enter it.
Result<std::string> schemaShape(Database& db) {
  TA_ASSIGN_OR_RETURN(
      Query st,
      db.prepare("SELECT m.type || ' ' || m.name || ' (' || coalesce((SELECT group_concat(c.name, "
                 "', ') FROM pragma_table_info(m.name) c), '') || ')' FROM sqlite_schema m "
                 "WHERE m.name NOT LIKE 'sqlite\\_%' ESCAPE '\\' ORDER BY m.type, m.name"));
  std::string shape;
  TA_RETURN_IF_ERROR(forEachRow(st, [&](Statement& row) { shape += row.columnText(0) + "\n"; }));
  return shape;
}

// The shape of an atlas at every version 0..latest, made once per process
// by applying the embedded migrations to a private in-memory database.
const Result<std::vector<std::string>>& shapesByVersion() {
  static const Result<std::vector<std::string>> shapes = []() -> Result<std::vector<std::string>> {
    TA_ASSIGN_OR_RETURN(auto db, Database::open(":memory:", Database::Mode::kReadWriteCreate));
    std::vector<std::string> out;
    TA_ASSIGN_OR_RETURN(std::string empty, schemaShape(*db));
    out.push_back(std::move(empty));
    for (const auto& m : migrations()) {
      TA_RETURN_IF_ERROR(db->exec(m.sql, std::string("schema/") + m.name));
      TA_ASSIGN_OR_RETURN(std::string shape, schemaShape(*db));
      out.push_back(std::move(shape));
    }
    return out;
  }();
  return shapes;
}

// atlas_info's 'schema_version' value, or nullopt where there is none (no
// atlas_info table, or a version before kSchemaRowSince).
Result<std::optional<std::string>> schemaVersionRow(Database& db) {
  {
    TA_ASSIGN_OR_RETURN(
        Query st,
        db.prepare("SELECT 1 FROM sqlite_schema WHERE type = 'table' AND name = 'atlas_info'"));
    TA_ASSIGN_OR_RETURN(const bool has_table, st->step());
    if (!has_table) return std::optional<std::string>();
  }
  TA_ASSIGN_OR_RETURN(Query st,
                      db.prepare("SELECT value FROM atlas_info WHERE key = 'schema_version'"));
  TA_ASSIGN_OR_RETURN(const bool row, st->step());
  if (!row) return std::optional<std::string>();
  return std::optional<std::string>(st->columnText(0));
}

// The schema version of the atlas in `db`, once the file header's number
// (PRAGMA user_version), the atlas_info row and the tables agree. Errors:
// kUnsupported for an atlas newer than this program (header and row agree);
// kCorrupt when they do not, or the tables are not those of the header's
// version (a damaged header must not read as "upgrade", nor be migrated).
Result<int> verifySchemaVersion(Database& db) {
  TA_ASSIGN_OR_RETURN(const int header, userVersion(db));
  TA_ASSIGN_OR_RETURN(const auto row, schemaVersionRow(db));
  const int latest = Atlas::latestSchemaVersion();
  const std::string said = "the file header says schema version " + std::to_string(header);
  const std::string row_says = row ? "its schema_version row says '" + row->substr(0, 32) + "'"
                                   : "it has no schema_version row (every version from " +
                                         std::to_string(kSchemaRowSince) + " on keeps one)";
  if (header > latest) {
    if (row && *row == std::to_string(header)) {
      return Error::unsupported("atlas", "schema version " + std::to_string(header) +
                                             " is newer than this program's " +
                                             std::to_string(latest) + "; upgrade terrain-atlas");
    }
    return Error::corrupt("atlas", said + ", newer than this program's " + std::to_string(latest) +
                                       ", but " + row_says + kRestore);
  }
  const auto& shapes = shapesByVersion();
  if (!shapes.ok()) return shapes.error();
  TA_ASSIGN_OR_RETURN(const std::string shape, schemaShape(db));
  if (header < 0 || shape != (*shapes)[static_cast<std::size_t>(header)]) {
    // Versions whose migrations change no table (0015 on SQLite) share a
    // shape: name the newest of them, the likeliest.
    const auto match = std::find(shapes->rbegin(), shapes->rend(), shape);
    const std::string tables =
        match == shapes->rend()
            ? "its tables are those of no schema version this program knows"
            : "its tables are those of version " + std::to_string(shapes->rend() - match - 1);
    return Error::corrupt("atlas", said + " but " + tables + kRestore);
  }
  if (header >= kSchemaRowSince ? !(row && *row == std::to_string(header)) : row.has_value()) {
    return Error::corrupt("atlas", said + " but " + row_says + kRestore);
  }
  return header;
}

Status migrate(Database& db) {
  Transaction tx(db, Transaction::kImmediate);
  TA_RETURN_IF_ERROR(tx.begun());
  TA_ASSIGN_OR_RETURN(const int current, verifySchemaVersion(db));
  if (current == Atlas::latestSchemaVersion()) return {};
  for (const auto& m : migrations()) {
    if (m.version <= current) continue;
    TA_RETURN_IF_ERROR(db.exec(m.sql, std::string("schema/") + m.name));
    TA_RETURN_IF_ERROR(db.exec("PRAGMA user_version = " + std::to_string(m.version)));
    if (m.version >= kSchemaRowSince) {
      TA_RETURN_IF_ERROR(db.exec("INSERT INTO atlas_info (key, value) VALUES ('schema_version', '" +
                                 std::to_string(m.version) +
                                 "') ON CONFLICT (key) DO UPDATE SET value = excluded.value"));
    }
  }
  return tx.commit();
}

// publishSiteSrs for the site `db` holds, in a transaction of its own.
Result<int> publishStoredSiteSrs(Database& db) {
  Transaction tx(db, Transaction::kRowLocks);
  TA_RETURN_IF_ERROR(tx.begun());
  TA_ASSIGN_OR_RETURN(const auto site, readSite(db));
  TA_ASSIGN_OR_RETURN(const int srid, publishSiteSrs(db, site));
  TA_RETURN_IF_ERROR(tx.commit());
  return srid;
}

}  // namespace

// The site row of `db`, or nullopt while none is set.
Result<std::optional<SiteAnchor>> readSite(Database& db) {
  TA_ASSIGN_OR_RETURN(
      Query st,
      db.prepare("SELECT name, body, latitude_deg, longitude_deg, height_m, crs FROM site"));
  TA_ASSIGN_OR_RETURN(const bool row, st->step());
  if (!row) return std::optional<SiteAnchor>();
  SiteAnchor s;
  s.name = st->columnText(0);
  s.body = st->columnText(1);
  s.latitude_deg = st->columnDouble(2);
  s.longitude_deg = st->columnDouble(3);
  s.height_m = st->columnDouble(4);
  s.crs = st->columnText(5);
  return std::optional<SiteAnchor>(std::move(s));
}

// ---- Connections -------------------------------------------------------------

Atlas::Impl::Reader::Reader(Impl& impl, std::unique_ptr<Database> own)
    : impl_(&impl), own_(std::move(own)) {}
Atlas::Impl::Reader::Reader(Impl& impl) : impl_(&impl), lock_(impl.write_mu) {}
Atlas::Impl::Reader::~Reader() {
  if (!own_) return;
  std::lock_guard lock(impl_->pool_mu);
  if (impl_->idle_readers.size() < impl_->max_readers)
    impl_->idle_readers.push_back(std::move(own_));
}

Result<Atlas::Impl::Reader> Atlas::Impl::reader() {
  if (memory) return Reader(*this);
  {
    std::lock_guard lock(pool_mu);
    if (!idle_readers.empty()) {
      auto db = std::move(idle_readers.back());
      idle_readers.pop_back();
      return Reader(*this, std::move(db));
    }
  }
  TA_ASSIGN_OR_RETURN(auto db, Database::open(path, Database::Mode::kReadOnly));
  return Reader(*this, std::move(db));
}

Result<Atlas::Impl::Writer> Atlas::Impl::writerLock() {
  if (read_only) return Error::unsupported("atlas", "the atlas is open read-only");
  return Writer{std::unique_lock(write_mu), writer.get()};
}

// ---- Open ----------------------------------------------------------------------

Atlas::Atlas(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Atlas::~Atlas() = default;

int Atlas::latestSchemaVersion() {
  return migrations().empty() ? 0 : migrations().back().version;
}

const std::string& Atlas::path() const {
  return impl_->path;
}

Result<int> Atlas::schemaVersion() {
  TA_ASSIGN_OR_RETURN(auto r, impl_->reader());
  if (impl_->dialect == Dialect::kPostgres) {
    return pg::schemaVersion(static_cast<pg::Database&>(r.db()));
  }
  return userVersion(r.db());
}

bool Atlas::exists(const std::string& path) {
  if (isPostgresUrl(path) || path == ":memory:") return true;
  std::error_code ec;
  return std::filesystem::is_regular_file(path, ec);
}

Result<std::unique_ptr<Atlas>> Atlas::open(const std::string& path, const OpenOptions& options) {
  if (path == ":memory:" && options.read_only) {
    return Error::invalid("atlas", "a private in-memory atlas cannot be opened read-only");
  }
  if (options.max_readers < 1) return Error::invalid("atlas.max_readers", "must be at least 1");
  auto impl = std::make_unique<Impl>();
  impl->path = path;
  impl->memory = path == ":memory:";
  impl->dialect = isPostgresUrl(path) ? Dialect::kPostgres : Dialect::kSqlite;
  impl->read_only = options.read_only;
  impl->max_readers = options.max_readers;
  if (impl->dialect == Dialect::kSqlite && !impl->memory)
    impl->submap_keys = std::make_unique<SubmapKeyIndexCache>(path);
  const auto mode = options.read_only ? Database::Mode::kReadOnly
                    : options.create  ? Database::Mode::kReadWriteCreate
                                      : Database::Mode::kReadWrite;
  TA_ASSIGN_OR_RETURN(auto db, Database::open(path, mode, options.fsync_each_commit));
  if (options.read_only) {
    TA_ASSIGN_OR_RETURN(const int v, impl->dialect == Dialect::kPostgres
                                         ? pg::schemaVersion(static_cast<pg::Database&>(*db))
                                         : verifySchemaVersion(*db));
    // Version 0 is a database without a table: what a read-only reader of an
    // atlas finds there is damage (a file truncated to nothing), not an
    // atlas to upgrade.
    if (v == 0) {
      return Error::corrupt("atlas", "'" + path +
                                         "' holds no atlas: an empty database (an atlas "
                                         "truncated to nothing, or a file that never was one)");
    }
    if (v != latestSchemaVersion()) {
      return Error::unsupported("atlas", "read-only atlas is at schema version " +
                                             std::to_string(v) + ", this program needs " +
                                             std::to_string(latestSchemaVersion()));
    }
    impl->idle_readers.push_back(std::move(db));
  } else {
    TA_RETURN_IF_ERROR(impl->dialect == Dialect::kPostgres
                           ? pg::migrate(static_cast<pg::Database&>(*db))
                           : migrate(*db));
    TA_ASSIGN_OR_RETURN(const bool new_default, installDefaultModel(*db));
    TA_RETURN_IF_ERROR(recomputeStatistics(*impl, *db));
    // Submaps stored before schema/0012 (or whose fill was interrupted) get
    // their height grids now, once.
    TA_RETURN_IF_ERROR(fillHeights(*db));
    db->setNoticeSink(
        [hub = impl->notices](const std::vector<std::string>& notices) { hub->publish(notices); });
    // An atlas with a site whose spatial_ref_sys row is missing (copied in,
    // upgraded, or the row deleted) gets it back. Best effort: a role that
    // may not write spatial_ref_sys still opens its atlas (GIS clients then
    // see the footprints as the view last had them; setSite and
    // publishSiteCrs report why).
    if (impl->dialect == Dialect::kPostgres) static_cast<void>(publishStoredSiteSrs(*db));
    impl->writer = std::move(db);
    auto atlas = std::unique_ptr<Atlas>(new Atlas(std::move(impl)));
    // A new shipped default re-labels every submap, as `atlas train --db` does.
    if (new_default) TA_RETURN_IF_ERROR(atlas->relabelSubmaps());
    return atlas;
  }
  return std::unique_ptr<Atlas>(new Atlas(std::move(impl)));
}

// ---- Site ----------------------------------------------------------------------

Status Atlas::setSite(const SiteAnchor& s) {
  // PROJ checks the CRS against the body before anything is written.
  TA_RETURN_IF_ERROR(geo::validateSite(s));
  TA_ASSIGN_OR_RETURN(auto w, impl_->writerLock());
  const bool pg = impl_->dialect == Dialect::kPostgres;
  // On PostgreSQL the site's spatial_ref_sys row is written in the same
  // transaction, behind its advisory lock, which READ COMMITTED lets every
  // statement after it see past (site_srs.hpp).
  Transaction tx(*w.db, pg ? Transaction::kRowLocks : Transaction::kImmediate);
  TA_RETURN_IF_ERROR(tx.begun());
  TA_RETURN_IF_ERROR(writeSite(*w.db, s, nowMs()));
  return tx.commit();
}

Status writeSite(Database& db, const SiteAnchor& s, std::int64_t updated_at_ms) {
  TA_ASSIGN_OR_RETURN(
      Query st,
      db.prepare("INSERT INTO site (id, name, body, latitude_deg, longitude_deg, "
                 "height_m, crs, updated_at_ms) VALUES (1, ?, ?, ?, ?, ?, ?, ?) "
                 "ON CONFLICT (id) DO UPDATE SET name = excluded.name, body = excluded.body, "
                 "latitude_deg = excluded.latitude_deg, longitude_deg = "
                 "excluded.longitude_deg, height_m = excluded.height_m, crs = excluded.crs, "
                 "updated_at_ms = excluded.updated_at_ms"));
  st->bind(1, s.name).bind(2, s.body).bind(3, s.latitude_deg).bind(4, s.longitude_deg);
  st->bind(5, s.height_m).bind(6, s.crs).bind(7, updated_at_ms);
  TA_RETURN_IF_ERROR(st->run());
  // On PostgreSQL, the site frame's spatial_ref_sys row and the view's SRID
  // with it (site_srs.hpp), so a copied site gets them too.
  if (db.dialect() == Dialect::kPostgres) TA_RETURN_IF_ERROR(publishSiteSrs(db, s));
  return {};
}

Result<std::optional<SiteAnchor>> Atlas::site() {
  TA_ASSIGN_OR_RETURN(auto r, impl_->reader());
  return readSite(r.db());
}

Result<int> Atlas::publishSiteCrs() {
  if (impl_->dialect != Dialect::kPostgres) return 0;
  TA_ASSIGN_OR_RETURN(auto w, impl_->writerLock());
  return publishStoredSiteSrs(*w.db);
}

// ---- Tokens --------------------------------------------------------------------

const char* roleName(Role role) {
  switch (role) {
    case Role::kRover:
      return "rover";
    case Role::kOperator:
      return "operator";
    case Role::kAdmin:
      return "admin";
  }
  return "?";
}

Result<Role> parseRole(const std::string& name, const std::string& where) {
  if (name == "rover") return Role::kRover;
  if (name == "operator") return Role::kOperator;
  if (name == "admin") return Role::kAdmin;
  return Error::invalid(where, "unknown role '" + name + "' (rover, operator, admin)");
}

namespace {

ApiToken tokenFromRow(Statement& st) {
  ApiToken t;
  t.id = st.columnInt(0);
  t.name = st.columnText(1);
  t.role = parseRole(st.columnText(2), "role").value();
  const auto digest = st.columnBlob(3);
  std::memcpy(t.token_sha256.data(), digest.data(), std::min(digest.size(), t.token_sha256.size()));
  t.created_at_ms = st.columnInt(4);
  if (!st.columnIsNull(5)) t.revoked_at_ms = st.columnInt(5);
  return t;
}

constexpr const char* kTokenColumns = "id, name, role, token_sha256, created_at_ms, revoked_at_ms";

}  // namespace

Result<ApiToken> Atlas::addToken(const std::string& name, Role role,
                                 const Sha256Digest& token_sha256) {
  if (name.empty() || name.size() > 64)
    return Error::invalid("token.name", "must be 1 to 64 characters");
  TA_ASSIGN_OR_RETURN(auto w, impl_->writerLock());
  Transaction tx(*w.db, Transaction::kImmediate);
  TA_RETURN_IF_ERROR(tx.begun());
  {
    TA_ASSIGN_OR_RETURN(Query st, w.db->prepare("SELECT 1 FROM api_tokens WHERE name = ?"));
    st->bind(1, name);
    TA_ASSIGN_OR_RETURN(const bool taken, st->step());
    if (taken) return Error::conflict("token.name", "a token named '" + name + "' exists");
  }
  ApiToken t;
  t.name = name;
  t.role = role;
  t.token_sha256 = token_sha256;
  t.created_at_ms = nowMs();
  TA_ASSIGN_OR_RETURN(
      Query st, w.db->prepare("INSERT INTO api_tokens (name, role, token_sha256, created_at_ms) "
                              "VALUES (?, ?, ?, ?) RETURNING id"));
  st->bind(1, name).bind(2, std::string_view(roleName(role))).bindBlob(3, digestView(token_sha256));
  st->bind(4, t.created_at_ms);
  TA_ASSIGN_OR_RETURN(t.id, insertedId(st));
  TA_RETURN_IF_ERROR(tx.commit());
  return t;
}

Result<std::optional<ApiToken>> Atlas::findToken(const Sha256Digest& token_sha256) {
  TA_ASSIGN_OR_RETURN(auto r, impl_->reader());
  TA_ASSIGN_OR_RETURN(Query st, r.db().prepare(std::string("SELECT ") + kTokenColumns +
                                               " FROM api_tokens WHERE token_sha256 = ? AND "
                                               "revoked_at_ms IS NULL"));
  st->bindBlob(1, digestView(token_sha256));
  TA_ASSIGN_OR_RETURN(const bool row, st->step());
  if (!row) return std::optional<ApiToken>();
  return std::optional<ApiToken>(tokenFromRow(*st));
}

Result<std::vector<ApiToken>> Atlas::listTokens() {
  TA_ASSIGN_OR_RETURN(auto r, impl_->reader());
  TA_ASSIGN_OR_RETURN(Query st, r.db().prepare(std::string("SELECT ") + kTokenColumns +
                                               " FROM api_tokens ORDER BY id"));
  return collectRows<ApiToken>(st, tokenFromRow);
}

Status Atlas::revokeToken(const std::string& name) {
  TA_ASSIGN_OR_RETURN(auto w, impl_->writerLock());
  Transaction tx(*w.db, Transaction::kImmediate);
  TA_RETURN_IF_ERROR(tx.begun());
  TA_ASSIGN_OR_RETURN(Query st,
                      w.db->prepare("UPDATE api_tokens SET revoked_at_ms = ? WHERE name = ? AND "
                                    "revoked_at_ms IS NULL"));
  st->bind(1, nowMs()).bind(2, name);
  TA_RETURN_IF_ERROR(st->run());
  if (st->changes() == 0) {
    return Error::notFound("token.name", "no unrevoked token named '" + name + "'");
  }
  return tx.commit();
}

// ---- Models --------------------------------------------------------------------

namespace {

// The last is 1 when the parameters match their checksum (schema/0008).
constexpr const char* kModelColumns =
    "version, params, created_at_ms, active, note, "
    "params_sha256 IS NOT NULL AND params_sha256 = ta_sha256(params)";

// kCorrupt ("model N") for parameters that fail their checksum.
Result<ClassModel> modelFromRow(Statement& st) {
  ClassModel m;
  m.version = static_cast<int>(st.columnInt(0));
  if (st.columnInt(5) != 1) {
    return Error::corrupt("model " + std::to_string(m.version), "parameters fail their checksum");
  }
  m.params = st.columnText(1);
  m.created_at_ms = st.columnInt(2);
  m.active = st.columnInt(3) != 0;
  m.note = st.columnText(4);
  return m;
}

}  // namespace

Result<ClassModel> Atlas::addModel(const std::string& params_json, const std::string& note,
                                   bool activate) {
  if (params_json.empty()) return Error::invalid("model.params", "is empty");
  TA_ASSIGN_OR_RETURN(auto w, impl_->writerLock());
  Transaction tx(*w.db, Transaction::kImmediate);
  TA_RETURN_IF_ERROR(tx.begun());
  if (activate)
    TA_RETURN_IF_ERROR(w.db->exec("UPDATE class_models SET active = 0 WHERE active = 1"));
  ClassModel m;
  m.params = params_json;
  m.note = note;
  m.active = activate;
  m.created_at_ms = nowMs();
  TA_ASSIGN_OR_RETURN(
      Query st,
      w.db->prepare("INSERT INTO class_models (version, params, created_at_ms, active, note) "
                    "VALUES ((SELECT coalesce(max(version), 0) + 1 FROM class_models), "
                    "?, ?, ?, ?) RETURNING version"));
  st->bind(1, params_json)
      .bind(2, m.created_at_ms)
      .bind(3, std::int64_t{activate ? 1 : 0})
      .bind(4, note);
  TA_ASSIGN_OR_RETURN(const bool row, st->step());
  if (!row) return Error::internal("model", "insert returned no version");
  m.version = static_cast<int>(st->columnInt(0));
  TA_RETURN_IF_ERROR(st->run());
  TA_RETURN_IF_ERROR(tx.commit());
  return m;
}

Result<std::optional<ClassModel>> Atlas::activeModel() {
  TA_ASSIGN_OR_RETURN(auto r, impl_->reader());
  TA_ASSIGN_OR_RETURN(Query st, r.db().prepare(std::string("SELECT ") + kModelColumns +
                                               " FROM class_models WHERE active = 1"));
  TA_ASSIGN_OR_RETURN(const bool row, st->step());
  if (!row) return std::optional<ClassModel>();
  TA_ASSIGN_OR_RETURN(ClassModel model, modelFromRow(*st));
  return std::optional<ClassModel>(std::move(model));
}

Result<std::vector<ClassModel>> Atlas::listModels() {
  TA_ASSIGN_OR_RETURN(auto r, impl_->reader());
  TA_ASSIGN_OR_RETURN(Query st, r.db().prepare(std::string("SELECT ") + kModelColumns +
                                               " FROM class_models ORDER BY version"));
  return collectRows<ClassModel>(st, modelFromRow);
}

Status Atlas::activateModel(int version) {
  TA_ASSIGN_OR_RETURN(auto w, impl_->writerLock());
  Transaction tx(*w.db, Transaction::kImmediate);
  TA_RETURN_IF_ERROR(tx.begun());
  {
    TA_ASSIGN_OR_RETURN(Query st, w.db->prepare("SELECT 1 FROM class_models WHERE version = ?"));
    st->bind(1, std::int64_t{version});
    TA_ASSIGN_OR_RETURN(const bool found, st->step());
    if (!found)
      return Error::notFound("model.version", "no model version " + std::to_string(version));
  }
  TA_RETURN_IF_ERROR(w.db->exec("UPDATE class_models SET active = 0 WHERE active = 1"));
  TA_ASSIGN_OR_RETURN(Query st,
                      w.db->prepare("UPDATE class_models SET active = 1 WHERE version = ?"));
  st->bind(1, std::int64_t{version});
  TA_RETURN_IF_ERROR(st->run());
  return tx.commit();
}

// ---- Summary -------------------------------------------------------------------

Result<AtlasSummary> Atlas::summary() {
  AtlasSummary s;
  {
    TA_ASSIGN_OR_RETURN(auto r, impl_->reader());
    Database& db = r.db();
    // One read transaction so the numbers agree with each other.
    Transaction tx(db, Transaction::kDeferred);
    TA_RETURN_IF_ERROR(tx.begun());
    {
      TA_ASSIGN_OR_RETURN(
          Query st,
          db.prepare("SELECT count(*), min(min_x_m), min(min_y_m), min(min_z_m), "
                     "max(max_x_m), max(max_y_m), max(max_z_m), max(updated_at_ms) FROM submaps"));
      TA_ASSIGN_OR_RETURN(const bool row, st->step());
      if (row && st->columnInt(0) > 0) {
        s.submaps = static_cast<std::size_t>(st->columnInt(0));
        s.extent_w.min_m = {st->columnDouble(1), st->columnDouble(2), st->columnDouble(3)};
        s.extent_w.max_m = {st->columnDouble(4), st->columnDouble(5), st->columnDouble(6)};
        s.updated_at_ms = st->columnInt(7);
      }
    }
    {
      TA_ASSIGN_OR_RETURN(Query st,
                          db.prepare("SELECT status, count(*) FROM scans GROUP BY status"));
      TA_RETURN_IF_ERROR(forEachRow(st, [&](Statement& row) {
        const std::string status = row.columnText(0);
        const auto n = static_cast<std::size_t>(row.columnInt(1));
        if (status == "queued") s.scans_queued = n;
        if (status == "processing") s.scans_processing = n;
        if (status == "done") s.scans_done = n;
        if (status == "failed") s.scans_failed = n;
      }));
    }
    {
      TA_ASSIGN_OR_RETURN(Query st,
                          db.prepare("SELECT class, count(*) FROM submaps GROUP BY class"));
      TA_RETURN_IF_ERROR(forEachRow(st, [&](Statement& row) {
        const auto n = static_cast<std::size_t>(row.columnInt(1));
        if (row.columnIsNull(0)) {
          s.unclassified = n;
          return;
        }
        auto c = parseTerrainClass(row.columnText(0), "class");
        if (c.ok()) s.class_counts[static_cast<std::size_t>(*c)] = n;
      }));
    }
  }
  TA_ASSIGN_OR_RETURN(s.dem, demInfo());
  return s;
}

}  // namespace ta::storage
