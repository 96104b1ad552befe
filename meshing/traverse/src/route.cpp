// Passability, A* with string pulling, and the route check (route.hpp).
#include "ta/traverse/route.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <queue>
#include <sstream>

namespace ta::traverse {

namespace {

constexpr double kRadToDeg = 180.0 / std::numbers::pi;

// Per cell of the grid: why it is blocked (0: passable) and its cost per
// metre, 1 + w x cost.
struct Passability {
  GridWindow window;
  std::vector<std::uint8_t> blocked_by;
  std::vector<float> per_m;
  double min_per_m = 1;

  std::uint8_t blockedAt(std::int64_t c, std::int64_t r) const {
    if (c < 0 || r < 0 || c >= window.cols || r >= window.rows) return kBlockedOutside;
    return blocked_by[window.index(c, r)];
  }
};

Passability passability(const CostGrid& grid, const RoverProfile& profile,
                        const UnknownGround& unknown, double cost_weight) {
  const GridWindow& w = grid.window;
  Passability p;
  p.window = w;
  p.blocked_by.assign(w.cellCount(), 0);
  p.per_m.assign(w.cellCount(), 1.0f);
  const auto reach = static_cast<std::int64_t>(std::floor(profile.radius_m / w.cell_m + 1e-9));
  const double r2 = profile.radius_m * profile.radius_m * (1 + 1e-9);
  const auto lethalAt = [&](std::int64_t c, std::int64_t r) {
    return c >= 0 && r >= 0 && c < w.cols && r < w.rows && grid.cells[w.index(c, r)].lethal();
  };
  for (std::int64_t r = 0; r < w.rows; ++r) {
    for (std::int64_t c = 0; c < w.cols; ++c) {
      const std::size_t i = w.index(c, r);
      const CellCost& cell = grid.cells[i];
      if (!cell.known()) {
        if (unknown.forbid) p.blocked_by[i] |= kBlockedUnknown;
        p.per_m[i] = static_cast<float>(1 + cost_weight * unknown.cost);
        continue;
      }
      p.per_m[i] = static_cast<float>(1 + cost_weight * std::min(1.0f, cell.cost));
      if (!cell.lethal()) continue;
      p.blocked_by[i] |= cell.lethal_by;
      // Inside a lethal region every cell is lethal itself: only its rim's
      // discs reach passable cells.
      bool rim = false;
      for (int dr = -1; dr <= 1 && !rim; ++dr)
        for (int dc = -1; dc <= 1 && !rim; ++dc)
          rim = (c + dc >= 0 && r + dr >= 0 && c + dc < w.cols && r + dr < w.rows) &&
                !lethalAt(c + dc, r + dr);
      if (!rim) continue;
      for (std::int64_t dr = -reach; dr <= reach; ++dr)
        for (std::int64_t dc = -reach; dc <= reach; ++dc) {
          const std::int64_t cc = c + dc, rr = r + dr;
          if (cc < 0 || rr < 0 || cc >= w.cols || rr >= w.rows) continue;
          const double dx = static_cast<double>(dc) * w.cell_m,
                       dy = static_cast<double>(dr) * w.cell_m;
          if (dx * dx + dy * dy > r2) continue;
          p.blocked_by[w.index(cc, rr)] |= cell.lethal_by;
        }
    }
  }
  float lo = std::numeric_limits<float>::infinity();
  for (std::size_t i = 0; i < p.per_m.size(); ++i)
    if (p.blocked_by[i] == 0) lo = std::min(lo, p.per_m[i]);
  p.min_per_m = std::isfinite(lo) ? lo : 1.0;
  return p;
}

// Walks the segment p -> q (W) through the window's cells (Amanatides & Woo):
// visit(col, row, t0, t1) for each cell it crosses, t along the segment in
// [0, 1]; cells may lie outside the window. Where it passes exactly through a
// corner, the two cells beside the corner are visited too, with t0 == t1.
template <typename Visit>
void walkSegment(const GridWindow& w, const Eigen::Vector2d& p, const Eigen::Vector2d& q,
                 Visit&& visit) {
  const double gx = p.x() / w.cell_m - static_cast<double>(w.col0);
  const double gy = p.y() / w.cell_m - static_cast<double>(w.row0);
  const double dx = (q.x() - p.x()) / w.cell_m, dy = (q.y() - p.y()) / w.cell_m;
  auto cx = static_cast<std::int64_t>(std::floor(gx));
  auto cy = static_cast<std::int64_t>(std::floor(gy));
  const auto ex = static_cast<std::int64_t>(std::floor(gx + dx));
  const auto ey = static_cast<std::int64_t>(std::floor(gy + dy));
  const std::int64_t sx = dx > 0 ? 1 : -1, sy = dy > 0 ? 1 : -1;
  const double inf = std::numeric_limits<double>::infinity();
  double tmx = dx > 0 ? (static_cast<double>(cx) + 1 - gx) / dx
                      : (dx < 0 ? (gx - static_cast<double>(cx)) / -dx : inf);
  double tmy = dy > 0 ? (static_cast<double>(cy) + 1 - gy) / dy
                      : (dy < 0 ? (gy - static_cast<double>(cy)) / -dy : inf);
  const double tdx = dx != 0 ? 1 / std::abs(dx) : inf, tdy = dy != 0 ? 1 / std::abs(dy) : inf;
  double t = 0;
  const std::int64_t steps = std::abs(ex - cx) + std::abs(ey - cy) + 2;
  for (std::int64_t k = 0; k <= steps; ++k) {
    const double next = std::min({tmx, tmy, 1.0});
    visit(cx, cy, t, next);
    if (next >= 1 || (cx == ex && cy == ey)) {
      if (next < 1) visit(cx, cy, next, 1.0);  // rounding: the rest lies in the last cell
      return;
    }
    if (tmx == tmy) {
      visit(cx + sx, cy, next, next);
      visit(cx, cy + sy, next, next);
      cx += sx;
      cy += sy;
      tmx += tdx;
      tmy += tdy;
    } else if (tmx < tmy) {
      cx += sx;
      tmx += tdx;
    } else {
      cy += sy;
      tmy += tdy;
    }
    t = next;
  }
}

// Sums a polyline's properties cell by cell; blocked cells are not checked.
struct PropertyWalk {
  const CostGrid& grid;
  const Passability& pass;
  RouteProperties props;
  double unknown_m = 0, dem_m = 0;

