#pragma once
// Terrain classes per ground cell (DESIGN.md "Classification", beyond the
// paper): a regular grid in the site frame W; each submap that covers a cell
// measures it from its own triangles, the cell classifier of the atlas's
// model (classify.hpp) turns that into a class, and where several submaps
// cover a cell the per-cell rule (cell_rule.hpp: the finest triangles over
// the cell centre, then the newest) picks the one that speaks for it, so a
// scan that sees flat ground and a hillside is not forced into one label.
//
//   y (north)
//   ^   row rows-1
//   |   ...
//   |   row 0: cells [x0 + c * cell, x0 + (c + 1) * cell) x [y0, y0 + cell)
//   +---------------------------------------> x (east); index = row * cols + col
//
// Cell features (cellFeatureNames(), in order), from one submap's mesh in W:
//   coverage          projected triangle area in the cell / cell area, in [0, 1]
//                     (1 - coverage is the hole and shadow share)
//   slope_mean_deg    3D-area-weighted mean triangle slope
//   slope_std_deg     and its standard deviation
//   steep_fraction    share of the 3D area at slopes >= 30 deg
//   roughness_m       RMS distance (along z) from a least-squares plane
//   relief_m          highest minus lowest surface point in the cell
//   plane_slope_deg   slope of that plane
//   rise_m            the plane's height at the cell centre above the lowest
//                     such height among the submap's cells within
//                     neighbourhood_m (a hill top is flat but high)
// A triangle is spread over the cells it overlaps by sampling it on a
// barycentric grid about cell_m / 4 apart (at least its centroid), each sample
// carrying its share of the triangle's area.

#include <array>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "ta/core/mesh.hpp"
#include "ta/core/pose.hpp"
#include "ta/core/result.hpp"
#include "ta/terrain/cell_rule.hpp"
#include "ta/terrain/classify.hpp"

namespace ta::terrain {

inline constexpr int kCellFeatureCount = 8;
using CellFeatures = std::array<double, kCellFeatureCount>;
const std::vector<std::string>& cellFeatureNames();

struct GroundGrid {
  double x0_m = 0, y0_m = 0;  // south-west corner of cell (0, 0), W
  double cell_m = 2.0;
  std::size_t cols = 0, rows = 0;

  std::size_t cellCount() const { return cols * rows; }
  // The grid of cell_m cells aligned on whole multiples of cell_m (so grids
  // of different queries line up) that covers [min_x, max_x] x [min_y, max_y].
  static GroundGrid covering(double min_x_m, double min_y_m, double max_x_m, double max_y_m,
                             double cell_m);
};

// One submap's measure of one cell.
struct CellObservation {
  std::size_t index = 0;  // into the grid, row * cols + col
  CellFeatures features{};
  // The submap's offer to the per-cell rule (cell_rule.hpp): the mean edge
  // length of its triangles over the cell centre, +inf when none is.
  double centre_edge_m = std::numeric_limits<double>::infinity();
};

// The cells of `grid` that the mesh (in S, placed by T_WS) covers at least
// params.min_coverage of, with their features. Cells outside the grid are
// ignored. Linear in the mesh size plus the cells under its box.
std::vector<CellObservation> measureCells(const GroundGrid& grid, const Mesh& mesh_s,
                                          const Pose& T_WS, const CellGridParams& params);

inline constexpr std::int8_t kUnobservedCell = -1;
// Observed, but won by a submap without a class while no cell classifier
// labels cells (ClassMapBuilder without one).
inline constexpr std::int8_t kUnclassifiedCell = -2;

struct ClassMap {
  GroundGrid grid;
  // per cell: TerrainClass code, kUnobservedCell or kUnclassifiedCell
  std::vector<std::int8_t> classes;
  std::vector<ClassProbabilities> probability;  // per cell; zeros where not labelled by cells
  std::vector<std::int64_t> source;             // per cell: the winning submap's source id, or -1
  std::array<double, kTerrainClassCount> area_m2{};  // area of the cells of each class
  double unclassified_m2 = 0;                        // area of the kUnclassifiedCell cells
  std::size_t observed_cells = 0;                    // labelled or unclassified
  bool labelled_by_cells = false;  // classes from the cell classifier, not the submaps' own
};

// Builds a class map from submaps given in any order: add() measures one
// submap and keeps, per cell, the winner of the per-cell rule
// (cell_rule.hpp); finish() labels the winners. With a model that has a cell
// classifier (model.has_cells) it labels each cell from the winner's
// measure of it; otherwise each cell takes its winner's own class (the
// submap_class given with it, kUnclassifiedCell for none), so per-class
// areas still count each cell once.
class ClassMapBuilder {
 public:
  ClassMapBuilder(const GroundGrid& grid, const TerrainModel& model);
  // No cell classifier: cells take their winning submap's class.
  explicit ClassMapBuilder(const GroundGrid& grid);
  void add(const Mesh& mesh_s, const Pose& T_WS, std::int64_t captured_at_ms,
           std::int64_t source_id, std::int8_t submap_class = kUnclassifiedCell);
  // The observations of one submap measured elsewhere (measureCells with
  // this builder's grid and cell_grid params).
  void addObservations(const std::vector<CellObservation>& cells, std::int64_t captured_at_ms,
                       std::int64_t source_id, std::int8_t submap_class = kUnclassifiedCell);
  ClassMap finish() const;

 private:
  GroundGrid grid_;
  const TerrainModel* model_ = nullptr;  // null, or has_cells
  CellGridParams cell_grid_;
  std::vector<CellFeatures> features_;
  std::vector<CellClaim> claims_;
  std::vector<std::int8_t> submap_class_;
};

}  // namespace ta::terrain
