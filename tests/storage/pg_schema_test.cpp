// The atlas's PostgreSQL schema (schema/pg/, storage/src/pg_schema.hpp)
// held to the SQLite one (schema/): a migration without its twin, or a twin
// that drifts from it, fails here.
#include "pg_schema.hpp"

#include <algorithm>
#include <catch2/catch.hpp>
#include <cctype>
#include <map>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "database.hpp"
#include "hash.hpp"
#include "migrations.hpp"
#include "support/pg_cluster.hpp"
#include "support/temp_dir.hpp"
#include "ta/storage/atlas.hpp"

namespace {

namespace pg = ta::storage::pg;
namespace sq = ta::storage;
using Lines = std::set<std::string>;

// What the dialects do differently on purpose, and nothing else: SQLite's
// R*Tree (a virtual table and its shadow tables) is, on PostgreSQL, two
// generated PostGIS columns of submaps with GiST indexes; SQLite's count of
// submap changes serves its keys in memory, which PostgreSQL does without
// (schema/0016); PostGIS brings its own spatial_ref_sys. Each must exist where it is said to, so
// that the list cannot hide a renamed table.
const std::set<std::string> kSqliteOnlyTables = {"submap_rtree", "submap_rtree_node",
                                                 "submap_rtree_parent", "submap_rtree_rowid",
                                                 "submap_changes"};
const std::set<std::string> kPgOnlyTables = {"spatial_ref_sys"};
const std::set<std::string> kPgOnlyColumns = {"submaps.footprint_w", "submaps.box_w"};
const std::set<std::string> kPgOnlyIndexes = {"submaps_footprint_w", "submaps_box_w"};

std::string typeClassOfSqlite(std::string type) {
  for (char& c : type) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  if (type == "INTEGER") return "integer";
  if (type == "REAL") return "real";
  if (type == "TEXT") return "text";
  if (type == "BLOB") return "blob";
  return "other(" + type + ")";
}

std::string typeClassOfPg(const std::string& type) {
  if (type == "bigint" || type == "integer" || type == "smallint") return "integer";
  if (type == "double precision" || type == "real") return "real";
  if (type == "text") return "text";
  if (type == "bytea") return "blob";
  return "other(" + type + ")";
}

// SQLite keeps a default as written ('', 0); PostgreSQL adds its type
// (''::text).
// (Not std::regex: GCC 12 warns of its internals under the sanitizers.)
std::string pgDefault(const std::string& d) {
  const auto cast = d.rfind("::");
  if (cast == std::string::npos) return d;
  for (std::size_t i = cast + 2; i < d.size(); ++i) {
    if (!((d[i] >= 'a' && d[i] <= 'z') || d[i] == ' ')) return d;
  }
  return cast + 2 < d.size() ? d.substr(0, cast) : d;
}

template <typename Db>
auto prepared(Db& db, const std::string& sql) {
  auto q = db.prepare(sql);
  INFO(sql << ": " << (q.ok() ? std::string() : q.error().message()));
  REQUIRE(q.ok());
  return std::move(q).value();
}

// The shape of the SQLite atlas at `db`: tables, their columns (position,
// name, type class, nullability, default), primary keys, unique
// constraints, foreign keys and indexes, one line each.
Lines sqliteShape(sq::Database& db, Lines* only_here) {
  Lines lines;
  std::vector<std::string> tables;
  {
    auto q = prepared(db,
                      "SELECT name FROM sqlite_schema WHERE type = 'table' AND name NOT LIKE "
                      "'sqlite\\_%' ESCAPE '\\' ORDER BY name");
    REQUIRE(sq::forEachRow(q, [&](sq::Statement& st) { tables.push_back(st.columnText(0)); }).ok());
  }
  for (const std::string& t : tables) {
    if (kSqliteOnlyTables.count(t)) {
      only_here->insert(t);
      continue;
    }
    lines.insert("table " + t);
    std::vector<std::string> pk(8);
    {
      auto q = prepared(db,
                        "SELECT name, type, \"notnull\", dflt_value, pk FROM pragma_table_info(?) "
                        "ORDER BY cid");
      q->bind(1, std::string_view(t));
      int position = 0;
      REQUIRE(sq::forEachRow(q, [&](sq::Statement& st) {
                const std::string name = st.columnText(0);
                const auto pk_index = st.columnInt(4);
                // A primary key is NOT NULL on PostgreSQL; on SQLite it is for
                // an INTEGER PRIMARY KEY or a composite one declared so, and a
                // quirk allows NULL in the others (atlas_info.key).
                const bool not_null = st.columnInt(2) != 0 || pk_index > 0;
                lines.insert("column " + t + " #" + std::to_string(++position) + " " + name + " " +
                             typeClassOfSqlite(st.columnText(1)) +
                             (not_null ? " not null" : " null") +
                             (st.columnIsNull(3) ? "" : " default " + st.columnText(3)));
                if (pk_index > 0) pk[static_cast<std::size_t>(pk_index - 1)] = name;
              }).ok());
    }
    std::string pk_cols;
    for (const auto& c : pk) {
      if (!c.empty()) pk_cols += (pk_cols.empty() ? "" : ", ") + c;
    }
    if (!pk_cols.empty()) lines.insert("primary key " + t + " (" + pk_cols + ")");
    struct Index {
      std::string name, origin;
      bool unique = false, partial = false;
    };
    std::vector<Index> indexes;
    {
      auto q = prepared(
          db, "SELECT name, \"unique\", origin, partial FROM pragma_index_list(?) ORDER BY name");
      q->bind(1, std::string_view(t));
      REQUIRE(sq::forEachRow(q, [&](sq::Statement& st) {
                indexes.push_back({st.columnText(0), st.columnText(2), st.columnInt(1) != 0,
                                   st.columnInt(3) != 0});
              }).ok());
    }
    for (const Index& ix : indexes) {
      if (ix.origin == "pk") continue;  // the primary key's, above
      std::string cols;
      auto q = prepared(db, "SELECT name FROM pragma_index_info(?) ORDER BY seqno");
      q->bind(1, std::string_view(ix.name));
      REQUIRE(sq::forEachRow(q, [&](sq::Statement& st) {
                cols += (cols.empty() ? "" : ", ") + st.columnText(0);
              }).ok());
      if (ix.origin == "u") {
        lines.insert("unique " + t + " (" + cols + ")");
      } else {
        lines.insert("index " + t + " " + ix.name + (ix.unique ? " unique" : "") +
                     (ix.partial ? " partial" : "") + " (" + cols + ")");
      }
    }
    {
      auto q = prepared(db,
                        "SELECT id, \"table\", group_concat(\"from\", ', '), group_concat(\"to\", "
                        "', '), on_delete FROM (SELECT * FROM pragma_foreign_key_list(?) ORDER BY "
                        "id, seq) GROUP BY id ORDER BY id");
      q->bind(1, std::string_view(t));
      REQUIRE(sq::forEachRow(q, [&](sq::Statement& st) {
                lines.insert("foreign key " + t + " (" + st.columnText(2) + ") -> " +
                             st.columnText(1) + " (" + st.columnText(3) + ") on delete " +
                             st.columnText(4));
              }).ok());
    }
  }
  return lines;
}

// The same shape of the PostgreSQL atlas at `db`, from its catalogs.
Lines pgShape(pg::Database& db, Lines* only_here) {
  Lines lines;
  std::vector<std::string> tables;
  {
    auto q = prepared(db,
                      "SELECT table_name::text FROM information_schema.tables WHERE "
                      "table_schema = current_schema() AND table_type = 'BASE TABLE' ORDER BY 1");
    REQUIRE(pg::forEachRow(q, [&](auto& st) { tables.push_back(st.columnText(0)); }).ok());
  }
  for (const std::string& t : tables) {
    if (kPgOnlyTables.count(t)) {
      only_here->insert(t);
      continue;
    }
    lines.insert("table " + t);
    {
      auto q = prepared(db,
                        "SELECT column_name::text, data_type::text, is_nullable::text, "
                        "column_default::text FROM information_schema.columns WHERE "
                        "table_schema = current_schema() AND table_name = ? "
                        "ORDER BY ordinal_position");
      q->bind(1, std::string_view(t));
      int position = 0;
      REQUIRE(pg::forEachRow(q, [&](auto& st) {
                const std::string name = st.columnText(0);
                if (kPgOnlyColumns.count(t + "." + name)) {
                  only_here->insert(t + "." + name + " " + st.columnText(1));
                  return;
                }
                lines.insert("column " + t + " #" + std::to_string(++position) + " " + name + " " +
                             typeClassOfPg(st.columnText(1)) +
                             (st.columnText(2) == "NO" ? " not null" : " null") +
                             (st.columnIsNull(3) ? "" : " default " + pgDefault(st.columnText(3))));
              }).ok());
    }
    // Constraints' columns in their declared order.
    const std::string cols_of =
        "(SELECT string_agg(a.attname::text, ', ' ORDER BY k.n) FROM unnest(%s) WITH "
        "ORDINALITY k(attnum, n) JOIN pg_attribute a ON a.attrelid = %s AND a.attnum = k.attnum)";
    const auto cols = [&](const char* keys, const char* rel) {
      std::string s = cols_of;
      s.replace(s.find("%s"), 2, keys);
      s.replace(s.find("%s"), 2, rel);
      return s;
    };
    {
      auto q = prepared(db, "SELECT c.contype::text, " + cols("c.conkey", "c.conrelid") + ", " +
                                "c.confrelid::regclass::text, " + cols("c.confkey", "c.confrelid") +
                                ", c.confdeltype::text FROM pg_constraint c WHERE c.conrelid = "
                                "CAST(? AS regclass) AND c.contype IN ('p', 'u', 'f')");
      q->bind(1, std::string_view(t));
      REQUIRE(pg::forEachRow(q, [&](auto& st) {
                const std::string kind = st.columnText(0);
                if (kind == "p") lines.insert("primary key " + t + " (" + st.columnText(1) + ")");
                if (kind == "u") lines.insert("unique " + t + " (" + st.columnText(1) + ")");
                if (kind == "f") {
                  static const std::map<std::string, std::string> kActions = {{"a", "NO ACTION"},
                                                                              {"r", "RESTRICT"},
                                                                              {"c", "CASCADE"},
                                                                              {"n", "SET NULL"},
                                                                              {"d", "SET DEFAULT"}};
                  lines.insert("foreign key " + t + " (" + st.columnText(1) + ") -> " +
                               st.columnText(2) + " (" + st.columnText(3) + ") on delete " +
                               kActions.at(st.columnText(4)));
                }
              }).ok());
    }
    {
      // Indexes made by CREATE INDEX: not those behind a key or a UNIQUE.
      auto q = prepared(db, "SELECT i.relname::text, x.indisunique, x.indpred IS NOT NULL, " +
                                cols("x.indkey::int2[]", "x.indrelid") +
                                " FROM pg_index x JOIN pg_class i ON i.oid = x.indexrelid WHERE "
                                "x.indrelid = CAST(? AS regclass) AND NOT EXISTS (SELECT 1 FROM "
                                "pg_constraint c WHERE c.conindid = x.indexrelid AND c.conrelid = "
                                "x.indrelid)");
      q->bind(1, std::string_view(t));
      REQUIRE(pg::forEachRow(q, [&](auto& st) {
                const std::string name = st.columnText(0);
                if (kPgOnlyIndexes.count(name)) {
                  only_here->insert(name);
                  return;
                }
                lines.insert("index " + t + " " + name + (st.columnInt(1) ? " unique" : "") +
                             (st.columnInt(2) ? " partial" : "") + " (" + st.columnText(3) + ")");
              }).ok());
    }
  }
  return lines;
}

std::string linesNotIn(const Lines& a, const Lines& b) {
  std::string out;
  for (const auto& l : a) {
    if (!b.count(l)) out += "  " + l + "\n";
  }
  return out.empty() ? "  (none)\n" : out;
}

std::unique_ptr<pg::Database> openEmptyPg(const std::string& name) {
  auto db = pg::Database::open(ta::test::sharedPgCluster().createDatabase(name),
                               pg::Database::Mode::kReadWrite);
  INFO((db.ok() ? std::string() : db.error().message()));
  REQUIRE(db.ok());
  return std::move(db).value();
}

std::string mustMigrate(pg::Database& db) {
  const auto s = pg::migrate(db);
  return s.ok() ? "" : s.error().message();
}

}  // namespace

