#include "ta/sim/site.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>

#include "site_impl.hpp"
#include "ta/sim/noise.hpp"
#include "ta/sim/random.hpp"

namespace ta::sim {
namespace {

// Fixed layout (see site.hpp's drawing); the parameters scale heights only.
constexpr double kHillCenterXM = 32.0;
constexpr double kHillCenterYM = 15.0;
constexpr double kHillRadiusXM = 13.0;
constexpr double kHillRadiusYM = 10.0;
constexpr double kCliffXM = 33.5;
// The hill zone is where the hill rises at least this much.
constexpr double kHillZoneMinM = 0.05;
constexpr double kPipeOpeningXM = 9.0;
constexpr double kPipeOpeningYM = 21.5;
// Rocks are kept off ground steeper than this (the cliff, crater walls).
constexpr double kRockMaxSlope = 0.45;
constexpr double kRockBinM = 0.01;

// Seeds of the independent random fields, mixed with SiteParams::seed.
constexpr std::uint64_t kSwellStream = 0x5357454C4CULL;
constexpr std::uint64_t kRoughStream = 0x524F554748ULL;
constexpr std::uint64_t kRockStream = 0x524F434BULL;

double smoothstep(double t) {
  t = std::clamp(t, 0.0, 1.0);
  return t * t * (3.0 - 2.0 * t);
}

double cliffX(double y_m) {
  return kCliffXM + 0.5 * std::sin(0.45 * y_m);
}

double hillRise(const SiteParams& p, double x_m, double y_m) {
  const double dx = (x_m - kHillCenterXM) / kHillRadiusXM;
  const double dy = (y_m - kHillCenterYM) / kHillRadiusYM;
  const double rho = std::sqrt(dx * dx + dy * dy);
  if (rho >= 1.0) return 0.0;
  const double mound = smoothstep(1.0 - rho);
  const double cut = 1.0 - smoothstep((x_m - cliffX(y_m)) / p.cliff_width_m);
  return p.hill_height_m * mound * cut;
}

// A bowl below the ground inside the rim crest radius, a Gaussian rim outside.
double craterRelief(const Crater& c, double x_m, double y_m) {
  const double r = std::hypot(x_m - c.x_m, y_m - c.y_m);
  if (r > 2.5 * c.radius_m) return 0.0;
  if (r < c.radius_m) {
    const double u = r / c.radius_m;
    return -c.depth_m + (c.depth_m + c.rim_height_m) * u * u;
  }
  const double w = (r - c.radius_m) / (0.5 * c.radius_m);
  return c.rim_height_m * std::exp(-w * w);
}

double swell(const SiteParams& p, double x_m, double y_m) {
  return p.undulation_m * gradientNoise2d(x_m / 25.0, y_m / 25.0, hashMix(p.seed, kSwellStream));
}

double smoothGround(const SiteParams& p, const std::vector<Crater>& craters, double x_m,
                    double y_m) {
  double z = swell(p, x_m, y_m) + hillRise(p, x_m, y_m);
  for (const Crater& c : craters) z += craterRelief(c, x_m, y_m);
  return z;
}

double hillSlope(const SiteParams& p, double x_m, double y_m) {
  constexpr double kStep = 0.05;
  const double gx = (hillRise(p, x_m + kStep, y_m) - hillRise(p, x_m - kStep, y_m)) / (2 * kStep);
  const double gy = (hillRise(p, x_m, y_m + kStep) - hillRise(p, x_m, y_m - kStep)) / (2 * kStep);
  return std::hypot(gx, gy);
}

bool nearWhole(double v) {
  return std::abs(v - std::round(v)) < 1e-6;
}

struct RockRegion {
  double x0_m, x1_m;
  double k;
  TerrainClass zone;
  std::uint64_t stream;
};

}  // namespace

double RockLaw::cumulativeAreaFraction(double d_m) const {
  return k * std::exp(-q() * d_m);
}

bool Pipe::inFootprint(double x_m, double y_m, double margin_m) const {
  const double dx = x_m - opening_center_w.x();
  const double dy = y_m - opening_center_w.y();
  const double s = dx * axis.x() + dy * axis.y();
  const double l = -dx * axis.y() + dy * axis.x();
  return s >= -margin_m && s <= length_m + margin_m && std::abs(l) <= outer_radius_m + margin_m;
}

std::optional<double> Pipe::topZ(double x_m, double y_m) const {
  if (!inFootprint(x_m, y_m)) return std::nullopt;
  const double dx = x_m - opening_center_w.x();
  const double dy = y_m - opening_center_w.y();
  const double l = -dx * axis.y() + dy * axis.x();
  return opening_center_w.z() + std::sqrt(std::max(0.0, outer_radius_m * outer_radius_m - l * l));
}

Status validateSiteParams(const SiteParams& p) {
  auto bad = [](const char* field, std::string detail) {
    return Error::invalid(std::string("site.") + field, std::move(detail));
  };
  auto finite = [](double v) { return std::isfinite(v); };
  if (!finite(p.cell_m) || p.cell_m < 0.01 || p.cell_m > 0.5) {
    return bad("cell_m", "must be within [0.01, 0.5] m");
  }
  if (!nearWhole(kSiteSizeXM / p.cell_m) || !nearWhole(kSiteSizeYM / p.cell_m)) {
    return bad("cell_m",
               "must divide the 60 m x 30 m site into whole cells (e.g. 0.025, 0.05, 0.1)");
  }
  if (!finite(p.roughness_m) || p.roughness_m < 0 || p.roughness_m > 0.5) {
    return bad("roughness_m", "must be within [0, 0.5] m");
  }
  if (!finite(p.undulation_m) || p.undulation_m < 0 || p.undulation_m > 1.0) {
    return bad("undulation_m", "must be within [0, 1] m");
  }
  if (!finite(p.hill_height_m) || p.hill_height_m < 0 || p.hill_height_m > 5.0) {
    return bad("hill_height_m", "must be within [0, 5] m");
  }
  if (!finite(p.cliff_width_m) || p.cliff_width_m < 0.2 || p.cliff_width_m > 10.0) {
    return bad("cliff_width_m", "must be within [0.2, 10] m");
  }
  if (!finite(p.flat_rock_k) || p.flat_rock_k <= 0 || p.flat_rock_k >= 0.5) {
    return bad("flat_rock_k", "must be within (0, 0.5)");
  }
  if (!finite(p.field_rock_k) || p.field_rock_k <= 0 || p.field_rock_k >= 0.5) {
    return bad("field_rock_k", "must be within (0, 0.5)");
  }
  if (!finite(p.rock_min_diameter_m) || p.rock_min_diameter_m < 0.02) {
    return bad("rock_min_diameter_m", "must be at least 0.02 m");
  }
  if (!finite(p.rock_max_diameter_m) || p.rock_max_diameter_m < p.rock_min_diameter_m ||
      p.rock_max_diameter_m > 3.0) {
    return bad("rock_max_diameter_m", "must be within [rock_min_diameter_m, 3] m");
  }
  if (!finite(p.pipe_outer_radius_m) || p.pipe_outer_radius_m < 0.2 ||
      p.pipe_outer_radius_m > 2.0) {
    return bad("pipe_outer_radius_m", "must be within [0.2, 2] m");
  }
  if (!finite(p.pipe_wall_m) || p.pipe_wall_m < 0.01 ||
      p.pipe_wall_m >= 0.5 * p.pipe_outer_radius_m) {
    return bad("pipe_wall_m", "must be within [0.01 m, half the outer radius)");
  }
  if (!finite(p.pipe_length_m) || p.pipe_length_m < 1.0 || p.pipe_length_m > 8.0) {
    return bad("pipe_length_m", "must be within [1, 8] m");
  }
  if (!finite(p.pipe_sink_m) || p.pipe_sink_m < 0 || p.pipe_sink_m > p.pipe_outer_radius_m) {
    return bad("pipe_sink_m", "must be within [0, pipe_outer_radius_m]");
  }
  return {};
}

double Site::Impl::interpolate(double x_m, double y_m) const {
  const double gx = std::clamp(x_m, 0.0, kSiteSizeXM) / cell_m;
  const double gy = std::clamp(y_m, 0.0, kSiteSizeYM) / cell_m;
  const int i = std::min(static_cast<int>(gx), nx - 1);
  const int j = std::min(static_cast<int>(gy), ny - 1);
  const double u = gx - i;
  const double v = gy - j;
  const double h00 = h(i, j), h10 = h(i + 1, j), h01 = h(i, j + 1), h11 = h(i + 1, j + 1);
  // Same split as the ray caster: triangle (00, 10, 11) where u >= v.
  if (u >= v) return h00 + (h10 - h00) * u + (h11 - h10) * v;
  return h00 + (h11 - h01) * u + (h01 - h00) * v;
}

Result<Site> Site::build(const SiteParams& params) {
  TA_RETURN_IF_ERROR(validateSiteParams(params));
  auto impl = std::make_unique<Impl>();
  Impl& s = *impl;
  s.params = params;
  s.nx = static_cast<int>(std::lround(kSiteSizeXM / params.cell_m));
  s.ny = static_cast<int>(std::lround(kSiteSizeYM / params.cell_m));
  s.cell_m = kSiteSizeXM / s.nx;

  s.craters = {
      Crater{47.0, 9.0, 2.5, 0.6, 0.3},
      Crater{53.5, 21.0, 1.8, 0.45, 0.25},
  };

  // The pipe rests on the smooth ground at its middle, sunk by pipe_sink_m.
  Pipe& pipe = s.pipe;
  pipe.axis = Eigen::Vector2d::UnitY();
  pipe.outer_radius_m = params.pipe_outer_radius_m;
  pipe.inner_radius_m = params.pipe_outer_radius_m - params.pipe_wall_m;
  pipe.length_m = params.pipe_length_m;
  pipe.wall_m = params.pipe_wall_m;
  const double pipe_mid_y = kPipeOpeningYM + 0.5 * params.pipe_length_m;
  const double pipe_ground = smoothGround(params, s.craters, kPipeOpeningXM, pipe_mid_y);
  pipe.opening_center_w = {kPipeOpeningXM, kPipeOpeningYM,
                           pipe_ground + params.pipe_outer_radius_m - params.pipe_sink_m};

  // Ground: smooth relief plus fBm roughness, sampled at every vertex.
  const int stride = s.stride();
  s.heights.assign(static_cast<std::size_t>(stride) * (s.ny + 1), 0.0f);
  s.rock.assign(s.heights.size(), 0);
  const FbmParams fbm;  // 3 m down to ~10 cm over six octaves
  const std::uint64_t rough_seed = hashMix(params.seed, kRoughStream);
  for (int j = 0; j <= s.ny; ++j) {
    const double y = j * s.cell_m;
    for (int i = 0; i <= s.nx; ++i) {
      const double x = i * s.cell_m;
      const double z =
          smoothGround(params, s.craters, x, y) + params.roughness_m * fbm2d(x, y, fbm, rough_seed);
      s.heights[static_cast<std::size_t>(j) * stride + i] = static_cast<float>(z);
    }
  }

  // Rocks per region from the Golombek-Rapp law, in 1 cm diameter bins.
  const RockRegion regions[] = {
      {0.0, kRockFieldStartXM, params.flat_rock_k, TerrainClass::kFlat, 1},
      {kRockFieldStartXM, kSiteSizeXM, params.field_rock_k, TerrainClass::kObstacles, 2},
  };
  for (const RockRegion& region : regions) {
    Rng rng(hashMix(params.seed, kRockStream, region.stream));
    const RockLaw law{region.k};
    const double area_m2 = (region.x1_m - region.x0_m) * kSiteSizeYM;
    for (double d_lo = params.rock_min_diameter_m; d_lo < params.rock_max_diameter_m - 1e-9;
         d_lo += kRockBinM) {
      const double d_hi = std::min(d_lo + kRockBinM, params.rock_max_diameter_m);
      const double d_mid = 0.5 * (d_lo + d_hi);
      const double covered_m2 =
          area_m2 * (law.cumulativeAreaFraction(d_lo) - law.cumulativeAreaFraction(d_hi));
      const double expected = covered_m2 / (std::numbers::pi * d_mid * d_mid / 4.0);
      // Stochastic rounding keeps the expected count exact and is cheap.
      const double whole = std::floor(expected);
      const int count = static_cast<int>(whole) + (rng.uniform() < expected - whole ? 1 : 0);
      for (int n = 0; n < count; ++n) {
        Rock r;
        const double d = rng.uniform(d_lo, d_hi);
        r.x_m = rng.uniform(region.x0_m, region.x1_m);
        r.y_m = rng.uniform(0.0, kSiteSizeYM);
        r.semi_major_m = 0.5 * d;
        r.semi_minor_m = 0.5 * d * rng.uniform(0.6, 1.0);
        r.yaw_rad = rng.uniform(0.0, std::numbers::pi);
        r.height_m = d * rng.uniform(0.35, 0.6);
        r.zone = region.zone;
        // Rejections after all draws so every candidate consumes the same numbers.
        if (pipe.inFootprint(r.x_m, r.y_m, 1.0 + r.semi_major_m)) continue;
        if (hillSlope(params, r.x_m, r.y_m) > kRockMaxSlope) continue;
        bool in_crater = false;
        for (const Crater& c : s.craters) {
          if (std::hypot(r.x_m - c.x_m, r.y_m - c.y_m) < 1.1 * c.radius_m) in_crater = true;
        }
        if (in_crater) continue;
        r.base_z_m = s.interpolate(r.x_m, r.y_m);
        s.rocks.push_back(r);
      }
    }
  }
  for (const Rock& r : s.rocks) {
    const int i0 = std::max(0, static_cast<int>(std::floor((r.x_m - r.semi_major_m) / s.cell_m)));
    const int i1 = std::min(s.nx, static_cast<int>(std::ceil((r.x_m + r.semi_major_m) / s.cell_m)));
    const int j0 = std::max(0, static_cast<int>(std::floor((r.y_m - r.semi_major_m) / s.cell_m)));
    const int j1 = std::min(s.ny, static_cast<int>(std::ceil((r.y_m + r.semi_major_m) / s.cell_m)));
    const double c = std::cos(r.yaw_rad), sn = std::sin(r.yaw_rad);
    for (int j = j0; j <= j1; ++j) {
      for (int i = i0; i <= i1; ++i) {
        const double dx = i * s.cell_m - r.x_m;
        const double dy = j * s.cell_m - r.y_m;
        const double du = (c * dx + sn * dy) / r.semi_major_m;
        const double dv = (-sn * dx + c * dy) / r.semi_minor_m;
        const double rho2 = du * du + dv * dv;
        if (rho2 >= 1.0) continue;
        const double top = r.base_z_m + r.height_m * std::sqrt(1.0 - rho2);
        const std::size_t idx = static_cast<std::size_t>(j) * stride + i;
        if (top > s.heights[idx] + 0.002) s.rock[idx] = 1;
        s.heights[idx] = std::max(s.heights[idx], static_cast<float>(top));
      }
    }
  }

  // Carve the heightfield below the pipe's outer skin so its inside is free.
  {
    const double r_out = pipe.outer_radius_m;
    const int i0 = std::max(0, static_cast<int>(std::floor((kPipeOpeningXM - r_out) / s.cell_m)));
    const int i1 = std::min(s.nx, static_cast<int>(std::ceil((kPipeOpeningXM + r_out) / s.cell_m)));
    const int j0 = std::max(0, static_cast<int>(std::floor(kPipeOpeningYM / s.cell_m)));
    const int j1 =
        std::min(s.ny, static_cast<int>(std::ceil((kPipeOpeningYM + pipe.length_m) / s.cell_m)));
    for (int j = j0; j <= j1; ++j) {
      for (int i = i0; i <= i1; ++i) {
        const double x = i * s.cell_m, y = j * s.cell_m;
        if (!pipe.inFootprint(x, y)) continue;
        const double l = x - kPipeOpeningXM;
        const double bottom =
            pipe.opening_center_w.z() - std::sqrt(std::max(0.0, r_out * r_out - l * l));
        const std::size_t idx = static_cast<std::size_t>(j) * stride + i;
        if (s.heights[idx] > bottom - 0.01) {
          s.heights[idx] = static_cast<float>(bottom - 0.01);
          s.rock[idx] = 0;
        }
      }
    }
  }

  // Max pyramid: level 0 over cells, level 1 over level-0 blocks.
  {
    MaxLevel& l0 = s.levels[0];
    l0.cells_per_block = kPyramidBranching;
    l0.cell_m = s.cell_m * kPyramidBranching;
    l0.nx = (s.nx + kPyramidBranching - 1) / kPyramidBranching;
    l0.ny = (s.ny + kPyramidBranching - 1) / kPyramidBranching;
    l0.max_z.assign(static_cast<std::size_t>(l0.nx) * l0.ny, -1e30f);
    for (int bj = 0; bj < l0.ny; ++bj) {
      for (int bi = 0; bi < l0.nx; ++bi) {
        float m = -1e30f;
        const int ie = std::min(s.nx, (bi + 1) * kPyramidBranching);
        const int je = std::min(s.ny, (bj + 1) * kPyramidBranching);
        for (int j = bj * kPyramidBranching; j <= je; ++j) {
          for (int i = bi * kPyramidBranching; i <= ie; ++i) m = std::max(m, s.h(i, j));
        }
        l0.max_z[static_cast<std::size_t>(bj) * l0.nx + bi] = m;
      }
    }
    MaxLevel& l1 = s.levels[1];
    l1.cells_per_block = kPyramidBranching * kPyramidBranching;
    l1.cell_m = l0.cell_m * kPyramidBranching;
    l1.nx = (l0.nx + kPyramidBranching - 1) / kPyramidBranching;
    l1.ny = (l0.ny + kPyramidBranching - 1) / kPyramidBranching;
    l1.max_z.assign(static_cast<std::size_t>(l1.nx) * l1.ny, -1e30f);
    for (int bj = 0; bj < l0.ny; ++bj) {
      for (int bi = 0; bi < l0.nx; ++bi) {
        float& m = l1.max_z[static_cast<std::size_t>(bj / kPyramidBranching) * l1.nx +
                            bi / kPyramidBranching];
        m = std::max(m, l0.max_z[static_cast<std::size_t>(bj) * l0.nx + bi]);
      }
    }
    s.global_max_z = *std::max_element(l1.max_z.begin(), l1.max_z.end());
  }

  return Site(std::move(impl));
}

Site::Site(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Site::Site(Site&&) noexcept = default;
Site& Site::operator=(Site&&) noexcept = default;
Site::~Site() = default;

const SiteParams& Site::params() const {
  return impl_->params;
}
double Site::cellM() const {
  return impl_->cell_m;
}
int Site::cellsX() const {
  return impl_->nx;
}
int Site::cellsY() const {
  return impl_->ny;
}
const std::vector<Rock>& Site::rocks() const {
  return impl_->rocks;
}
const std::vector<Crater>& Site::craters() const {
  return impl_->craters;
}
const Pipe& Site::pipe() const {
  return impl_->pipe;
}

double Site::heightAt(double x_m, double y_m) const {
  return impl_->interpolate(x_m, y_m);
}

double Site::surfaceTopAt(double x_m, double y_m) const {
  const double h = impl_->interpolate(x_m, y_m);
  const auto top = impl_->pipe.topZ(x_m, y_m);
  return top ? std::max(h, *top) : h;
}

double Site::smoothGroundAt(double x_m, double y_m) const {
  return smoothGround(impl_->params, impl_->craters, x_m, y_m);
}

double Site::hillHeightAt(double x_m, double y_m) const {
  return hillRise(impl_->params, x_m, y_m);
}

TerrainClass Site::zoneAt(double x_m, double y_m) const {
  if (impl_->pipe.inFootprint(x_m, y_m)) return TerrainClass::kObstacles;
  if (hillRise(impl_->params, x_m, y_m) >= kHillZoneMinM) return TerrainClass::kHill;
  if (x_m >= kRockFieldStartXM) return TerrainClass::kObstacles;
  return TerrainClass::kFlat;
}

bool Site::isRockAt(double x_m, double y_m) const {
  const Impl& s = *impl_;
  const int i = std::clamp(static_cast<int>(std::lround(x_m / s.cell_m)), 0, s.nx);
  const int j = std::clamp(static_cast<int>(std::lround(y_m / s.cell_m)), 0, s.ny);
  return s.rock[static_cast<std::size_t>(j) * s.stride() + i] != 0;
}

bool Site::contains(double x_m, double y_m, double margin_m) const {
  return x_m >= margin_m && x_m <= kSiteSizeXM - margin_m && y_m >= margin_m &&
         y_m <= kSiteSizeYM - margin_m;
}

}  // namespace ta::sim
