#pragma once
// Traversability of ground cells for one rover profile (issue 23).
//
// From one submap's height grid (height_grid.hpp), per cell whose floor is
// seen and whose footprint (the disc of radius_m around its centre) is at
// least kMinFootprintSeen seen:
//   slope_deg     tilt of the least-squares plane z = a + gx dx + gy dy of
//                 the floor heights within radius_m: atan(|(gx, gy)|)
//   gradient_x/y  that plane's gx, gy (dz/dx, dz/dy), for the pitch along a
//                 heading
//   roughness_m   the largest |residual| of the floor from that plane
//   step_m        max - min floor height within wheel_m / 2 of the centre
//   clearance_m   ceiling - floor at the cell (+inf under open sky)
//   rise_m        where at least kMinRiseCells of the wheel disc's cells
//                 stand at half its step or more (something wider than a
//                 cell or two stands there): step_m less what the plane's
//                 tilt makes over a wheel, |gradient| x wheel_m; else 0.
//                 What stands out of the ground (classes.hpp).
//   top_dc/dr     where rise_m >= kTopRiseM: the offset in cells to the
//                 top of what stands out there, found by climbing the
//                 submap's floor (to the highest of the 8 neighbours, while
//                 one is higher) no further than radius_m from the cell in x
//                 and y, so a rock is placed where its top is, not where its
//                 flanks are
//   top_width_m   where rise_m >= kTopRiseM: the narrowest width of what
//                 stands out at that top, at half its height: its chords
//                 along the lattice's four axes (x, y, the diagonals)
//                 through the top, at half the top's height above the
//                 ground, the least-squares plane of the floor on the ring
//                 kGroundRingInM .. kGroundRingOutM around the top. A
//                 half-chord that runs into unseen cells is taken as long as
//                 the other (a rock's far side lies in its shadow); one
//                 still above half height at the ring's outer edge ends
//                 there. NaN where the ring is less than half seen, the top
//                 is not above its plane, or no axis has a half-chord.
// and cost = max(slope / max_slope, step / max_step, roughness /
// max_roughness) in [0, 1); a cell over any limit, or with clearance below
// height_m, is lethal: cost 1, lethal_by naming the limits it breaks. Other
// cells are unknown: cost NaN.
//
// Merging (CostMapBuilder): several submaps' cost grids become one by the
// per-cell rule (cell_rule.hpp) among the submaps that measured the cell —
// every measure of a cell comes from one submap, so no step spans two — and
// saw its floor. Under a ceiling some submap saw at least the profile's
// height_m above its floor (a roof the rover could drive under: the
// tunnel's), the lowest floor seen is the floor, and a submap that saw the
// cell obliquely took a roof or a wall for it: one whose floor at such a
// cell lies more than kCeilingGapM above another's does not speak for the
// cell, and one whose floor is right at the cell but so wrong within the
// footprint its measures span ranks after every submap whose footprint is
// right. Elsewhere the lower of two floors proves nothing (a coarse view
// cuts a rock's top, and a mesh bridges the shadow behind it), and the
// per-cell rule alone decides.
#include <cstdint>
#include <limits>
#include <vector>

#include "ta/core/dem_grid.hpp"
#include "ta/core/result.hpp"
#include "ta/traverse/grid.hpp"
#include "ta/traverse/height_grid.hpp"
#include "ta/traverse/profile.hpp"

namespace ta::traverse {

// The share of a footprint's cells that must be seen for its measures.
inline constexpr double kMinFootprintSeen = 0.5;

// A rock D across, roughly round, stands at half its height or more over a
// disc 0.87 D across: for the 0.3 m rocks the classes count (classes.hpp),
// about 5 cells of 0.1 m; 3 leaves room for an elongated rock and the
// lattice's sampling, and is more than a rock of 0.2 m covers.
inline constexpr std::size_t kMinRiseCells = 3;

// The rise whose top and width are sought: the classes' obstacle rise
// (classes.hpp); lesser ones, the ground's roughness among them, are left
// 0 and NaN.
inline constexpr double kTopRiseM = 0.1;

// The ring (radii from a top) whose floor is the ground what stands there is
// measured from (top_width_m): clear of a rock up to 0.6 m across, twice the
// smallest the classes count, and near enough to be the ground it stands on.
inline constexpr double kGroundRingInM = 0.3;
inline constexpr double kGroundRingOutM = 0.6;

// Bits of CellCost::lethal_by.
inline constexpr std::uint8_t kLethalSlope = 1;
inline constexpr std::uint8_t kLethalStep = 2;
inline constexpr std::uint8_t kLethalRoughness = 4;
inline constexpr std::uint8_t kLethalCeiling = 8;

// Words for lethal_by bits: "slope", "step+ceiling", ... ("" for none).
std::string lethalWords(std::uint8_t lethal_by);

enum class CellOrigin : std::uint8_t {
  kUnknown = 0,  // unseen: no measure
  kMesh = 1,     // measured on a submap's mesh
  kDem = 2,      // the coarse DEM's slope only (step, roughness NaN)
};

struct CellCost {
  float cost = std::numeric_limits<float>::quiet_NaN();  // [0, 1]; 1 lethal; NaN unknown
  float slope_deg = std::numeric_limits<float>::quiet_NaN();
  float gradient_x = 0, gradient_y = 0;
  float roughness_m = std::numeric_limits<float>::quiet_NaN();
  float step_m = std::numeric_limits<float>::quiet_NaN();
  float clearance_m = std::numeric_limits<float>::infinity();
  float rise_m = 0;
  float top_width_m = std::numeric_limits<float>::quiet_NaN();
  float floor_z_m = std::numeric_limits<float>::quiet_NaN();  // W metres
  // The cell's claim under the per-cell rule: its submap's mean edge length
  // over the centre (height_grid.hpp).
  float claim_edge_m = std::numeric_limits<float>::infinity();
  std::uint8_t lethal_by = 0;
  CellOrigin origin = CellOrigin::kUnknown;
  std::int8_t top_dc = 0, top_dr = 0;  // |offset| <= radius_m / cell_m <= 50

