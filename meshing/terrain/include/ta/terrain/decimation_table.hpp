#pragma once
// The source work's Table 1 (Rekleitis et al. 2007: decimation of 91 scans at
// target ratios 75/80/90/95 %, 1.5 cm) and the slope histograms of its Fig. 6,
// accumulated from meshed scans. Shared by bench/mesh_bench and `atlas
// report` so both print the same numbers from the same definitions.

#include <cstddef>
#include <cstdint>
#include <map>
#include <vector>

#include "ta/meshing/pipeline.hpp"

namespace ta::terrain {

// One target column of Table 1.
struct DecimationColumn {
  double target_ratio = 0;
  std::size_t scans = 0;
  double avg_points = 0;  // vertices after decimation
  double avg_triangles = 0;
  double avg_ratio = 0;                     // achieved ratio, mean over scans
  double std_ratio = 0;                     // population standard deviation over scans
  double max_error_m = 0;                   // largest measured error of any scan
  std::vector<std::uint64_t> slope_counts;  // triangles per slope bin, summed over scans (Fig. 6)
};

struct DecimationTable {
  std::size_t scans = 0;       // of the first target column (the "original" column)
  double avg_points_full = 0;  // vertices of the full-resolution meshes
  double avg_triangles_full = 0;
  double slope_bin_deg = 5;
  std::vector<std::uint64_t> slope_counts_full;  // full-resolution triangles per bin, summed
  std::vector<DecimationColumn> columns;         // by ascending target
};

// Collects meshed scans per target ratio. add() for every (target, scan); a
// scan that failed to mesh is simply not added.
class DecimationTableBuilder {
 public:
  void add(double target_ratio, const meshing::MeshedScan& meshed);
  // Columns by ascending target; the original column from the lowest target's
  // scans (the full-resolution mesh does not depend on the target).
  DecimationTable table() const;

 private:
  struct Samples {
    std::vector<double> points_before, triangles_before, points_after, triangles_after, ratio,
        error;
    std::vector<std::uint64_t> slope, slope_full;
    double bin_deg = 5;
  };
  std::map<double, Samples> by_target_;
};

// The share of each bin in `counts` (0 for an empty histogram).
std::vector<double> shares(const std::vector<std::uint64_t>& counts);

}  // namespace ta::terrain