TEST_CASE("every SQLite migration has a PostgreSQL twin of the same number and name") {
  const auto& lite = ta::storage::migrations();
  const auto& twins = ta::storage::pgMigrations();
  std::string missing;
  for (const auto& m : lite) {
    const bool found = std::any_of(twins.begin(), twins.end(), [&](const auto& t) {
      return t.version == m.version && std::string(t.name) == m.name;
    });
    if (!found) missing += std::string(" schema/") + m.name;
  }
  INFO("SQLite migrations without a twin in schema/pg/ (same file name):" << missing);
  CHECK(missing.empty());
  CHECK(twins.size() == lite.size());
  CHECK(pg::latestSchemaVersion() == ta::storage::Atlas::latestSchemaVersion());
}

TEST_CASE("the PostgreSQL schema has SQLite's tables, columns, keys and indexes, name for name") {
  const int version = pg::latestSchemaVersion();
  REQUIRE(version >= 10);
  REQUIRE(ta::storage::migrations().size() >= static_cast<std::size_t>(version));

  ta::test::TempDir dir;
  auto lite =
      sq::Database::open((dir.path() / "atlas.db").string(), sq::Database::Mode::kReadWriteCreate);
  REQUIRE(lite.ok());
  for (const auto& m : ta::storage::migrations()) {
    if (m.version > version) break;
    INFO(m.name);
    REQUIRE((*lite)->exec(m.sql).ok());
  }
  auto db = openEmptyPg("schema_twins");
  INFO(mustMigrate(*db));
  REQUIRE(pg::migrate(*db).ok());

  Lines only_sqlite, only_pg;
  const Lines a = sqliteShape(**lite, &only_sqlite);
  const Lines b = pgShape(*db, &only_pg);
  // The declared differences are all there, and are what they say.
  CHECK(only_sqlite == kSqliteOnlyTables);
  CHECK(only_pg == Lines{"spatial_ref_sys", "submaps.box_w USER-DEFINED",
                         "submaps.footprint_w USER-DEFINED", "submaps_box_w",
                         "submaps_footprint_w"});
  INFO("in SQLite's schema at version " << version << " only:\n"
                                        << linesNotIn(a, b) << "in PostgreSQL's only:\n"
                                        << linesNotIn(b, a));
  CHECK(a == b);
  CHECK(a.size() > 100);  // the walk saw the schema, not an empty one
}

