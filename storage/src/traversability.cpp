// Cost maps, routes and route checks over the atlas (atlas.hpp
// "Traversability"): per-submap height grids and costs, cached, merged by the
// per-cell rule.
#include <algorithm>
#include <cmath>

#include "atlas_impl.hpp"
#include "heights.hpp"

namespace ta::storage {
namespace {

// Bounds of the two caches: a 40 deg scan's height grid is ~1 MB, a 360 deg
// one up to ~12 MB; its costs four times that.
constexpr std::size_t kHeightsCacheBytes = std::size_t{256} << 20;
constexpr std::size_t kCostsCacheBytes = std::size_t{512} << 20;

std::size_t bytesOf(const traverse::HeightGrid& g) {
  return g.floor_z_m.size() * 3 * sizeof(float);
}
std::size_t bytesOf(const traverse::CostGrid& g) {
  return g.cells.size() * (sizeof(traverse::CellCost) + sizeof(std::int64_t));
}

template <typename Key, typename Value>
std::shared_ptr<const Value> findIn(std::list<std::pair<Key, std::shared_ptr<const Value>>>& lru,
                                    const Key& key) {
  const auto it =
      std::find_if(lru.begin(), lru.end(), [&](const auto& e) { return e.first == key; });
  if (it == lru.end()) return nullptr;
  lru.splice(lru.begin(), lru, it);
  return it->second;
}

template <typename Key, typename Value>
void keepIn(std::list<std::pair<Key, std::shared_ptr<const Value>>>& lru, std::size_t& bytes,
            std::size_t budget, const Key& key, std::shared_ptr<const Value> value) {
  bytes += bytesOf(*value);
  lru.emplace_front(key, std::move(value));
  while (bytes > budget && lru.size() > 1) {
    bytes -= bytesOf(*lru.back().second);
    lru.pop_back();
  }
}

Status checkBox(double min_x, double min_y, double max_x, double max_y) {
  if (!std::isfinite(min_x) || !std::isfinite(min_y) || !std::isfinite(max_x) ||
      !std::isfinite(max_y))
    return Error::invalid("bbox", "has a non-finite bound");
  if (min_x > max_x || min_y > max_y) return Error::invalid("bbox", "min is greater than max");
  if (std::max({std::abs(min_x), std::abs(min_y), std::abs(max_x), std::abs(max_y)}) >
      kMaxSiteCoordM)
    return Error::invalid("bbox", "lies beyond the site's bounds");
  return {};
}

}  // namespace

// The stored grid (schema/0012) when it is that of this version of the
// submap; else (no row yet, or the submap changed since the page was read)
// the grid rasterized from the mesh, as the writers make it.
Result<std::shared_ptr<const traverse::HeightGrid>> Atlas::loadHeights(const SubmapRecord& s) {
  {
    TA_ASSIGN_OR_RETURN(auto r, impl_->reader());
    TA_ASSIGN_OR_RETURN(auto stored, readHeights(r.db(), s.id));
    if (stored && stored->submap_version == s.version)
      return std::make_shared<const traverse::HeightGrid>(std::move(stored->grid));
  }
  TA_ASSIGN_OR_RETURN(const Mesh mesh, submapMesh(s.id));
  TA_ASSIGN_OR_RETURN(traverse::HeightGrid made, traverse::rasterizeHeights(mesh, s.T_WS));
  return std::make_shared<const traverse::HeightGrid>(std::move(made));
}

void Atlas::dropCachedCosts(const traverse::RoverProfile& profile) {
  std::lock_guard lock(impl_->traverse_mu);
  impl_->costs_lru.remove_if([&](const auto& e) {
    const Impl::CostKey same{e.first.id, e.first.version, profile};
    if (!(e.first == same)) return false;
    impl_->costs_bytes -= bytesOf(*e.second);
    return true;
  });
}

std::size_t Atlas::cachedCostGrids() {
  std::lock_guard lock(impl_->traverse_mu);
  return impl_->costs_lru.size();
}

Result<CostMapAnswer> Atlas::costMap(const CostMapQuery& q) {
  TA_RETURN_IF_ERROR(checkBox(q.min_x_m, q.min_y_m, q.max_x_m, q.max_y_m));
  TA_RETURN_IF_ERROR(traverse::validateProfile(q.profile));
  const traverse::GridWindow window =
      traverse::GridWindow::covering(q.min_x_m, q.min_y_m, q.max_x_m, q.max_y_m);
  if (static_cast<double>(window.cols) * static_cast<double>(window.rows) >
      static_cast<double>(q.max_cells))
    return Error::tooLarge("bbox", "the box holds more than " + std::to_string(q.max_cells) +
                                       " cells of 0.1 m; ask for a smaller one");
  CostMapAnswer answer;
  traverse::CostMapBuilder builder(window, q.profile);
  // The submaps' costs, cached (or computed and cached) by (id, version, profile).
  const auto costsOf =
      [&](const SubmapRecord& s) -> Result<std::shared_ptr<const traverse::CostGrid>> {
    const Impl::CostKey key{s.id.value, s.version, q.profile};
    std::shared_ptr<const traverse::CostGrid> costs;
    std::shared_ptr<const traverse::HeightGrid> heights;
    {
      std::lock_guard lock(impl_->traverse_mu);
      costs = findIn(impl_->costs_lru, key);
      if (!costs) heights = findIn(impl_->heights_lru, std::make_pair(s.id.value, s.version));
    }
    if (costs) return costs;
    if (!heights) {
      TA_ASSIGN_OR_RETURN(heights, loadHeights(s));
      std::lock_guard lock(impl_->traverse_mu);
      keepIn(impl_->heights_lru, impl_->heights_bytes, kHeightsCacheBytes,
             std::make_pair(s.id.value, s.version), heights);
    }
    costs = std::make_shared<const traverse::CostGrid>(
        traverse::computeCosts(*heights, q.profile, s.id.value));
    std::lock_guard lock(impl_->traverse_mu);
    keepIn(impl_->costs_lru, impl_->costs_bytes, kCostsCacheBytes, key, costs);
    return costs;
  };
  // Two passes over the submaps (the merge's: every ceiling, then every
  // offer); the second finds the first's costs cached. The box is grown by
  // the footprint so the ceilings around its edges are known too.
  const double reach_m = traverse::footprintReachM(q.profile);
  RegionQuery region;
  region.box = Box3::of2d(q.min_x_m - reach_m, q.min_y_m - reach_m, q.max_x_m + reach_m,
                          q.max_y_m + reach_m);
  region.limit = 1000;
  std::vector<SubmapRecord> offered;
  while (true) {
    TA_ASSIGN_OR_RETURN(const SubmapPage page, querySubmaps(region));
    for (const SubmapRecord& s : page.submaps) {
      if (offered.size() + 1 > q.max_submaps)
        return Error::tooLarge("bbox", "more than " + std::to_string(q.max_submaps) +
                                           " submaps meet this box; ask for a smaller one");
      TA_ASSIGN_OR_RETURN(const auto costs, costsOf(s));
      builder.addCeilings(*costs);
      offered.push_back(s);
    }
    if (!page.next_after) break;
    region.after = page.next_after;
  }
  for (const SubmapRecord& s : offered) {
    TA_ASSIGN_OR_RETURN(const auto costs, costsOf(s));
    builder.add(*costs, s.captured_at_ms, s.id.value);
  }
  answer.submaps = offered.size();
  answer.grid = std::move(builder).finish();
  if (q.dem_fallback) {
    TA_ASSIGN_OR_RETURN(const auto grid, dem());
    if (grid) answer.dem_cells = traverse::fillFromDem(answer.grid, *grid, q.profile);
  }
  return answer;
}

Result<RouteAnswer> Atlas::route(const RouteQuery& q) {
  TA_RETURN_IF_ERROR(traverse::validateRouteRequest(q.request));
  TA_RETURN_IF_ERROR(traverse::validateProfile(q.profile));
  if (!(q.margin_m >= 0 && q.margin_m <= 1000))
    return Error::invalid("margin_m", "must be within [0, 1000] m");
  const Eigen::Vector2d lo = q.request.from_w.cwiseMin(q.request.to_w).array() - q.margin_m;
  const Eigen::Vector2d hi = q.request.from_w.cwiseMax(q.request.to_w).array() + q.margin_m;
  // The atlas's own extent within that box: the submaps' boxes and the DEM.
  Box3 extent;
  {
    RegionQuery region;
    region.box = Box3::of2d(lo.x(), lo.y(), hi.x(), hi.y());
    region.limit = 1000;
    while (true) {
      TA_ASSIGN_OR_RETURN(const SubmapPage page, querySubmaps(region));
      for (const SubmapRecord& s : page.submaps) {
        extent.extend(s.box_w.min_m);
        extent.extend(s.box_w.max_m);
      }
      if (!page.next_after) break;
      region.after = page.next_after;
    }
  }
  if (q.dem_fallback) {
    TA_ASSIGN_OR_RETURN(const auto info, demInfo());
    if (info) {
      TA_ASSIGN_OR_RETURN(const auto grid, dem());
      if (grid) {
        extent.extend({grid->x0_m, grid->y0_m, 0});
        extent.extend({grid->x0_m + static_cast<double>(grid->ncols) * grid->cell_m,
                       grid->y0_m + static_cast<double>(grid->nrows) * grid->cell_m, 0});
      }
    }
  }
  const auto inside = [&](const Eigen::Vector2d& p) {
    return !extent.empty() && p.x() >= extent.min_m.x() && p.x() <= extent.max_m.x() &&
           p.y() >= extent.min_m.y() && p.y() <= extent.max_m.y();
  };
  for (const auto& [p, name] :
       {std::pair{q.request.from_w, "from"}, std::pair{q.request.to_w, "to"}}) {
    if (!inside(p))
      return Error::unprocessable("route.outside",
                                  std::string(name) + " lies outside every submap and the DEM");
  }
  CostMapQuery cq;
  cq.min_x_m = std::max(lo.x(), extent.min_m.x());
  cq.min_y_m = std::max(lo.y(), extent.min_m.y());
  cq.max_x_m = std::min(hi.x(), extent.max_m.x());
  cq.max_y_m = std::min(hi.y(), extent.max_m.y());
  cq.profile = q.profile;
  cq.dem_fallback = q.dem_fallback;
  const double area_m2 = (cq.max_x_m - cq.min_x_m) * (cq.max_y_m - cq.min_y_m);
  if (area_m2 > q.request.max_area_m2)
    return Error::busy("route.budget",
                       "the search area passes " + std::to_string(q.request.max_area_m2) + " m^2");
  cq.max_cells =
      static_cast<std::size_t>(q.request.max_area_m2 / (traverse::kCellM * traverse::kCellM)) + 1;
  TA_ASSIGN_OR_RETURN(CostMapAnswer costs, costMap(cq));
  TA_ASSIGN_OR_RETURN(traverse::Route route, traverse::planRoute(costs.grid, q.profile, q.request));
  return RouteAnswer{std::move(route), costs.submaps};
}

Result<traverse::RouteCheck> Atlas::checkRoute(const std::vector<Eigen::Vector2d>& polyline_w,
                                               double half_width_m,
                                               const traverse::RoverProfile& profile,
                                               const traverse::UnknownGround& unknown,
                                               double cost_weight, bool dem_fallback) {
  if (polyline_w.size() < 2) return Error::invalid("polyline", "needs at least 2 points");
  Eigen::Vector2d lo = polyline_w.front(), hi = polyline_w.front();
  for (const Eigen::Vector2d& p : polyline_w) {
    if (!p.allFinite()) return Error::invalid("polyline", "a point is not finite");
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  if (!(half_width_m >= 0 && half_width_m <= 50))
    return Error::invalid("half_width_m", "must be a number in [0, 50] m");
  TA_RETURN_IF_ERROR(traverse::validateProfile(profile));
  // The footprints of the cells a corridor reaches decide them.
  const double grow = half_width_m + 2 * profile.radius_m + traverse::kCellM;
  CostMapQuery cq;
  cq.min_x_m = lo.x() - grow;
  cq.min_y_m = lo.y() - grow;
  cq.max_x_m = hi.x() + grow;
  cq.max_y_m = hi.y() + grow;
  cq.profile = profile;
  cq.dem_fallback = dem_fallback;
  TA_ASSIGN_OR_RETURN(CostMapAnswer costs, costMap(cq));
  return traverse::checkRoute(costs.grid, profile, polyline_w, half_width_m, unknown, cost_weight);
}

}  // namespace ta::storage
