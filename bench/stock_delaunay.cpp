#include "stock_delaunay.hpp"

#include <CGAL/Delaunay_triangulation_2.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Triangulation_vertex_base_with_info_2.h>

#include <chrono>
#include <cstdint>
#include <utility>
#include <vector>

#include "ta/core/mesh.hpp"

namespace ta::bench {
namespace {

using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using Delaunay = CGAL::Delaunay_triangulation_2<
    Kernel, CGAL::Triangulation_data_structure_2<
                CGAL::Triangulation_vertex_base_with_info_2<std::uint32_t, Kernel>>>;

}  // namespace

struct StockDelaunay::Sites {
  std::vector<std::pair<Kernel::Point_2, std::uint32_t>> list;
};

StockDelaunay::StockDelaunay(const PointCloud& cloud) : sites_(std::make_unique<Sites>()) {
  sites_->list.reserve(cloud.size());
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const Eigen::Vector3f& p = cloud.points_s[i];
    if (!p.allFinite() || p.squaredNorm() == 0) continue;
    const AngularPoint a = angularOf(p);
    sites_->list.emplace_back(Kernel::Point_2(a.azimuth_rad, a.elevation_rad),
                              static_cast<std::uint32_t>(i));
  }
}

StockDelaunay::~StockDelaunay() = default;

StockDelaunay::Run StockDelaunay::time() const {
  Run run;
  Delaunay dt;
  const auto t0 = std::chrono::steady_clock::now();
  dt.insert(sites_->list.begin(), sites_->list.end());
  const auto t1 = std::chrono::steady_clock::now();
  run.ms = std::chrono::duration<double, std::milli>(t1 - t0).count();
  run.sites = sites_->list.size();
  run.vertices = dt.number_of_vertices();
  run.faces = dt.number_of_faces();
  return run;
}

}  // namespace ta::bench