TEST_CASE("the views have the same columns, name for name and in order, on both backends") {
  ta::test::TempDir dir;
  auto lite =
      sq::Database::open((dir.path() / "atlas.db").string(), sq::Database::Mode::kReadWriteCreate);
  REQUIRE(lite.ok());
  for (const auto& m : ta::storage::migrations()) REQUIRE((*lite)->exec(m.sql).ok());
  auto db = openEmptyPg("view_twins");
  INFO(mustMigrate(*db));
  REQUIRE(pg::migrate(*db).ok());
  // Views are not tables: the walk above leaves them out, this one takes
  // only them. PostgreSQL's PostGIS brings views of its own.
  const Lines pg_own = {"geography_columns", "geometry_columns", "raster_columns",
                        "raster_overviews"};
  std::map<std::string, std::string> a, b;
  {
    auto q = prepared(**lite,
                      "SELECT m.name, (SELECT group_concat(c.name, ', ') FROM (SELECT name FROM "
                      "pragma_table_info(m.name) ORDER BY cid) c) FROM sqlite_schema m WHERE "
                      "m.type = 'view' ORDER BY m.name");
    REQUIRE(
        sq::forEachRow(q, [&](sq::Statement& st) { a[st.columnText(0)] = st.columnText(1); }).ok());
  }
  {
    auto q = prepared(*db,
                      "SELECT table_name::text, string_agg(column_name::text, ', ' ORDER BY "
                      "ordinal_position) FROM information_schema.columns WHERE table_schema = "
                      "current_schema() AND table_name IN (SELECT table_name FROM "
                      "information_schema.views WHERE table_schema = current_schema()) GROUP BY "
                      "table_name ORDER BY 1");
    REQUIRE(pg::forEachRow(q, [&](auto& st) {
              if (!pg_own.count(st.columnText(0))) b[st.columnText(0)] = st.columnText(1);
            }).ok());
  }
  CHECK(a.count("submap_footprints") == 1);
  CHECK(a == b);
}

