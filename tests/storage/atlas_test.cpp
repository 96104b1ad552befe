#include "ta/storage/atlas.hpp"

#include <sqlite3.h>

#include <catch2/catch.hpp>
#include <fstream>

#include "fixtures.hpp"
#include "support/temp_dir.hpp"

namespace {

int rawUserVersion(const std::string& path) {
  sqlite3* db = nullptr;
  REQUIRE(sqlite3_open(path.c_str(), &db) == SQLITE_OK);
  sqlite3_stmt* st = nullptr;
  REQUIRE(sqlite3_prepare_v2(db, "PRAGMA user_version", -1, &st, nullptr) == SQLITE_OK);
  REQUIRE(sqlite3_step(st) == SQLITE_ROW);
  const int v = sqlite3_column_int(st, 0);
  sqlite3_finalize(st);
  sqlite3_close(db);
  return v;
}

void rawExec(const std::string& path, const char* sql) {
  sqlite3* db = nullptr;
  REQUIRE(sqlite3_open(path.c_str(), &db) == SQLITE_OK);
  REQUIRE(sqlite3_exec(db, sql, nullptr, nullptr, nullptr) == SQLITE_OK);
  sqlite3_close(db);
}

}  // namespace

TEST_CASE("a new atlas is created at the latest schema version", "[backends]") {
  ta::test::TempDir dir;
  const std::string path = (dir.path() / "a.db").string();
  CHECK(ta::storage::Atlas::latestSchemaVersion() >= 1);
  {
    auto atlas = ta::test::openAtlas(path);
    REQUIRE(atlas.ok());
    CHECK((*atlas)->schemaVersion().value() == ta::storage::Atlas::latestSchemaVersion());
  }
  // Reopening applies nothing twice.
  auto again = ta::test::openAtlas(path);
  REQUIRE(again.ok());
  CHECK((*again)->schemaVersion().value() == ta::storage::Atlas::latestSchemaVersion());
  CHECK((*again)->check().value().ok());
}

TEST_CASE("a new SQLite atlas keeps its schema version in the file header") {
  ta::test::TempDir dir;
  const std::string path = (dir.path() / "a.db").string();
  REQUIRE(ta::storage::Atlas::open(path).ok());
  CHECK(rawUserVersion(path) == ta::storage::Atlas::latestSchemaVersion());
}

TEST_CASE("an empty SQLite file at version 0 is migrated") {
  ta::test::TempDir dir;
  const std::string path = (dir.path() / "v0.db").string();
  rawExec(path, "CREATE TABLE unrelated(x); DROP TABLE unrelated;");
  REQUIRE(rawUserVersion(path) == 0);
  REQUIRE(ta::storage::Atlas::open(path).ok());
  CHECK(rawUserVersion(path) == ta::storage::Atlas::latestSchemaVersion());
}

TEST_CASE("an atlas newer than the program is refused and left as it was") {
  ta::test::TempDir dir;
  const std::string path = (dir.path() / "new.db").string();
  // From version 7 on an atlas keeps its version in atlas_info as well as in
  // the file header; a header alone saying 9999 is damage (checksums_test).
  rawExec(path,
          "CREATE TABLE atlas_info (key TEXT PRIMARY KEY, value TEXT NOT NULL) STRICT; "
          "INSERT INTO atlas_info VALUES ('schema_version', '9999'); PRAGMA user_version = 9999;");
  const auto atlas = ta::storage::Atlas::open(path);
  REQUIRE_FALSE(atlas.ok());
  CHECK(atlas.error().code == ta::ErrorCode::kUnsupported);
  CHECK_THAT(atlas.error().detail, Catch::Contains("9999"));
  CHECK(rawUserVersion(path) == 9999);
}

TEST_CASE("a file that is not an atlas is reported as corrupt, not overwritten") {
  ta::test::TempDir dir;
  const auto path = dir.path() / "junk.db";
  std::ofstream(path) << std::string(4096, 'x');
  const auto atlas = ta::storage::Atlas::open(path.string());
  REQUIRE_FALSE(atlas.ok());
  CHECK(atlas.error().code == ta::ErrorCode::kCorrupt);
  std::ifstream in(path);
  std::string content((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  CHECK(content == std::string(4096, 'x'));
}

TEST_CASE("opening without create fails cleanly when the file is missing") {
  ta::test::TempDir dir;
  const auto atlas =
      ta::storage::Atlas::open((dir.path() / "missing.db").string(), {.create = false});
  REQUIRE_FALSE(atlas.ok());
  CHECK(atlas.error().code == ta::ErrorCode::kIo);
  CHECK_FALSE(std::filesystem::exists(dir.path() / "missing.db"));
}

TEST_CASE("an in-memory atlas cannot be opened read-only") {
  const auto atlas = ta::storage::Atlas::open(":memory:", {.read_only = true});
  REQUIRE_FALSE(atlas.ok());
  CHECK(atlas.error().code == ta::ErrorCode::kInvalid);
}
