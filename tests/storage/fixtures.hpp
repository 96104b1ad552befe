#pragma once
// Shared fixtures of the storage tests: simulator scans, tiny hand-made
// submaps for index tests, and raw SQLite access to files under test.

#include <sqlite3.h>

#include <array>
#include <catch2/catch.hpp>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <map>
#include <string>
#include <string_view>
#include <vector>

#ifdef TA_TESTS_WITH_PG
#include "support/pg_cluster.hpp"
#endif
#include "ta/meshing/pipeline.hpp"
#include "ta/sim/campaign.hpp"
#include "ta/sim/lidar.hpp"
#include "ta/sim/site.hpp"
#include "ta/storage/atlas.hpp"

namespace ta::test {

inline const sim::Site& site() {
  static const sim::Site s = [] {
    auto built = sim::Site::build({});
    REQUIRE(built.ok());
    return std::move(built).value();
  }();
  return s;
}

// The backend the storage tests run on: SQLite, or PostgreSQL when
// TA_TEST_BACKEND=postgresql (ctest runs the test cases tagged [backends]
// a second time so, tests/CMakeLists.txt), on this process's throwaway
// cluster (support/pg_cluster.hpp). Only the test binaries that link the
// cluster helper (TA_TESTS_WITH_PG, tests/CMakeLists.txt) can.
inline bool onPostgres() {
#ifdef TA_TESTS_WITH_PG
  const char* b = std::getenv("TA_TEST_BACKEND");
  return b && std::string_view(b) == "postgresql";
#else
  return false;
#endif
}

// Where a test's atlas lives: `where` itself on SQLite; on PostgreSQL a
// database of its own, fresh for every ":memory:" and the same one for
// every use of one path (a reopen finds what was stored).
inline std::string atlasWhere(const std::string& where) {
#ifndef TA_TESTS_WITH_PG
  return where;
#else
  if (!onPostgres()) return where;
  static std::map<std::string, std::string> urls;
  static int made = 0;
  if (where != ":memory:") {
    if (const auto it = urls.find(where); it != urls.end()) return it->second;
  }
  std::string url = sharedPgCluster().createDatabase("atlas_" + std::to_string(++made));
  if (where != ":memory:") urls[where] = url;
  return url;
#endif
}

// Atlas::open on the test's backend (atlasWhere).
inline Result<std::unique_ptr<storage::Atlas>> openAtlas(const std::string& where,
                                                         const storage::OpenOptions& options = {}) {
  return storage::Atlas::open(atlasWhere(where), options);
}

// A private atlas: in memory on SQLite, a fresh database on PostgreSQL.
inline std::unique_ptr<storage::Atlas> memoryAtlas() {
  auto a = openAtlas(":memory:");
  INFO((a.ok() ? std::string() : a.error().message()));
  REQUIRE(a.ok());
  return std::move(a).value();
}

// A simulator scan of about `points` points from rover pose (x, y, yaw).
inline Scan simScan(std::uint64_t index, double x, double y, double yaw_deg,
                    std::size_t points = 4000) {
  sim::LidarParams lidar;
  lidar.target_points = points;
  sim::ScanRequest request;
  request.rover = {x, y, yaw_deg};
  request.scan_index = index;
  request.captured_at_ms = sim::kSimBaseTimeMs + static_cast<std::int64_t>(index) * 1000;
  auto s = sim::simulateScan(site(), request, lidar);
  REQUIRE(s.ok());
  return std::move(s->scan);
}

// A small simulated campaign: scans from sampled rover poses, a flat, a hill
// and an obstacles one in turn, as `atlas simulate --campaign` picks them;
// scan i has simScan index first_index + i.
inline std::vector<Scan> campaignScans(int n, std::size_t points, std::uint64_t first_index) {
  sim::CampaignParams params;
  std::vector<Scan> scans;
  const TerrainClass order[] = {TerrainClass::kFlat, TerrainClass::kHill, TerrainClass::kObstacles};
  for (int i = 0; i < n; ++i) {
    const auto index = static_cast<std::size_t>(i);
    auto pose = sim::chooseCampaignPose(site(), params, index, order[index % 3]);
    REQUIRE(pose.ok());
    scans.push_back(simScan(first_index + index, pose->x_m, pose->y_m, pose->yaw_deg, points));
  }
  return scans;
}

inline ScanId idOf(std::uint64_t n) {
  std::array<std::uint8_t, 16> b{};
  for (int i = 0; i < 8; ++i) b[15 - i] = static_cast<std::uint8_t>(n >> (8 * i));
  b[6] = 0x40;  // version 4
  b[8] = 0x80;  // RFC 4122 variant
  b[0] = 0xa7;
  return ScanId(b);
}

// A three-point scan at a pose: enough to queue, never meshed.
inline Scan tinyScan(std::uint64_t n, const Pose& pose, const std::string& rover = "rover-1") {
  Scan s;
  s.meta.scan_id = idOf(n);
  s.meta.rover_id = rover;
  s.meta.captured_at_ms = 1'800'000'000'000 + static_cast<std::int64_t>(n) * 1000;
  s.meta.T_WS = pose;
  s.cloud.points_s = {{2, 0, -0.5f}, {2, 1, -0.5f}, {3, 0, -0.5f}};
  return s;
}

// A hand-made "meshed scan": a square of side_m metres, 2 m ahead of the
// sensor and 0.5 m below it, as two triangles (full resolution = final).
inline ta::meshing::MeshedScan squareMeshed(double side_m) {
  ta::meshing::MeshedScan m;
  const float s = static_cast<float>(side_m);
  m.mesh.vertices_s = {
      {2, -s / 2, -0.5f}, {2 + s, -s / 2, -0.5f}, {2 + s, s / 2, -0.5f}, {2, s / 2, -0.5f}};
  m.mesh.triangles = {{0, 1, 2}, {0, 2, 3}};
  m.full_resolution = m.mesh;
  m.report.decimation.vertices_before = 4;
  m.report.decimation.triangles_before = 2;
  m.statistics.total_area_m2 = side_m * side_m;
  m.statistics.projected_area_m2 = side_m * side_m;
  m.statistics.slope_histogram.counts.assign(18, 0);
  m.statistics.slope_histogram.counts[0] = 2;
  m.statistics.slope_histogram.area_fraction.assign(18, 0.0);
  m.statistics.slope_histogram.area_fraction[0] = 1.0;
  m.statistics.slope_histogram_full = m.statistics.slope_histogram;
  return m;
}

inline storage::SubmapSource sourceOf(const Scan& scan) {
  storage::SubmapSource src;
  src.meta = scan.meta;
  src.input_points = scan.cloud.size();
  src.decimation.reserved_error_m = 0.0015;
  src.software = "test";
  return src;
}

// Queues a tiny scan and stores a square submap for it.
inline storage::SubmapRecord addSquare(storage::Atlas& atlas, std::uint64_t n, const Pose& pose,
                                       double side_m = 1.0, const std::string& rover = "rover-1") {
  const Scan scan = tinyScan(n, pose, rover);
  REQUIRE(atlas.enqueueScan(scan, 1).ok());
  auto stored = atlas.storeSubmap(sourceOf(scan), squareMeshed(side_m));
  REQUIRE(stored.ok());
  return std::move(stored).value();
}

// A hand-made "meshed scan" of a height field: a lattice of step_m over
// [x0, x1] x [y0, y1] of the sensor frame at height z_s(x, y), two
// triangles a lattice cell (full resolution = final).
template <typename HeightS>
ta::meshing::MeshedScan heightFieldMeshed(double x0, double x1, double y0, double y1, double step_m,
                                          HeightS z_s) {
  ta::meshing::MeshedScan m = squareMeshed(1.0);
  m.mesh = {};
  const int nx = static_cast<int>(std::lround((x1 - x0) / step_m)) + 1;
  const int ny = static_cast<int>(std::lround((y1 - y0) / step_m)) + 1;
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) {
      const double x = x0 + i * step_m, y = y0 + j * step_m;
      m.mesh.vertices_s.push_back(Eigen::Vector3f(static_cast<float>(x), static_cast<float>(y),
                                                  static_cast<float>(z_s(x, y))));
    }
  const auto at = [nx](int i, int j) { return static_cast<std::uint32_t>(j * nx + i); };
  for (int j = 0; j + 1 < ny; ++j)
    for (int i = 0; i + 1 < nx; ++i) {
      m.mesh.triangles.push_back({at(i, j), at(i + 1, j), at(i + 1, j + 1)});
      m.mesh.triangles.push_back({at(i, j), at(i + 1, j + 1), at(i, j + 1)});
    }
  m.full_resolution = m.mesh;
  m.report.decimation.vertices_before = m.mesh.vertices_s.size();
  m.report.decimation.triangles_before = m.mesh.triangles.size();
  m.statistics.slope_histogram.counts[0] = static_cast<std::uint32_t>(m.mesh.triangles.size());
  m.statistics.slope_histogram_full = m.statistics.slope_histogram;
  return m;
}

