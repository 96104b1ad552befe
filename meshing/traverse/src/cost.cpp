// Per-cell traversability measures, costs and their merge (cost.hpp).
#include "ta/traverse/cost.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <cassert>
#include <cmath>
#include <numbers>
#include <string>
#include <unordered_map>

#include "ta/terrain/cell_rule.hpp"

namespace ta::traverse {

namespace {

constexpr double kRadToDeg = 180.0 / std::numbers::pi;

struct Offset {
  std::int64_t dc, dr;
  double dx_m, dy_m;
};

// The cells whose centres lie within radius_m of a cell's centre (itself
// included).
std::vector<Offset> discOffsets(double radius_m, double cell_m) {
  std::vector<Offset> out;
  const auto reach = static_cast<std::int64_t>(std::floor(radius_m / cell_m + 1e-9));
  for (std::int64_t dr = -reach; dr <= reach; ++dr)
    for (std::int64_t dc = -reach; dc <= reach; ++dc) {
      const double dx = static_cast<double>(dc) * cell_m, dy = static_cast<double>(dr) * cell_m;
      if (dx * dx + dy * dy <= radius_m * radius_m * (1 + 1e-9)) out.push_back({dc, dr, dx, dy});
    }
  return out;
}

// top_width_m (cost.hpp) of the top at (c, r).
// `ring`: the offsets kGroundRingInM .. kGroundRingOutM from a cell.
double narrowestWidthM(const HeightGrid& heights, const std::vector<Offset>& ring, std::int64_t c,
                       std::int64_t r) {
  const GridWindow& w = heights.window;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const auto seenAt = [&](std::int64_t cc, std::int64_t rr) {
    return cc >= 0 && rr >= 0 && cc < w.cols && rr < w.rows && heights.seen(w.index(cc, rr));
  };
  const auto zAt = [&](std::int64_t cc, std::int64_t rr) {
    return static_cast<double>(heights.floor_z_m[w.index(cc, rr)]);
  };
  const double cell_m = w.cell_m, z0 = zAt(c, r);
  Eigen::Matrix3d ata = Eigen::Matrix3d::Zero();
  Eigen::Vector3d atb = Eigen::Vector3d::Zero();
  std::size_t seen = 0;
  for (const Offset& o : ring) {
    if (!seenAt(c + o.dc, r + o.dr)) continue;
    const Eigen::Vector3d row(1, o.dx_m, o.dy_m);
    ata += row * row.transpose();
    atb += row * (zAt(c + o.dc, r + o.dr) - z0);
    ++seen;
  }
  if (2 * seen < ring.size() || seen < 3 || std::abs(ata.determinant()) < 1e-12) return nan;
  const Eigen::Vector3d plane = ata.ldlt().solve(atb);
  const double height = -plane[0];  // the top above the plane
  if (!(height > 0)) return nan;
  const auto above = [&](std::int64_t dc, std::int64_t dr) {
    return zAt(c + dc, r + dr) - z0 -
           (plane[0] + plane[1] * static_cast<double>(dc) * cell_m +
            plane[2] * static_cast<double>(dr) * cell_m);
  };
  constexpr std::int64_t kAxes[4][2] = {{1, 0}, {0, 1}, {1, 1}, {1, -1}};
  double narrowest = nan;
  for (const auto& axis : kAxes) {
    double half[2] = {nan, nan};
    for (int side = 0; side < 2; ++side) {
      const std::int64_t sc = side == 0 ? axis[0] : -axis[0];
      const std::int64_t sr = side == 0 ? axis[1] : -axis[1];
      const double step_m = std::hypot(static_cast<double>(sc), static_cast<double>(sr)) * cell_m;
      double prev = height;
      for (std::int64_t k = 1;; ++k) {
        if (static_cast<double>(k) * step_m > kGroundRingOutM + 1e-9) {
          half[side] = kGroundRingOutM;
          break;
        }
        if (!seenAt(c + k * sc, r + k * sr)) break;
        const double a = above(k * sc, k * sr);
        if (a < height / 2) {  // crossed half height: where, linearly between the cells
          half[side] = (static_cast<double>(k - 1) + (prev - height / 2) / (prev - a)) * step_m;
          break;
        }
        prev = a;
      }
    }
    const double chord = std::isnan(half[0])   ? 2 * half[1]
                         : std::isnan(half[1]) ? 2 * half[0]
                                               : half[0] + half[1];
    if (!std::isnan(chord) && !(chord >= narrowest)) narrowest = chord;
  }
  return narrowest;
}

// The top of what stands out at (c, r) (top_dc/dr, cost.hpp): steepest
// ascent on the floor while a higher neighbour lies within reach cells of
// (c, r) in x and y.
std::array<std::int64_t, 2> climbToTop(const HeightGrid& heights, std::int64_t c, std::int64_t r,
                                       std::int64_t reach) {
  const GridWindow& w = heights.window;
  std::int64_t tc = c, tr = r;
  for (;;) {
    std::int64_t bc = tc, br = tr;
    float bz = heights.floor_z_m[w.index(tc, tr)];
    for (std::int64_t dr = -1; dr <= 1; ++dr)
      for (std::int64_t dc = -1; dc <= 1; ++dc) {
        const std::int64_t cc = tc + dc, rr = tr + dr;
        if (cc < 0 || rr < 0 || cc >= w.cols || rr >= w.rows) continue;
        if (std::abs(cc - c) > reach || std::abs(rr - r) > reach) continue;
        const std::size_t j = w.index(cc, rr);
        if (heights.seen(j) && heights.floor_z_m[j] > bz) {
          bz = heights.floor_z_m[j];
          bc = cc;
          br = rr;
        }
      }
    if (bc == tc && br == tr) return {tc, tr};
    tc = bc;
    tr = br;
  }
}

}  // namespace

std::string lethalWords(std::uint8_t lethal_by) {
  std::string out;
  const auto add = [&](std::uint8_t bit, const char* word) {
    if ((lethal_by & bit) == 0) return;
    if (!out.empty()) out += "+";
    out += word;
  };
  add(kLethalSlope, "slope");
  add(kLethalStep, "step");
  add(kLethalRoughness, "roughness");
  add(kLethalCeiling, "ceiling");
  return out;
}

std::size_t CostGrid::knownCount() const {
  return static_cast<std::size_t>(
      std::count_if(cells.begin(), cells.end(), [](const CellCost& c) { return c.known(); }));
}

std::size_t CostGrid::lethalCount() const {
  return static_cast<std::size_t>(
      std::count_if(cells.begin(), cells.end(), [](const CellCost& c) { return c.lethal(); }));
}

CostGrid computeCosts(const HeightGrid& heights, const RoverProfile& profile,
                      std::int64_t source_id) {
  assert(validateProfile(profile).ok());
  const GridWindow& w = heights.window;
  CostGrid out;
  out.window = w;
  out.cells.assign(w.cellCount(), CellCost{});
  out.source.assign(w.cellCount(), -1);
  const std::vector<Offset> foot = discOffsets(profile.radius_m, w.cell_m);
  const std::vector<Offset> wheel = discOffsets(profile.wheel_m / 2, w.cell_m);
  const auto min_seen =
      static_cast<std::size_t>(std::ceil(kMinFootprintSeen * static_cast<double>(foot.size())));
  for (std::int64_t r = 0; r < w.rows; ++r) {
    for (std::int64_t c = 0; c < w.cols; ++c) {
      const std::size_t i = w.index(c, r);
      if (!heights.seen(i)) continue;
      const double z0 = heights.floor_z_m[i];
      // The plane z - z0 = a + gx dx + gy dy by least squares over the
      // footprint's seen cells: normal equations in centred coordinates.
      Eigen::Matrix3d ata = Eigen::Matrix3d::Zero();
      Eigen::Vector3d atb = Eigen::Vector3d::Zero();
      std::size_t seen = 0;
      for (const Offset& o : foot) {
        const std::int64_t cc = c + o.dc, rr = r + o.dr;
        if (cc < 0 || rr < 0 || cc >= w.cols || rr >= w.rows) continue;
        const std::size_t j = w.index(cc, rr);
        if (!heights.seen(j)) continue;
        const Eigen::Vector3d row(1, o.dx_m, o.dy_m);
        ata += row * row.transpose();
        atb += row * (heights.floor_z_m[j] - z0);
        ++seen;
      }
      if (seen < min_seen || seen < 3) continue;
      const Eigen::LDLT<Eigen::Matrix3d> ldlt(ata);
      if (ldlt.info() != Eigen::Success || std::abs(ata.determinant()) < 1e-12) continue;
      const Eigen::Vector3d plane = ldlt.solve(atb);
      double roughness = 0;
      for (const Offset& o : foot) {
        const std::int64_t cc = c + o.dc, rr = r + o.dr;
        if (cc < 0 || rr < 0 || cc >= w.cols || rr >= w.rows) continue;
        const std::size_t j = w.index(cc, rr);
        if (!heights.seen(j)) continue;
        const double fit = plane[0] + plane[1] * o.dx_m + plane[2] * o.dy_m;
        roughness = std::max(roughness, std::abs(heights.floor_z_m[j] - z0 - fit));
      }
      double lo = z0, hi = z0;
      for (const Offset& o : wheel) {
        const std::int64_t cc = c + o.dc, rr = r + o.dr;
        if (cc < 0 || rr < 0 || cc >= w.cols || rr >= w.rows) continue;
        const std::size_t j = w.index(cc, rr);
        if (!heights.seen(j)) continue;
        lo = std::min(lo, static_cast<double>(heights.floor_z_m[j]));
        hi = std::max(hi, static_cast<double>(heights.floor_z_m[j]));
      }
      // How much of the wheel's disc stands at half the step or more: a
      // rock wider than a cell covers several of its cells (see rise_m).
      std::size_t high = 0;
      if (hi > lo) {
        const double half = (lo + hi) / 2;
        for (const Offset& o : wheel) {
          const std::int64_t cc = c + o.dc, rr = r + o.dr;
          if (cc < 0 || rr < 0 || cc >= w.cols || rr >= w.rows) continue;
          const std::size_t j = w.index(cc, rr);
          high += heights.seen(j) && heights.floor_z_m[j] >= half ? 1 : 0;
        }
      }
      const bool wide = high >= kMinRiseCells;
      CellCost& cell = out.cells[i];
      cell.origin = CellOrigin::kMesh;
      cell.floor_z_m = static_cast<float>(z0);
      if (wide)
        cell.rise_m = static_cast<float>(
            std::max(0.0, (hi - lo) - std::hypot(plane[1], plane[2]) * profile.wheel_m));
      cell.gradient_x = static_cast<float>(plane[1]);
      cell.gradient_y = static_cast<float>(plane[2]);
      const double slope_deg = std::atan(std::hypot(plane[1], plane[2])) * kRadToDeg;
      cell.slope_deg = static_cast<float>(slope_deg);
      cell.roughness_m = static_cast<float>(roughness);
      cell.step_m = static_cast<float>(hi - lo);
      const double clearance = static_cast<double>(heights.ceiling_z_m[i]) - z0;
      cell.clearance_m = static_cast<float>(clearance);
      cell.claim_edge_m = heights.centre_edge_m[i];
      const double slope_ratio = slope_deg / profile.max_slope_deg;
      const double step_ratio = (hi - lo) / profile.max_step_m;
      const double rough_ratio = roughness / profile.max_roughness_m;
      if (slope_ratio >= 1) cell.lethal_by |= kLethalSlope;
      if (step_ratio >= 1) cell.lethal_by |= kLethalStep;
      if (rough_ratio >= 1) cell.lethal_by |= kLethalRoughness;
      if (clearance < profile.height_m) cell.lethal_by |= kLethalCeiling;
      cell.cost = cell.lethal()
                      ? 1.0f
                      : static_cast<float>(std::max({slope_ratio, step_ratio, rough_ratio}));
      out.source[i] = source_id;
    }
  }
  // Within the int8 offsets of CellCost, whatever the grid's cell.
  const auto reach = std::min<std::int64_t>(
      static_cast<std::int64_t>(std::floor(profile.radius_m / w.cell_m + 1e-9)), 127);
  std::vector<Offset> ring = discOffsets(kGroundRingOutM, w.cell_m);
  std::erase_if(ring,
                [](const Offset& o) { return std::hypot(o.dx_m, o.dy_m) < kGroundRingInM - 1e-9; });
  std::unordered_map<std::size_t, float> width_of_top;  // few cells rise kTopRiseM
  for (std::int64_t r = 0; r < w.rows; ++r)
    for (std::int64_t c = 0; c < w.cols; ++c) {
      CellCost& cell = out.cells[w.index(c, r)];
      if (!(cell.rise_m >= kTopRiseM)) continue;
      const auto [tc, tr] = climbToTop(heights, c, r, reach);
      cell.top_dc = static_cast<std::int8_t>(tc - c);
      cell.top_dr = static_cast<std::int8_t>(tr - r);
      const auto [it, added] = width_of_top.try_emplace(w.index(tc, tr), 0.0f);
      if (added) it->second = static_cast<float>(narrowestWidthM(heights, ring, tc, tr));
      cell.top_width_m = it->second;
    }
  return out;
}

CostMapBuilder::CostMapBuilder(const GridWindow& window) : CostMapBuilder(window, 0, kNoOverhang) {}

CostMapBuilder::CostMapBuilder(const GridWindow& window, const RoverProfile& profile)
    : CostMapBuilder(window, footprintReachM(profile), profile.height_m) {}

CostMapBuilder::CostMapBuilder(const GridWindow& window, double reach_m, double under_m)
    : under_m_(under_m) {
  merged_.window = window;
  merged_.cells.assign(window.cellCount(), CellCost{});
  merged_.source.assign(window.cellCount(), -1);
  captured_at_ms_.assign(window.cellCount(), 0);
  clean_.assign(window.cellCount(), 0);
  reach_ = static_cast<std::int64_t>(std::floor(std::max(0.0, reach_m) / window.cell_m + 1e-9));
  ceilings_window_ = window;
  ceilings_window_.col0 -= reach_;
  ceilings_window_.row0 -= reach_;
  ceilings_window_.cols += 2 * reach_;
  ceilings_window_.rows += 2 * reach_;
  overhang_.assign(ceilings_window_.cellCount(), 0);
  lowest_floor_m_.assign(ceilings_window_.cellCount(), std::numeric_limits<float>::infinity());
}

namespace {

// Calls visit(offer, local col, local row of grid, index in m) for every
// measured cell of `grid` inside `m`.
template <typename Visit>
void forEachOffer(const CostGrid& grid, const GridWindow& m, Visit&& visit) {
  const GridWindow& g = grid.window;
  const std::int64_t c_lo = std::max(m.col0, g.col0),
                     c_hi = std::min(m.col0 + m.cols, g.col0 + g.cols);
  const std::int64_t r_lo = std::max(m.row0, g.row0),
                     r_hi = std::min(m.row0 + m.rows, g.row0 + g.rows);
  for (std::int64_t r = r_lo; r < r_hi; ++r)
    for (std::int64_t c = c_lo; c < c_hi; ++c) {
      const CellCost& offer = grid.cells[g.index(c - g.col0, r - g.row0)];
      if (offer.origin == CellOrigin::kMesh)
        visit(offer, c - g.col0, r - g.row0, m.index(c - m.col0, r - m.row0));
    }
}

}  // namespace

void CostMapBuilder::addCeilings(const CostGrid& grid) {
  assert(grid.window.cell_m == merged_.window.cell_m);
  assert(!adding_);
  forEachOffer(grid, ceilings_window_,
               [&](const CellCost& offer, std::int64_t, std::int64_t, std::size_t i) {
                 lowest_floor_m_[i] = std::min(lowest_floor_m_[i], offer.floor_z_m);
                 if (offer.clearance_m >= under_m_ && !std::isinf(offer.clearance_m))
                   overhang_[i] = 1;
               });
}

void CostMapBuilder::add(const CostGrid& grid, std::int64_t captured_at_ms,
                         std::int64_t source_id) {
  assert(grid.window.cell_m == merged_.window.cell_m);
  adding_ = true;
  const GridWindow& g = grid.window;
  // The cells where, under an overhang some submap saw high enough to drive
  // under, this grid's floor lies above another's: a summed-area table over
  // its window, so each footprint is one look-up.
  const auto stride = static_cast<std::size_t>(g.cols + 1);
  std::vector<std::int32_t> above(stride * static_cast<std::size_t>(g.rows + 1), 0);
  const auto at = [&](std::int64_t c, std::int64_t r) -> std::int32_t& {
    return above[static_cast<std::size_t>(r) * stride + static_cast<std::size_t>(c)];
  };
  forEachOffer(grid, ceilings_window_,
               [&](const CellCost& offer, std::int64_t c, std::int64_t r, std::size_t i) {
                 at(c + 1, r + 1) =
                     overhang_[i] != 0 && static_cast<double>(offer.floor_z_m) >
                                              static_cast<double>(lowest_floor_m_[i]) + kCeilingGapM
                         ? 1
                         : 0;
               });
  for (std::int64_t r = 1; r <= g.rows; ++r)
    for (std::int64_t c = 1; c <= g.cols; ++c)
      at(c, r) += at(c - 1, r) + at(c, r - 1) - at(c - 1, r - 1);
  const auto aboveIn = [&](std::int64_t c0, std::int64_t r0, std::int64_t c1, std::int64_t r1) {
    c0 = std::max<std::int64_t>(c0, 0);
    r0 = std::max<std::int64_t>(r0, 0);
    c1 = std::min(c1, g.cols - 1);
    r1 = std::min(r1, g.rows - 1);
    return at(c1 + 1, r1 + 1) - at(c0, r1 + 1) - at(c1 + 1, r0) + at(c0, r0);
  };
  forEachOffer(
      grid, merged_.window,
      [&](const CellCost& offer, std::int64_t c, std::int64_t r, std::size_t i) {
        if (aboveIn(c, r, c, r) > 0) return;
        // The footprint's box: a little more than its disc, on the side of caution.
        const bool clean = aboveIn(c - reach_, r - reach_, c + reach_, r + reach_) == 0;
        if (!clean && clean_[i]) return;
        if (clean == static_cast<bool>(clean_[i])) {
          const terrain::CellClaim challenger{offer.claim_edge_m, captured_at_ms, source_id};
          const terrain::CellClaim holder{merged_.cells[i].claim_edge_m, captured_at_ms_[i],
                                          merged_.source[i]};
          if (!terrain::winsCell(challenger, holder)) return;
        }
        merged_.cells[i] = offer;
        merged_.source[i] = source_id;
        captured_at_ms_[i] = captured_at_ms;
        clean_[i] = clean ? 1 : 0;
      });
}

CostGrid CostMapBuilder::finish() && {
  return std::move(merged_);
}

double footprintReachM(const RoverProfile& profile) {
  return std::max(profile.radius_m, profile.wheel_m / 2);
}

CostGrid mergeCosts(const GridWindow& window, const RoverProfile& profile,
                    const std::vector<const CostGrid*>& grids,
                    const std::vector<std::int64_t>& captured_at_ms,
                    const std::vector<std::int64_t>& source_ids) {
  assert(grids.size() == captured_at_ms.size() && grids.size() == source_ids.size());
  CostMapBuilder builder(window, profile);
  for (const CostGrid* g : grids) builder.addCeilings(*g);
  for (std::size_t k = 0; k < grids.size(); ++k)
    builder.add(*grids[k], captured_at_ms[k], source_ids[k]);
  return std::move(builder).finish();
}

std::vector<float> worstCosts(const CostGrid& grid, const GridWindow& out) {
  std::vector<float> cost(out.cellCount(), std::numeric_limits<float>::quiet_NaN());
  const GridWindow& fine = grid.window;
  for (std::int64_t r = 0; r < fine.rows; ++r)
    for (std::int64_t c = 0; c < fine.cols; ++c) {
      const CellCost& cell = grid.cells[fine.index(c, r)];
      if (!cell.known()) continue;
      const auto at = out.cellOf(fine.centreXM(c), fine.centreYM(r));
      if (!at) continue;
      float& v = cost[out.index((*at)[0], (*at)[1])];
      v = std::isnan(v) ? cell.cost : std::max(v, cell.cost);
    }
  return cost;
}

std::size_t fillFromDem(CostGrid& grid, const DemGrid& dem, const RoverProfile& profile) {
  const GridWindow& w = grid.window;
  std::size_t filled = 0;
  if (dem.ncols < 2 || dem.nrows < 2 || dem.heights_m.size() != dem.ncols * dem.nrows) return 0;
  for (std::int64_t r = 0; r < w.rows; ++r) {
    for (std::int64_t c = 0; c < w.cols; ++c) {
      CellCost& cell = grid.cells[w.index(c, r)];
      if (cell.known()) continue;
      // Bilinear over the four DEM cell centres around the point.
      const double u = (w.centreXM(c) - dem.x0_m) / dem.cell_m - 0.5;
      const double v = (w.centreYM(r) - dem.y0_m) / dem.cell_m - 0.5;
      const double fu = std::floor(u), fv = std::floor(v);
      if (!(fu >= 0 && fv >= 0 && fu + 1 < static_cast<double>(dem.ncols) &&
            fv + 1 < static_cast<double>(dem.nrows)))
        continue;
      const auto col = static_cast<std::size_t>(fu), row = static_cast<std::size_t>(fv);
      const double h00 = dem.at(col, row), h10 = dem.at(col + 1, row);
      const double h01 = dem.at(col, row + 1), h11 = dem.at(col + 1, row + 1);
      if (std::isnan(h00) || std::isnan(h10) || std::isnan(h01) || std::isnan(h11)) continue;
      const double tu = u - fu, tv = v - fv;
      const double gx = ((h10 - h00) * (1 - tv) + (h11 - h01) * tv) / dem.cell_m;
      const double gy = ((h01 - h00) * (1 - tu) + (h11 - h10) * tu) / dem.cell_m;
      const double slope_deg = std::atan(std::hypot(gx, gy)) * kRadToDeg;
      cell = CellCost{};
      cell.origin = CellOrigin::kDem;
      cell.gradient_x = static_cast<float>(gx);
      cell.gradient_y = static_cast<float>(gy);
      cell.slope_deg = static_cast<float>(slope_deg);
      const double ratio = slope_deg / profile.max_slope_deg;
      if (ratio >= 1) cell.lethal_by = kLethalSlope;
      cell.cost = ratio >= 1 ? 1.0f : static_cast<float>(ratio);
      ++filled;
    }
  }
  return filled;
}

}  // namespace ta::traverse
