// Stored statistics are those of the decoded mesh at the submap's current
// pose, whoever writes them (ingest, pose edit, the recompute on open;
// compaction in compact_test.cpp).
#include <sqlite3.h>

#include <catch2/catch.hpp>
#include <numbers>
#include <string>

#include "damage.hpp"
#include "fixtures.hpp"
#include "support/sanitized.hpp"
#include "support/temp_dir.hpp"
#include "ta/meshing/statistics.hpp"
#include "ta/storage/atlas.hpp"
#include "ta/storage/ingest.hpp"

using namespace ta;

namespace {

storage::SubmapRecord ingest(storage::Atlas& atlas, const Scan& scan) {
  REQUIRE(atlas.enqueueScan(scan, 1).ok());
  auto out = storage::processNextScan(atlas, {});
  REQUIRE(out.ok());
  REQUIRE(out->has_value());
  REQUIRE((*out)->submap);
  return *(*out)->submap;
}

// What every writer stores: the statistics of the decoded mesh at pose.
meshing::ScanStatistics decodedAt(storage::Atlas& atlas, const storage::SubmapRecord& r,
                                  const Pose& T_WS) {
  auto mesh = atlas.submapMesh(r.id);
  REQUIRE(mesh.ok());
  meshing::StatisticsParams params;
  params.slope_bin_deg = r.statistics.slope_histogram.bin_deg;
  return meshing::storedMeshStatistics(*mesh, T_WS, r.sensor, params,
                                       r.statistics.effective_range_m,
                                       r.statistics.slope_histogram_full);
}

// Every column of a submaps row, typed and byte for byte, read by a
// connection of its own.
std::string rowBytes(const std::string& path, std::int64_t id) {
  sqlite3* db = nullptr;
  REQUIRE(sqlite3_open_v2(path.c_str(), &db, SQLITE_OPEN_READONLY, nullptr) == SQLITE_OK);
  sqlite3_stmt* st = nullptr;
  REQUIRE(sqlite3_prepare_v2(db, "SELECT * FROM submaps WHERE id = ?", -1, &st, nullptr) ==
          SQLITE_OK);
  sqlite3_bind_int64(st, 1, id);
  REQUIRE(sqlite3_step(st) == SQLITE_ROW);
  std::string out;
  for (int c = 0; c < sqlite3_column_count(st); ++c) {
    out += std::to_string(sqlite3_column_type(st, c)) + ":";
    const auto* bytes = static_cast<const char*>(sqlite3_column_blob(st, c));
    out.append(bytes ? bytes : "", static_cast<std::size_t>(sqlite3_column_bytes(st, c)));
    out += '|';
  }
  sqlite3_finalize(st);
  sqlite3_close(db);
  return out;
}

std::size_t scanPoints() {
  return test::kSanitized ? 2000 : 6000;
}

}  // namespace

TEST_CASE(
    "ingest stores the statistics of the decoded mesh, a pose edit to the submap's own pose "
    "changes nothing, and away and back gives the first figures to the bit",
    "[backends]") {
  auto atlas = test::memoryAtlas();
  const auto stored = ingest(*atlas, test::simScan(1, 22.0, 15.0, 0.0, scanPoints()));
  CHECK(stored.statistics == decodedAt(*atlas, stored, stored.T_WS));

  auto same = atlas->updateSubmapPose(stored.id, stored.T_WS, stored.version);
  REQUIRE(same.ok());
  CHECK(same->version == stored.version);
  CHECK(same->statistics == stored.statistics);

  // Away and back: the figures of the first pose again, to the bit.
  Pose turned = stored.T_WS;
  turned.rotation =
      Eigen::Quaterniond(Eigen::AngleAxisd(20 * std::numbers::pi / 180, Eigen::Vector3d::UnitX())) *
      turned.rotation;
  auto away = atlas->updateSubmapPose(stored.id, turned);
  REQUIRE(away.ok());
  CHECK(away->statistics.mean_slope_deg != stored.statistics.mean_slope_deg);
  CHECK(away->statistics == decodedAt(*atlas, stored, turned));
  auto back = atlas->updateSubmapPose(stored.id, stored.T_WS);
  REQUIRE(back.ok());
  CHECK(back->version == stored.version + 2);
  CHECK(back->statistics == stored.statistics);
  CHECK(back->classification->terrain_class == stored.classification->terrain_class);
}

