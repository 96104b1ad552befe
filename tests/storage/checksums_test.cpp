// Checksums on every stored blob (schema/0007) and an atlas whose schema
// version disagrees with itself (issue 20, findings 4 and 8).
#include <catch2/catch.hpp>
#include <cmath>
#include <fstream>

#include "damage.hpp"
#include "fixtures.hpp"
#include "migrations.hpp"
#include "support/temp_dir.hpp"
#include "ta/storage/atlas.hpp"
#include "ta/storage/dem.hpp"

using namespace ta;
using storage::Atlas;

namespace {

// 300 x 20 cells of 1 m from (0, 0): two tiles, (0, 0) and (256, 0), of
// heights 10 + col / 100.
DemGrid twoTileDem() {
  DemGrid g;
  g.cell_m = 1;
  g.ncols = 300;
  g.nrows = 20;
  for (std::size_t r = 0; r < g.nrows; ++r) {
    for (std::size_t c = 0; c < g.ncols; ++c)
      g.heights_m.push_back(static_cast<float>(10 + static_cast<double>(c) / 100));
  }
  return g;
}

// Overwrites `bytes` at `offset` of the file, as damage to its header would.
void patchFile(const std::string& path, std::streamoff offset, const std::string& bytes) {
  std::fstream f(path, std::ios::in | std::ios::out | std::ios::binary);
  REQUIRE(f);
  f.seekp(offset);
  f.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  REQUIRE(f);
}

// A fresh atlas file at the latest version, closed (its WAL checkpointed).
std::string freshAtlas(const test::TempDir& dir) {
  const std::string path = (dir.path() / "a.db").string();
  auto atlas = Atlas::open(path);
  REQUIRE(atlas.ok());
  return path;
}

}  // namespace

TEST_CASE("a DEM tile with a flipped byte is refused as corrupt, naming the tile", "[backends]") {
  test::TempDir dir;
  const std::string path = (dir.path() / "a.db").string();
  {
    auto atlas = test::openAtlas(path);
    REQUIRE(atlas.ok());
    REQUIRE((*atlas)->importDem(twoTileDem(), "two.asc").ok());
    auto report = (*atlas)->check();
    REQUIRE(report.ok());
    CHECK(report->ok());
    CHECK(report->dem_tiles_checked == 2);
  }
  // The high byte of cell (256 + 3, 0)'s float: served, it would be a height
  // off by orders of magnitude.
  test::damageDemTile(path, 256, 0, 4 * 3 + 3);
  auto atlas = test::openAtlas(path);
  REQUIRE(atlas.ok());
  auto dem = (*atlas)->dem();
  REQUIRE_FALSE(dem.ok());
  CHECK(dem.error().code == ErrorCode::kCorrupt);
  CHECK(dem.error().where == "dem tile (256, 0)");
  CHECK(dem.error().detail == "heights fail their checksum");
  // The elevation query falls back to the DEM: it answers the error, not a number.
  auto z = (*atlas)->elevationAt(259.5, 0.5);
  REQUIRE_FALSE(z.ok());
  CHECK(z.error().code == ErrorCode::kCorrupt);
  CHECK(z.error().where == "dem tile (256, 0)");
  auto report = (*atlas)->check();
  REQUIRE(report.ok());
  CHECK(report->dem_tiles_checked == 2);
  REQUIRE(report->issues.size() == 1);
  CHECK(report->issues[0].where == "dem tile (256, 0)");
  CHECK(report->issues[0].detail == "heights fail their checksum");
}