// Queues a tiny scan and stores `meshed` as its submap.
inline storage::SubmapRecord addMeshed(storage::Atlas& atlas, std::uint64_t n, const Pose& pose,
                                       const ta::meshing::MeshedScan& meshed) {
  const Scan scan = tinyScan(n, pose);
  REQUIRE(atlas.enqueueScan(scan, 1).ok());
  auto stored = atlas.storeSubmap(sourceOf(scan), meshed);
  REQUIRE(stored.ok());
  return std::move(stored).value();
}

// The same with direction (b) of the bound as if proven before Draco at
// surface_error_proven_m (the square is its own full-resolution mesh, so
// any value bounds it): the record's surface_error_m is that plus the
// quantization error.
inline storage::SubmapRecord addProvenSquare(storage::Atlas& atlas, std::uint64_t n,
                                             const Pose& pose, double surface_error_proven_m) {
  const Scan scan = tinyScan(n, pose);
  REQUIRE(atlas.enqueueScan(scan, 1).ok());
  ta::meshing::MeshedScan meshed = squareMeshed(1.0);
  meshed.report.decimation.surface_error_proven_m = surface_error_proven_m;
  auto stored = atlas.storeSubmap(sourceOf(scan), meshed);
  REQUIRE(stored.ok());
  return std::move(stored).value();
}