TEST_CASE("a pose edit to a submap's own pose changes no byte of its SQLite row") {
  test::TempDir dir;
  const std::string path = (dir.path() / "atlas.db").string();
  auto atlas = storage::Atlas::open(path);
  REQUIRE(atlas.ok());
  const auto stored = ingest(**atlas, test::simScan(1, 22.0, 15.0, 0.0, scanPoints()));
  const std::string before = rowBytes(path, stored.id.value);
  auto same = (*atlas)->updateSubmapPose(stored.id, stored.T_WS, stored.version);
  REQUIRE(same.ok());
  CHECK(rowBytes(path, stored.id.value) == before);
}

TEST_CASE("opening an atlas whose statistics predate the decoded-mesh rule recomputes them, once",
          "[backends]") {
  test::TempDir dir;
  const std::string path = (dir.path() / "atlas.db").string();
  storage::SubmapRecord stored;
  {
    auto atlas = test::openAtlas(path);
    REQUIRE(atlas.ok());
    stored = ingest(**atlas, test::simScan(1, 22.0, 15.0, 0.0, scanPoints()));
  }
  // As an older build left it: figures of another mesh, no statistics version.
  test::tamper(path,
               "UPDATE submaps SET mean_slope_deg = 99, total_area_m2 = 1; "
               "DELETE FROM atlas_info WHERE key = 'statistics_version'");
  {
    auto atlas = test::openAtlas(path);
    REQUIRE(atlas.ok());
    auto now = (*atlas)->submap(stored.id);
    REQUIRE(now.ok());
    CHECK(now->statistics == stored.statistics);
    CHECK(now->version == stored.version + 1);
    REQUIRE(now->classification);
    CHECK(now->classification->terrain_class == stored.classification->terrain_class);
  }
  // Once: with the version recorded, open leaves stored figures alone.
  test::tamper(path, "UPDATE submaps SET mean_slope_deg = 99");
  auto atlas = test::openAtlas(path);
  REQUIRE(atlas.ok());
  CHECK((*atlas)->submap(stored.id)->statistics.mean_slope_deg == 99);
}

TEST_CASE("the recompute on open leaves a row it cannot measure as it is, and the atlas opens",
          "[backends]") {
  test::TempDir dir;
  const std::string path = (dir.path() / "atlas.db").string();
  SubmapId id;
  {
    auto atlas = test::openAtlas(path);
    REQUIRE(atlas.ok());
    id = test::addSquare(**atlas, 1, test::poseAt(0, 0), 2.0).id;
  }
  // A bin width no histogram has (7 does not divide 90), as damage would leave it.
  test::tamper(path,
               "UPDATE submaps SET slope_bin_deg = 7, mean_slope_deg = 42; "
               "DELETE FROM atlas_info WHERE key = 'statistics_version'");
  auto atlas = test::openAtlas(path);
  REQUIRE(atlas.ok());
  auto s = (*atlas)->submap(id);
  REQUIRE(s.ok());
  CHECK(s->statistics.mean_slope_deg == 42);
  CHECK(s->version == 1);
  // A pose edit cannot measure it either, and says so.
  CHECK((*atlas)->updateSubmapPose(id, test::poseAt(1, 0)).error().code == ErrorCode::kCorrupt);
}

TEST_CASE(
    "the recompute on open leaves a row that fails its checksum as it is, recomputes the others "
    "and opens",
    "[backends]") {
  test::TempDir dir;
  const std::string path = (dir.path() / "atlas.db").string();
  SubmapId damaged, other;
  double other_slope = 0;
  {
    auto atlas = test::openAtlas(path);
    REQUIRE(atlas.ok());
    damaged = test::addSquare(**atlas, 1, test::poseAt(0, 0), 2.0).id;
    const auto second = test::addSquare(**atlas, 2, test::poseAt(5, 0), 2.0);
    other = second.id;
    other_slope = second.statistics.mean_slope_deg;
  }
  // Figures an older build left, then a flipped bit in the first row's
  // histogram (after the update: the checksum triggers would mend it).
  test::tamper(path,
               "UPDATE submaps SET mean_slope_deg = 42; "
               "DELETE FROM atlas_info WHERE key = 'statistics_version'");
  test::damageBlob(path, "submaps", "slope_counts", damaged.value, 0);
  auto atlas = test::openAtlas(path);
  REQUIRE(atlas.ok());
  CHECK((*atlas)->submap(damaged).error().code == ErrorCode::kCorrupt);
  auto now = (*atlas)->submap(other);
  REQUIRE(now.ok());
  CHECK(now->statistics.mean_slope_deg == other_slope);
  auto report = (*atlas)->check();
  REQUIRE(report.ok());
  REQUIRE(report->issues.size() == 1);
  CHECK(report->issues[0].where == "submap " + std::to_string(damaged.value));
}
