// `storage_bench`: the atlas in SQLite. Region query latency (p50 / p99)
// over atlases of 1,000 / 10,000 / 100,000 submaps, submap insert throughput
// (durable and bulk), and the bytes per submap on disk for a simulated
// 91-scan campaign ingested through the real pipeline.
//
//   build/bench/storage_bench [--quick] [--region-only]   (--quick: 1k and 10k only, 30 scans)
//   build/bench/storage_bench --make-atlas PATH N   (writes an atlas of N such submaps, for
//   server_bench.sh)
#include <sqlite3.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "bench_support.hpp"
#include "ta/formats/ply.hpp"
#include "ta/sim/campaign.hpp"
#include "ta/sim/site.hpp"
#include "ta/storage/atlas.hpp"
#include "ta/storage/ingest.hpp"

namespace {

using Clock = std::chrono::steady_clock;
namespace fs = std::filesystem;
using ta::bench::addBoxSubmap;
using ta::bench::regionSide;

double secondsSince(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

[[noreturn]] void fail(const ta::Error& e) {
  std::fprintf(stderr, "storage_bench: %s\n", e.message().c_str());
  std::exit(1);
}

template <typename T>
T must(ta::Result<T> r) {
  if (!r.ok()) fail(r.error());
  return std::move(r).value();
}

double percentile(std::vector<double> v, double p) {
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<std::size_t>(p * static_cast<double>(v.size())))];
}

std::unique_ptr<ta::storage::Atlas> makeRegionAtlas(const fs::path& path, std::size_t n,
                                                    std::mt19937_64& rng) {
  fs::remove(path);
  // Bulk load: nothing here needs to survive a power loss.
  auto atlas = must(ta::storage::Atlas::open(path.string(), {.fsync_each_commit = false}));
  std::uniform_real_distribution<double> xy(0, regionSide(n)), yaw(-3.14159, 3.14159), z(-2, 2),
      relief(0.2, 3);
  for (std::uint64_t i = 0; i < n; ++i)
    addBoxSubmap(*atlas, i, xy(rng), xy(rng), yaw(rng), z(rng), relief(rng));
  return atlas;
}

void regionQueries(const fs::path& dir, std::size_t n) {
  std::mt19937_64 rng(n);
  const auto t0 = Clock::now();
  auto atlas = makeRegionAtlas(dir / ("region_" + std::to_string(n) + ".db"), n, rng);
  const double build_s = secondsSince(t0);
  std::uniform_real_distribution<double> xy(0, regionSide(n));

  auto measure = [&](double box_m, std::size_t limit, int count) {
    std::vector<double> ms;
    std::size_t hits = 0;
    for (int q = 0; q < count; ++q) {
      ta::storage::RegionQuery rq;
      const double x = xy(rng), y = xy(rng);
      rq.box = ta::storage::Box3::of2d(x, y, x + box_m, y + box_m);
      rq.limit = limit;
      const auto t = Clock::now();
      auto page = must(atlas->querySubmaps(rq));
      ms.push_back(1000.0 * secondsSince(t));
      hits += page.submaps.size();
    }
    std::printf("| %zu | %.0f x %.0f m, limit %zu | %.1f | %.3f | %.3f |\n", n, box_m, box_m, limit,
                static_cast<double>(hits) / count, percentile(ms, 0.5), percentile(ms, 0.99));
  };
  measure(20, 100, 2000);  // an operator's look at one spot
  measure(100, 100, 500);  // a neighbourhood, first page
  std::printf("|   | (built in %.1f s: %.0f submaps/s, bulk) | | | |\n", build_s,
              static_cast<double>(n) / build_s);
}

void insertThroughput(const fs::path& dir, bool durable, std::size_t n) {
  const fs::path path = dir / (durable ? "insert_full.db" : "insert_normal.db");
  fs::remove(path);
  auto atlas = must(ta::storage::Atlas::open(path.string(), {.fsync_each_commit = durable}));
  const auto t0 = Clock::now();
  for (std::uint64_t i = 0; i < n; ++i)
    addBoxSubmap(*atlas, i, static_cast<double>(i % 100), static_cast<double>(i / 100), 0);
  const double s = secondsSince(t0);
  std::printf("| %s | %zu | %.0f | %.2f |\n",
              durable ? "synchronous=FULL (the queue's promise)" : "synchronous=NORMAL (bulk)", n,
              static_cast<double>(n) / s, 1000.0 * s / static_cast<double>(n));
}

// Bytes of each table and index, from SQLite's dbstat.
void tableSizes(const fs::path& path, std::size_t submaps) {
  sqlite3* db = nullptr;
  if (sqlite3_open_v2(path.c_str(), &db, SQLITE_OPEN_READONLY, nullptr) != SQLITE_OK) return;
  sqlite3_stmt* st = nullptr;
  if (sqlite3_prepare_v2(db, "SELECT name, sum(pgsize) FROM dbstat GROUP BY name ORDER BY 2 DESC",
                         -1, &st, nullptr) == SQLITE_OK) {
    std::printf("| table or index | bytes | per submap |\n| --- | ---: | ---: |\n");
    while (sqlite3_step(st) == SQLITE_ROW) {
      const auto bytes = static_cast<double>(sqlite3_column_int64(st, 1));
      if (bytes < 8192) continue;
      std::printf("| %s | %.0f | %.0f |\n",
                  reinterpret_cast<const char*>(sqlite3_column_text(st, 0)), bytes,
                  bytes / static_cast<double>(submaps));
    }
  } else {
    std::printf("(dbstat is not available in this SQLite)\n");
  }
  sqlite3_finalize(st);
  sqlite3_close(db);
}