inline Pose poseAt(double x, double y, double z = 0.5, double yaw_rad = 0) {
  Pose p;
  p.translation_m = {x, y, z};
  p.rotation = Eigen::Quaterniond(Eigen::AngleAxisd(yaw_rad, Eigen::Vector3d::UnitZ()));
  return p;
}

inline void rawExec(const std::string& path, const std::string& sql) {
  sqlite3* db = nullptr;
  REQUIRE(sqlite3_open(path.c_str(), &db) == SQLITE_OK);
  char* msg = nullptr;
  const int rc = sqlite3_exec(db, sql.c_str(), nullptr, nullptr, &msg);
  INFO((msg ? msg : ""));
  sqlite3_free(msg);
  sqlite3_close(db);
  REQUIRE(rc == SQLITE_OK);
}

// The first column of the first row of `sql` over the file at `path`, as an integer.
inline std::int64_t rawCount(const std::string& path, const std::string& sql) {
  sqlite3* db = nullptr;
  REQUIRE(sqlite3_open(path.c_str(), &db) == SQLITE_OK);
  sqlite3_stmt* st = nullptr;
  REQUIRE(sqlite3_prepare_v2(db, sql.c_str(), -1, &st, nullptr) == SQLITE_OK);
  const std::int64_t n = sqlite3_step(st) == SQLITE_ROW ? sqlite3_column_int64(st, 0) : -1;
  sqlite3_finalize(st);
  sqlite3_close(db);
  return n;
}

// Flips one byte of a blob in place (row by rowid), as disk damage would.
inline void flipBlobByte(const std::string& path, const char* table, const char* column,
                         std::int64_t rowid, int offset) {
  sqlite3* db = nullptr;
  REQUIRE(sqlite3_open(path.c_str(), &db) == SQLITE_OK);
  sqlite3_blob* blob = nullptr;
  REQUIRE(sqlite3_blob_open(db, "main", table, column, rowid, 1, &blob) == SQLITE_OK);
  REQUIRE(offset < sqlite3_blob_bytes(blob));
  unsigned char byte = 0;
  REQUIRE(sqlite3_blob_read(blob, &byte, 1, offset) == SQLITE_OK);
  byte ^= 0x5a;
  REQUIRE(sqlite3_blob_write(blob, &byte, 1, offset) == SQLITE_OK);
  sqlite3_blob_close(blob);
  sqlite3_close(db);
}

// Flips one byte of a DEM tile's heights in place (dem_tiles has no rowid
// for flipBlobByte), its checksum left as it was, as disk damage would.
inline void flipDemTileByte(const std::string& path, std::int64_t col0, std::int64_t row0,
                            int offset) {
  sqlite3* db = nullptr;
  REQUIRE(sqlite3_open(path.c_str(), &db) == SQLITE_OK);
  sqlite3_stmt* st = nullptr;
  REQUIRE(sqlite3_prepare_v2(db, "SELECT heights FROM dem_tiles WHERE col0 = ? AND row0 = ?", -1,
                             &st, nullptr) == SQLITE_OK);
  sqlite3_bind_int64(st, 1, col0);
  sqlite3_bind_int64(st, 2, row0);
  REQUIRE(sqlite3_step(st) == SQLITE_ROW);
  std::string heights(static_cast<const char*>(sqlite3_column_blob(st, 0)),
                      static_cast<std::size_t>(sqlite3_column_bytes(st, 0)));
  sqlite3_finalize(st);
  REQUIRE(offset < static_cast<int>(heights.size()));
  heights[static_cast<std::size_t>(offset)] ^= 0x5a;
  REQUIRE(sqlite3_prepare_v2(db, "UPDATE dem_tiles SET heights = ? WHERE col0 = ? AND row0 = ?", -1,
                             &st, nullptr) == SQLITE_OK);
  sqlite3_bind_blob(st, 1, heights.data(), static_cast<int>(heights.size()), SQLITE_TRANSIENT);
  sqlite3_bind_int64(st, 2, col0);
  sqlite3_bind_int64(st, 3, row0);
  REQUIRE(sqlite3_step(st) == SQLITE_DONE);
  sqlite3_finalize(st);
  sqlite3_close(db);
}

}  // namespace ta::test
