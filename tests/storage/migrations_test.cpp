#include "migrations.hpp"

#include <catch2/catch.hpp>

#include "database.hpp"
#include "fixtures.hpp"
#include "support/temp_dir.hpp"
#include "ta/storage/atlas.hpp"

using namespace ta;

namespace {

// The column names of `table` in the atlas file at `path`, joined by ", ".
std::string columnList(const std::string& path, const std::string& table) {
  sqlite3* db = nullptr;
  REQUIRE(sqlite3_open(path.c_str(), &db) == SQLITE_OK);
  sqlite3_stmt* st = nullptr;
  const std::string sql = "SELECT name FROM pragma_table_info('" + table + "') ORDER BY cid";
  REQUIRE(sqlite3_prepare_v2(db, sql.c_str(), -1, &st, nullptr) == SQLITE_OK);
  std::string out;
  while (sqlite3_step(st) == SQLITE_ROW) {
    if (!out.empty()) out += ", ";
    out += reinterpret_cast<const char*>(sqlite3_column_text(st, 0));
  }
  sqlite3_finalize(st);
  sqlite3_close(db);
  return out;
}

// One read of a submap column straight from the file, as SQL sees it.
struct RawError {
  double measured_error_m = 0;
  double point_error_m = 0;
  bool surface_is_null = false;
};
RawError rawErrors(const std::string& path, std::int64_t id) {
  sqlite3* db = nullptr;
  REQUIRE(sqlite3_open(path.c_str(), &db) == SQLITE_OK);
  sqlite3_stmt* st = nullptr;
  REQUIRE(sqlite3_prepare_v2(db,
                             "SELECT measured_error_m, point_error_m, surface_error_m IS NULL "
                             "FROM submaps WHERE id = ?",
                             -1, &st, nullptr) == SQLITE_OK);
  sqlite3_bind_int64(st, 1, id);
  REQUIRE(sqlite3_step(st) == SQLITE_ROW);
  RawError r{sqlite3_column_double(st, 0), sqlite3_column_double(st, 1),
             sqlite3_column_int(st, 2) != 0};
  sqlite3_finalize(st);
  sqlite3_close(db);
  return r;
}

}  // namespace

namespace {

// Runs `sql` on the file at `path` through a connection with the atlas's SQL
// functions (ta_sha256, ta_sha256_fields), which migrations from 0007 on call.
void execWithAtlasFunctions(const std::string& path, const std::string& sql) {
  auto db = ta::storage::Database::open(path, ta::storage::Database::Mode::kReadWriteCreate);
  REQUIRE(db.ok());
  const auto run = (*db)->exec(sql, "test");
  INFO((run.ok() ? "" : run.error().message()));
  REQUIRE(run.ok());
}

}  // namespace

TEST_CASE("migrations are numbered from 1 without gaps and each carries SQL") {
  const auto& m = storage::migrations();
  REQUIRE(m.size() >= 5);
  for (std::size_t i = 0; i < m.size(); ++i) {
    CHECK(m[i].version == static_cast<int>(i + 1));
    CHECK(std::string(m[i].sql).size() > 20);
  }
  CHECK(storage::Atlas::latestSchemaVersion() == m.back().version);
}