void campaignBytes(const fs::path& dir, std::size_t scans) {
  auto site = must(ta::sim::Site::build({}));
  ta::sim::CampaignParams params;
  params.scan_count = scans;
  params.lidar.threads = 0;
  const fs::path campaign = dir / "campaign";
  fs::remove_all(campaign);
  auto written = must(ta::sim::runCampaign(site, params, campaign));
  const fs::path path = dir / "campaign.db";
  fs::remove(path);
  fs::remove(fs::path(path.string() + "-wal"));
  auto atlas = must(ta::storage::Atlas::open(path.string()));
  std::size_t input_bytes = 0;
  for (const auto& r : written.scans) input_bytes += fs::file_size(campaign / r.ply_file);
  const auto t0 = Clock::now();
  for (const auto& r : written.scans) {
    ta::Scan scan;
    scan.meta = r.meta;
    std::string bytes(fs::file_size(campaign / r.ply_file), '\0');
    FILE* f = std::fopen((campaign / r.ply_file).c_str(), "rb");
    if (!f || std::fread(bytes.data(), 1, bytes.size(), f) != bytes.size()) std::exit(1);
    std::fclose(f);
    scan.cloud = must(ta::formats::readPly(bytes));
    must(atlas->enqueueScan(scan, 0));
  }
  const double enqueue_s = secondsSince(t0);
  const auto t1 = Clock::now();
  std::vector<std::thread> workers;
  const unsigned threads = std::max(1u, std::thread::hardware_concurrency());
  for (unsigned i = 0; i < threads; ++i) {
    workers.emplace_back([&] {
      while (true) {
        auto o = must(ta::storage::processNextScan(*atlas, {}));
        if (!o) return;
      }
    });
  }
  for (auto& t : workers) t.join();
  const double ingest_s = secondsSince(t1);
  std::size_t mesh_bytes = 0, triangles = 0;
  ta::storage::RegionQuery q;
  q.limit = ta::storage::kMaxRegionLimit;
  for (const auto& s : must(atlas->querySubmaps(q)).submaps) {
    mesh_bytes += s.mesh_bytes;
    triangles += s.counts.triangles;
  }
  atlas.reset();  // checkpoints the WAL into the file
  const auto file_bytes = fs::file_size(path);
  std::printf(
      "%zu scans (%.1f MB of binary PLY): enqueued in %.2f s (durable, one commit each), meshed "
      "and stored "
      "in %.1f s on %u threads\n\n",
      scans, static_cast<double>(input_bytes) / 1e6, enqueue_s, ingest_s, threads);
  std::printf("| what | bytes per submap |\n| --- | ---: |\n");
  std::printf("| atlas file, raw scans kept | %.0f |\n",
              static_cast<double>(file_bytes) / static_cast<double>(scans));
  std::printf("| of which the Draco mesh (%.1f bytes/triangle) | %.0f |\n",
              static_cast<double>(mesh_bytes) / static_cast<double>(triangles),
              static_cast<double>(mesh_bytes) / static_cast<double>(scans));
  std::printf("| the scan's binary PLY, for comparison | %.0f |\n\n",
              static_cast<double>(input_bytes) / static_cast<double>(scans));
  tableSizes(path, scans);
}

}  // namespace

int main(int argc, char** argv) {
  ta::bench::benchName() = "storage_bench";
  bool quick = false, region_only = false;
  if (argc == 4 && std::strcmp(argv[1], "--make-atlas") == 0) {
    const auto n = static_cast<std::size_t>(std::strtoull(argv[3], nullptr, 10));
    if (n == 0) {
      std::fprintf(stderr, "storage_bench: --make-atlas needs a positive submap count\n");
      return 2;
    }
    std::mt19937_64 rng(n);
    makeRegionAtlas(argv[2], n, rng);
    std::printf("wrote %zu submaps over %.0f x %.0f m to %s\n", n, regionSide(n), regionSide(n),
                argv[2]);
    return 0;
  }
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--quick") == 0) {
      quick = true;
    } else if (std::strcmp(argv[i], "--region-only") == 0) {
      region_only = true;
    } else {
      std::fprintf(stderr,
                   "usage: storage_bench [--quick] [--region-only] | --make-atlas PATH N\n");
      return 2;
    }
  }
  const fs::path dir = fs::temp_directory_path() / "ta-storage-bench";
  fs::create_directories(dir);

  std::printf("## Region queries (file atlas, warm cache, one reader)\n\n");
  std::printf(
      "| submaps | query box | hits | p50 ms | p99 ms |\n| ---: | --- | ---: | ---: | ---: |\n");
  for (std::size_t n : {std::size_t{1000}, std::size_t{10000}, std::size_t{100000}}) {
    if (quick && n > 10000) continue;
    regionQueries(dir, n);
  }
  if (region_only) return 0;
  std::printf("\n## Submap inserts (queue the scan, store the submap: two commits)\n\n");
  std::printf("| durability | submaps | per second | ms each |\n| --- | ---: | ---: | ---: |\n");
  insertThroughput(dir, true, quick ? 100 : 500);
  insertThroughput(dir, false, quick ? 1000 : 5000);
  std::printf("\n## Bytes on disk, simulated campaign through the pipeline\n\n");
  campaignBytes(dir, quick ? 30 : 91);
  fs::remove_all(dir);
  return 0;
}
