#include <atomic>
#include <catch2/catch.hpp>
#include <chrono>
#include <random>
#include <thread>

#include "fixtures.hpp"
#include "support/temp_dir.hpp"
#include "ta/core/dem_grid.hpp"
#include "ta/storage/atlas.hpp"

using namespace ta;
using storage::Atlas;
using storage::Box3;
using storage::RegionQuery;

namespace {

struct Placed {
  SubmapId id;
  Box3 box;
  std::string rover;
  std::int64_t captured_at_ms;
  std::optional<TerrainClass> terrain_class;
};

// All pages of a query, following the cursor.
std::vector<SubmapId> allPages(Atlas& atlas, RegionQuery q) {
  std::vector<SubmapId> ids;
  for (int guard = 0; guard < 100000; ++guard) {
    auto page = atlas.querySubmaps(q);
    REQUIRE(page.ok());
    for (const auto& s : page->submaps) ids.push_back(s.id);
    if (!page->next_after) break;
    q.after = page->next_after;
  }
  return ids;
}

}  // namespace

TEST_CASE(
    "region queries over many submaps (10000 on SQLite, 2500 on PostgreSQL) match a brute-force "
    "filter page by page",
    "[backends]") {
  // 10,000 fills SQLite's R*Tree several levels deep; PostgreSQL's GiST
  // answers alike at 2,500, where 10,000 single-row commits take minutes.
  const std::uint64_t n = ta::test::onPostgres() ? 2500 : 10000;
  auto opened = ta::test::openAtlas(":memory:");
  REQUIRE(opened.ok());
  Atlas& atlas = **opened;
  std::mt19937_64 rng(42);
  std::uniform_real_distribution<double> xy(0, 1000), yaw(-3.14159, 3.14159), side(0.5, 20);
  std::vector<Placed> placed;
  const char* rovers[] = {"rover-1", "rover-2", "rover-3"};
  for (std::uint64_t i = 0; i < n; ++i) {
    const auto rec = test::addSquare(atlas, i, test::poseAt(xy(rng), xy(rng), 0.5, yaw(rng)),
                                     side(rng), rovers[i % 3]);
    std::optional<TerrainClass> c;
    if (i % 4 != 0) {
      storage::SubmapClass k;
      k.terrain_class = static_cast<TerrainClass>(i % 3);
      k.probability = {1, 0, 0};
      REQUIRE(atlas.setSubmapClass(rec.id, k).ok());
      c = k.terrain_class;
    }
    placed.push_back({rec.id, rec.box_w, rec.rover_id, rec.captured_at_ms, c});
  }
  std::uniform_real_distribution<double> extent(1, 300);
  for (int trial = 0; trial < 60; ++trial) {
    RegionQuery q;
    const double x0 = xy(rng), y0 = xy(rng);
    q.box = Box3::of2d(x0, y0, x0 + extent(rng), y0 + extent(rng));
    if (trial % 3 == 1)
      q.box->min_m.z() = -0.4, q.box->max_m.z() = 0.2;  // 3D: the squares sit at z = 0
    if (trial % 5 == 2) q.terrain_class = static_cast<TerrainClass>(trial % 3);
    if (trial % 7 == 3) q.rover_id = rovers[trial % 3];
    if (trial % 4 == 1) {
      q.captured_from_ms = 1'800'000'000'000 + 2'000'000;
      q.captured_to_ms = 1'800'000'000'000 + 7'000'000;
    }
    q.limit = 1 + static_cast<std::size_t>(trial * 7 % 50);
    std::vector<SubmapId> expected;
    for (const auto& p : placed) {
      if (!p.box.intersects(*q.box)) continue;
      if (q.terrain_class && p.terrain_class != q.terrain_class) continue;
      if (q.rover_id && p.rover != *q.rover_id) continue;
      if (q.captured_from_ms && p.captured_at_ms < *q.captured_from_ms) continue;
      if (q.captured_to_ms && p.captured_at_ms >= *q.captured_to_ms) continue;
      expected.push_back(p.id);
    }
    INFO("trial " << trial);
    CHECK(allPages(atlas, q) == expected);
  }
  // No box: everything, in id order.
  RegionQuery all;
  all.limit = 999;
  CHECK(allPages(atlas, all).size() == n);
}

