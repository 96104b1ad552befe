// `classify_bench`: how fast the per-cell class map of a region is served,
// computed on demand (Atlas::classMap: decode each submap's Draco mesh,
// measure its cells, classify; measures cached per submap version) against a
// stored class map (the same cells precomputed into an indexed SQLite table,
// read back by a range query), and the cost of one per-scan classification.
//
//   build/bench/classify_bench [--quick]   (--quick: 30 scans instead of 91)
#include <sqlite3.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include "bench_support.hpp"
#include "ta/sim/campaign.hpp"
#include "ta/sim/site.hpp"
#include "ta/storage/atlas.hpp"
#include "ta/storage/ingest.hpp"
#include "ta/terrain/classify.hpp"

namespace {

using ta::bench::Clock;
using ta::bench::fail;
using ta::bench::msSince;
using ta::bench::must;
namespace fs = std::filesystem;

double median(std::vector<double> v) {
  return ta::bench::quantile(std::move(v), 0.5);
}

void sql(sqlite3* db, const char* text) {
  char* err = nullptr;
  if (sqlite3_exec(db, text, nullptr, nullptr, &err) != SQLITE_OK) fail(err ? err : "sqlite");
}

// The stored alternative: every cell of the site's map in a table keyed by
// (row, col), as a classify step would keep it, and a range read of a box.
struct StoredMap {
  sqlite3* db = nullptr;
  sqlite3_stmt* read = nullptr;

  StoredMap(const fs::path& path, const ta::terrain::ClassMap& map) {
    if (sqlite3_open(path.c_str(), &db) != SQLITE_OK) fail("open stored map");
    sql(db,
        "PRAGMA journal_mode = WAL; CREATE TABLE cells (row INTEGER, col INTEGER, class INTEGER, "
        "p_flat REAL, "
        "p_hill REAL, p_obstacles REAL, submap INTEGER, PRIMARY KEY (row, col)) WITHOUT ROWID; "
        "BEGIN");
    sqlite3_stmt* ins = nullptr;
    sqlite3_prepare_v2(db, "INSERT INTO cells VALUES (?, ?, ?, ?, ?, ?, ?)", -1, &ins, nullptr);
    for (std::size_t i = 0; i < map.grid.cellCount(); ++i) {
      if (map.classes[i] == ta::terrain::kUnobservedCell) continue;
      sqlite3_bind_int64(ins, 1, static_cast<sqlite3_int64>(i / map.grid.cols));
      sqlite3_bind_int64(ins, 2, static_cast<sqlite3_int64>(i % map.grid.cols));
      sqlite3_bind_int(ins, 3, map.classes[i]);
      for (int k = 0; k < 3; ++k)
        sqlite3_bind_double(ins, 4 + k, map.probability[i][static_cast<std::size_t>(k)]);
      sqlite3_bind_int64(ins, 7, map.source[i]);
      sqlite3_step(ins);
      sqlite3_reset(ins);
    }
    sqlite3_finalize(ins);
    sql(db, "COMMIT");
    sqlite3_prepare_v2(
        db,
        "SELECT row, col, class, p_flat, p_hill, p_obstacles FROM cells WHERE row BETWEEN ? AND ? "
        "AND col BETWEEN ? AND ?",
        -1, &read, nullptr);
  }
  ~StoredMap() {
    sqlite3_finalize(read);
    sqlite3_close(db);
  }
  // Reads the cells of a box into a grid, as the query would answer it.
  std::size_t query(long r0, long r1, long c0, long c1, std::vector<std::int8_t>& grid) {
    const long cols = c1 - c0 + 1;
    grid.assign(static_cast<std::size_t>((r1 - r0 + 1) * cols), ta::terrain::kUnobservedCell);
    sqlite3_bind_int64(read, 1, r0);
    sqlite3_bind_int64(read, 2, r1);
    sqlite3_bind_int64(read, 3, c0);
    sqlite3_bind_int64(read, 4, c1);
    std::size_t n = 0;
    while (sqlite3_step(read) == SQLITE_ROW) {
      const long r = sqlite3_column_int64(read, 0) - r0, c = sqlite3_column_int64(read, 1) - c0;
      grid[static_cast<std::size_t>(r * cols + c)] =
          static_cast<std::int8_t>(sqlite3_column_int(read, 2));
      ++n;
    }
    sqlite3_reset(read);
    return n;
  }
};

}  // namespace

