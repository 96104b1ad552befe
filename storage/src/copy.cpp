// `atlas copy` (ta/storage/copy.hpp): table by table, in one read snapshot of
// the source and one write transaction on the destination.
#include "ta/storage/copy.hpp"

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <set>
#include <utility>

#include "atlas_access.hpp"
#include "hash.hpp"

namespace ta::storage {
namespace {

// How one table is copied. Every column of it is, by name, as the schema
// has it (a migration that adds a column needs nothing here).
struct CopySpec {
  const char* table;
  const char* key;  // its primary key: the order rows are copied in
  // Rows a new atlas holds (Atlas::open writes them), as a WHERE clause:
  // a destination with only those is empty.
  const char* created_rows = nullptr;
  // Blob columns whose stored checksum (a column of the same row) stands for
  // them in the digest; Atlas::check holds each to its checksum.
  std::vector<std::string> large = {};
  // Checksum columns an insert trigger recomputes: written back as stored,
  // so that a damaged row stays damaged (and the check finds it) rather
  // than getting a checksum of its damage. `key` is then one column.
  std::vector<std::string> restamped = {};
  // Columns read through an expression instead of as stored.
  std::vector<std::pair<std::string, std::string>> read_as = {};
};

// Dependency order: a table after every table it refers to.
const std::vector<CopySpec>& copySpecs() {
  static const std::vector<CopySpec> specs = {
      {"atlas_info", "key", "1 = 1"},
      {"class_models", "version", "version = 1", {}, {"params_sha256"}},
      {"rover_profiles", "name", "name = 'default' AND version = 1"},
      {"site", "id"},
      {"dem", "id"},
      {"dem_tiles", "col0, row0", nullptr, {"heights"}},
      {"api_tokens", "id"},
      // A lease held in the source is not carried (copy.hpp).
      {"scans", "id", nullptr, {}, {}, {{"claim_token", "NULL"}, {"lease_expires_at_ms", "NULL"}}},
      {"scan_points", "scan_row", nullptr, {"points"}},
      {"submaps", "id", nullptr, {}, {"blobs_sha256"}},
      {"submap_meshes", "submap_id", nullptr, {"mesh_draco"}},
      {"submap_levels", "submap_id, max_error_m", nullptr, {"mesh_draco"}},
      {"submap_heights", "submap_id", nullptr, {"heights_zstd"}},
      {"graph_edges", "id", nullptr, {}, {"covariance_sha256"}},
  };
  return specs;
}

// Tables a backend makes and fills itself: SQLite's R*Tree of the submap
// boxes and its count of submap changes (both kept by the submaps triggers)
// and PostGIS's spatial_ref_sys (written with the site, writeSite).
bool derivedTable(const std::string& name) {
  return name.rfind("submap_rtree", 0) == 0 || name == "submap_changes" ||
         name == "spatial_ref_sys";
}

Error atEnd(const char* end, const Error& e) {
  return {e.code, end, e.where.empty() ? e.detail : e.where + ": " + e.detail};
}

// The tables of the database's schema but the derived ones.
Result<std::vector<std::string>> copyableTablesIn(Database& db) {
  TA_ASSIGN_OR_RETURN(
      Query st,
      db.prepare(db.dialect() == Dialect::kSqlite
                     ? "SELECT name FROM sqlite_schema WHERE type = 'table' AND name NOT LIKE "
                       "'sqlite\\_%' ESCAPE '\\' ORDER BY name"
                     : "SELECT tablename FROM pg_catalog.pg_tables WHERE schemaname = "
                       "current_schema() ORDER BY tablename"));
  TA_ASSIGN_OR_RETURN(
      auto names, collectRows<std::string>(st, [](Statement& row) { return row.columnText(0); }));
  std::erase_if(names, derivedTable);
  return names;
}

enum class ValueKind : std::uint8_t { kInteger = 1, kReal, kText, kBlob };

struct CopyColumn {
  std::string name;
  ValueKind kind;
  bool large = false;
};

// The stored columns of `table` (not PostgreSQL's generated ones), in the
// schema's order.
Result<std::vector<CopyColumn>> copyColumnsOf(Database& db, const CopySpec& spec) {
  const bool sqlite = db.dialect() == Dialect::kSqlite;
  TA_ASSIGN_OR_RETURN(
      Query st,
      db.prepare(sqlite ? "SELECT name, type FROM pragma_table_info(?1) ORDER BY cid"
                        : "SELECT column_name, data_type FROM information_schema.columns WHERE "
                          "table_schema = current_schema() AND table_name = ?1 AND "
                          "is_generated = 'NEVER' ORDER BY ordinal_position"));
  st->bind(1, std::string_view(spec.table));
  std::vector<CopyColumn> columns;
  TA_RETURN_IF_ERROR(forEachRow(st, [&](Statement& row) -> Status {
    CopyColumn c;
    c.name = row.columnText(0);
    const std::string type = row.columnText(1);
    if (type == "INTEGER" || type == "bigint" || type == "integer") {
      c.kind = ValueKind::kInteger;
    } else if (type == "REAL" || type == "double precision") {
      c.kind = ValueKind::kReal;
    } else if (type == "TEXT" || type == "text") {
      c.kind = ValueKind::kText;
    } else if (type == "BLOB" || type == "bytea") {
      c.kind = ValueKind::kBlob;
    } else {
      return Error::unsupported(std::string(spec.table) + "." + c.name,
                                "a column of type '" + type + "', which copy cannot carry");
    }
    c.large = std::find(spec.large.begin(), spec.large.end(), c.name) != spec.large.end();
    columns.push_back(std::move(c));
    return {};
  }));
  if (columns.empty()) {
    return Error::corrupt(spec.table, "the table is missing from the atlas");
  }
  return columns;
}

std::string joinedList(const std::vector<std::string>& parts) {
  std::string out;
  for (const auto& p : parts) out += (out.empty() ? "" : ", ") + p;
  return out;
}

// One row's values fed to a digest: a kind byte (0 for NULL), then the value
// (integers and the bits of reals as 8 bytes little-endian, text and blobs
// with their length first), so that no two rows feed alike.
void feedValue(Sha256& h, Statement& row, int i, ValueKind kind) {
  auto feed8 = [&](std::uint64_t v) {
    char b[8];
    for (int k = 0; k < 8; ++k) b[k] = static_cast<char>(v >> (8 * k));
    h.update(std::string_view(b, 8));
  };
  if (row.columnIsNull(i)) {
    h.update(std::string_view("\0", 1));
    return;
  }
  const char tag = static_cast<char>(kind);
  h.update(std::string_view(&tag, 1));
  switch (kind) {
    case ValueKind::kInteger:
      feed8(static_cast<std::uint64_t>(row.columnInt(i)));
      break;
    case ValueKind::kReal: {
      const double d = row.columnDouble(i);
      std::uint64_t bits;
      std::memcpy(&bits, &d, sizeof bits);
      feed8(bits);
      break;
    }
    case ValueKind::kText: {
      const std::string t = row.columnText(i);
      feed8(t.size());
      h.update(t);
      break;
    }
    case ValueKind::kBlob: {
      const std::string_view b = row.columnBlob(i);
      feed8(b.size());
      h.update(b);
      break;
    }
  }
}

// A table's digest: its row count and its rows' digests, sorted (the two
// backends need not order text keys alike).
struct TableDigest {
  std::vector<Sha256Digest> rows;
  bool operator==(const TableDigest&) const = default;
  void seal() { std::sort(rows.begin(), rows.end()); }
};

// The digest of `table` as `db` holds it: every column but the large ones.
Result<TableDigest> tableDigest(Database& db, const CopySpec& spec,
                                const std::vector<CopyColumn>& columns) {
  std::vector<std::string> names;
  std::vector<ValueKind> kinds;
  for (const auto& c : columns) {
    if (c.large) continue;
    names.push_back(c.name);
    kinds.push_back(c.kind);
  }
  TA_ASSIGN_OR_RETURN(Query st, db.prepare("SELECT " + joinedList(names) + " FROM " + spec.table));
  TableDigest digest;
  Sha256 h;
  TA_RETURN_IF_ERROR(forEachRow(st, [&](Statement& row) {
    for (std::size_t i = 0; i < kinds.size(); ++i) feedValue(h, row, static_cast<int>(i), kinds[i]);
    digest.rows.push_back(h.finish());
  }));
  digest.seal();
  return digest;
}

Result<std::size_t> rowCount(Database& db, const std::string& table, const char* except = nullptr) {
  TA_ASSIGN_OR_RETURN(Query st,
                      db.prepare("SELECT count(*) FROM " + table +
                                 (except ? std::string(" WHERE NOT (") + except + ")" : "")));
  TA_ASSIGN_OR_RETURN(const bool row, st->step());
  if (!row) return Error::internal(table, "count(*) returned no row");
  return static_cast<std::size_t>(st->columnInt(0));
}

// The first table of the destination that holds rows a new atlas does not,
// with their count; none when it is empty.
Result<std::optional<CopiedTable>> firstHeldTable(Database& db) {
  for (const auto& spec : copySpecs()) {
    TA_ASSIGN_OR_RETURN(const std::size_t n,
                        rowCount(db, spec.table, spec.created_rows ? spec.created_rows : "1 = 0"));
    if (n > 0) return std::optional<CopiedTable>(CopiedTable{spec.table, n});
  }
  return std::optional<CopiedTable>();
}

Error notEmpty(const std::string& to, const CopiedTable& held) {
  return Error::conflict("to", "'" + to + "' is not empty (" + held.table + " holds " +
                                   std::to_string(held.rows) + " row" +
                                   (held.rows == 1 ? "" : "s") +
                                   "); copy into a new file or an empty database");
}

// Copies one table's rows from `src` to `dst`, feeding `digest` with what was
// read (the values written), `progress` with every row.
Status copyTableRows(Database& src, Database& dst, const CopySpec& spec,
                     const std::vector<CopyColumn>& columns, TableDigest& digest,
                     CopyReport& report, const std::function<void()>& row_done) {
  std::vector<std::string> reads, names, marks;
  for (const auto& c : columns) {
    std::string read = c.name;
    for (const auto& [column, expression] : spec.read_as) {
      if (column == c.name) read = expression + " AS " + c.name;
    }
    reads.push_back(std::move(read));
    names.push_back(c.name);
    marks.push_back("?");
  }
  // Read in pages in key order, each from where the last ended: a
  // PostgreSQL result is held whole in memory, and a table of raw scans
  // may be many times its size.
  std::vector<std::string> keys;
  for (std::size_t at = 0, comma; at < std::strlen(spec.key); at = comma + 2) {
    comma = std::string_view(spec.key).find(", ", at);
    if (comma == std::string_view::npos) comma = std::strlen(spec.key);
    keys.emplace_back(std::string_view(spec.key).substr(at, comma - at));
  }
  std::vector<int> key_columns;
  std::vector<std::string> key_marks;
  for (const auto& k : keys) {
    const auto it = std::find_if(columns.begin(), columns.end(),
                                 [&](const CopyColumn& c) { return c.name == k; });
    if (it == columns.end()) return Error::internal(spec.table, "no key column " + k);
    key_columns.push_back(static_cast<int>(it - columns.begin()));
    key_marks.push_back("?" + std::to_string(key_marks.size() + 1));
  }
  const std::size_t page_rows = spec.large.empty() ? 1024 : 16;
  const std::string select = "SELECT " + joinedList(reads) + " FROM " + spec.table;
  const std::string order =
      " ORDER BY " + std::string(spec.key) + " LIMIT " + std::to_string(page_rows);
  const std::string first_page = select + order;
  const std::string next_page =
      select + " WHERE (" + spec.key + ") > (" + joinedList(key_marks) + ")" + order;
  TA_ASSIGN_OR_RETURN(Query insert,
                      dst.prepare("INSERT INTO " + std::string(spec.table) + " (" +
                                  joinedList(names) + ") VALUES (" + joinedList(marks) + ")"));
  // The restamp: UPDATE t SET c = ?1, ... WHERE key = ?N.
  std::vector<int> restamp_at;
  std::optional<Query> restamp;
  int key_at = -1;
  if (!spec.restamped.empty()) {
    std::string sets;
    for (const auto& r : spec.restamped) {
      const auto it = std::find_if(columns.begin(), columns.end(),
                                   [&](const CopyColumn& c) { return c.name == r; });
      if (it == columns.end()) return Error::internal(spec.table, "no column " + r);
      restamp_at.push_back(static_cast<int>(it - columns.begin()));
      sets += (sets.empty() ? "" : ", ") + r + " = ?" + std::to_string(restamp_at.size());
    }
    const auto key = std::find_if(columns.begin(), columns.end(),
                                  [&](const CopyColumn& c) { return c.name == spec.key; });
    if (key == columns.end()) return Error::internal(spec.table, "no key column");
    key_at = static_cast<int>(key - columns.begin());
    TA_ASSIGN_OR_RETURN(
        Query q, dst.prepare("UPDATE " + std::string(spec.table) + " SET " + sets + " WHERE " +
                             spec.key + " = ?" + std::to_string(restamp_at.size() + 1)));
    restamp.emplace(std::move(q));
  }
  // Binds column i of `row` to parameter p of `st`; the bytes it carries.
  auto bindValue = [](Statement& st, int p, Statement& row, int i, ValueKind kind) -> std::size_t {
    if (row.columnIsNull(i)) {
      st.bindNull(p);
      return 0;
    }
    switch (kind) {
      case ValueKind::kInteger:
        st.bind(p, row.columnInt(i));
        return 8;
      case ValueKind::kReal:
        st.bind(p, row.columnDouble(i));
        return 8;
      case ValueKind::kText: {
        const std::string t = row.columnText(i);
        st.bind(p, std::string_view(t));
        return t.size();
      }
      case ValueKind::kBlob: {
        const std::string_view b = row.columnBlob(i);
        st.bindBlob(p, b);
        return b.size();
      }
    }
    return 0;
  };
  Sha256 h;
  std::size_t rows = 0;
  // The last row's key, for the next page.
  struct KeyValue {
    std::int64_t i = 0;
    double d = 0;
    std::string t;
  };
  std::vector<KeyValue> last(key_columns.size());
  auto copyRow = [&](Statement& row) -> Status {
    insert->reset();
    for (std::size_t i = 0; i < columns.size(); ++i) {
      const int at = static_cast<int>(i);
      report.bytes += bindValue(*insert, at + 1, row, at, columns[i].kind);
      if (!columns[i].large) feedValue(h, row, at, columns[i].kind);
    }
    TA_RETURN_IF_ERROR(insert->run());
    if (restamp) {
      (*restamp)->reset();
      for (std::size_t r = 0; r < restamp_at.size(); ++r) {
        bindValue(**restamp, static_cast<int>(r + 1), row, restamp_at[r],
                  columns[static_cast<std::size_t>(restamp_at[r])].kind);
      }
      bindValue(**restamp, static_cast<int>(restamp_at.size() + 1), row, key_at,
                columns[static_cast<std::size_t>(key_at)].kind);
      TA_RETURN_IF_ERROR((*restamp)->run());
    }
    for (std::size_t k = 0; k < key_columns.size(); ++k) {
      const int at = key_columns[k];
      last[k] = {row.columnInt(at), row.columnDouble(at), row.columnText(at)};
    }
    digest.rows.push_back(h.finish());
    ++rows;
    row_done();
    return {};
  };
  for (bool first = true;; first = false) {
    auto read = src.prepare(first ? first_page : next_page);
    if (!read.ok()) return Error{read.error().code, spec.table, read.error().message()};
    if (!first) {
      for (std::size_t k = 0; k < key_columns.size(); ++k) {
        const int p = static_cast<int>(k + 1);
        switch (columns[static_cast<std::size_t>(key_columns[k])].kind) {
          case ValueKind::kInteger:
            (*read)->bind(p, last[k].i);
            break;
          case ValueKind::kReal:
            (*read)->bind(p, last[k].d);
            break;
          case ValueKind::kText:
          case ValueKind::kBlob:
            (*read)->bind(p, std::string_view(last[k].t));
            break;
        }
      }
    }
    const std::size_t before = rows;
    const Status walked = forEachRow(*read, copyRow);
    if (!walked.ok()) return Error{walked.error().code, spec.table, walked.error().message()};
    if (rows - before < page_rows) break;
  }
  digest.seal();
  report.tables.push_back({spec.table, rows});
  report.rows += rows;
  return {};
}

// PostgreSQL's identity sequences past the largest copied id, so that the
// next row of each table gets a fresh one. (setval is not transactional: a
// copy rolled back leaves a sequence ahead, which costs nothing.) SQLite's
// next rowid is one past the largest already.
Status moveSequences(Database& dst) {
  if (dst.dialect() != Dialect::kPostgres) return {};
  TA_ASSIGN_OR_RETURN(Query st, dst.prepare("SELECT table_name, column_name FROM "
                                            "information_schema.columns WHERE table_schema = "
                                            "current_schema() AND is_identity = 'YES'"));
  using Identity = std::pair<std::string, std::string>;
  TA_ASSIGN_OR_RETURN(auto identities, collectRows<Identity>(st, [](Statement& row) {
                        return Identity(row.columnText(0), row.columnText(1));
                      }));
  for (const auto& [table, column] : identities) {
    TA_ASSIGN_OR_RETURN(Query set, dst.prepare("SELECT setval(pg_get_serial_sequence('" + table +
                                               "', '" + column + "'), coalesce((SELECT max(" +
                                               column + ") FROM " + table + "), 0) + 1, false)"));
    TA_ASSIGN_OR_RETURN(const bool row, set->step());
    if (!row) return Error::internal(table, "setval returned no row");
  }
  return {};
}

// The copied site written again through writeSite, which writes what a site
// brings with it on the destination's backend.
Status rewriteSite(Database& dst) {
  TA_ASSIGN_OR_RETURN(const auto site, readSite(dst));
  if (!site) return {};
  TA_ASSIGN_OR_RETURN(Query st, dst.prepare("SELECT updated_at_ms FROM site"));
  TA_ASSIGN_OR_RETURN(const bool row, st->step());
  const std::int64_t updated_at_ms = row ? st->columnInt(0) : 0;
  st->reset();
  return writeSite(dst, *site, updated_at_ms);
}

bool sameSqliteFile(const std::string& a, const std::string& b) {
  std::error_code ec1, ec2;
  const auto ca = std::filesystem::weakly_canonical(a, ec1);
  const auto cb = std::filesystem::weakly_canonical(b, ec2);
  return !ec1 && !ec2 && ca == cb;
}

// Makes `to` an empty atlas at this program's version, or says why it is not
// one to copy into (changing nothing then). True when it created a SQLite
// file (removed again when the copy fails).
Result<bool> prepareDestination(const std::string& to) {
  const bool pg = isPostgresUrl(to);
  std::error_code ec;
  // A file of no bytes is new unless a write-ahead log holds its pages.
  const bool new_file =
      !pg && (!std::filesystem::exists(to, ec) || (std::filesystem::is_regular_file(to, ec) &&
                                                   std::filesystem::file_size(to, ec) == 0 &&
                                                   !std::filesystem::exists(to + "-wal", ec)));
  if (!new_file) {
    if (!pg && !std::filesystem::is_regular_file(to, ec)) {
      return Error::invalid("to", "'" + to + "' is not a file");
    }
    // Look first (read-only on SQLite): a destination in use is not migrated.
    // A rollback journal beside a SQLite file is a first transaction that was
    // killed (before the atlas's WAL mode): only a writer can roll it back,
    // which restores the file as it was before.
    const bool hot_journal = !pg && std::filesystem::exists(to + "-journal", ec);
    auto db = Database::open(
        to, pg || hot_journal ? Database::Mode::kReadWrite : Database::Mode::kReadOnly);
    if (!db.ok()) return atEnd("to", db.error());
    auto tables = copyableTablesIn(**db);
    if (!tables.ok()) return atEnd("to", tables.error());
    if (!tables->empty()) {
      if (std::find(tables->begin(), tables->end(), "atlas_info") == tables->end()) {
        return Error::unsupported("to", "'" + to + "' holds tables that are no atlas's (" +
                                            tables->front() +
                                            "); copy into a new file or an empty database");
      }
      // The schema version as a read-only open verifies it.
      auto seen = Atlas::open(to, {.create = false, .read_only = true});
      if (!seen.ok()) return atEnd("to", seen.error());
      auto held = firstHeldTable(**db);
      if (!held.ok()) return atEnd("to", held.error());
      if (*held) return notEmpty(to, **held);
    }
  }
  auto made = Atlas::open(to, {.create = true});
  if (!made.ok()) return atEnd("to", made.error());
  return new_file;
}

void removeSqliteFile(const std::string& path) {
  std::error_code ec;
  for (const char* suffix : {"", "-wal", "-shm", "-journal"}) {
    std::filesystem::remove(path + suffix, ec);
  }
}

// The copy proper, into an empty atlas at `to`.
Result<CopyReport> copyInto(Atlas& source, const std::string& to, const CopyProgress& progress) {
  auto read = AtlasAccess::impl(source).reader();
  if (!read.ok()) return atEnd("from", read.error());
  Database& src = read->db();
  auto dest = Atlas::open(to, {.create = false});
  if (!dest.ok()) return atEnd("to", dest.error());
  auto write = AtlasAccess::impl(**dest).writerLock();
  if (!write.ok()) return atEnd("to", write.error());
  Database& dst = *write->db;

  Transaction snapshot(src, Transaction::kDeferred);
  if (!snapshot.begun().ok()) return atEnd("from", snapshot.begun().error());
  Transaction tx(dst, Transaction::kImmediate);
  if (!tx.begun().ok()) return atEnd("to", tx.begun().error());

  // Both ends hold exactly the tables copy knows.
  for (auto* db : {&src, &dst}) {
    const char* end = db == &src ? "from" : "to";
    auto tables = copyableTablesIn(*db);
    if (!tables.ok()) return atEnd(end, tables.error());
    for (const auto& t : *tables) {
      const auto& known = copiedTables();
      if (std::find(known.begin(), known.end(), t) == known.end()) {
        return Error::unsupported(
            end, "the atlas has a table '" + t + "' that copy does not know; nothing was copied");
      }
    }
  }
  // Checked again inside the write transaction: no writer came first.
  {
    auto held = firstHeldTable(dst);
    if (!held.ok()) return atEnd("to", held.error());
    if (*held) return notEmpty(to, **held);
  }

  std::vector<std::vector<CopyColumn>> columns;
  std::size_t total = 0;
  for (const auto& spec : copySpecs()) {
    auto from_columns = copyColumnsOf(src, spec);
    if (!from_columns.ok()) return atEnd("from", from_columns.error());
    auto to_columns = copyColumnsOf(dst, spec);
    if (!to_columns.ok()) return atEnd("to", to_columns.error());
    auto names = [](const std::vector<CopyColumn>& cs) {
      std::set<std::pair<std::string, ValueKind>> out;
      for (const auto& c : cs) out.emplace(c.name, c.kind);
      return out;
    };
    if (names(*from_columns) != names(*to_columns)) {
      return Error::internal(spec.table, "the two ends' columns differ at one schema version");
    }
    columns.push_back(std::move(*from_columns));
    auto n = rowCount(src, spec.table);
    if (!n.ok()) return atEnd("from", n.error());
    total += *n;
  }
  // What a new atlas wrote itself makes way for the source's rows.
  for (auto it = copySpecs().rbegin(); it != copySpecs().rend(); ++it) {
    if (Status s = dst.exec(std::string("DELETE FROM ") + it->table); !s.ok()) {
      return atEnd("to", s.error());
    }
  }

  CopyReport report;
  std::size_t done = 0;
  const std::function<void()> row_done = [&] {
    if (progress) progress("copy", ++done, total);
  };
  std::vector<TableDigest> digests(copySpecs().size());
  for (std::size_t t = 0; t < copySpecs().size(); ++t) {
    TA_RETURN_IF_ERROR(
        copyTableRows(src, dst, copySpecs()[t], columns[t], digests[t], report, row_done));
  }
  if (Status s = moveSequences(dst); !s.ok()) return atEnd("to", s.error());
  if (Status s = rewriteSite(dst); !s.ok()) return atEnd("to", s.error());

  // Read back: every table as the source has it.
  for (std::size_t t = 0; t < copySpecs().size(); ++t) {
    const CopySpec& spec = copySpecs()[t];
    auto copied = tableDigest(dst, spec, columns[t]);
    if (!copied.ok()) return atEnd("to", copied.error());
    if (*copied == digests[t]) continue;
    const std::size_t have = copied->rows.size(), want = digests[t].rows.size();
    return Error::corrupt(
        spec.table, have != want ? "the copy holds " + std::to_string(have) + " rows, the source " +
                                       std::to_string(want) + "; nothing was copied"
                                 : "the copy's rows differ from the source's; nothing was "
                                   "copied");
  }
  auto checked = checkAtlasIn(dst, [&](std::size_t d, std::size_t n) {
    if (progress) progress("check", d, n);
  });
  if (!checked.ok()) return atEnd("to", checked.error());
  if (!checked->ok()) {
    std::string first;
    for (std::size_t i = 0; i < checked->issues.size() && i < 3; ++i) {
      first += (i ? "; " : "") + checked->issues[i].where + ": " + checked->issues[i].detail;
    }
    return Error::corrupt("to", "the copy fails its check (" +
                                    std::to_string(checked->issues.size()) +
                                    " issues; the source's own, whose stored checksums came "
                                    "along: atlas check --db SOURCE): " +
                                    first + "; nothing was copied");
  }
  report.check = std::move(*checked);
  if (Status s = tx.commit(); !s.ok()) return atEnd("to", s.error());
  return report;
}

}  // namespace

const std::vector<std::string>& copiedTables() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> out;
    for (const auto& spec : copySpecs()) out.emplace_back(spec.table);
    return out;
  }();
  return names;
}