TEST_CASE("an atlas at every earlier schema version opens, is migrated, and keeps its data") {
  const auto& m = storage::migrations();
  for (int version = 0; version < static_cast<int>(m.size()); ++version) {
    test::TempDir dir;
    const std::string path = (dir.path() / "old.db").string();
    std::string sql;
    for (int i = 0; i < version; ++i) sql += m[static_cast<std::size_t>(i)].sql;
    sql += "PRAGMA user_version = " + std::to_string(version) + ";";
    execWithAtlasFunctions(path, sql);
    sql.clear();
    // Data an atlas of that version could hold. From 0003 on, a submap: one
    // stored by today's code, copied in through the columns the old schema
    // has, with a measured error of its own to follow through the migration.
    const bool has_submaps = version >= 3;
    constexpr double kOldMeasuredM = 0.0042;
    if (has_submaps) {
      const std::string fresh = (dir.path() / "fresh.db").string();
      {
        auto made = storage::Atlas::open(fresh);
        REQUIRE(made.ok());
        test::addSquare(**made, 1, test::poseAt(3, 4));
      }
      sql += "ATTACH '" + fresh + "' AS fresh;";
      for (const char* table : {"scans", "submaps", "submap_meshes"}) {
        const std::string columns = columnList(path, table);
        sql += std::string("INSERT INTO ") + table + " (" + columns + ") SELECT " + columns +
               " FROM fresh." + table + ";";
      }
      sql += "UPDATE submaps SET measured_error_m = " + std::to_string(kOldMeasuredM) + ";";
      // From 0006 on the row holds direction (a) itself.
      if (version >= 6)
        sql += "UPDATE submaps SET point_error_m = " + std::to_string(kOldMeasuredM) + ";";
      sql += "DETACH fresh;";
    }
    if (version >= 1)
      sql += "INSERT INTO atlas_info VALUES ('created_by', 'v" + std::to_string(version) + "');";
    // From 0007 on the runner keeps the version in atlas_info too.
    if (version >= 7) {
      sql += "INSERT INTO atlas_info VALUES ('schema_version', '" + std::to_string(version) + "');";
    }
    if (version >= 2) {
      sql +=
          "INSERT INTO scans (scan_id, rover_id, captured_at_ms, received_at_ms, sidecar, "
          "point_count, "
          "payload_sha256, status, updated_at_ms) VALUES (zeroblob(16), 'r', 1, 2, '{}', 0, "
          "zeroblob(32), "
          "'failed', 3);";
    }
    // From 0008 on, writes to submaps fire triggers that call the atlas's functions.
    if (version >= 8) {
      execWithAtlasFunctions(path, sql);
    } else {
      test::rawExec(path, sql);
    }
    INFO("from version " << version);
    auto atlas = storage::Atlas::open(path);
    REQUIRE(atlas.ok());
    CHECK((*atlas)->schemaVersion().value() == storage::Atlas::latestSchemaVersion());
    auto summary = (*atlas)->summary();
    REQUIRE(summary.ok());
    CHECK(summary->scans_failed == (version >= 2 ? 1u : 0u));
    // Every table of the latest schema is usable.
    CHECK((*atlas)->listTokens().ok());
    CHECK((*atlas)->listModels().ok());
    CHECK((*atlas)->graphEdges().ok());
    CHECK((*atlas)->site().ok());
    CHECK((*atlas)->demInfo().ok());
    // 0013: a claim's token and lease end on every scan row, NULL where
    // no claim holds one.
    CHECK_THAT(columnList(path, "scans"), Catch::EndsWith("claim_token, lease_expires_at_ms"));
    // 0014: the GIS view, one row per submap.
    CHECK(test::rawCount(path, "SELECT count(*) FROM submap_footprints") == (has_submaps ? 1 : 0));
    // 0010: no levels until `atlas levels set` asks for them.
    CHECK((*atlas)->levelMaxErrors().value().empty());
    // 0011: the shipped "default" profile, RoverProfile's defaults.
    auto profiles = (*atlas)->profiles();
    REQUIRE(profiles.ok());
    REQUIRE(profiles->size() == 1);
    CHECK(profiles->front().name == "default");
    CHECK(profiles->front().profile.max_slope_deg == traverse::RoverProfile{}.max_slope_deg);
    CHECK(profiles->front().profile.wheel_m == traverse::RoverProfile{}.wheel_m);
    auto report = (*atlas)->check();
    REQUIRE(report.ok());
    CHECK(report->ok());
    CHECK(report->submaps_checked == (has_submaps ? 1u : 0u));
    if (!has_submaps) continue;
    // The submap keeps its row: direction (a) is what measured_error_m held,
    // direction (b) is unknown, so it is one-way only.
    auto page = (*atlas)->querySubmaps({});
    REQUIRE(page.ok());
    REQUIRE(page->submaps.size() == 1);
    const storage::SubmapRecord& s = page->submaps.front();
    CHECK(s.measured_error_m == kOldMeasuredM);
    // 0012: the open filled its height grid (check compared it with its mesh's).
    CHECK(test::rawCount(path, "SELECT count(*) FROM submap_heights") == 1);
    CHECK(s.point_error_m == kOldMeasuredM);
    CHECK_FALSE(s.surface_error_m.has_value());
    const RawError raw = rawErrors(path, s.id.value);
    CHECK(raw.point_error_m == kOldMeasuredM);
    CHECK(raw.surface_is_null);
    // A submap stored before 0010 has its own mesh as its one level, and it
    // serves any request.
    auto levels = (*atlas)->submapLevels(s.id);
    REQUIRE(levels.ok());
    REQUIRE(levels->size() == 1);
    CHECK_FALSE(levels->front().coarse);
    CHECK(levels->front().max_error_m == s.max_error_m);
    auto coarse = (*atlas)->submapLevelMesh(s.id, 1.0);
    REQUIRE(coarse.ok());
    CHECK_FALSE(coarse->level.coarse);
    CHECK(coarse->mesh_s.triangleCount() == s.counts.triangles);
    REQUIRE(report->warnings.size() == 1);
    CHECK(report->warnings[0].where == "submap " + std::to_string(s.id.value));
    CHECK_THAT(report->warnings[0].detail, Catch::Contains("one-way only"));
  }
}