int main(int argc, char** argv) {
  ta::bench::benchName() = "classify_bench";
  const bool quick = argc > 1 && std::strcmp(argv[1], "--quick") == 0;
  const fs::path dir = fs::temp_directory_path() / "ta-classify-bench";
  fs::remove_all(dir);
  fs::create_directories(dir);
  const auto site = must(ta::sim::Site::build({}));
  ta::sim::CampaignParams params;
  params.scan_count = quick ? 30 : 91;
  params.lidar.threads = 0;
  std::printf("simulating and ingesting %zu scans...\n", params.scan_count);
  const std::string db = (dir / "atlas.db").string();
  ta::storage::OpenOptions bulk;
  bulk.fsync_each_commit = false;
  {
    // The campaign's scans, simulated in memory as runCampaign places them,
    // through the real ingest (which labels each with the default model).
    auto atlas = must(ta::storage::Atlas::open(db, bulk));
    ta::bench::ingestCampaign(*atlas, site, params);
  }

  // Per-scan classification.
  {
    auto atlas = must(ta::storage::Atlas::open(db, bulk));
    const auto model = must(atlas->activeTerrainModel());
    const auto page = must(atlas->querySubmaps({}));
    const auto t = Clock::now();
    std::size_t n = 0;
    for (int rep = 0; rep < 1000; ++rep)
      for (const auto& s : page.submaps)
        n += static_cast<std::size_t>(
            ta::terrain::classifyScan(model->model, s.statistics).terrain_class);
    std::printf("per-scan classification: %.2f us per scan (%zu)\n",
                1000.0 * msSince(t) / (1000.0 * static_cast<double>(page.submaps.size())), n % 2);
  }

  struct Box {
    const char* name;
    double x0, y0, x1, y1;
  };
  const Box boxes[] = {{"whole site 60 x 30 m", 0, 0, 60, 30}, {"10 x 10 m", 25, 10, 35, 20}};
  std::printf("\n%-22s %8s %12s %12s %12s\n", "region", "submaps", "cold ms", "warm ms",
              "stored ms");
  ta::terrain::ClassMap whole;
  for (const Box& b : boxes) {
    ta::storage::ClassMapQuery q;
    q.region.box = ta::storage::Box3::of2d(b.x0, b.y0, b.x1, b.y1);
    std::vector<double> cold, warm;
    std::size_t submaps = 0;
    for (int rep = 0; rep < 5; ++rep) {
      auto atlas = must(ta::storage::Atlas::open(db, bulk));  // a fresh handle: empty caches
      auto t = Clock::now();
      const auto a = must(atlas->classMap(q));
      cold.push_back(msSince(t));
      submaps = a.submaps;
      if (b.x1 - b.x0 > 50) whole = a.map;
      for (int w = 0; w < 5; ++w) {
        t = Clock::now();
        must(atlas->classMap(q));
        warm.push_back(msSince(t));
      }
    }
    // The stored alternative, in the site's 2 m grid.
    StoredMap stored(dir / ("stored-" + std::to_string(&b - boxes) + ".db"), whole);
    std::vector<double> read;
    std::vector<std::int8_t> grid;
    const long c0 = static_cast<long>(b.x0 / 2), c1 = static_cast<long>(b.x1 / 2) - 1;
    const long r0 = static_cast<long>(b.y0 / 2), r1 = static_cast<long>(b.y1 / 2) - 1;
    for (int rep = 0; rep < 25; ++rep) {
      const auto t = Clock::now();
      stored.query(r0, r1, c0, c1, grid);
      read.push_back(msSince(t));
    }
    std::printf("%-22s %8zu %12.2f %12.2f %12.3f\n", b.name, submaps, median(cold), median(warm),
                median(read));
  }
  std::printf(
      "\n(cold: a fresh atlas handle, every mesh decoded and measured; warm: measures cached per "
      "submap "
      "version; stored: the precomputed cells read from an indexed table. Medians.)\n");
  fs::remove_all(dir);
  return 0;
}
