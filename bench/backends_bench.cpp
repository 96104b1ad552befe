// `backends_bench`: region-query latency on the two storage backends, the
// same atlas and the same queries on both (issue 24). For each size the atlas
// of storage_bench's region table (one two-triangle meshed scan stored at n
// poses, one submap per 100 m^2: bench_support.hpp) is built twice at once,
// in a SQLite file and in a PostgreSQL database of a throwaway cluster this
// program starts (tests/support/pg_cluster.hpp, with PostgreSQL's default
// shared_buffers of 128MB, and fsync off: queries only read, and the bulk
// load commits without waiting for the disk on both, synchronous=NORMAL and
// synchronous_commit=off; with fsync on, WAL flushes on a shared disk halved
// the load's speed). Then each
// query runs on SQLite and on PostgreSQL back to back (which goes first
// alternates), so both see the same host; one warm reader each, after a
// warm-up pass. The ratio of the medians is what carries to another host.
//
// malloc keeps what it frees here (mallopt below): each stored submap's
// height grid is a few hundred kB, which glibc otherwise maps and unmaps
// anew every time, and the page faults were half the build's time.
//
//   build/bench/backends_bench             10,000 and 100,000 submaps
//   build/bench/backends_bench --quick     10,000 only
//   build/bench/backends_bench --sizes 1000,10000
#include <malloc.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "bench_support.hpp"
#include "support/pg_cluster.hpp"
#include "support/temp_dir.hpp"
#include "ta/storage/atlas.hpp"

namespace {

namespace fs = std::filesystem;
using ta::bench::Clock;
using ta::bench::fail;
using ta::bench::must;

// The same n submaps, drawn from a generator seeded by n (storage_bench's
// makeRegionAtlas draws them so too).
void fill(ta::storage::Atlas& atlas, std::size_t n) {
  std::mt19937_64 rng(n);
  std::uniform_real_distribution<double> xy(0, ta::bench::regionSide(n)), yaw(-3.14159, 3.14159),
      z(-2, 2), relief(0.2, 3);
  for (std::uint64_t i = 0; i < n; ++i) {
    const double x = xy(rng), y = xy(rng), a = yaw(rng), h = z(rng), r = relief(rng);
    ta::bench::addBoxSubmap(atlas, i, x, y, a, h, r);
  }
}

struct Latencies {
  std::vector<double> sqlite_ms, pg_ms;
  std::size_t hits = 0;
};

void compare(ta::storage::Atlas& sqlite, ta::storage::Atlas& pg, std::size_t n, double box_m,
             std::size_t limit, int count) {
  std::mt19937_64 rng(n + static_cast<std::size_t>(box_m));
  std::uniform_real_distribution<double> xy(0, ta::bench::regionSide(n));
  Latencies l;
  const auto timed = [&](ta::storage::Atlas& atlas, const ta::storage::RegionQuery& q,
                         std::vector<double>* ms) {
    const auto t = Clock::now();
    const auto page = must(atlas.querySubmaps(q));
    if (ms) ms->push_back(ta::bench::msSince(t));
    return page;
  };
  const int warmup = count / 10;
  for (int i = 0; i < warmup + count; ++i) {
    ta::storage::RegionQuery q;
    const double x = xy(rng), y = xy(rng);
    q.box = ta::storage::Box3::of2d(x, y, x + box_m, y + box_m);
    q.limit = limit;
    const bool measured = i >= warmup;
    ta::storage::SubmapPage a, b;
    if (i % 2 == 0) {
      a = timed(sqlite, q, measured ? &l.sqlite_ms : nullptr);
      b = timed(pg, q, measured ? &l.pg_ms : nullptr);
    } else {
      b = timed(pg, q, measured ? &l.pg_ms : nullptr);
      a = timed(sqlite, q, measured ? &l.sqlite_ms : nullptr);
    }
    // The same answer from both, or the latencies compare nothing.
    if (a.submaps.size() != b.submaps.size()) fail("the backends disagree on a region query");
    for (std::size_t k = 0; k < a.submaps.size(); ++k) {
      if (!(a.submaps[k].scan_id == b.submaps[k].scan_id))
        fail("the backends disagree on a region query");
    }
    if (measured) l.hits += a.submaps.size();
  }
  const double s50 = ta::bench::quantile(l.sqlite_ms, 0.5),
               s99 = ta::bench::quantile(l.sqlite_ms, 0.99);
  const double p50 = ta::bench::quantile(l.pg_ms, 0.5), p99 = ta::bench::quantile(l.pg_ms, 0.99);
  std::printf(
      "| %zu | %.0f x %.0f m, limit %zu | %.1f | %.3f / %.3f | %.3f / %.3f | %.2f / %.2f |\n", n,
      box_m, box_m, limit, static_cast<double>(l.hits) / count, s50, s99, p50, p99, p50 / s50,
      p99 / s99);
  std::fflush(stdout);
}

}  // namespace