TEST_CASE("region queries refuse bad limits and boxes", "[backends]") {
  auto atlas = ta::test::openAtlas(":memory:");
  REQUIRE(atlas.ok());
  RegionQuery q;
  q.limit = 0;
  CHECK((*atlas)->querySubmaps(q).error().where == "limit");
  q.limit = storage::kMaxRegionLimit + 1;
  CHECK((*atlas)->querySubmaps(q).error().where == "limit");
  q.limit = 10;
  q.box = Box3::of2d(5, 0, 1, 1);
  CHECK((*atlas)->querySubmaps(q).error().where == "bbox");
  q.box = Box3::of2d(0, 0, NAN, 1);
  CHECK((*atlas)->querySubmaps(q).error().where == "bbox");
}

TEST_CASE("readers keep answering, with consistent pages, while a writer stores submaps",
          "[backends]") {
  test::TempDir dir;
  const std::string path = (dir.path() / "a.db").string();
  auto opened = ta::test::openAtlas(path);
  REQUIRE(opened.ok());
  Atlas& atlas = **opened;
  for (std::uint64_t i = 0; i < 20; ++i)
    test::addSquare(atlas, i, test::poseAt(static_cast<double>(i), 0));

  std::atomic<bool> done{false};
  std::atomic<int> reads{0}, errors{0}, shrank{0};
  auto reader = [&] {
    std::size_t last = 0;
    while (!done) {
      RegionQuery q;
      q.limit = storage::kMaxRegionLimit;
      auto page = atlas.querySubmaps(q);
      if (!page.ok()) {
        ++errors;
        continue;
      }
      if (page->submaps.size() < last) ++shrank;
      last = page->submaps.size();
      ++reads;
    }
  };
  std::thread r1(reader), r2(reader);
  // Each store is its own durable transaction (fsync), the slow path. The writer
  // waits for two answers after each store, so reads interleave with writes on
  // any machine and backend, not only where a store is slower than a query.
  for (std::uint64_t i = 20; i < 80; ++i) {
    test::addSquare(atlas, i, test::poseAt(static_cast<double>(i), 0));
    const int mark = reads + errors;
    while (reads + errors < mark + 2) std::this_thread::yield();
  }
  done = true;
  r1.join();
  r2.join();
  CHECK(errors == 0);
  CHECK(shrank == 0);
  CHECK(reads >= 120);
  CHECK(atlas.summary()->submaps == 80);
  CHECK(atlas.check()->ok());
}

TEST_CASE("the spatial index stays in step through inserts, pose updates and deletes",
          "[backends]") {
  auto opened = ta::test::openAtlas(":memory:");
  REQUIRE(opened.ok());
  Atlas& atlas = **opened;
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> xy(0, 100);
  std::vector<SubmapId> ids;
  for (std::uint64_t i = 0; i < 200; ++i)
    ids.push_back(test::addSquare(atlas, i, test::poseAt(xy(rng), xy(rng))).id);
  for (std::size_t i = 0; i < ids.size(); i += 3)
    REQUIRE(atlas.updateSubmapPose(ids[i], test::poseAt(xy(rng), xy(rng))).ok());
  for (std::size_t i = 1; i < ids.size(); i += 5) REQUIRE(atlas.deleteSubmap(ids[i]).ok());
  auto report = atlas.check();
  REQUIRE(report.ok());
  CHECK(report->ok());
  // Every remaining submap is found by a query on its own box.
  for (std::size_t i = 0; i < ids.size(); ++i) {
    auto rec = atlas.submap(ids[i]);
    if (!rec.ok()) continue;
    RegionQuery q;
    q.box = rec->box_w;
    q.limit = 1000;
    auto page = atlas.querySubmaps(q);
    bool found = false;
    for (const auto& s : page->submaps) found = found || s.id == ids[i];
    CHECK(found);
  }
}