TEST_CASE(
    "the migration to version 7 checksums the DEM tiles stored before it, damage done before it "
    "cannot be detected") {
  test::TempDir dir;
  const std::string path = (dir.path() / "old.db").string();
  const auto& m = storage::migrations();
  std::string sql;
  for (const auto& migration : m) {
    if (migration.version < 7) sql += migration.sql;
  }
  sql += "PRAGMA user_version = 6;";
  sql += "INSERT INTO dem VALUES (1, 0, 0, 1, 300, 20, 256, 'two.asc', 1);";
  test::rawExec(path, sql);
  // The tiles as a version-6 atlas stored them, the second one already
  // damaged (its cell (256, 0) changed) before the migration runs.
  std::vector<storage::DemTile> tiles = storage::tileDem(twoTileDem(), 256);
  REQUIRE(tiles.size() == 2);
  tiles[1].bytes[3] ^= 0x01;
  {
    sqlite3* db = nullptr;
    REQUIRE(sqlite3_open(path.c_str(), &db) == SQLITE_OK);
    for (const auto& t : tiles) {
      sqlite3_stmt* st = nullptr;
      REQUIRE(sqlite3_prepare_v2(db, "INSERT INTO dem_tiles VALUES (?, ?, ?, ?, ?)", -1, &st,
                                 nullptr) == SQLITE_OK);
      sqlite3_bind_int64(st, 1, static_cast<std::int64_t>(t.col0));
      sqlite3_bind_int64(st, 2, static_cast<std::int64_t>(t.row0));
      sqlite3_bind_int64(st, 3, static_cast<std::int64_t>(t.cols));
      sqlite3_bind_int64(st, 4, static_cast<std::int64_t>(t.rows));
      sqlite3_bind_blob(st, 5, t.bytes.data(), static_cast<int>(t.bytes.size()), SQLITE_TRANSIENT);
      REQUIRE(sqlite3_step(st) == SQLITE_DONE);
      sqlite3_finalize(st);
    }
    sqlite3_close(db);
  }
  auto atlas = Atlas::open(path);
  REQUIRE(atlas.ok());
  CHECK((*atlas)->schemaVersion().value() == Atlas::latestSchemaVersion());
  auto report = (*atlas)->check();
  REQUIRE(report.ok());
  CHECK(report->dem_tiles_checked == 2);
  CHECK(report->ok());  // the damage is inside what the migration hashed
  auto dem = (*atlas)->dem();
  REQUIRE(dem.ok());
  REQUIRE(dem->has_value());
  CHECK((*dem)->heights_m[0] == twoTileDem().heights_m[0]);
  CHECK((*dem)->heights_m[256] != twoTileDem().heights_m[256]);
  // Damage after the migration is caught.
  atlas->reset();
  test::flipDemTileByte(path, 0, 0, 1);
  atlas = Atlas::open(path);
  REQUIRE(atlas.ok());
  auto damaged = (*atlas)->dem();
  REQUIRE_FALSE(damaged.ok());
  CHECK(damaged.error().where == "dem tile (0, 0)");
}

TEST_CASE("a damaged schema version in the file header is refused as corrupt, never as newer") {
  test::TempDir dir;
  const std::string path = freshAtlas(dir);
  for (const int bad :
       {9999, Atlas::latestSchemaVersion() + 1, -1, 0, 3, Atlas::latestSchemaVersion() - 1}) {
    INFO("user_version " << bad);
    test::rawExec(path, "PRAGMA user_version = " + std::to_string(bad));
    for (const bool read_only : {false, true}) {
      auto atlas = Atlas::open(path, {.create = false, .read_only = read_only});
      REQUIRE_FALSE(atlas.ok());
      CHECK(atlas.error().code == ErrorCode::kCorrupt);
      CHECK_THAT(atlas.error().detail,
                 Catch::StartsWith("the file header says schema version " + std::to_string(bad)));
      CHECK_THAT(atlas.error().detail, !Catch::Contains("upgrade"));
      CHECK_THAT(atlas.error().detail, Catch::Contains("restore the atlas from a backup"));
    }
  }
  // Nothing was migrated over it: put back, it opens as it was.
  test::rawExec(path, "PRAGMA user_version = " + std::to_string(Atlas::latestSchemaVersion()));
  auto atlas = Atlas::open(path);
  REQUIRE(atlas.ok());
  CHECK((*atlas)->check()->ok());
}

TEST_CASE("a header that moved to a lower version names the version its tables are") {
  test::TempDir dir;
  const std::string path = freshAtlas(dir);
  test::rawExec(path, "PRAGMA user_version = 3");
  auto atlas = Atlas::open(path);
  REQUIRE_FALSE(atlas.ok());
  CHECK(atlas.error().detail ==
        "the file header says schema version 3 but its tables are those of version " +
            std::to_string(Atlas::latestSchemaVersion()) +
            ": the file is damaged; restore the atlas from a backup");
}

