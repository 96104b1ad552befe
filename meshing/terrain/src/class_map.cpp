// Per-cell terrain classes (class_map.hpp).
#include "ta/terrain/class_map.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cassert>
#include <cmath>
#include <limits>
#include <numbers>

namespace ta::terrain {
namespace {

constexpr double kSteepDeg = 30.0;
constexpr double kRadToDeg = 180.0 / std::numbers::pi;
// At most this many samples per triangle (a 16 x 16 barycentric grid): a
// triangle larger than that is a flat expanse the decimation left whole.
constexpr int kMaxSubdivisions = 16;

// Sums of one cell under one submap.
struct CellSums {
  double area_xy = 0;  // projected area
  double area_3d = 0;
  double slope_w = 0, slope_mean = 0, slope_m2 = 0;  // West's weighted moments, by 3D area
  double steep_3d = 0;
  // Least-squares plane z = a + b x + c y, x and y from the cell centre, by projected area.
  double w = 0, wx = 0, wy = 0, wz = 0, wxx = 0, wxy = 0, wyy = 0, wxz = 0, wyz = 0, wzz = 0;
  double z_min = std::numeric_limits<double>::infinity();
  double z_max = -std::numeric_limits<double>::infinity();

  void addSlope(double slope_deg, double a3) {
    if (!(a3 > 0)) return;
    slope_w += a3;
    const double d = slope_deg - slope_mean;
    slope_mean += (a3 / slope_w) * d;
    slope_m2 += a3 * d * (slope_deg - slope_mean);
    area_3d += a3;
    if (slope_deg >= kSteepDeg) steep_3d += a3;
  }
  void addPoint(double x, double y, double z, double a) {
    z_min = std::min(z_min, z);
    z_max = std::max(z_max, z);
    if (!(a > 0)) return;
    area_xy += a;
    w += a;
    wx += a * x;
    wy += a * y;
    wz += a * z;
    wxx += a * x * x;
    wxy += a * x * y;
    wyy += a * y * y;
    wxz += a * x * z;
    wyz += a * y * z;
    wzz += a * z * z;
  }
};

}  // namespace

const std::vector<std::string>& cellFeatureNames() {
  static const std::vector<std::string> kNames = {
      "coverage",    "slope_mean_deg", "slope_std_deg",   "steep_fraction",
      "roughness_m", "relief_m",       "plane_slope_deg", "rise_m"};
  return kNames;
}

GroundGrid GroundGrid::covering(double min_x, double min_y, double max_x, double max_y,
                                double cell_m) {
  GroundGrid g;
  g.cell_m = cell_m;
  const double c0 = std::floor(min_x / cell_m), r0 = std::floor(min_y / cell_m);
  const double c1 = std::ceil(max_x / cell_m), r1 = std::ceil(max_y / cell_m);
  g.x0_m = c0 * cell_m;
  g.y0_m = r0 * cell_m;
  g.cols = static_cast<std::size_t>(std::max(1.0, c1 - c0));
  g.rows = static_cast<std::size_t>(std::max(1.0, r1 - r0));
  return g;
}

std::vector<CellObservation> measureCells(const GroundGrid& grid, const Mesh& mesh_s,
                                          const Pose& T_WS, const CellGridParams& params) {
  std::vector<CellObservation> out;
  if (mesh_s.triangles.empty() || grid.cellCount() == 0) return out;
  std::vector<Eigen::Vector3d> v(mesh_s.vertices_s.size());
  Eigen::Vector2d lo = Eigen::Vector2d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector2d hi = -lo;
  for (std::size_t i = 0; i < v.size(); ++i) {
    v[i] = T_WS.apply(mesh_s.vertices_s[i].cast<double>());
    lo = lo.cwiseMin(v[i].head<2>());
    hi = hi.cwiseMax(v[i].head<2>());
  }
  // The window of the grid under the mesh's box: everything below works in it.
  const double cell = grid.cell_m;
  const auto clampCol = [&](double x) {
    return static_cast<long>(
        std::clamp(std::floor((x - grid.x0_m) / cell), -1.0, static_cast<double>(grid.cols)));
  };
  const auto clampRow = [&](double y) {
    return static_cast<long>(
        std::clamp(std::floor((y - grid.y0_m) / cell), -1.0, static_cast<double>(grid.rows)));
  };
  const long c0 = std::max(0L, clampCol(lo.x())),
             c1 = std::min(static_cast<long>(grid.cols) - 1, clampCol(hi.x()));
  const long r0 = std::max(0L, clampRow(lo.y())),
             r1 = std::min(static_cast<long>(grid.rows) - 1, clampRow(hi.y()));
  if (c0 > c1 || r0 > r1) return out;
  const long wc = c1 - c0 + 1, wr = r1 - r0 + 1;
  std::vector<CellSums> sums(static_cast<std::size_t>(wc * wr));
  auto cellOf = [&](double x, double y) -> CellSums* {
    const long c = static_cast<long>(std::floor((x - grid.x0_m) / cell)) - c0;
    const long r = static_cast<long>(std::floor((y - grid.y0_m) / cell)) - r0;
    if (c < 0 || r < 0 || c >= wc || r >= wr) return nullptr;
    return &sums[static_cast<std::size_t>(r * wc + c)];
  };
  auto centreOf = [&](const CellSums* s) {
    const long i = s - sums.data();
    return Eigen::Vector2d(grid.x0_m + (static_cast<double>(c0 + i % wc) + 0.5) * cell,
                           grid.y0_m + (static_cast<double>(r0 + i / wc) + 0.5) * cell);
  };
  // The per-cell rule's offer: the triangles over each cell centre.
  std::vector<CentreCover> centre(sums.size());
  auto coverCentres = [&](const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                          const Eigen::Vector3d& c) {
    const double x_lo = std::min({a.x(), b.x(), c.x()}), x_hi = std::max({a.x(), b.x(), c.x()});
    const double y_lo = std::min({a.y(), b.y(), c.y()}), y_hi = std::max({a.y(), b.y(), c.y()});
    // Window cells whose centre lies in the triangle's xy box.
    const long ca = std::max(c0, static_cast<long>(std::ceil((x_lo - grid.x0_m) / cell - 0.5)));
    const long cb = std::min(c1, static_cast<long>(std::floor((x_hi - grid.x0_m) / cell - 0.5)));
    const long ra = std::max(r0, static_cast<long>(std::ceil((y_lo - grid.y0_m) / cell - 0.5)));
    const long rb = std::min(r1, static_cast<long>(std::floor((y_hi - grid.y0_m) / cell - 0.5)));
    for (long r = ra; r <= rb; ++r) {
      for (long col = ca; col <= cb; ++col) {
        const double x = grid.x0_m + (static_cast<double>(col) + 0.5) * cell;
        const double y = grid.y0_m + (static_cast<double>(r) + 0.5) * cell;
        if (coversXy(a, b, c, x, y))
          centre[static_cast<std::size_t>((r - r0) * wc + (col - c0))].add(a, b, c);
      }
    }
  };
  const double sample_m = cell / 4;
  for (const Triangle& t : mesh_s.triangles) {
    const Eigen::Vector3d& a = v[t[0]];
    const Eigen::Vector3d& b = v[t[1]];
    const Eigen::Vector3d& c = v[t[2]];
    coverCentres(a, b, c);
    const Eigen::Vector3d n = (b - a).cross(c - a);
    const double a3 = 0.5 * n.norm();
    const double axy = 0.5 * std::abs(n.z());
    const double slope_deg =
        a3 > 0 ? std::acos(std::min(1.0, std::abs(n.z()) / (2 * a3))) * kRadToDeg : 0.0;
    for (const Eigen::Vector3d* p : {&a, &b, &c}) {
      if (CellSums* s = cellOf(p->x(), p->y())) {
        s->z_min = std::min(s->z_min, p->z());
        s->z_max = std::max(s->z_max, p->z());
      }
    }
    const int m =
        std::clamp(static_cast<int>(std::ceil(std::sqrt(std::max(axy, a3 * 0.25)) / sample_m)), 1,
                   kMaxSubdivisions);
    const double share = 1.0 / (m * m);
    // The m^2 sub-triangles of a barycentric grid, each by its centroid.
    auto sample = [&](double u, double w) {
      const Eigen::Vector3d p = a + u * (b - a) + w * (c - a);
      CellSums* s = cellOf(p.x(), p.y());
      if (!s) return;
      const Eigen::Vector2d o = centreOf(s);
      s->addPoint(p.x() - o.x(), p.y() - o.y(), p.z(), axy * share);
      s->addSlope(slope_deg, a3 * share);
    };
    for (int i = 0; i < m; ++i) {
      for (int j = 0; i + j < m; ++j) {
        sample((i + 1.0 / 3) / m, (j + 1.0 / 3) / m);
        if (i + j <= m - 2) sample((i + 2.0 / 3) / m, (j + 2.0 / 3) / m);
      }
    }
  }

  // Features of every cell covered enough; the plane heights for the rise.
  const double cell_area = cell * cell;
  struct Local {
    long index;
    CellFeatures f;
    double z_centre;
  };
  std::vector<Local> local;
  for (long i = 0; i < wc * wr; ++i) {
    const CellSums& s = sums[static_cast<std::size_t>(i)];
    const double coverage = std::min(1.0, s.area_xy / cell_area);
    if (!(coverage >= params.min_coverage) || !(s.w > 0)) continue;
    CellFeatures f{};
    f[0] = coverage;
    f[1] = s.slope_w > 0 ? s.slope_mean : 0.0;
    f[2] = s.slope_w > 0 ? std::sqrt(std::max(0.0, s.slope_m2 / s.slope_w)) : 0.0;
    f[3] = s.area_3d > 0 ? s.steep_3d / s.area_3d : 0.0;
    Eigen::Matrix3d A;
    A << s.w, s.wx, s.wy, s.wx, s.wxx, s.wxy, s.wy, s.wxy, s.wyy;
    const Eigen::Vector3d rhs(s.wz, s.wxz, s.wyz);
    Eigen::Vector3d plane(s.wz / s.w, 0, 0);
    // A plane needs spread in both x and y; a sliver of samples keeps the mean height.
    const Eigen::FullPivLU<Eigen::Matrix3d> lu(A);
    if (lu.rank() == 3 && std::abs(A.determinant()) > 1e-12 * std::pow(s.w * cell_area, 3))
      plane = lu.solve(rhs);
    const double sse = s.wzz - 2 * plane.dot(rhs) + plane.dot(A * plane);
    f[4] = std::sqrt(std::max(0.0, sse / s.w));
    f[5] = std::isfinite(s.z_max - s.z_min) ? s.z_max - s.z_min : 0.0;
    f[6] = std::atan(std::hypot(plane[1], plane[2])) * kRadToDeg;
    local.push_back({i, f, plane[0]});
  }
  const long reach = static_cast<long>(std::floor(params.neighbourhood_m / cell));
  std::vector<double> z_of(static_cast<std::size_t>(wc * wr),
                           std::numeric_limits<double>::quiet_NaN());
  for (const Local& l : local) z_of[static_cast<std::size_t>(l.index)] = l.z_centre;
  const double reach2 = params.neighbourhood_m * params.neighbourhood_m;
  out.reserve(local.size());
  for (Local& l : local) {
    const long c = l.index % wc, r = l.index / wc;
    double lowest = l.z_centre;
    for (long dr = -reach; dr <= reach; ++dr) {
      for (long dc = -reach; dc <= reach; ++dc) {
        const long cc = c + dc, rr = r + dr;
        if (cc < 0 || rr < 0 || cc >= wc || rr >= wr) continue;
        if (static_cast<double>(dc * dc + dr * dr) * cell * cell > reach2) continue;
        const double z = z_of[static_cast<std::size_t>(rr * wc + cc)];
        if (z < lowest) lowest = z;  // false for NaN: unobserved cells
      }
    }
    l.f[7] = l.z_centre - lowest;
    CellObservation o;
    o.index = static_cast<std::size_t>((r0 + r) * static_cast<long>(grid.cols) + c0 + c);
    o.features = l.f;
    o.centre_edge_m = centre[static_cast<std::size_t>(l.index)].meanEdgeM();
    out.push_back(o);
  }
  return out;
}

ClassMapBuilder::ClassMapBuilder(const GroundGrid& grid, const TerrainModel& model)
    : ClassMapBuilder(grid) {
  cell_grid_ = model.cell_grid;
  if (model.has_cells) model_ = &model;
}

ClassMapBuilder::ClassMapBuilder(const GroundGrid& grid)
    : grid_(grid),
      features_(grid.cellCount()),
      claims_(grid.cellCount()),
      submap_class_(grid.cellCount(), kUnclassifiedCell) {}

void ClassMapBuilder::add(const Mesh& mesh_s, const Pose& T_WS, std::int64_t captured_at_ms,
                          std::int64_t source_id, std::int8_t submap_class) {
  addObservations(measureCells(grid_, mesh_s, T_WS, cell_grid_), captured_at_ms, source_id,
                  submap_class);
}

void ClassMapBuilder::addObservations(const std::vector<CellObservation>& cells,
                                      std::int64_t captured_at_ms, std::int64_t source_id,
                                      std::int8_t submap_class) {
  for (const CellObservation& o : cells) {
    if (o.index >= features_.size()) continue;
    const CellClaim claim{o.centre_edge_m, captured_at_ms, source_id};
    if (!winsCell(claim, claims_[o.index])) continue;
    features_[o.index] = o.features;
    claims_[o.index] = claim;
    submap_class_[o.index] = submap_class;
  }
}

ClassMap ClassMapBuilder::finish() const {
  ClassMap map;
  map.grid = grid_;
  map.labelled_by_cells = model_ != nullptr;
  const std::size_t n = grid_.cellCount();
  map.classes.assign(n, kUnobservedCell);
  map.probability.assign(n, ClassProbabilities{});
  map.source.assign(n, -1);
  const double cell_area = grid_.cell_m * grid_.cell_m;
  Eigen::VectorXd x(kCellFeatureCount);
  for (std::size_t i = 0; i < n; ++i) {
    if (claims_[i].source_id < 0) continue;
    map.source[i] = claims_[i].source_id;
    ++map.observed_cells;
    if (!model_) {
      map.classes[i] = submap_class_[i] >= 0 ? submap_class_[i] : kUnclassifiedCell;
      if (map.classes[i] == kUnclassifiedCell)
        map.unclassified_m2 += cell_area;
      else
        map.area_m2[static_cast<std::size_t>(map.classes[i])] += cell_area;
      continue;
    }
    for (int k = 0; k < kCellFeatureCount; ++k) x[k] = features_[i][static_cast<std::size_t>(k)];
    const ClassProbabilities p = classProbabilities(model_->cell, x);
    const TerrainClass c = mostProbable(p);
    map.probability[i] = p;
    map.classes[i] = static_cast<std::int8_t>(c);
    map.area_m2[static_cast<std::size_t>(c)] += cell_area;
  }
  return map;
}

}  // namespace ta::terrain