TEST_CASE("queries are answered while one long write transaction is open", "[backends]") {
  test::TempDir dir;
  const std::string path = (dir.path() / "a.db").string();
  auto opened = ta::test::openAtlas(path);
  REQUIRE(opened.ok());
  Atlas& atlas = **opened;
  for (std::uint64_t i = 0; i < 10; ++i)
    test::addSquare(atlas, i, test::poseAt(static_cast<double>(i), 0));
  // A 3000 x 3000 DEM: one transaction writing ~36 MB of tiles.
  ta::DemGrid big;
  big.cell_m = 0.05;
  big.ncols = big.nrows = 3000;
  big.heights_m.assign(big.ncols * big.nrows, 1.0f);

  std::atomic<bool> writing{true};
  std::atomic<int> during{0}, errors{0};
  std::thread writer([&] {
    CHECK(atlas.importDem(big, "big").ok());
    writing = false;
  });
  while (writing) {
    auto page = atlas.querySubmaps({});
    if (!page.ok() || page->submaps.size() != 10) ++errors;
    ++during;
  }
  writer.join();
  CHECK(errors == 0);
  CHECK(during > 10);  // queries kept finishing while the import ran (~2 s; a query takes ~1 ms)
  CHECK(atlas.demInfo()->value().ncols == 3000);
}

namespace {

// Every page of `q` from querySubmapKeys, each beside the page querySubmaps
// (the database's statement) gives.
void requireKeysMatchRecords(Atlas& atlas, RegionQuery q) {
  for (int guard = 0; guard < 100000; ++guard) {
    auto keys = atlas.querySubmapKeys(q);
    auto records = atlas.querySubmaps(q);
    REQUIRE(keys.ok());
    REQUIRE(records.ok());
    std::vector<storage::SubmapKey> expected;
    for (const auto& s : records->submaps) expected.push_back({s.id, s.version, s.updated_at_ms});
    REQUIRE(keys->submaps == expected);
    REQUIRE(keys->next_after == records->next_after);
    if (!keys->next_after) return;
    q.after = keys->next_after;
  }
}

// Asks region queries until one is answered from the keys in memory (they
// are read again at most every few times the last read took), then checks
// `q` page by page.
void requireFreshKeysMatch(Atlas& atlas, const RegionQuery& q) {
  const auto before = atlas.regionKeyCounts().from_memory;
  for (int i = 0; i < 20000 && atlas.regionKeyCounts().from_memory == before; ++i) {
    REQUIRE(atlas.querySubmapKeys(q).ok());
    std::this_thread::sleep_for(std::chrono::microseconds(200));
  }
  REQUIRE(atlas.regionKeyCounts().from_memory > before);
  requireKeysMatchRecords(atlas, q);
}

}  // namespace