TEST_CASE("a damaged schema version row is refused as corrupt") {
  test::TempDir dir;
  const std::string path = freshAtlas(dir);
  const std::string latest = std::to_string(Atlas::latestSchemaVersion());
  for (const char* value : {"80", "x", ""}) {
    INFO("row '" << value << "'");
    test::rawExec(path, std::string("UPDATE atlas_info SET value = '") + value +
                            "' WHERE key = 'schema_version'");
    auto atlas = Atlas::open(path);
    REQUIRE_FALSE(atlas.ok());
    CHECK(atlas.error().code == ErrorCode::kCorrupt);
    CHECK(atlas.error().detail == "the file header says schema version " + latest +
                                      " but its schema_version row says '" + value +
                                      "': the file is damaged; restore the atlas from a backup");
  }
  test::rawExec(path, "DELETE FROM atlas_info WHERE key = 'schema_version'");
  auto atlas = Atlas::open(path);
  REQUIRE_FALSE(atlas.ok());
  CHECK(atlas.error().code == ErrorCode::kCorrupt);
  CHECK_THAT(atlas.error().detail, Catch::Contains("it has no schema_version row"));
}

TEST_CASE("an atlas whose header and row agree on a newer version asks for an upgrade") {
  test::TempDir dir;
  const std::string path = freshAtlas(dir);
  test::rawExec(path,
                "PRAGMA user_version = 9999; UPDATE atlas_info SET value = '9999' WHERE key = "
                "'schema_version'");
  auto atlas = Atlas::open(path);
  REQUIRE_FALSE(atlas.ok());
  CHECK(atlas.error().code == ErrorCode::kUnsupported);
  CHECK_THAT(atlas.error().detail, Catch::Contains("upgrade terrain-atlas"));
}

TEST_CASE("a SQLite header of an unknown schema format is refused as corrupt") {
  test::TempDir dir;
  const std::string path = freshAtlas(dir);
  // Offset 44: the schema format number, 1 to 4 (https://sqlite.org/fileformat.html).
  patchFile(path, 44, std::string("\0\0\0\x09", 4));
  for (const bool read_only : {false, true}) {
    auto atlas = Atlas::open(path, {.create = false, .read_only = read_only});
    REQUIRE_FALSE(atlas.ok());
    CHECK(atlas.error().code == ErrorCode::kCorrupt);
    CHECK_THAT(atlas.error().detail, Catch::Contains("unsupported file format"));
  }
  patchFile(path, 0, "Not SQLite at all");
  auto atlas = Atlas::open(path, {.create = false});
  REQUIRE_FALSE(atlas.ok());
  CHECK(atlas.error().code == ErrorCode::kCorrupt);
}

TEST_CASE("a SQLite file that is not an atlas is refused, not migrated") {
  test::TempDir dir;
  const std::string path = (dir.path() / "other.db").string();
  test::rawExec(path, "CREATE TABLE notes (id INTEGER PRIMARY KEY, text TEXT)");
  auto atlas = Atlas::open(path);
  REQUIRE_FALSE(atlas.ok());
  CHECK(atlas.error().code == ErrorCode::kCorrupt);
  CHECK_THAT(atlas.error().detail,
             Catch::Contains("its tables are those of no schema version this program knows"));
}

TEST_CASE(
    "a submap row's slope histogram or covariance with a flipped bit is refused as corrupt, "
    "naming the submap, on every read and by atlas check",
    "[backends]") {
  test::TempDir dir;
  const std::string path = (dir.path() / "a.db").string();
  SubmapId id{};
  {
    auto atlas = test::openAtlas(path);
    REQUIRE(atlas.ok());
    Pose pose = test::poseAt(0, 0);
    pose.covariance = Eigen::Matrix<double, 6, 6>::Identity() * 0.01;
    id = test::addSquare(**atlas, 1, pose).id;
    REQUIRE((*atlas)->check()->ok());
  }
  const std::string where = "submap " + std::to_string(id.value);
  // Byte 0 is the lowest of a little-endian value: the area fraction moves
  // by 1e-16 and the covariance's first variance as little (the sums and the
  // symmetry still hold), the count from 2 to 88 triangles.
  const char* column = GENERATE("slope_counts", "slope_area_fraction", "slope_area_fraction_full",
                                "pose_covariance");
  INFO(column);
  test::damageBlob(path, "submaps", column, id.value, 0);
  auto atlas = test::openAtlas(path);
  REQUIRE(atlas.ok());
  const std::string detail = "pose covariance or slope histograms fail their checksum";
  auto record = (*atlas)->submap(id);
  REQUIRE_FALSE(record.ok());
  CHECK(record.error().code == ErrorCode::kCorrupt);
  CHECK(record.error().where == where);
  CHECK(record.error().detail == detail);
  storage::RegionQuery everywhere;
  auto page = (*atlas)->querySubmaps(everywhere);
  REQUIRE_FALSE(page.ok());
  CHECK(page.error().where == where);
  auto report = (*atlas)->check();
  REQUIRE(report.ok());
  REQUIRE(report->issues.size() == 1);
  CHECK(report->issues[0].where == where);
  CHECK(report->issues[0].detail == detail);
}

