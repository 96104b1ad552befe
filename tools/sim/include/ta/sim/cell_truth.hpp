#pragma once
// The per-cell truth the physics-based classes are scored on (issue 23),
// fixed here before any classifier exists, from the simulator's own terrain
// model and nothing a scan saw:
//   obstacles  a rock at least kTruthRockM across (2 x semi_major_m) has its
//              centre in the cell;
//   hill       else, the generating surface (smoothGroundAt: swell, hill and
//              craters; no roughness, no rocks) has a mean slope of at least
//              kTruthHillDeg over the cell: the mean, over a lattice of
//              kTruthSamples x kTruthSamples points at the centres of equal
//              sub-squares, of atan |gradient|, the gradient by central
//              differences 0.01 m either side;
//   flat       otherwise.
// Cells are [x0, x0 + cell) x [y0, y0 + cell); the pipe has no rule of its
// own (its footprint counts by the rules above). Scoring counts only cells
// the atlas saw; that is the scorer's to say.

#include "ta/core/scan.hpp"
#include "ta/sim/site.hpp"

namespace ta::sim {

inline constexpr double kTruthRockM = 0.3;
inline constexpr double kTruthHillDeg = 5.0;
inline constexpr int kTruthSamples = 20;

// The truth of the cell whose south-west corner is (x0_m, y0_m).
TerrainClass cellTruth(const Site& site, double x0_m, double y0_m, double cell_m = 2.0);

// The mean slope (deg) of the generating surface over that cell, as above.
double meanGeneratingSlopeDeg(const Site& site, double x0_m, double y0_m, double cell_m);

}  // namespace ta::sim
