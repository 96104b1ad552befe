#pragma once
// Scoring the physics-based classes (ta/traverse/classes.hpp) against the
// simulator's per-cell truth (ta/sim/cell_truth.hpp) on a site: 360 deg
// scans on a lattice over it, meshed by the pipeline, their 0.1 m measures
// merged by the per-cell rule, classed per 2 m cell, and each observed cell
// compared with its truth. Shared by meshing_tests (a lower bound) and
// traverse_bench (the figure in docs/BENCHMARKS.md).

#include <array>
#include <cstddef>
#include <vector>

#include "ta/meshing/pipeline.hpp"
#include "ta/sim/campaign.hpp"
#include "ta/sim/cell_truth.hpp"
#include "ta/sim/lidar.hpp"
#include "ta/traverse/classes.hpp"
#include "ta/traverse/cost.hpp"
#include "ta/traverse/height_grid.hpp"

namespace ta::physics_score {

// A site the classes were never looked at on while they were written: its
// own seed, rock densities and hill shape.
inline sim::SiteParams untunedSite() {
  sim::SiteParams p;
  p.seed = 20261224;
  p.flat_rock_k = 0.03;
  p.field_rock_k = 0.12;
  p.hill_height_m = 3.0;
  p.cliff_width_m = 1.8;
  return p;
}

// Scan positions every spacing_m over the site, each nudged (up to 2 m) to
// the first spot a rover could stand on (checkCampaignPose).
inline std::vector<sim::RoverPose2d> latticePoses(const sim::Site& site, double spacing_m) {
  std::vector<sim::RoverPose2d> poses;
  sim::LidarParams lidar;
  lidar.pan = true;
  for (double y = spacing_m / 2; y < sim::kSiteSizeYM; y += spacing_m)
    for (double x = spacing_m / 2; x < sim::kSiteSizeXM; x += spacing_m) {
      bool placed = false;
      for (double r = 0; r <= 2.0 && !placed; r += 0.5)
        for (int k = 0; k < 8 && !placed; ++k) {
          const double a = k * 0.785398;
          const sim::RoverPose2d pose{x + r * std::cos(a), y + r * std::sin(a), 0};
          const auto placement = sim::placeRover(site, pose, lidar);
          if (placement.ok() && sim::checkCampaignPose(site, *placement, 1.0).ok()) {
            poses.push_back(pose);
            placed = true;
          }
          if (r == 0) break;
        }
    }
  return poses;
}

struct Score {
  std::size_t scans = 0;
  std::size_t observed = 0;  // 2 m cells scored
  std::size_t correct = 0;
  // confusion[truth][class]
  std::array<std::array<std::size_t, 3>, 3> confusion{};
  double accuracy() const {
    return observed == 0 ? 0 : static_cast<double>(correct) / static_cast<double>(observed);
  }
};

inline Score scorePhysicsClasses(const sim::Site& site, const std::vector<sim::RoverPose2d>& poses,
                                 std::size_t points_per_scan) {
  traverse::RoverProfile profile;  // its radius_m and wheel_m set the measures
  const traverse::GridWindow fine =
      traverse::GridWindow::covering(0, 0, sim::kSiteSizeXM - 1e-6, sim::kSiteSizeYM - 1e-6);
  traverse::CostMapBuilder builder(fine);
  Score score;
  sim::LidarParams lidar;
  lidar.pan = true;
  lidar.target_points = points_per_scan;
  meshing::MeshingParams meshing;
  meshing.prove_surface = false;
  for (std::size_t k = 0; k < poses.size(); ++k) {
    sim::ScanRequest request;
    request.rover = poses[k];
    request.scan_index = k;
    const auto scan = sim::simulateScan(site, request, lidar);
    if (!scan.ok()) continue;
    const auto meshed = meshing::meshScan(scan->scan, meshing);
    if (!meshed.ok()) continue;
    const auto heights = traverse::rasterizeHeights(meshed->mesh, scan->scan.meta.T_WS);
    if (!heights.ok()) continue;
    const auto id = static_cast<std::int64_t>(k + 1);
    builder.add(traverse::computeCosts(*heights, profile, id), id, id);
    ++score.scans;
  }
  const traverse::CostGrid merged = std::move(builder).finish();
  const traverse::GridWindow coarse = traverse::GridWindow::covering(
      0, 0, sim::kSiteSizeXM - 1e-6, sim::kSiteSizeYM - 1e-6, traverse::kClassCellM);
  const traverse::PhysicsClassMap classes =
      traverse::classifyByPhysics(merged, coarse, profile.wheel_m);
  for (std::int64_t r = 0; r < coarse.rows; ++r)
    for (std::int64_t c = 0; c < coarse.cols; ++c) {
      const traverse::PhysicsCell& cell = classes.cells[coarse.index(c, r)];
      if (cell.terrain_class == traverse::kUnobservedClass) continue;
      const auto truth = static_cast<std::size_t>(
          sim::cellTruth(site, coarse.minXM() + static_cast<double>(c) * coarse.cell_m,
                         coarse.minYM() + static_cast<double>(r) * coarse.cell_m, coarse.cell_m));
      const auto got = static_cast<std::size_t>(cell.terrain_class);
      ++score.confusion[truth][got];
      ++score.observed;
      score.correct += truth == got ? 1 : 0;
    }
  return score;
}

}  // namespace ta::physics_score
