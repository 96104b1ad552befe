#include "migrations.hpp"

#include <catch2/catch.hpp>

#include "fixtures.hpp"
#include "support/temp_dir.hpp"
#include "ta/storage/atlas.hpp"

using namespace ta;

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
    // Data an atlas of that version could hold.
    if (version >= 1)
      sql += "INSERT INTO atlas_info VALUES ('created_by', 'v" + std::to_string(version) + "');";
    if (version >= 2) {
      sql +=
          "INSERT INTO scans (scan_id, rover_id, captured_at_ms, received_at_ms, sidecar, "
          "point_count, "
          "payload_sha256, status, updated_at_ms) VALUES (zeroblob(16), 'r', 1, 2, '{}', 0, "
          "zeroblob(32), "
          "'failed', 3);";
    }
    test::rawExec(path, sql);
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
    auto report = (*atlas)->check();
    REQUIRE(report.ok());
    CHECK(report->ok());
  }
}