TEST_CASE("atlas check reports a submap's damaged mesh blob beside its damaged row", "[backends]") {
  test::TempDir dir;
  const std::string path = (dir.path() / "a.db").string();
  SubmapId id{};
  {
    auto atlas = test::openAtlas(path);
    REQUIRE(atlas.ok());
    id = test::addSquare(**atlas, 1, test::poseAt(0, 0)).id;
  }
  test::damageBlob(path, "submaps", "slope_counts", id.value, 0);
  test::damageBlob(path, "submap_meshes", "mesh_draco", id.value, 5);
  auto atlas = test::openAtlas(path);
  REQUIRE(atlas.ok());
  auto report = (*atlas)->check();
  REQUIRE(report.ok());
  REQUIRE(report->issues.size() == 2);
  CHECK(report->issues[0].detail == "pose covariance or slope histograms fail their checksum");
  CHECK(report->issues[1].detail == "mesh blob fails its checksum");
}

TEST_CASE(
    "a pose edit rewrites the row's checksum, so an edited submap reads back whole and still "
    "checks",
    "[backends]") {
  auto atlas = test::memoryAtlas();
  const auto stored = test::addSquare(*atlas, 1, test::poseAt(0, 0));
  Pose moved = test::poseAt(3, 4);
  moved.covariance = Eigen::Matrix<double, 6, 6>::Identity() * 0.04;
  REQUIRE(atlas->updateSubmapPose(stored.id, moved, stored.version).ok());
  auto again = atlas->submap(stored.id);
  REQUIRE(again.ok());
  REQUIRE(again->T_WS.covariance.has_value());
  CHECK((*again->T_WS.covariance)(0, 0) == 0.04);
  CHECK(atlas->check()->ok());
}

TEST_CASE("a graph edge's covariance with a flipped bit is refused as corrupt, naming the edge",
          "[backends]") {
  test::TempDir dir;
  const std::string path = (dir.path() / "a.db").string();
  std::int64_t edge_id = 0;
  {
    auto atlas = test::openAtlas(path);
    REQUIRE(atlas.ok());
    const auto a = test::addSquare(**atlas, 1, test::poseAt(0, 0));
    const auto b = test::addSquare(**atlas, 2, test::poseAt(1, 0));
    storage::GraphEdge edge;
    edge.from = a.id;
    edge.to = b.id;
    edge.T_from_to = test::poseAt(1, 0, 0);
    edge.T_from_to.covariance = Eigen::Matrix<double, 6, 6>::Identity() * 0.01;
    edge.source = "icp";
    auto added = (*atlas)->addGraphEdge(edge);
    REQUIRE(added.ok());
    edge_id = *added;
    REQUIRE((*atlas)->graphEdges()->size() == 1);
    REQUIRE((*atlas)->check()->ok());
  }
  test::damageBlob(path, "graph_edges", "covariance", edge_id, 0);
  auto atlas = test::openAtlas(path);
  REQUIRE(atlas.ok());
  const std::string where = "edge " + std::to_string(edge_id);
  auto edges = (*atlas)->graphEdges();
  REQUIRE_FALSE(edges.ok());
  CHECK(edges.error().code == ErrorCode::kCorrupt);
  CHECK(edges.error().where == where);
  CHECK(edges.error().detail == "covariance fails its checksum");
  auto report = (*atlas)->check();
  REQUIRE(report.ok());
  REQUIRE(report->issues.size() == 1);
  CHECK(report->issues[0].where == where);
  CHECK(report->issues[0].detail == "covariance fails its checksum");
}