TEST_CASE(
    "region query keys from memory answer what the database does, page by page, and follow "
    "another connection's every commit") {
  test::TempDir dir;
  const std::string path = (dir.path() / "a.db").string();
  storage::OpenOptions fast;
  fast.fsync_each_commit = false;
  auto opened = Atlas::open(path, fast);
  REQUIRE(opened.ok());
  Atlas& atlas = **opened;
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> xy(0, 500), yaw(-3.14159, 3.14159), side(0.5, 12);
  const char* rovers[] = {"rover-1", "rover-2", "rover-3"};
  std::vector<SubmapId> ids;
  for (std::uint64_t i = 0; i < 600; ++i) {
    // A few submaps hundreds of metres across, wider than the grid takes.
    const double s = i % 300 == 7 ? 200.0 : side(rng);
    const auto rec =
        test::addSquare(atlas, i, test::poseAt(xy(rng), xy(rng), 0.5, yaw(rng)), s, rovers[i % 3]);
    if (i % 4 != 0) {
      storage::SubmapClass k;
      k.terrain_class = static_cast<TerrainClass>(i % 3);
      k.probability = {1, 0, 0};
      REQUIRE(atlas.setSubmapClass(rec.id, k).ok());
    }
    ids.push_back(rec.id);
  }
  std::uniform_real_distribution<double> extent(0.01, 700), corner(-200, 700);
  const auto randomQuery = [&](int trial) {
    RegionQuery q;
    if (trial % 9 != 8) {
      // Large boxes, small ones, and points.
      const double x0 = corner(rng), y0 = corner(rng);
      const double scale = trial % 11 == 5 ? 0 : trial % 2 ? 0.05 : 1;
      q.box = Box3::of2d(x0, y0, x0 + extent(rng) * scale, y0 + extent(rng) * scale);
      if (trial % 3 == 1) q.box->min_m.z() = -0.4, q.box->max_m.z() = 0.2;
      if (trial % 6 == 2) q.box->max_m.z() = -0.1;  // below the squares, the other side open
    }
    if (trial % 5 == 2) q.terrain_class = static_cast<TerrainClass>(trial % 3);
    if (trial % 7 == 3) q.rover_id = trial % 2 ? rovers[trial % 3] : "rover-of-nowhere";
    if (trial % 4 == 1) {
      q.captured_from_ms = 1'800'000'000'000 + 100'000;
      q.captured_to_ms = 1'800'000'000'000 + 400'000;
    }
    q.limit = 1 + static_cast<std::size_t>(trial * 7 % 60);
    return q;
  };
  requireFreshKeysMatch(atlas, RegionQuery{});
  for (int trial = 0; trial < 150; ++trial) {
    INFO("trial " << trial);
    requireKeysMatchRecords(atlas, randomQuery(trial));
  }
  CHECK(atlas.regionKeyCounts().from_memory > 150);

  // Another connection (as another process would) adds, moves, re-labels
  // and deletes; each commit is in the next answer from memory.
  auto other = Atlas::open(path, fast);
  REQUIRE(other.ok());
  // A commit that changes no submap (a scan queued) keeps them standing.
  const auto reads = atlas.regionKeyCounts().index_reads;
  REQUIRE((*other)->enqueueScan(test::tinyScan(9000, test::poseAt(1, 1), "rover-9"), 1).ok());
  requireFreshKeysMatch(atlas, RegionQuery{});
  CHECK(atlas.regionKeyCounts().index_reads == reads);
  RegionQuery near;
  near.box = Box3::of2d(90, 90, 130, 130);
  const auto added = test::addSquare(**other, 5000, test::poseAt(110, 110), 2.0, "rover-9");
  requireFreshKeysMatch(atlas, near);
  RegionQuery rover9;
  rover9.rover_id = "rover-9";
  REQUIRE(atlas.querySubmapKeys(rover9)->submaps.size() == 1);
  REQUIRE((*other)->updateSubmapPose(added.id, test::poseAt(400, 20)).ok());
  requireFreshKeysMatch(atlas, near);
  near.box = Box3::of2d(390, 10, 410, 30);
  requireKeysMatchRecords(atlas, near);
  storage::SubmapClass hill;
  hill.terrain_class = TerrainClass::kHill;
  hill.probability = {0, 1, 0};
  REQUIRE((*other)->setSubmapClass(added.id, hill).ok());
  near.terrain_class = TerrainClass::kHill;
  requireFreshKeysMatch(atlas, near);
  REQUIRE((*other)->deleteSubmap(added.id).ok());
  requireFreshKeysMatch(atlas, rover9);
  CHECK(atlas.querySubmapKeys(rover9)->submaps.empty());
  CHECK(atlas.regionKeyCounts().index_reads >= reads + 4);
  for (int trial = 0; trial < 30; ++trial) requireKeysMatchRecords(atlas, randomQuery(trial));
}
