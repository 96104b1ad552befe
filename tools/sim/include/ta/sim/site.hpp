#pragma once
// The simulated Mars emulation site, modelled on the Canadian Space Agency's
// 60 m x 30 m terrain (paper-figures.md, "Setting").
//
// Frame W: x east, y north, z up, metres; the site covers x in [0, 60],
// y in [0, 30]; nothing exists outside it (rays leaving it get no return).
//
//   y=30 +--------------------+--------------------+--------------------+
//        |        ||pipe      |      _____         |  o  .   o   (  )   |
//        |        ||(closed   |    /  hill \|cliff |   .  o  .  crater  |
//        |        |_ north)   |   | gentle  |      | o   .   o   .  o   |
//        |   flat, few rocks  |   | slope W |      |  (  )  rock field  |
//        |   opening faces S  |    \_______/|      | crater  .   o   .  |
//   y=0  +--------------------+--------------------+--------------------+
//       x=0                 x=20                 x=40                 x=60
//
// - Ground: a low-frequency undulation (~`undulation_m`) plus fBm gradient
//   noise of a few cm (`roughness_m`), wavelengths 3 m down to ~10 cm.
// - Hill: an elliptic mound centred near (32, 15), `hill_height_m` high, whose
//   west side falls gently (max ~17 deg) and whose east side is cut by a cliff
//   (max ~75 deg over `cliff_width_m`) along x ~ 33.5 m.
// - Rock field (x >= 40): many rocks and two craters with raised rims, at
//   (47, 9) r 2.5 m and (53.5, 21) r 1.8 m.
// - Tunnel: a drain pipe (hollow cylinder, closed far end) lying north-south
//   in the flat zone, sunk `pipe_sink_m` into the ground, its opening at
//   (9, 21.5) facing south. The heightfield is carved below the pipe's outer
//   skin inside its footprint so the inside of the pipe is free.
//
// Rocks follow the Golombek & Rapp (1997) Mars rock size-frequency model: the
// cumulative fractional area covered by rocks of diameter >= D is
//   F_k(D) = k * exp(-q(k) * D),  q(k) = 1.79 + 0.152 / k,
// k being the total rock coverage. The flat zone and the hill use
// `flat_rock_k` (default 0.02, "few rocks"), the rock field `field_rock_k`
// (default 0.18). Diameters are drawn in 1 cm bins over [rock_min_diameter_m,
// rock_max_diameter_m]; a bin expects area * (F(D_lo) - F(D_hi)) / (pi D^2/4)
// rocks. A rock is a half-buried ellipsoid: long axis D, short axis
// 0.6..1.0 D, visible height 0.35..0.6 D (about 0.5 D), random yaw; it is
// merged into the heightfield as max(ground, rock top). Rocks are not placed
// in crater bowls, on steep hill ground or near the pipe.
//
// Representation: a regular heightfield of `cell_m` cells (default 2.5 cm),
// each cell two triangles split along its (0,0)-(1,1) diagonal, plus the
// analytic pipe. Ray casting walks a 3-level max pyramid (8 x 8 cells, then
// 8 x 8 blocks) with DDA, and tests the pipe analytically once per ray.
//
// Ground truth: zoneAt() gives the TerrainClass of any (x, y) — kHill where the
// hill rises at least 5 cm, kObstacles in the rock field (x >= 40) and on the
// pipe's footprint, kFlat elsewhere — and each ray hit says whether it struck
// the ground, a rock or the pipe.

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <optional>
#include <vector>

#include "ta/core/result.hpp"
#include "ta/core/scan.hpp"

namespace ta::sim {

inline constexpr double kSiteSizeXM = 60.0;
inline constexpr double kSiteSizeYM = 30.0;
// The rock field (kObstacles) starts at this x.
inline constexpr double kRockFieldStartXM = 40.0;

// The Golombek & Rapp (1997) law for one rock abundance k.
struct RockLaw {
  double k = 0.02;  // total fractional area covered by rocks, (0, 1)