TEST_CASE(
    "a classification model whose parameters changed on disk is refused as corrupt, even when "
    "they still parse",
    "[backends]") {
  test::TempDir dir;
  const std::string path = (dir.path() / "a.db").string();
  std::string params;
  {
    auto atlas = test::openAtlas(path);
    REQUIRE(atlas.ok());
    auto model = (*atlas)->activeModel();
    REQUIRE(model.ok());
    REQUIRE(model->has_value());
    REQUIRE((*model)->version == 1);
    params = (*model)->params;
  }
  // One digit of a weight becomes another: the JSON is as valid as before.
  const auto digit = params.find_first_of("123456789");
  REQUIRE(digit != std::string::npos);
  test::damageChar(path, "class_models", "params", 1, static_cast<int>(digit),
                   params[digit] == '1' ? '2' : '1');
  auto atlas = test::openAtlas(path);
  REQUIRE(atlas.ok());
  for (const auto& failed : {(*atlas)->activeTerrainModel().error(),
                             (*atlas)->activeModel().error(), (*atlas)->listModels().error()}) {
    CHECK(failed.code == ErrorCode::kCorrupt);
    CHECK(failed.where == "model 1");
    CHECK(failed.detail == "parameters fail their checksum");
  }
  auto report = (*atlas)->check();
  REQUIRE(report.ok());
  REQUIRE(report->issues.size() == 1);
  CHECK(report->issues[0].where == "model 1");
}

TEST_CASE(
    "the migration to version 8 checksums the rows stored before it, and a histogram damaged "
    "before "
    "it is still caught by its sums") {
  test::TempDir dir;
  const std::string path = (dir.path() / "a.db").string();
  SubmapId id{};
  {
    auto atlas = Atlas::open(path);
    REQUIRE(atlas.ok());
    id = test::addSquare(**atlas, 1, test::poseAt(0, 0)).id;
  }
  // Back to version 7 as it was: 0008's triggers and columns gone, and
  // 0009's columns, 0010's table and setting, 0011's and 0012's tables,
  // 0013's columns, 0014's view and 0016's count.
  test::rawExec(
      path,
      "DROP TABLE submap_changes; DROP TRIGGER submap_changes_insert;"
      "DROP TRIGGER submap_changes_update; DROP TRIGGER submap_changes_delete;"
      "DROP VIEW submap_footprints;"
      "ALTER TABLE scans DROP COLUMN claim_token;"
      "ALTER TABLE scans DROP COLUMN lease_expires_at_ms;"
      "DROP TABLE submap_heights; DROP TABLE rover_profiles;"
      "DROP TABLE submap_levels; DELETE FROM atlas_info WHERE key = 'level_max_errors_m';"
      "ALTER TABLE scans DROP COLUMN remesh_target_ratio;"
      "ALTER TABLE scans DROP COLUMN remesh_max_error_m;"
      "ALTER TABLE scans DROP COLUMN remesh_max_range_m;"
      "DROP TRIGGER submaps_blobs_sha256_insert; DROP TRIGGER submaps_blobs_sha256_update;"
      "DROP TRIGGER graph_edges_covariance_sha256_insert;"
      "DROP TRIGGER graph_edges_covariance_sha256_update;"
      "DROP TRIGGER class_models_params_sha256_insert;"
      "DROP TRIGGER class_models_params_sha256_update;"
      "ALTER TABLE submaps DROP COLUMN blobs_sha256;"
      "ALTER TABLE graph_edges DROP COLUMN covariance_sha256;"
      "ALTER TABLE class_models DROP COLUMN params_sha256;"
      "UPDATE atlas_info SET value = '7' WHERE key = 'schema_version';"
      "PRAGMA user_version = 7;");
  test::flipBlobByte(path, "submaps", "slope_counts", id.value, 0);  // 2 triangles -> 88
  auto atlas = Atlas::open(path);
  REQUIRE(atlas.ok());
  CHECK((*atlas)->schemaVersion().value() == Atlas::latestSchemaVersion());
  auto record = (*atlas)->submap(id);
  REQUIRE(record.ok());  // the damage is inside what the migration hashed
  auto report = (*atlas)->check();
  REQUIRE(report.ok());
  REQUIRE(report->issues.size() == 1);
  CHECK(report->issues[0].where == "submap " + std::to_string(id.value));
  CHECK(report->issues[0].detail ==
        "slope histogram: counts add up to 88 triangles, the mesh has 2");
  // Damage after the migration is caught by the checksum.
  atlas->reset();
  test::flipBlobByte(path, "submaps", "slope_area_fraction", id.value, 0);
  atlas = Atlas::open(path);
  REQUIRE(atlas.ok());
  CHECK((*atlas)->submap(id).error().where == "submap " + std::to_string(id.value));
}
