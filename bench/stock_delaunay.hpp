#pragma once
// CGAL's Delaunay triangulation used as it comes: one range insert of a
// scan's angle-space sites with their indices. The issue quotes this piece
// at 0.37 s for 500k points on its machine, so timing it beside the pipeline
// tells a slow host from slow code (mesh_bench --yardstick,
// triangulate_bench --stock, bench/mesh_ab.py).
#include <memory>

#include "ta/core/scan.hpp"

namespace ta::bench {

class StockDelaunay {
 public:
  // The finite, nonzero points' (azimuth, elevation), built once here so
  // that time() measures the insertion alone.
  explicit StockDelaunay(const PointCloud& cloud);
  ~StockDelaunay();
  StockDelaunay(const StockDelaunay&) = delete;
  StockDelaunay& operator=(const StockDelaunay&) = delete;

  struct Run {
    double ms = 0;
    std::size_t sites = 0, vertices = 0, faces = 0;
  };
  // Triangulates the sites once, timed (the triangulation's destruction is not).
  Run time() const;

 private:
  struct Sites;
  std::unique_ptr<Sites> sites_;
};

}  // namespace ta::bench
