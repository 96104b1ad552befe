// `surface_bench`: direction (b) of the decimation bound (surface_proof.hpp)
// on the 91-scan simulated campaign of mesh_bench, at targets 0.90 and 0.95:
// each scan meshed one way (the points alone bounded) and both ways
// (MeshingParams::prove_surface: proven and repaired) back to back; the
// reductions, how many scans the repair touched, the largest proven and
// attained distances, and the time both ways as a multiple of one way.
//
// With --grazing, the campaign's poses seen from a 1.5 m mast pitched 3 deg
// down with a 3 x 30 deg raster: ground at about 20-45 m, seen at grazing
// incidence, where the points-only decimation strays most (issue 18).
//
//   build/bench/surface_bench [--scans N] [--grazing]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <vector>

#include "ta/meshing/pipeline.hpp"
#include "ta/sim/campaign.hpp"
#include "ta/sim/lidar.hpp"
#include "ta/sim/site.hpp"

int main(int argc, char** argv) {
  std::size_t scan_count = 91;
  bool grazing = false;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--scans") && i + 1 < argc) {
      scan_count = std::strtoul(argv[++i], nullptr, 10);
    } else if (!std::strcmp(argv[i], "--grazing")) {
      grazing = true;
    } else {
      std::fprintf(stderr, "usage: surface_bench [--scans N] [--grazing]\n");
      return 2;
    }
  }
  auto built = ta::sim::Site::build({});
  if (!built.ok()) return 1;
  const ta::sim::Site& site = *built;
  ta::sim::CampaignParams campaign;
  campaign.scan_count = scan_count;
  campaign.lidar.threads = 0;
  if (grazing) {
    campaign.lidar.mast_height_m = 1.5;
    campaign.lidar.sensor_pitch_deg = -3.0;
    campaign.lidar.vfov_deg = 3.0;
    campaign.lidar.hfov_deg = 30;
    campaign.lidar.target_points = 5000;
  }
  std::vector<ta::Scan> scans;
  for (std::size_t i = 0; i < scan_count; ++i) {
    auto sim = ta::sim::simulateCampaignScan(site, campaign, i);
    if (sim.ok()) scans.push_back(std::move(sim->sim.scan));
  }
  std::printf("surface_bench: %zu campaign scans%s, max_error_m 0.015, one thread\n\n",
              scans.size(), grazing ? " seen grazing (1.5 m mast, 3 deg down)" : "");
  std::printf(
      "| target | one-way ratio (mean) | both-ways ratio (mean) | both-ways ratio (min) | scans "
      "repaired | repairs (mean) | scans short of the target | max attained mm | max proven mm | "
      "max proven - attained mm | one-way ms/scan | both-ways ms/scan | both / one |\n"
      "|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
  const auto seconds = [](auto start) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  };
  for (const double target : {0.90, 0.95}) {
    std::size_t repaired = 0, short_of = 0, n = 0;
    int repairs = 0;
    double one_ratio = 0, both_ratio = 0, min_ratio = 1, attained = 0, proven = 0, gap = 0;
    double one_s = 0, both_s = 0;
    for (const auto& scan : scans) {
      // One way and both ways side by side, so the time ratio is of one
      // moment of the host.
      ta::meshing::MeshingParams params;
      params.decimation.target_ratio = target;
      params.prove_surface = false;
      auto start = std::chrono::steady_clock::now();
      auto one = ta::meshing::meshScan(scan, params);
      one_s += seconds(start);
      params.prove_surface = true;
      start = std::chrono::steady_clock::now();
      auto both = ta::meshing::meshScan(scan, params);
      both_s += seconds(start);
      if (!one.ok() || !both.ok()) continue;
      ++n;
      const auto& d = both->report.decimation;
      one_ratio += one->report.decimation.achieved_ratio;
      both_ratio += d.achieved_ratio;
      min_ratio = std::min(min_ratio, d.achieved_ratio);
      repaired += d.surface_repairs > 0;
      repairs += d.surface_repairs;
      short_of += d.achieved_ratio < target - 1e-9;
      attained = std::max(attained, d.surface_error_attained_m);
      proven = std::max(proven, d.surface_error_proven_m);
      gap = std::max(gap, d.surface_error_proven_m - d.surface_error_attained_m);
    }
    const double count = static_cast<double>(std::max<std::size_t>(n, 1));
    std::printf(
        "| %.2f | %.2f %% | %.2f %% | %.2f %% | %zu | %.2f | %zu | %.2f | %.2f | %.2f | %.1f | "
        "%.1f | "
        "%.2f |\n",
        target, 100 * one_ratio / count, 100 * both_ratio / count, 100 * min_ratio, repaired,
        repairs / count, short_of, 1e3 * attained, 1e3 * proven, 1e3 * gap, 1e3 * one_s / count,
        1e3 * both_s / count, both_s / one_s);
    std::fflush(stdout);
  }
  return 0;
}
