// `levels_bench`: what the levels of detail (0.05, 0.20 and 1.00 m, issue 22)
// add to the ingest of a scan: the same simulated scan ingested into an
// in-memory atlas with levels off and on (storage::processNextScan, the
// worker's own call: meshing, the proofs, Draco, the commit), in pairs run
// back to back so both see the same host, and the median of the per-pair
// ratios; beside it, where the extra time goes (the pipeline's "levels"
// stage: the continued decimation's checkpoints are in "decimate", the
// levels' proofs in "levels") and what the levels hold.
//
//   build/bench/levels_bench [--points N] [--pairs P] [--x X --y Y --yaw DEG]
//   build/bench/levels_bench --once off|on [--points N]   (one ingest: under callgrind)
//   --attributes: each point also has an intensity and an 8-bit colour (the
//   simulator gives neither), to see what they add to the levels' bytes.
//
// Wall times on a shared machine lie; the ratio of a pair does much less.
// For instruction counts, run --once off and --once on under
// `valgrind --tool=callgrind` and compare the totals.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "ta/meshing/pipeline.hpp"
#include "ta/sim/lidar.hpp"
#include "ta/sim/site.hpp"
#include "ta/storage/atlas.hpp"
#include "ta/storage/ingest.hpp"

namespace {

using Clock = std::chrono::steady_clock;

[[noreturn]] void fail(const ta::Error& e) {
  std::fprintf(stderr, "levels_bench: %s\n", e.message().c_str());
  std::exit(1);
}

struct Run {
  double seconds = 0;
  ta::storage::ProcessOutcome outcome;
  std::vector<ta::storage::SubmapLevel> levels;
};

Run ingestOnce(const ta::Scan& scan, bool levels) {
  auto atlas = ta::storage::Atlas::open(":memory:");
  if (!atlas.ok()) fail(atlas.error());
  // A new atlas makes no levels unless asked: ask for the three.
  if (levels) {
    if (auto set = (*atlas)->setLevelMaxErrors({0.05, 0.20, 1.00}); !set.ok()) fail(set.error());
  }
  if (auto q = (*atlas)->enqueueScan(scan, 1); !q.ok()) fail(q.error());
  ta::storage::IngestParams params;
  params.levels = levels;
  const auto start = Clock::now();
  auto done = ta::storage::processNextScan(**atlas, params);
  Run run;
  run.seconds = std::chrono::duration<double>(Clock::now() - start).count();
  if (!done.ok()) fail(done.error());
  if (!done->has_value() || !(*done)->submap) {
    std::fprintf(stderr, "levels_bench: the scan was not stored\n");
    std::exit(1);
  }
  run.outcome = std::move(**done);
  auto listed = (*atlas)->submapLevels(run.outcome.submap->id);
  if (!listed.ok()) fail(listed.error());
  run.levels = std::move(listed).value();
  return run;
}

double stage(const ta::meshing::MeshingReport& r, const char* name) {
  for (const auto& s : r.stages)
    if (s.stage == name) return s.seconds;
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  std::size_t points = 31'000;
  int pairs = 5;
  double x = 24, y = 15, yaw = 0;
  const char* once = nullptr;
  bool attributes = false;
  for (int i = 1; i < argc; ++i) {
    const bool more = i + 1 < argc;
    if (!std::strcmp(argv[i], "--points") && more) {
      points = std::strtoul(argv[++i], nullptr, 10);
    } else if (!std::strcmp(argv[i], "--pairs") && more) {
      pairs = std::atoi(argv[++i]);
    } else if (!std::strcmp(argv[i], "--x") && more) {
      x = std::atof(argv[++i]);
    } else if (!std::strcmp(argv[i], "--y") && more) {
      y = std::atof(argv[++i]);
    } else if (!std::strcmp(argv[i], "--yaw") && more) {
      yaw = std::atof(argv[++i]);
    } else if (!std::strcmp(argv[i], "--attributes")) {
      attributes = true;
    } else if (!std::strcmp(argv[i], "--once") && more) {
      once = argv[++i];
    } else {
      std::fprintf(stderr,
                   "usage: levels_bench [--points N] [--pairs P] [--x X --y Y --yaw DEG] "
                   "[--once off|on] [--attributes]\n");
      return 2;
    }
  }
  auto site = ta::sim::Site::build({});
  if (!site.ok()) fail(site.error());
  ta::sim::LidarParams lidar;
  lidar.target_points = points;
  ta::sim::ScanRequest request;
  request.rover = {x, y, yaw};
  auto sim = ta::sim::simulateScan(*site, request, lidar);
  if (!sim.ok()) fail(sim.error());
  ta::Scan& scan = sim->scan;
  if (attributes) {
    // Smooth over the ground, as a camera's colour and a return's strength
    // are: from each point's height and range in S.
    scan.cloud.colour_bits = 8;
    for (const auto& p : scan.cloud.points_s) {
      const auto band = [](double v) {
        return static_cast<std::uint16_t>(std::clamp(v, 0.0, 255.0));
      };
      scan.cloud.intensity.push_back(static_cast<float>(1000.0 / (1.0 + p.norm())));
      scan.cloud.colour.push_back({band(128 + 60 * p.z()), band(100 + 3 * p.norm()), 90});
    }
  }
  if (once) {
    const Run run = ingestOnce(scan, !std::strcmp(once, "on"));
    std::printf("%s: %zu points, %zu levels stored, %.3f s\n", once, scan.cloud.size(),
                run.levels.size() - 1, run.seconds);
    return 0;
  }
  std::vector<double> ratios;
  Run last_on;
  double off_levels_stage = 0;
  for (int p = 0; p < pairs; ++p) {
    // Alternate which goes first, so neither always meets a warmer cache.
    Run off, on;
    if (p % 2 == 0) {
      off = ingestOnce(scan, false);
      on = ingestOnce(scan, true);
    } else {
      on = ingestOnce(scan, true);
      off = ingestOnce(scan, false);
    }
    ratios.push_back(on.seconds / off.seconds);
    std::printf(
        "pair %d: off %.3f s, on %.3f s, on/off %.3f (levels stage %.3f s, decimate %.3f "
        "vs %.3f s)\n",
        p + 1, off.seconds, on.seconds, ratios.back(), stage(on.outcome.report, "levels"),
        stage(on.outcome.report, "decimate"), stage(off.outcome.report, "decimate"));
    off_levels_stage += stage(off.outcome.report, "levels");
    last_on = std::move(on);
  }
  std::sort(ratios.begin(), ratios.end());
  std::printf(
      "\n%zu points (%zu retained), %d pairs: median ingest time with levels / without = "
      "%.3f\n",
      scan.cloud.size(), last_on.outcome.submap->counts.retained_points, pairs,
      ratios[ratios.size() / 2]);
  std::printf("\n| level | vertices | triangles | bytes | point error | surface error |\n");
  std::printf("|---|---|---|---|---|---|\n");
  for (const auto& l : last_on.levels) {
    std::printf(
        "| %.3g m%s | %zu | %zu | %zu | %.2f mm | %s |\n", l.max_error_m, l.coarse ? "" : " (own)",
        l.vertices, l.triangles, l.mesh_bytes, 1e3 * l.point_error_m,
        l.surface_error_m ? (std::to_string(1e3 * *l.surface_error_m) + " mm").c_str() : "unknown");
  }
  (void)off_levels_stage;
  // Where the extra time goes: the pipeline alone, with the atlas's levels,
  // each level's proof timed (reference_error_m: 0 against the
  // full-resolution surface, else through a finer proven mesh).
  ta::storage::IngestParams params;
  ta::meshing::MeshingParams m = ta::storage::meshingParamsFor(params);
  m.levels.max_error_m = {0.05, 0.20, 1.00};
  auto meshed = ta::meshing::meshScan(scan, m);
  if (!meshed.ok()) fail(meshed.error());
  std::printf("\npipeline stages with levels:");
  for (const auto& st : meshed->report.stages)
    std::printf(" %s %.3f s", st.stage.c_str(), st.seconds);
  std::printf(
      "\n\n| level | triangles | proof s | vertices put back | triangles left out | points | "
      "attained | proven | proven through |\n|---|---|---|---|---|---|---|---|---|\n");
  for (const auto& l : meshed->levels) {
    std::printf("| %.3g m | %zu | %.3f | %zu | %zu | %.2f mm | %.2f mm | %.2f mm | %s |\n",
                l.max_error_m, l.mesh.triangleCount(), l.report.surface_proof_seconds,
                l.restored_vertices, l.dropped_triangles, 1e3 * l.report.measured_max_error_m,
                1e3 * l.report.surface_error_attained_m, 1e3 * l.report.surface_error_proven_m,
                l.finer_copy              ? "none: the finer mesh itself"
                : l.reference_error_m > 0 ? "a finer mesh"
                                          : "the full-resolution surface");
  }
  return 0;
}