  // q(k) = 1.79 + 0.152 / k, in 1/m.
  double q() const { return 1.79 + 0.152 / k; }
  // F_k(D): fraction of the ground covered by rocks of diameter >= d_m.
  double cumulativeAreaFraction(double d_m) const;
};

struct SiteParams {
  std::uint64_t seed = 1;
  double cell_m = 0.025;       // heightfield cell; must tile 60 m and 30 m
  double roughness_m = 0.03;   // fBm amplitude of the ground
  double undulation_m = 0.12;  // amplitude of the ~25 m ground swell
  double hill_height_m = 2.6;  // crest above the surrounding ground
  double cliff_width_m = 1.0;  // horizontal run of the cliff face
  double flat_rock_k = 0.02;   // Golombek-Rapp k of the flat zone and hill
  double field_rock_k = 0.18;  // Golombek-Rapp k of the rock field
  double rock_min_diameter_m = 0.1;
  double rock_max_diameter_m = 1.5;
  double pipe_outer_radius_m = 0.8;
  double pipe_wall_m = 0.05;
  double pipe_length_m = 6.0;
  double pipe_sink_m = 0.1;  // how deep the pipe's bottom lies below ground
};

// Checks ranges of the site parameters. Errors name the field under "site.".
Status validateSiteParams(const SiteParams& params);

struct Rock {
  double x_m = 0, y_m = 0;  // centre
  double semi_major_m = 0;  // half the diameter D
  double semi_minor_m = 0;
  double yaw_rad = 0;   // direction of the major axis from +x
  double height_m = 0;  // visible height above base_z_m
  double base_z_m = 0;  // ground height at the centre
  TerrainClass zone = TerrainClass::kFlat;
};

struct Crater {
  double x_m = 0, y_m = 0;
  double radius_m = 0;      // rim crest radius
  double depth_m = 0;       // bowl floor below the surrounding ground
  double rim_height_m = 0;  // rim crest above the surrounding ground
};

// The drain pipe: a tube r in [inner, outer] for s in [0, length], closed by a
// cap of thickness wall at s in [length - wall, length]; s runs from the
// opening along `axis`.
struct Pipe {
  Eigen::Vector3d opening_center_w = Eigen::Vector3d::Zero();  // axis point at s = 0
  Eigen::Vector2d axis = Eigen::Vector2d::UnitY();             // unit, horizontal
  double outer_radius_m = 0.8;
  double inner_radius_m = 0.75;
  double length_m = 6.0;
  double wall_m = 0.05;

  // Whether (x, y) lies within `margin_m` of the pipe's footprint rectangle.
  bool inFootprint(double x_m, double y_m, double margin_m = 0.0) const;
  // Highest z of the pipe above (x, y), or nullopt outside the footprint.
  std::optional<double> topZ(double x_m, double y_m) const;
};

enum class SurfaceKind : std::uint8_t { kGround = 0, kRock = 1, kPipe = 2 };

struct RayHit {
  double range_m = 0;  // distance from the ray origin
  Eigen::Vector3d point_w = Eigen::Vector3d::Zero();
  SurfaceKind kind = SurfaceKind::kGround;
};

class Site {
 public:
  // Builds the site from its parameters: deterministic, the same params give
  // the same terrain bit for bit. Cost grows with 1 / cell_m^2 (about half a
  // second at 2.5 cm). Errors: invalid parameters (validateSiteParams).
  static Result<Site> build(const SiteParams& params);

  Site(Site&&) noexcept;
  Site& operator=(Site&&) noexcept;
  ~Site();

  const SiteParams& params() const;
  double cellM() const;
  int cellsX() const;
  int cellsY() const;

  // Height of the heightfield (ground, craters, hill, rocks; carved under the
  // pipe) at (x, y), interpolated on the same two triangles the ray caster
  // uses. Points outside the site are clamped to its edge.
  double heightAt(double x_m, double y_m) const;
  // The 2.5D upper envelope: max(heightAt, pipe top). What a DEM holds.
  double surfaceTopAt(double x_m, double y_m) const;
  // The smooth ground without noise or rocks: undulation + hill + craters.
  double smoothGroundAt(double x_m, double y_m) const;
  // The hill's own rise above the ground at (x, y), >= 0.
  double hillHeightAt(double x_m, double y_m) const;
  // Ground-truth zone of (x, y) (see the file comment).
  TerrainClass zoneAt(double x_m, double y_m) const;
  // Whether the heightfield vertex nearest (x, y) is the top of a rock.
  bool isRockAt(double x_m, double y_m) const;
  // Whether (x, y) is inside the site rectangle shrunk by margin_m.
  bool contains(double x_m, double y_m, double margin_m = 0.0) const;

  const std::vector<Rock>& rocks() const;
  const std::vector<Crater>& craters() const;
  const Pipe& pipe() const;

  // First intersection of the ray origin_w + t * dir_w, t in (0, max_range_m],
  // with the terrain or the pipe. dir_w must be unit length; range_m is then
  // the Euclidean distance. nullopt if nothing is hit within max_range_m or
  // inside the site. The origin must lie above the heightfield.
  std::optional<RayHit> castRay(const Eigen::Vector3d& origin_w, const Eigen::Vector3d& dir_w,
                                double max_range_m) const;

  // Opaque outside the simulator's sources (site_impl.hpp).
  struct Impl;

 private:
  explicit Site(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace ta::sim