TEST_CASE("PostgreSQL migrations run once, record their version and refuse a newer atlas") {
  auto db = openEmptyPg("migrations_once");
  auto before = pg::schemaVersion(*db);
  REQUIRE(before.ok());
  CHECK(*before == 0);
  // Two connections migrating a new atlas at once: one applies, the other finds it done.
  const std::string url = ta::test::sharedPgCluster().createDatabase("migrations_race");
  std::vector<std::string> outcomes(2);
  {
    std::vector<std::thread> threads;
    for (int k = 0; k < 2; ++k) {
      threads.emplace_back([&, k] {
        auto c = pg::Database::open(url, pg::Database::Mode::kReadWrite);
        if (!c.ok()) {
          outcomes[static_cast<std::size_t>(k)] = c.error().message();
          return;
        }
        const auto s = pg::migrate(**c);
        outcomes[static_cast<std::size_t>(k)] = s.ok() ? "ok" : s.error().message();
      });
    }
    for (auto& t : threads) t.join();
  }
  CHECK(outcomes == std::vector<std::string>{"ok", "ok"});

  INFO(mustMigrate(*db));
  REQUIRE(pg::migrate(*db).ok());
  REQUIRE(pg::migrate(*db).ok());  // nothing left to do
  auto after = pg::schemaVersion(*db);
  REQUIRE(after.ok());
  CHECK(*after == pg::latestSchemaVersion());
  {
    auto q = prepared(*db, "SELECT value FROM atlas_info WHERE key = 'level_max_errors_m'");
    REQUIRE(*q->step());  // 0010's row, written once
    CHECK(q->columnText(0).empty());
  }
  REQUIRE(db->exec("UPDATE atlas_info SET value = '" +
                   std::to_string(pg::latestSchemaVersion() + 1) + "' WHERE key = 'schema_version'")
              .ok());
  const auto newer = pg::migrate(*db);
  REQUIRE_FALSE(newer.ok());
  CHECK(newer.error().code == ta::ErrorCode::kUnsupported);
  CHECK_THAT(newer.error().detail, Catch::Contains("upgrade terrain-atlas"));
  REQUIRE(db->exec("UPDATE atlas_info SET value = 'x7' WHERE key = 'schema_version'").ok());
  const auto damaged = pg::schemaVersion(*db);
  REQUIRE_FALSE(damaged.ok());
  CHECK(damaged.error().code == ta::ErrorCode::kCorrupt);
}

