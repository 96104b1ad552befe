// `route_bench`: the whole site's cost map at 0.1 m and route latency on the
// 91-scan demo atlas (issue 23): Atlas::costMap cold (a fresh handle: every
// submap decoded, rasterized and costed) and warm (costs cached per submap
// version and profile), then Atlas::route between random pairs of free
// cells, p50 and p99, with how many were refused (422) or over budget (503).
//
//   build/bench/route_bench [--quick] [--routes N]   (--quick: 30 scans)
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include "bench_support.hpp"
#include "ta/sim/campaign.hpp"
#include "ta/sim/dem.hpp"
#include "ta/sim/site.hpp"
#include "ta/storage/atlas.hpp"
#include "ta/storage/ingest.hpp"

using ta::bench::Clock;
using ta::bench::fail;
using ta::bench::msSince;
using ta::bench::must;
namespace fs = std::filesystem;

int main(int argc, char** argv) {
  ta::bench::benchName() = "route_bench";
  bool quick = false;
  std::size_t routes = 50;
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--quick") == 0) quick = true;
    if (std::strcmp(argv[i], "--routes") == 0 && i + 1 < argc)
      routes = std::strtoul(argv[++i], nullptr, 10);
  }
  const fs::path dir = fs::temp_directory_path() / "ta-route-bench";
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
    auto atlas = must(ta::storage::Atlas::open(db, bulk));
    // The demo's coarse DEM (1 m, as `atlas simulate --dem` writes it).
    const auto grids = must(ta::sim::siteGrids(site, 1.0));
    if (auto st = atlas->importDem(grids.dem, "dem.asc"); !st.ok()) fail(st.error().message());
    ta::bench::ingestCampaign(*atlas, site, params);
  }
  auto atlas = must(ta::storage::Atlas::open(db, bulk));  // a fresh handle: empty caches
  ta::storage::CostMapQuery whole;
  whole.max_x_m = ta::sim::kSiteSizeXM;
  whole.max_y_m = ta::sim::kSiteSizeYM;
  whole.profile.radius_m = 0.5;
  auto t0 = Clock::now();
  const auto cold = must(atlas->costMap(whole));
  const double cold_ms = msSince(t0);
  t0 = Clock::now();
  const auto warm = must(atlas->costMap(whole));
  const double warm_ms = msSince(t0);
  const double cells = static_cast<double>(warm.grid.cells.size());
  std::printf(
      "whole-site cost map, 0.1 m (%zu cells, %zu submaps): cold %.0f ms, warm %.0f ms; "
      "known %.1f %%, lethal %.1f %%, from the DEM %zu\n",
      warm.grid.cells.size(), warm.submaps, cold_ms, warm_ms,
      100 * static_cast<double>(warm.grid.knownCount()) / cells,
      100 * static_cast<double>(warm.grid.lethalCount()) / cells, warm.dem_cells);
  (void)cold;
  // Random pairs of free measured cells.
  std::vector<Eigen::Vector2d> free_cells;
  const auto& w = warm.grid.window;
  for (std::int64_t r = 0; r < w.rows; r += 5)
    for (std::int64_t c = 0; c < w.cols; c += 5) {
      const auto& cell = warm.grid.cells[w.index(c, r)];
      if (cell.origin == ta::traverse::CellOrigin::kMesh && !cell.lethal() && cell.cost < 0.5f)
        free_cells.emplace_back(w.centreXM(c), w.centreYM(r));
    }
  if (free_cells.size() < 2) fail("no free cells");
  std::mt19937 rng(23);
  std::uniform_int_distribution<std::size_t> pick(0, free_cells.size() - 1);
  std::vector<double> ok_ms;
  std::size_t refused = 0, busy = 0;
  double expanded = 0;
  for (std::size_t k = 0; k < routes; ++k) {
    ta::storage::RouteQuery q;
    q.profile = whole.profile;
    q.request.from_w = free_cells[pick(rng)];
    q.request.to_w = free_cells[pick(rng)];
    t0 = Clock::now();
    const auto r = atlas->route(q);
    const double ms = msSince(t0);
    if (r.ok()) {
      ok_ms.push_back(ms);
      expanded += static_cast<double>(r->route.expanded_cells);
    } else if (r.error().code == ta::ErrorCode::kBusy) {
      ++busy;
    } else {
      ++refused;
    }
  }
  std::printf(
      "routes (warm, radius_m 0.5, unknown forbidden): %zu found, %zu refused (422), %zu over "
      "budget (503); p50 %.0f ms, p99 %.0f ms; mean cells expanded %.0f\n",
      ok_ms.size(), refused, busy, ta::bench::quantile(ok_ms, 0.5),
      ta::bench::quantile(ok_ms, 0.99),
      ok_ms.empty() ? 0.0 : expanded / static_cast<double>(ok_ms.size()));
  fs::remove_all(dir);
  return 0;
}