int main(int argc, char** argv) {
  ta::bench::benchName() = "backends_bench";
  mallopt(M_MMAP_THRESHOLD, 64 << 20);
  mallopt(M_TRIM_THRESHOLD, 256 << 20);
  std::vector<std::size_t> sizes = {10000, 100000};
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--quick") {
      sizes = {10000};
    } else if (a == "--sizes" && i + 1 < argc) {
      sizes = ta::bench::countList(argv[++i]);
    } else {
      fail("usage: backends_bench [--quick] [--sizes N,...]");
    }
  }
  ta::test::TempDir dir;
  ta::test::PgCluster cluster({.durable = false, .shared_buffers = "128MB"});
  std::printf(
      "backends_bench: region queries, SQLite and PostgreSQL 15 + PostGIS 3 on the same atlas, "
      "one warm reader each, the same queries back to back\n\n"
      "| submaps | query box | hits | SQLite p50 / p99 ms | PostgreSQL p50 / p99 ms | "
      "PostgreSQL / SQLite p50 / p99 |\n| ---: | --- | ---: | ---: | ---: | ---: |\n");
  std::vector<std::string> built;
  for (std::size_t n : sizes) {
    const std::string file = (dir.path() / ("region_" + std::to_string(n) + ".db")).string();
    const std::string url = cluster.createDatabase("region_" + std::to_string(n));
    // Both built at once (one thread each): the same submaps, in half the time.
    double sqlite_s = 0, pg_s = 0;
    std::thread pg_load([&] {
      const auto t = Clock::now();
      auto atlas = must(ta::storage::Atlas::open(url, {.fsync_each_commit = false}));
      fill(*atlas, n);
      pg_s = ta::bench::msSince(t) / 1000.0;
    });
    {
      const auto t = Clock::now();
      auto atlas = must(ta::storage::Atlas::open(file, {.fsync_each_commit = false}));
      fill(*atlas, n);
      sqlite_s = ta::bench::msSince(t) / 1000.0;
    }
    pg_load.join();
    auto sqlite = must(ta::storage::Atlas::open(file, {.create = false, .read_only = true}));
    auto pg = must(ta::storage::Atlas::open(url, {.create = false, .read_only = true}));
    if (must(sqlite->summary()).submaps != n || must(pg->summary()).submaps != n)
      fail("an atlas does not hold " + std::to_string(n) + " submaps");
    compare(*sqlite, *pg, n, 20, 100, 2000);  // an operator's look at one spot
    compare(*sqlite, *pg, n, 100, 100, 500);  // a neighbourhood, first page
    char line[160];
    std::snprintf(line, sizeof line,
                  "%zu submaps built in %.0f s on SQLite (%.0f a second), %.0f s on PostgreSQL "
                  "(%.0f a second), at once",
                  n, sqlite_s, static_cast<double>(n) / sqlite_s, pg_s,
                  static_cast<double>(n) / pg_s);
    built.emplace_back(line);
  }
  std::printf("\n");
  for (const auto& line : built) std::printf("%s\n", line.c_str());
  return 0;
}