TEST_CASE("PostgreSQL's ta_sha256 and ta_sha256_fields hash the bytes the program hashes") {
  auto db = openEmptyPg("checksum_functions");
  INFO(mustMigrate(*db));
  REQUIRE(pg::migrate(*db).ok());
  std::string zeros(300, '\0');
  const std::vector<std::optional<std::string_view>> fields = {
      std::string_view("covariance"), std::nullopt, std::string_view(), std::string_view(zeros)};
  auto q = prepared(*db,
                    "SELECT ta_sha256_fields(?, NULL, ?, ?), ta_sha256_fields(NULL::bytea), "
                    "ta_sha256(CAST(? AS bytea)), ta_sha256(CAST(? AS text))");
  q->bindBlob(1, "covariance").bindBlob(2, std::string_view()).bindBlob(3, zeros);
  q->bindBlob(4, zeros).bind(5, std::string_view("{\"weights\": [1, 2]}"));
  auto row = q->step();
  INFO((row.ok() ? std::string() : row.error().message()));
  REQUIRE(row.ok());
  REQUIRE(*row);
  CHECK(q->columnBlob(0) == ta::storage::digestView(ta::storage::fieldsSha256(fields)));
  CHECK(q->columnBlob(1) == ta::storage::digestView(ta::storage::fieldsSha256({std::nullopt})));
  CHECK(q->columnBlob(2) == ta::storage::digestView(ta::storage::sha256(zeros)));
  CHECK(q->columnBlob(3) == ta::storage::digestView(ta::storage::sha256("{\"weights\": [1, 2]}")));
}