  bool known() const { return origin != CellOrigin::kUnknown; }
  bool lethal() const { return lethal_by != 0; }
};

struct CostGrid {
  GridWindow window;
  std::vector<CellCost> cells;       // window.cellCount()
  std::vector<std::int64_t> source;  // per cell: the submap that measured it, -1 none

  std::size_t knownCount() const;
  std::size_t lethalCount() const;
};

// The costs of one submap's cells (the measures above, from `heights` alone)
// for `profile`, on the height grid's window; every cell's source is
// source_id. Precondition: validateProfile(profile) passed (asserted).
// Linear in the cells times the footprint's cells.
CostGrid computeCosts(const HeightGrid& heights, const RoverProfile& profile,
                      std::int64_t source_id);

// Merges submaps' cost grids into one over `window` (its cell_m must be
// theirs; cells outside it are ignored), whatever order they come in, in two
// passes: addCeilings for every grid, then add for every grid.
class CostMapBuilder {
 public:
  // The per-cell rule alone.
  explicit CostMapBuilder(const GridWindow& window);
  // For the costs of `profile`: its footprint's reach (footprintReachM) and
  // height_m.
  CostMapBuilder(const GridWindow& window, const RoverProfile& profile);
  // First pass: the lowest floor of each cell (of the window grown by the
  // reach) and whether a ceiling at least height_m above a floor was seen
  // there, among the grids' measured cells. Precondition: same cell_m; no
  // add yet.
  void addCeilings(const CostGrid& grid);
  // Second pass: offers every measured cell of `grid` (a submap captured at
  // captured_at_ms, its id source_id) that saw the floor (above) to the
  // per-cell rule, those whose footprint saw it first. Precondition: same
  // cell_m.
  void add(const CostGrid& grid, std::int64_t captured_at_ms, std::int64_t source_id);
  CostGrid finish() &&;

 private:
  static constexpr double kNoOverhang = std::numeric_limits<double>::infinity();
  CostMapBuilder(const GridWindow& window, double reach_m, double under_m);

  CostGrid merged_;
  std::vector<std::int64_t> captured_at_ms_;
  std::vector<std::uint8_t> clean_;     // per cell: its holder's footprint saw the floor
  GridWindow ceilings_window_;          // window grown by reach cells
  std::vector<std::uint8_t> overhang_;  // per ceilings_window_ cell: a ceiling to drive under
  std::vector<float> lowest_floor_m_;   // per ceilings_window_ cell; +inf none seen
  std::int64_t reach_ = 0;              // cells
  double under_m_ = kNoOverhang;        // the clearance an overhang needs
  bool adding_ = false;
};

// How far from a cell computeCosts looks for `profile`: its footprint or
// wheel, whichever reaches further.
double footprintReachM(const RoverProfile& profile);

// Both passes of CostMapBuilder over `grids` for `profile`, the i-th
// captured at captured_at_ms[i] with id source_ids[i].
CostGrid mergeCosts(const GridWindow& window, const RoverProfile& profile,
                    const std::vector<const CostGrid*>& grids,
                    const std::vector<std::int64_t>& captured_at_ms,
                    const std::vector<std::int64_t>& source_ids);

// The worst cost of each cell of `out` — a window of a lattice whose cell_m
// is a whole multiple of grid's — over the known cells of `grid` whose
// centres it holds; NaN where none is known. Row-major from the south-west.
std::vector<float> worstCosts(const CostGrid& grid, const GridWindow& out);

// Gives each unknown cell of `grid` whose centre the DEM covers (a height
// there and at its neighbours) the DEM's slope, by the bilinear surface of
// its cell centres: slope_deg and gradients, cost slope / max_slope (lethal
// past it), origin kDem, step and roughness NaN. Returns how many it filled.
std::size_t fillFromDem(CostGrid& grid, const DemGrid& dem, const RoverProfile& profile);

}  // namespace ta::traverse
