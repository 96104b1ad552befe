#pragma once
// Scoring the physics-based classes (ta/traverse/classes.hpp) against the
// simulator's per-cell truth (ta/sim/cell_truth.hpp) on a site: 360 deg
// scans on a lattice over it, meshed by the pipeline, their 0.1 m measures
// merged by the per-cell rule, classed per 2 m cell, and each observed cell
// compared with its truth. Shared by meshing_tests (a lower bound) and
// traverse_bench (the figure in docs/BENCHMARKS.md).

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "ta/meshing/pipeline.hpp"
#include "ta/sim/campaign.hpp"
#include "ta/sim/cell_truth.hpp"
#include "ta/sim/lidar.hpp"
#include "ta/terrain/class_map.hpp"
#include "ta/terrain/classify.hpp"
#include "ta/traverse/classes.hpp"
#include "ta/traverse/cost.hpp"
#include "ta/traverse/height_grid.hpp"

namespace ta::physics_score {

// The default site but for its seed, rock densities (flat ground, the rock
// field), hill height and cliff width.
inline sim::SiteParams siteOf(std::uint64_t seed, double flat_rock_k, double field_rock_k,
                              double hill_height_m, double cliff_width_m) {
  sim::SiteParams p;
  p.seed = seed;
  p.flat_rock_k = flat_rock_k;
  p.field_rock_k = field_rock_k;
  p.hill_height_m = hill_height_m;
  p.cliff_width_m = cliff_width_m;
  return p;
}

// A site the classes were never looked at on while they were written: its
// own seed, rock densities and hill shape. (The first such site, seed
// 20261224, scored the first version of the rise measure and so is no longer
// untouched: firstCheckSite(). The measure was then reworked on the default
// site alone.)
inline sim::SiteParams untunedSite() {
  return siteOf(20261225, 0.025, 0.15, 2.2, 0.8);
}

// The site the classes are scored on once, after untunedSite() had been
// looked at: its parameters fixed before any score of it was seen.
inline sim::SiteParams freshSite() {
  return siteOf(20261226, 0.035, 0.1, 2.8, 1.3);
}

// The site the final design is scored on once: its parameters fixed
// (another seed; rock densities, hill height and cliff unlike the other
// sites') before any design that is to be scored on it was written.
inline sim::SiteParams blindSite() {
  return siteOf(20261227, 0.045, 0.13, 2.0, 1.6);
}

inline sim::SiteParams firstCheckSite() {
  return siteOf(20261224, 0.03, 0.12, 3.0, 1.8);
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

// One scored cell, for a look at where the classes and the truth differ.
struct ScoredCell {
  double x0_m = 0, y0_m = 0;
  int truth = 0, got = 0;
  double rise_m = 0, slope_deg = 0, truth_slope_deg = 0;
  double largest_rock_m = 0, tallest_rock_m = 0;  // rocks centred in the cell
};

struct Score {
  std::vector<ScoredCell> cells;
  // The learned per-cell classes (the default model's cell classifier,
  // class_map.hpp) on the same scans, scored the same way.
  std::size_t learned_observed = 0, learned_correct = 0;
  std::array<std::array<std::size_t, 3>, 3> learned_confusion{};
  double learnedAccuracy() const {
    return learned_observed == 0
               ? 0
               : static_cast<double>(learned_correct) / static_cast<double>(learned_observed);
  }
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
  std::vector<traverse::CostGrid> grids;
  std::vector<std::int64_t> ids;
  Score score;
  const terrain::TerrainModel model = terrain::defaultTerrainModel().value();
  const terrain::GroundGrid ground = terrain::GroundGrid::covering(
      0, 0, sim::kSiteSizeXM - 1e-6, sim::kSiteSizeYM - 1e-6, traverse::kClassCellM);
  terrain::ClassMapBuilder learned(ground, model);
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
    grids.push_back(traverse::computeCosts(*heights, profile, id));
    ids.push_back(id);
    learned.add(meshed->mesh, scan->scan.meta.T_WS, id, id);
    ++score.scans;
  }
  std::vector<const traverse::CostGrid*> each;
  for (const traverse::CostGrid& g : grids) each.push_back(&g);
  const traverse::CostGrid merged = traverse::mergeCosts(fine, profile, each, ids, ids);
  grids.clear();
  const traverse::GridWindow coarse = traverse::GridWindow::covering(
      0, 0, sim::kSiteSizeXM - 1e-6, sim::kSiteSizeYM - 1e-6, traverse::kClassCellM);
  const traverse::PhysicsClassMap classes = traverse::classifyByPhysics(merged, coarse);
  for (std::int64_t r = 0; r < coarse.rows; ++r)
    for (std::int64_t c = 0; c < coarse.cols; ++c) {
      const traverse::PhysicsCell& cell = classes.cells[coarse.index(c, r)];
      if (cell.terrain_class == traverse::kUnobservedClass) continue;
      const auto truth = static_cast<std::size_t>(
          sim::cellTruth(site, coarse.minXM() + static_cast<double>(c) * coarse.cell_m,
                         coarse.minYM() + static_cast<double>(r) * coarse.cell_m, coarse.cell_m));
      const auto got = static_cast<std::size_t>(cell.terrain_class);
      ScoredCell sc;
      sc.x0_m = coarse.minXM() + static_cast<double>(c) * coarse.cell_m;
      sc.y0_m = coarse.minYM() + static_cast<double>(r) * coarse.cell_m;
      sc.truth = static_cast<int>(truth);
      sc.got = static_cast<int>(got);
      sc.rise_m = cell.rise_m;
      sc.slope_deg = cell.slope_deg;
      sc.truth_slope_deg = sim::meanGeneratingSlopeDeg(site, sc.x0_m, sc.y0_m, coarse.cell_m);
      for (const sim::Rock& rock : site.rocks())
        if (rock.x_m >= sc.x0_m && rock.x_m < sc.x0_m + coarse.cell_m && rock.y_m >= sc.y0_m &&
            rock.y_m < sc.y0_m + coarse.cell_m) {
          sc.largest_rock_m = std::max(sc.largest_rock_m, 2 * rock.semi_major_m);
          sc.tallest_rock_m = std::max(sc.tallest_rock_m, rock.height_m);
        }
      score.cells.push_back(sc);
      ++score.confusion[truth][got];
      ++score.observed;
      score.correct += truth == got ? 1 : 0;
    }
  const terrain::ClassMap learned_map = learned.finish();
  for (std::size_t r = 0; r < ground.rows; ++r)
    for (std::size_t c = 0; c < ground.cols; ++c) {
      const std::int8_t got = learned_map.classes[r * ground.cols + c];
      if (got < 0) continue;
      const double x0 = ground.x0_m + static_cast<double>(c) * ground.cell_m;
      const double y0 = ground.y0_m + static_cast<double>(r) * ground.cell_m;
      const auto truth = static_cast<std::size_t>(sim::cellTruth(site, x0, y0, ground.cell_m));
      ++score.learned_confusion[truth][static_cast<std::size_t>(got)];
      ++score.learned_observed;
      score.learned_correct += truth == static_cast<std::size_t>(got) ? 1 : 0;
    }
  return score;
}

}  // namespace ta::physics_score