TEST_CASE("a submap's PostGIS footprint and 3D box follow its box columns, GiST-indexed") {
  auto db = openEmptyPg("footprints");
  INFO(mustMigrate(*db));
  REQUIRE(pg::migrate(*db).ok());
  REQUIRE(db->exec("INSERT INTO scans (id, scan_id, rover_id, captured_at_ms, received_at_ms, "
                   "sidecar, point_count, payload_sha256, status, updated_at_ms) VALUES (1, "
                   "'\\x00112233445566778899aabbccddeeff', 'r1', 0, 0, '{}', 0, "
                   "sha256(''), 'done', 0)")
              .ok());
  // Every NOT NULL column of submaps a value of its type; the box below.
  std::string names, values;
  {
    auto q = prepared(*db,
                      "SELECT column_name::text, data_type::text FROM information_schema.columns "
                      "WHERE table_name = 'submaps' AND is_nullable = 'NO' AND column_default IS "
                      "NULL AND is_generated = 'NEVER' AND is_identity = 'NO'");
    REQUIRE(pg::forEachRow(q, [&](auto& st) {
              const std::string name = st.columnText(0), type = st.columnText(1);
              names += (names.empty() ? "" : ", ") + name;
              const std::string v = name == "scan_id"    ? "'\\x00112233445566778899aabbccddeeff'"
                                    : name == "scan_row" ? "1"
                                    : type == "bytea"    ? "'\\x0102'"
                                    : type == "text"     ? "'x'"
                                                         : "0";
              values += (values.empty() ? "" : ", ") + v;
            }).ok());
  }
  REQUIRE(db->exec("INSERT INTO submaps (" + names + ") VALUES (" + values + ")").ok());
  REQUIRE(db->exec("UPDATE submaps SET min_x_m = 10, max_x_m = 12, min_y_m = -3, max_y_m = -1, "
                   "min_z_m = 0.5, max_z_m = 2")
              .ok());
  const auto count = [&](const std::string& where) {
    auto q = prepared(*db, "SELECT count(*) FROM submaps WHERE " + where);
    REQUIRE(*q->step());
    return q->columnInt(0);
  };
  CHECK(count("footprint_w && ST_MakeEnvelope(11, -2, 20, 5)") == 1);
  CHECK(count("footprint_w && ST_MakeEnvelope(12.5, -2, 20, 5)") == 0);
  CHECK(count("box_w &&& ST_MakeLine(ST_MakePoint(11, -2, 1), ST_MakePoint(20, 5, 1.5))") == 1);
  CHECK(count("box_w &&& ST_MakeLine(ST_MakePoint(11, -2, 2.5), ST_MakePoint(20, 5, 3))") == 0);
  // The trigger's checksum over the row's small blobs, as the program reads it.
  {
    auto q = prepared(*db, "SELECT blobs_sha256 FROM submaps");
    REQUIRE(*q->step());
    const std::string two("\x01\x02", 2);
    CHECK(q->columnBlob(0) ==
          ta::storage::digestView(ta::storage::fieldsSha256({std::nullopt, two, two, two, two})));
  }
  // The planner can answer both through their GiST indexes.
  REQUIRE(db->exec("SET enable_seqscan = off").ok());
  const auto plan = [&](const std::string& where) {
    auto q = prepared(*db, "EXPLAIN SELECT id FROM submaps WHERE " + where);
    std::string text;
    REQUIRE(pg::forEachRow(q, [&](auto& st) { text += st.columnText(0) + "\n"; }).ok());
    return text;
  };
  CHECK_THAT(plan("footprint_w && ST_MakeEnvelope(11, -2, 20, 5)"),
             Catch::Contains("submaps_footprint_w"));
  CHECK_THAT(plan("box_w &&& ST_MakeLine(ST_MakePoint(11, -2, 1), ST_MakePoint(20, 5, 1.5))"),
             Catch::Contains("submaps_box_w"));
}
