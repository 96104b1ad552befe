// `copy_bench`: the cost of `atlas copy` (storage::copyAtlas) both ways
// between a SQLite file and PostgreSQL, on an atlas of N simulated campaign
// scans ingested through the real pipeline (raw points kept, as atlasd keeps
// them), against two yardsticks run in the same command on the same atlas:
// a plain file copy of the SQLite source (what copying costs with no
// database in the way) and `atlas check` of it (Atlas::check, which the copy
// runs on its copy before it commits). Each case runs `--runs` times into a
// fresh destination; the median is printed, and the time the copy spent
// checking (from its progress) beside the whole.
//
//   build/bench/copy_bench [--submaps N] [--points P] [--runs R] [--url URL]
//
// Without --url a throwaway PostgreSQL cluster is started for the run
// (tests/support/pg_cluster.hpp, fsync off: what is timed is the copy, not
// the disk); with it, URL must name an empty database, and one run is made
// (nothing empties it between runs).
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <tuple>
#include <vector>

#include "support/pg_cluster.hpp"
#include "ta/sim/campaign.hpp"
#include "ta/sim/site.hpp"
#include "ta/storage/atlas.hpp"
#include "ta/storage/copy.hpp"
#include "ta/storage/ingest.hpp"

namespace {

using Clock = std::chrono::steady_clock;
namespace fs = std::filesystem;

[[noreturn]] void fail(const ta::Error& e) {
  std::fprintf(stderr, "copy_bench: %s\n", e.message().c_str());
  std::exit(1);
}

template <typename T>
T must(ta::Result<T> r) {
  if (!r.ok()) fail(r.error());
  return std::move(r).value();
}

double secondsSince(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

// N campaign scans of P points, ingested (levels off: what the copy moves is
// rows and blobs either way).
void buildAtlas(const std::string& path, std::size_t submaps, std::size_t points) {
  auto site = must(ta::sim::Site::build({}));
  auto atlas = must(ta::storage::Atlas::open(path));
  ta::sim::CampaignParams params;
  params.scan_count = submaps;
  params.lidar.target_points = points;
  ta::storage::IngestParams ingest;
  ingest.levels = false;
  for (std::size_t i = 0; i < submaps; ++i) {
    auto scan = must(ta::sim::simulateCampaignScan(site, params, i));
    if (auto q = atlas->enqueueScan(scan.sim.scan, 1); !q.ok()) fail(q.error());
    auto done = must(ta::storage::processNextScan(*atlas, ingest));
    if (!done || !done->submap) {
      std::fprintf(stderr, "copy_bench: scan %zu was not stored\n", i);
      std::exit(1);
    }
  }
}

struct Timed {
  double seconds = 0;
  double check_seconds = 0;  // of it, the check of the copy
  ta::storage::CopyReport report;
};

Timed timedCopy(const std::string& from, const std::string& to) {
  Timed t;
  const auto start = Clock::now();
  std::optional<Clock::time_point> check_start;
  t.report =
      must(ta::storage::copyAtlas(from, to, [&](std::string_view phase, std::size_t, std::size_t) {
        if (phase == "check" && !check_start) check_start = Clock::now();
      }));
  t.seconds = secondsSince(start);
  if (check_start)
    t.check_seconds = std::chrono::duration<double>(Clock::now() - *check_start).count();
  return t;
}

}  // namespace

int main(int argc, char** argv) {
  std::size_t submaps = 60, points = 31000, runs = 3;
  std::string url;
  for (int i = 1; i < argc; ++i) {
    auto next = [&]() -> const char* {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "copy_bench: %s needs a value\n", argv[i]);
        std::exit(2);
      }
      return argv[++i];
    };
    if (std::strcmp(argv[i], "--submaps") == 0) {
      submaps = std::strtoull(next(), nullptr, 10);
    } else if (std::strcmp(argv[i], "--points") == 0) {
      points = std::strtoull(next(), nullptr, 10);
    } else if (std::strcmp(argv[i], "--runs") == 0) {
      runs = std::strtoull(next(), nullptr, 10);
    } else if (std::strcmp(argv[i], "--url") == 0) {
      url = next();
    } else {
      std::fprintf(stderr, "usage: copy_bench [--submaps N] [--points P] [--runs R] [--url URL]\n");
      return 2;
    }
  }
  if (submaps == 0 || runs == 0) {
    std::fprintf(stderr, "copy_bench: --submaps and --runs must be positive\n");
    return 2;
  }
  const fs::path dir = fs::temp_directory_path() / "ta-copy-bench";
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string source = (dir / "source.db").string();
  auto t0 = Clock::now();
  buildAtlas(source, submaps, points);
  std::fprintf(stderr, "copy_bench: built %zu submaps of %zu points in %.1f s\n", submaps, points,
               secondsSince(t0));
  std::unique_ptr<ta::test::PgCluster> cluster;
  int databases = 0;
  // A fresh empty database for each run.
  auto freshUrl = [&]() -> std::string {
    if (!url.empty()) return url;
    if (!cluster) cluster = std::make_unique<ta::test::PgCluster>();
    return cluster->createDatabase("copy_" + std::to_string(++databases));
  };
  if (!url.empty() && runs > 1) {
    std::fprintf(stderr, "copy_bench: with --url, one run (the database is not emptied)\n");
    runs = 1;
  }

  std::vector<double> file_copy, check, to_pg, to_pg_check, to_file, to_file_check;
  ta::storage::CopyReport report;
  std::string pg_copy;
  for (std::size_t r = 0; r < runs; ++r) {
    const std::string plain = (dir / ("plain" + std::to_string(r) + ".db")).string();
    t0 = Clock::now();
    fs::copy_file(source, plain, fs::copy_options::overwrite_existing);
    file_copy.push_back(secondsSince(t0));
    fs::remove(plain);
    {
      auto atlas = must(ta::storage::Atlas::open(source, {.create = false, .read_only = true}));
      t0 = Clock::now();
      auto checked = must(atlas->check());
      check.push_back(secondsSince(t0));
      if (!checked.ok()) {
        std::fprintf(stderr, "copy_bench: the source fails its check\n");
        return 1;
      }
    }
    pg_copy = freshUrl();
    const Timed there = timedCopy(source, pg_copy);
    to_pg.push_back(there.seconds);
    to_pg_check.push_back(there.check_seconds);
    report = there.report;
    const std::string back = (dir / ("back" + std::to_string(r) + ".db")).string();
    const Timed home = timedCopy(pg_copy, back);
    to_file.push_back(home.seconds);
    to_file_check.push_back(home.check_seconds);
    fs::remove(back);
  }
  const double bytes = static_cast<double>(fs::file_size(source));
  std::printf(
      "## atlas copy, %zu submaps of %zu points (%zu rows, %.1f MB of values; file %.1f "
      "MB), median of %zu\n\n",
      submaps, points, report.rows, static_cast<double>(report.bytes) / 1e6, bytes / 1e6, runs);
  std::printf("| case | time | of it, the check of the copy | / file copy | / atlas check |\n");
  std::printf("| --- | ---: | ---: | ---: | ---: |\n");
  const double fc = median(file_copy), ck = median(check);
  std::printf("| file copy of the source (yardstick) | %.3f s | | 1 | %.2f |\n", fc, fc / ck);
  std::printf("| atlas check of the source (yardstick) | %.3f s | | %.1f | 1 |\n", ck, ck / fc);
  for (const auto& [name, times, checks] :
       {std::tuple("SQLite -> PostgreSQL", &to_pg, &to_pg_check),
        std::tuple("PostgreSQL -> SQLite", &to_file, &to_file_check)}) {
    const double t = median(*times);
    std::printf("| %s | %.3f s | %.3f s | %.1f | %.2f |\n", name, t, median(*checks), t / fc,
                t / ck);
  }
  fs::remove_all(dir);
  return 0;
}