Result<CopyReport> copyAtlas(const std::string& from, const std::string& to,
                             const CopyProgress& progress) {
  for (const auto& [end, where] : {std::pair("from", &from), std::pair("to", &to)}) {
    if (*where == ":memory:" || where->empty()) {
      return Error::invalid(end, "needs a SQLite file or a postgresql:// URL");
    }
  }
  if (from == to || (!isPostgresUrl(from) && !isPostgresUrl(to) && sameSqliteFile(from, to))) {
    return Error::invalid("to", "is the source itself");
  }
  std::error_code ec;
  if (!isPostgresUrl(from) && !std::filesystem::is_regular_file(from, ec)) {
    return Error::notFound("from", "no atlas file '" + from + "'");
  }
  // The source first: a bad source leaves the destination alone.
  auto source = Atlas::open(from, {.create = false, .read_only = true});
  if (!source.ok()) return atEnd("from", source.error());
  TA_ASSIGN_OR_RETURN(const bool created, prepareDestination(to));
  auto copied = copyInto(**source, to, progress);
  if (!copied.ok() && created) removeSqliteFile(to);
  // Opened once more for writing, as atlasd would: an open completes what a
  // backend keeps beside the atlas's tables and writes at open when it is
  // missing (on PostgreSQL, the site's spatial_ref_sys row). Best effort:
  // the copy is committed and checked; the next open does the same.
  if (copied.ok() && isPostgresUrl(to)) static_cast<void>(Atlas::open(to));
  return copied;
}

}  // namespace ta::storage
