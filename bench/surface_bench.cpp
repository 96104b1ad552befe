// `surface_bench`: direction (b) of the decimation bound (surface_proof.hpp)
// on the 91-scan simulated campaign of mesh_bench, at targets 0.90 and 0.95:
// how many scans today's decimation leaves over the bound, the largest
// proven and attained distances, and the proof's time and memory per point.
//
//   build/bench/surface_bench [--scans N]
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <vector>

#include "ta/meshing/pipeline.hpp"
#include "ta/meshing/surface_proof.hpp"
#include "ta/sim/campaign.hpp"
#include "ta/sim/lidar.hpp"
#include "ta/sim/site.hpp"

int main(int argc, char** argv) {
  std::size_t scan_count = 91;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--scans") && i + 1 < argc) {
      scan_count = std::strtoul(argv[++i], nullptr, 10);
    } else {
      std::fprintf(stderr, "usage: surface_bench [--scans N]\n");
      return 2;
    }
  }
  auto built = ta::sim::Site::build({});
  if (!built.ok()) return 1;
  const ta::sim::Site& site = *built;
  ta::sim::CampaignParams campaign;
  campaign.scan_count = scan_count;
  campaign.lidar.threads = 0;
  std::vector<ta::Scan> scans;
  for (std::size_t i = 0; i < scan_count; ++i) {
    const auto intended = static_cast<ta::TerrainClass>(i % ta::kTerrainClassCount);
    auto pose = ta::sim::chooseCampaignPose(site, campaign, i, intended);
    if (!pose.ok()) continue;
    ta::sim::ScanRequest request;
    request.rover = *pose;
    request.scan_index = i;
    auto sim = ta::sim::simulateScan(site, request, campaign.lidar);
    if (sim.ok()) scans.push_back(std::move(sim->scan));
  }
  std::printf("surface_bench: %zu campaign scans, max_error_m 0.015, one thread\n\n", scans.size());
  std::printf(
      "| target | scans over the bound (attained > 15 mm) | scans not proven within it | max "
      "attained mm | max proven mm | max proven - attained mm | proof ms/scan (mean) | proof "
      "us/point | proof structures bytes/point (max) |\n|---|---|---|---|---|---|---|---|---|\n");
  for (const double target : {0.90, 0.95}) {
    std::size_t over = 0, unproven = 0;
    double attained = 0, proven = 0, gap = 0, seconds = 0, points = 0, bytes_pp = 0;
    for (const auto& scan : scans) {
      ta::meshing::MeshingParams params;
      params.decimation.target_ratio = target;
      params.prove_surface = true;
      auto meshed = ta::meshing::meshScan(scan, params);
      if (!meshed.ok()) continue;
      const auto& d = meshed->report.decimation;
      over += d.surface_error_attained_m > d.bound_m;
      unproven += d.surface_triangles_unproven > 0;
      attained = std::max(attained, d.surface_error_attained_m);
      proven = std::max(proven, d.surface_error_proven_m);
      gap = std::max(gap, d.surface_error_proven_m - d.surface_error_attained_m);
      seconds += d.surface_proof_seconds;
      points += static_cast<double>(scan.cloud.size());
      // The proof's structures: the angular index (reported by the proof)
      // plus its per-final-triangle results (probe, bound, attained, counts:
      // 40 bytes each).
      ta::meshing::SurfaceProofParams proof_params;
      proof_params.bound_m = d.bound_m;
      if (&scan == &scans.front()) {
        const auto proof =
            ta::meshing::proveSurfaceBound(meshed->mesh, meshed->full_resolution, proof_params);
        bytes_pp = static_cast<double>(proof.index_bytes + 40 * meshed->mesh.triangles.size()) /
                   static_cast<double>(scan.cloud.size());
      }
    }
    std::printf("| %.2f | %zu | %zu | %.2f | %.2f | %.2f | %.1f | %.1f | %.1f (first scan) |\n",
                target, over, unproven, 1e3 * attained, 1e3 * proven, 1e3 * gap,
                1e3 * seconds / static_cast<double>(scans.size()), 1e6 * seconds / points,
                bytes_pp);
    std::fflush(stdout);
  }
  return 0;
}