  void add(const Eigen::Vector2d& p, const Eigen::Vector2d& q) {
    const double len = (q - p).norm();
    if (len == 0) return;
    const Eigen::Vector2d heading = (q - p) / len;
    props.length_m += len;
    walkSegment(grid.window, p, q, [&](std::int64_t c, std::int64_t r, double t0, double t1) {
      const double l = (t1 - t0) * len;
      if (c < 0 || r < 0 || c >= grid.window.cols || r >= grid.window.rows) {
        unknown_m += l;
        return;
      }
      const std::size_t i = grid.window.index(c, r);
      const CellCost& cell = grid.cells[i];
      props.cost += l * pass.per_m[i];
      if (!cell.known()) {
        unknown_m += l;
        return;
      }
      if (cell.origin == CellOrigin::kDem) dem_m += l;
      props.max_slope_deg = std::max(props.max_slope_deg, static_cast<double>(cell.slope_deg));
      const double along = cell.gradient_x * heading.x() + cell.gradient_y * heading.y();
      props.max_pitch_deg = std::max(props.max_pitch_deg, std::atan(std::abs(along)) * kRadToDeg);
      if (cell.origin == CellOrigin::kMesh)
        props.max_step_m = std::max(props.max_step_m, static_cast<double>(cell.step_m));
    });
  }
  RouteProperties finish() {
    if (props.length_m > 0) {
      props.unknown_share = std::clamp(unknown_m / props.length_m, 0.0, 1.0);
      props.dem_share = std::clamp(dem_m / props.length_m, 0.0, 1.0);
    }
    return props;
  }
};

// The cost of the straight segment p -> q, or +inf when it touches a blocked
// cell.
double segmentCost(const Passability& pass, const Eigen::Vector2d& p, const Eigen::Vector2d& q) {
  const double len = (q - p).norm();
  double sum = 0;
  walkSegment(pass.window, p, q, [&](std::int64_t c, std::int64_t r, double t0, double t1) {
    if (pass.blockedAt(c, r) != 0) {
      sum = std::numeric_limits<double>::infinity();
      return;
    }
    sum += (t1 - t0) * len * pass.per_m[pass.window.index(c, r)];
  });
  return sum;
}

std::string pointWords(const Eigen::Vector2d& p) {
  std::ostringstream s;
  s.precision(3);
  s << std::fixed << "(" << p.x() << ", " << p.y() << ")";
  return s.str();
}

Status checkUnknown(const UnknownGround& unknown) {
  if (!unknown.forbid && !(unknown.cost >= 0 && unknown.cost < 1))
    return Error::invalid("unknown.cost", "must be a number in [0, 1)");
  return {};
}

}  // namespace

std::string blockedWords(std::uint8_t blocked_by) {
  std::string out = lethalWords(blocked_by & 15);
  const auto add = [&](std::uint8_t bit, const char* word) {
    if ((blocked_by & bit) == 0) return;
    if (!out.empty()) out += "+";
    out += word;
  };
  add(kBlockedUnknown, "unknown");
  add(kBlockedOutside, "outside");
  return out;
}

Status validateRouteRequest(const RouteRequest& request) {
  if (!request.from_w.allFinite()) return Error::invalid("from", "must be finite x,y metres");
  if (!request.to_w.allFinite()) return Error::invalid("to", "must be finite x,y metres");
  TA_RETURN_IF_ERROR(checkUnknown(request.unknown));
  if (!(request.cost_weight >= 0 && request.cost_weight <= 100))
    return Error::invalid("cost_weight", "must be a number in [0, 100]");
  if (request.max_expanded_cells == 0)
    return Error::invalid("max_expanded_cells", "must be at least 1");
  return {};
}

Result<Route> planRoute(const CostGrid& grid, const RoverProfile& profile,
                        const RouteRequest& request) {
  TA_RETURN_IF_ERROR(validateRouteRequest(request));
  TA_RETURN_IF_ERROR(validateProfile(profile));
  const GridWindow& w = grid.window;
  if (w.areaM2() > request.max_area_m2)
    return Error::busy("route.budget",
                       "the search area passes " + std::to_string(request.max_area_m2) + " m^2");
  const Passability pass = passability(grid, profile, request.unknown, request.cost_weight);
  const auto endCell = [&](const Eigen::Vector2d& p, const char* name) -> Result<Eigen::Vector2i> {
    const auto cell = w.cellOf(p.x(), p.y());
    if (!cell)
      return Error::unprocessable(
          "route.outside", std::string(name) + " " + pointWords(p) + " lies outside the atlas");
    const std::uint8_t b = pass.blocked_by[w.index((*cell)[0], (*cell)[1])];
    if ((b & 15) != 0)
      return Error::unprocessable("route.lethal",
                                  std::string(name) + " " + pointWords(p) +
                                      " lies on or within radius_m of lethal ground (" +
                                      lethalWords(b & 15) + ")");
    if (b != 0)
      return Error::unprocessable(
          "route.unknown", std::string(name) + " " + pointWords(p) + " lies on unknown ground");
    return *cell;
  };
  TA_ASSIGN_OR_RETURN(const Eigen::Vector2i from_cell, endCell(request.from_w, "from"));
  TA_ASSIGN_OR_RETURN(const Eigen::Vector2i to_cell, endCell(request.to_w, "to"));

  const std::size_t n = w.cellCount();
  const std::size_t start = w.index(from_cell[0], from_cell[1]);
  const std::size_t goal = w.index(to_cell[0], to_cell[1]);
  std::vector<double> g(n, std::numeric_limits<double>::infinity());
  std::vector<std::int64_t> parent(n, -1);
  std::vector<std::uint8_t> closed(n, 0);
  using Entry = std::pair<double, std::size_t>;
  std::priority_queue<Entry, std::vector<Entry>, std::greater<>> open;
  const Eigen::Vector2d goal_w(w.centreXM(to_cell[0]), w.centreYM(to_cell[1]));
  // Admissible: no metre costs less than the cheapest passable cell's.
  const auto h = [&](std::int64_t c, std::int64_t r) {
    return std::hypot(w.centreXM(c) - goal_w.x(), w.centreYM(r) - goal_w.y()) * pass.min_per_m;
  };
  g[start] = 0;
  open.push({h(from_cell[0], from_cell[1]), start});
  std::size_t expanded = 0;
  std::uint8_t met = 0;  // what blocked neighbours the search ran into
  bool found = false;
  while (!open.empty()) {
    const auto [f, i] = open.top();
    open.pop();
    if (closed[i]) continue;
    closed[i] = 1;
    if (i == goal) {
      found = true;
      break;
    }
    if (++expanded > request.max_expanded_cells)
      return Error::busy("route.budget", "the search expanded more than " +
                                             std::to_string(request.max_expanded_cells) + " cells");
    const auto c = static_cast<std::int64_t>(i % static_cast<std::size_t>(w.cols));
    const auto r = static_cast<std::int64_t>(i / static_cast<std::size_t>(w.cols));
    for (int dr = -1; dr <= 1; ++dr) {
      for (int dc = -1; dc <= 1; ++dc) {
        if (dr == 0 && dc == 0) continue;
        const std::uint8_t b = pass.blockedAt(c + dc, r + dr);
        if (b != 0) {
          met |= b;
          continue;
        }
        // No corner cutting: a diagonal step needs both cells beside it.
        if (dr != 0 && dc != 0 &&
            (pass.blockedAt(c + dc, r) != 0 || pass.blockedAt(c, r + dr) != 0))
          continue;
        const std::size_t j = w.index(c + dc, r + dr);
        if (closed[j]) continue;
        const double step_m = (dr != 0 && dc != 0 ? std::numbers::sqrt2 : 1.0) * w.cell_m;
        const double cand = g[i] + step_m * 0.5 * (pass.per_m[i] + pass.per_m[j]);
        if (cand < g[j]) {
          g[j] = cand;
          parent[j] = static_cast<std::int64_t>(i);
          open.push({cand + h(c + dc, r + dr), j});
        }
      }
    }
  }
  if (!found) {
    if ((met & kBlockedUnknown) != 0 && (met & 15) == 0)
      return Error::unprocessable("route.unknown", "unknown ground separates from and to");
    if ((met & 15) != 0)
      return Error::unprocessable(
          (met & kBlockedUnknown) != 0 ? "route.unknown" : "route.lethal",
          std::string("lethal ground (") + lethalWords(met & 15) + ")" +
              ((met & kBlockedUnknown) != 0 ? " and unknown ground separate" : " separates") +
              " from and to");
    return Error::unprocessable("route.outside", "the atlas's edge separates from and to");
  }
  // The cell path, then pulled straight.
  std::vector<Eigen::Vector2d> cells;
  for (std::int64_t k = static_cast<std::int64_t>(goal); k >= 0;
       k = parent[static_cast<std::size_t>(k)]) {
    const auto kk = static_cast<std::size_t>(k);
    cells.emplace_back(
        w.centreXM(static_cast<std::int64_t>(kk % static_cast<std::size_t>(w.cols))),
        w.centreYM(static_cast<std::int64_t>(kk / static_cast<std::size_t>(w.cols))));
  }
  std::reverse(cells.begin(), cells.end());
  cells.front() = request.from_w;
  cells.back() = request.to_w;
  // Cost along the cell path up to each vertex.
  std::vector<double> along(cells.size(), 0);
  for (std::size_t k = 1; k < cells.size(); ++k)
    along[k] = along[k - 1] + segmentCost(pass, cells[k - 1], cells[k]);
  Route route;
  route.expanded_cells = expanded;
  route.points_w.push_back(cells.front());
  std::size_t anchor = 0;
  while (anchor + 1 < cells.size()) {
    std::size_t best = anchor + 1;
    for (std::size_t j = anchor + 2; j < cells.size(); ++j) {
      const double direct = segmentCost(pass, cells[anchor], cells[j]);
      if (!(direct <= along[j] - along[anchor] + 1e-9)) break;
      best = j;
    }
    route.points_w.push_back(cells[best]);
    anchor = best;
  }
  PropertyWalk walk{grid, pass, {}};
  for (std::size_t k = 1; k < route.points_w.size(); ++k)
    walk.add(route.points_w[k - 1], route.points_w[k]);
  route.properties = walk.finish();
  return route;
}

Result<RouteCheck> checkRoute(const CostGrid& grid, const RoverProfile& profile,
                              const std::vector<Eigen::Vector2d>& polyline_w, double half_width_m,
                              const UnknownGround& unknown, double cost_weight) {
  if (polyline_w.size() < 2) return Error::invalid("polyline", "needs at least 2 points");
  for (const Eigen::Vector2d& p : polyline_w)
    if (!p.allFinite()) return Error::invalid("polyline", "a point is not finite");
  if (!(half_width_m >= 0 && half_width_m <= 50))
    return Error::invalid("half_width_m", "must be a number in [0, 50] m");
  TA_RETURN_IF_ERROR(validateProfile(profile));
  TA_RETURN_IF_ERROR(checkUnknown(unknown));
  if (!(cost_weight >= 0 && cost_weight <= 100))
    return Error::invalid("cost_weight", "must be a number in [0, 100]");
  const Passability pass = passability(grid, profile, unknown, cost_weight);
  const GridWindow& w = grid.window;
  const auto reach = static_cast<std::int64_t>(std::floor(half_width_m / w.cell_m + 1e-9));
  const double hw2 = half_width_m * half_width_m * (1 + 1e-9);
  const auto blockedNear = [&](std::int64_t c, std::int64_t r) {
    std::uint8_t b = pass.blockedAt(c, r);
    for (std::int64_t dr = -reach; dr <= reach; ++dr)
      for (std::int64_t dc = -reach; dc <= reach; ++dc) {
        const double dx = static_cast<double>(dc) * w.cell_m,
                     dy = static_cast<double>(dr) * w.cell_m;
        if (dx * dx + dy * dy <= hw2) b |= pass.blockedAt(c + dc, r + dr);
      }
    return b;
  };
  RouteCheck out;
  PropertyWalk walk{grid, pass, {}};
  double start_m = 0;
  for (std::size_t k = 1; k < polyline_w.size(); ++k) {
    const Eigen::Vector2d& p = polyline_w[k - 1];
    const Eigen::Vector2d& q = polyline_w[k];
    const double len = (q - p).norm();
    walkSegment(w, p, q, [&](std::int64_t c, std::int64_t r, double t0, double t1) {
      const std::uint8_t b = blockedNear(c, r);
      if (b == 0) return;
      const double a_m = start_m + t0 * len, b_m = start_m + t1 * len;
      if (!out.unsafe.empty() && out.unsafe.back().blocked_by == b &&
          out.unsafe.back().to_m >= a_m - 1e-9) {
        out.unsafe.back().to_m = b_m;
        out.unsafe.back().to_w = p + t1 * (q - p);
        return;
      }
      out.unsafe.push_back({a_m, b_m, p + t0 * (q - p), p + t1 * (q - p), b, blockedWords(b)});
    });
    walk.add(p, q);
    start_m += len;
  }
  out.properties = walk.finish();
  return out;
}

}  // namespace ta::traverse
