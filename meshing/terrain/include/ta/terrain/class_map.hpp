#pragma once
// Terrain classes per ground cell (DESIGN.md "Classification", beyond the
// paper): a regular grid in the site frame W; each submap that covers a cell
// measures it from its own triangles, the cell classifier of the atlas's
// model (classify.hpp) turns that into a class, and where several submaps
// cover a cell the newest one (latest capture, then highest id) wins, so a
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
#include <string>
#include <vector>

#include "ta/core/mesh.hpp"
#include "ta/core/pose.hpp"
#include "ta/core/result.hpp"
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
};

// The cells of `grid` that the mesh (in S, placed by T_WS) covers at least
// params.min_coverage of, with their features. Cells outside the grid are
// ignored. Linear in the mesh size plus the cells under its box.
std::vector<CellObservation> measureCells(const GroundGrid& grid, const Mesh& mesh_s,
                                          const Pose& T_WS, const CellGridParams& params);

inline constexpr std::int8_t kUnobservedCell = -1;

struct ClassMap {
  GroundGrid grid;
  std::vector<std::int8_t> classes;             // per cell: TerrainClass code, or kUnobservedCell
  std::vector<ClassProbabilities> probability;  // per cell; zeros where unobserved
  std::vector<std::int64_t> source;             // per cell: the winning submap's source id, or -1
  std::array<double, kTerrainClassCount> area_m2{};  // area of the cells of each class
  std::size_t observed_cells = 0;
};

// Builds a class map from submaps given in any order: add() measures one
// submap and keeps, per cell, the newest observation; finish() classifies the
// winners with the model's cell classifier. Precondition: model.has_cells.
class ClassMapBuilder {
 public:
  ClassMapBuilder(const GroundGrid& grid, const TerrainModel& model);
  // Newer means a later captured_at_ms, then a higher source_id.
  void add(const Mesh& mesh_s, const Pose& T_WS, std::int64_t captured_at_ms,
           std::int64_t source_id);
  // The observations of one submap measured elsewhere (measureCells with
  // this builder's grid and the model's cell_grid params).
  void addObservations(const std::vector<CellObservation>& cells, std::int64_t captured_at_ms,
                       std::int64_t source_id);
  ClassMap finish() const;

 private:
  GroundGrid grid_;
  const TerrainModel* model_;
  std::vector<CellFeatures> features_;
  std::vector<std::int64_t> time_;
  std::vector<std::int64_t> source_;
};

}  // namespace ta::terrain
