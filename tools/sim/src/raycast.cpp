// Ray casting against the site: DDA down a 3-level max pyramid over the
// heightfield (64 x 64-cell blocks, 8 x 8-cell blocks, cells), skipping every
// block the ray passes above, and one analytic test against the pipe.

#include <algorithm>
#include <cmath>
#include <limits>

#include "site_impl.hpp"

namespace ta::sim {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
// Tolerance at cell borders so a ray through a shared edge is not lost.
constexpr double kTEps = 1e-7;

struct Ray {
  double ox, oy, oz;
  double dx, dy, dz;
  double inv_dx, inv_dy;  // inf where the component is zero
};

struct HeightfieldHit {
  double t = kInf;
  int i = 0, j = 0;  // cell
  double x = 0, y = 0;
};

class Walker {
 public:
  Walker(const Site::Impl& site, const Ray& ray) : s_(site), r_(ray) {}

  // Visits level `level` blocks (level -1: cells) with index in [i_lo, i_hi) x
  // [j_lo, j_hi) crossed by the ray over [t0, t1], in order of t; stops at the
  // first hit.
  bool walk(int level, int i_lo, int j_lo, int i_hi, int j_hi, double t0, double t1,
            HeightfieldHit& hit) const {
    const double cs = level < 0 ? s_.cell_m : s_.levels[level].cell_m;
    const double px = r_.ox + r_.dx * t0;
    const double py = r_.oy + r_.dy * t0;
    int i = std::clamp(static_cast<int>(std::floor(px / cs)), i_lo, i_hi - 1);
    int j = std::clamp(static_cast<int>(std::floor(py / cs)), j_lo, j_hi - 1);
    const int step_i = r_.dx > 0 ? 1 : (r_.dx < 0 ? -1 : 0);
    const int step_j = r_.dy > 0 ? 1 : (r_.dy < 0 ? -1 : 0);
    double t_next_x = step_i > 0 ? ((i + 1) * cs - r_.ox) * r_.inv_dx
                                 : (step_i < 0 ? (i * cs - r_.ox) * r_.inv_dx : kInf);
    double t_next_y = step_j > 0 ? ((j + 1) * cs - r_.oy) * r_.inv_dy
                                 : (step_j < 0 ? (j * cs - r_.oy) * r_.inv_dy : kInf);
    const double t_delta_x = step_i != 0 ? cs * std::abs(r_.inv_dx) : kInf;
    const double t_delta_y = step_j != 0 ? cs * std::abs(r_.inv_dy) : kInf;
    double t = t0;
    for (;;) {
      const double t_exit = std::min({t_next_x, t_next_y, t1});
      if (level < 0) {
        if (testCell(i, j, t, t_exit, hit)) return true;
      } else {
        const MaxLevel& lv = s_.levels[level];
        const double z_low = r_.oz + r_.dz * (r_.dz < 0 ? t_exit : t);
        if (z_low <= lv.max_z[static_cast<std::size_t>(j) * lv.nx + i] + 1e-6) {
          const int child_nx = level == 0 ? s_.nx : s_.levels[0].nx;
          const int child_ny = level == 0 ? s_.ny : s_.levels[0].ny;
          const int ci_lo = i * kPyramidBranching;
          const int cj_lo = j * kPyramidBranching;
          if (walk(level - 1, ci_lo, cj_lo, std::min(ci_lo + kPyramidBranching, child_nx),
                   std::min(cj_lo + kPyramidBranching, child_ny), t, t_exit, hit)) {
            return true;
          }
        }
      }
      if (t_exit >= t1) return false;
      if (t_next_x < t_next_y) {
        i += step_i;
        if (i < i_lo || i >= i_hi) return false;
        t = t_next_x;
        t_next_x += t_delta_x;
      } else {
        j += step_j;
        if (j < j_lo || j >= j_hi) return false;
        t = t_next_y;
        t_next_y += t_delta_y;
      }
    }
  }

 private:
  // The two triangles of cell (i, j) over [ta, tb]: planes in the cell's local
  // (u, v) in [0, 1]^2, split along u = v.
  bool testCell(int i, int j, double ta, double tb, HeightfieldHit& hit) const {
    const double h00 = s_.h(i, j), h10 = s_.h(i + 1, j), h01 = s_.h(i, j + 1),
                 h11 = s_.h(i + 1, j + 1);
    const double z_lo = r_.oz + r_.dz * (r_.dz < 0 ? tb : ta);
    if (z_lo > std::max({h00, h10, h01, h11}) + 1e-6) return false;
    const double inv_cs = 1.0 / s_.cell_m;
    const double u0 = (r_.ox - i * s_.cell_m) * inv_cs;
    const double v0 = (r_.oy - j * s_.cell_m) * inv_cs;
    const double du = r_.dx * inv_cs;
    const double dv = r_.dy * inv_cs;
    double best = kInf;
    // Triangle A (00, 10, 11), u >= v: z = h00 + (h10 - h00) u + (h11 - h10) v.
    {
      const double a1 = h10 - h00, a2 = h11 - h10;
      const double c1 = r_.dz - a1 * du - a2 * dv;
      if (c1 < 0) {
        const double t = -(r_.oz - h00 - a1 * u0 - a2 * v0) / c1;
        if (t >= ta - kTEps && t <= tb + kTEps) {
          const double u = u0 + du * t, v = v0 + dv * t;
          if (u >= v - 1e-9) best = t;
        }
      }
    }
    // Triangle B (00, 11, 01), u <= v: z = h00 + (h11 - h01) u + (h01 - h00) v.
    {
      const double b1 = h11 - h01, b2 = h01 - h00;
      const double c1 = r_.dz - b1 * du - b2 * dv;
      if (c1 < 0) {
        const double t = -(r_.oz - h00 - b1 * u0 - b2 * v0) / c1;
        if (t >= ta - kTEps && t <= tb + kTEps && t < best) {
          const double u = u0 + du * t, v = v0 + dv * t;
          if (u <= v + 1e-9) best = t;
        }
      }
    }
    if (best == kInf) return false;
    hit.t = best;
    hit.i = i;
    hit.j = j;
    hit.x = r_.ox + r_.dx * best;
    hit.y = r_.oy + r_.dy * best;
    return true;
  }

  const Site::Impl& s_;
  const Ray& r_;
};

// Clips t to the slab lo <= o + d t <= hi; false if the interval empties.
bool clipSlab(double o, double d, double lo, double hi, double& t0, double& t1) {
  if (d == 0) return o >= lo && o <= hi;
  double ta = (lo - o) / d, tb = (hi - o) / d;
  if (ta > tb) std::swap(ta, tb);
  t0 = std::max(t0, ta);
  t1 = std::min(t1, tb);
  return t0 <= t1;
}

}  // namespace

double intersectPipe(const Pipe& pipe, const Eigen::Vector3d& origin, const Eigen::Vector3d& dir,
                     double t_min, double t_max) {
  // Pipe-local coordinates: s along the axis, l lateral, w vertical.
  const Eigen::Vector2d a = pipe.axis;
  const Eigen::Vector3d rel = origin - pipe.opening_center_w;
  const double s0 = rel.x() * a.x() + rel.y() * a.y();
  const double l0 = -rel.x() * a.y() + rel.y() * a.x();
  const double w0 = rel.z();
  const double ds = dir.x() * a.x() + dir.y() * a.y();
  const double dl = -dir.x() * a.y() + dir.y() * a.x();
  const double dw = dir.z();
  double best = kInf;
  auto consider = [&](double t) {
    if (t > t_min && t < t_max && t < best) best = t;
  };
  // Cylinders r = R: outer over s in [0, L], inner over s in [0, L - wall].
  const double qa = dl * dl + dw * dw;
  const double qb = 2.0 * (l0 * dl + w0 * dw);
  const double r2_now = l0 * l0 + w0 * w0;
  auto cylinder = [&](double radius, double s_max) {
    if (qa < 1e-18) return;
    const double qc = r2_now - radius * radius;
    const double disc = qb * qb - 4.0 * qa * qc;
    if (disc < 0) return;
    const double sq = std::sqrt(disc);
    for (const double t : {(-qb - sq) / (2.0 * qa), (-qb + sq) / (2.0 * qa)}) {
      const double s = s0 + ds * t;
      if (s >= 0 && s <= s_max) consider(t);
    }
  };
  cylinder(pipe.outer_radius_m, pipe.length_m);
  cylinder(pipe.inner_radius_m, pipe.length_m - pipe.wall_m);
  // Planes s = const: the opening annulus, the cap's outer and inner faces.
  auto disk = [&](double s_plane, double r_lo, double r_hi) {
    if (std::abs(ds) < 1e-18) return;
    const double t = (s_plane - s0) / ds;
    const double l = l0 + dl * t, w = w0 + dw * t;
    const double r2 = l * l + w * w;
    if (r2 >= r_lo * r_lo && r2 <= r_hi * r_hi) consider(t);
  };
  disk(0.0, pipe.inner_radius_m, pipe.outer_radius_m);
  disk(pipe.length_m, 0.0, pipe.outer_radius_m);
  disk(pipe.length_m - pipe.wall_m, 0.0, pipe.inner_radius_m);
  return best == kInf ? -1.0 : best;
}

std::optional<RayHit> Site::castRay(const Eigen::Vector3d& origin_w, const Eigen::Vector3d& dir_w,
                                    double max_range_m) const {
  const Impl& s = *impl_;
  double t0 = 0.0, t1 = max_range_m;
  if (!clipSlab(origin_w.x(), dir_w.x(), 0.0, kSiteSizeXM, t0, t1)) return std::nullopt;
  if (!clipSlab(origin_w.y(), dir_w.y(), 0.0, kSiteSizeYM, t0, t1)) return std::nullopt;

  const double t_pipe = intersectPipe(s.pipe, origin_w, dir_w, t0, t1);
  if (t_pipe > 0) t1 = t_pipe;

  // Nothing of the heightfield lies above global_max_z.
  double th0 = t0, th1 = t1;
  bool terrain_possible = true;
  if (dir_w.z() >= 0) {
    if (origin_w.z() > s.global_max_z)
      terrain_possible = false;
    else if (dir_w.z() > 0)
      th1 = std::min(th1, (s.global_max_z - origin_w.z()) / dir_w.z());
  } else if (origin_w.z() > s.global_max_z) {
    th0 = std::max(th0, (s.global_max_z - origin_w.z()) / dir_w.z());
  }

  if (terrain_possible && th0 <= th1) {
    Ray ray{origin_w.x(),
            origin_w.y(),
            origin_w.z(),
            dir_w.x(),
            dir_w.y(),
            dir_w.z(),
            dir_w.x() != 0 ? 1.0 / dir_w.x() : kInf,
            dir_w.y() != 0 ? 1.0 / dir_w.y() : kInf};
    HeightfieldHit hf;
    const Walker walker(s, ray);
    if (walker.walk(1, 0, 0, s.levels[1].nx, s.levels[1].ny, th0, th1, hf)) {
      RayHit hit;
      hit.range_m = hf.t;
      hit.point_w = origin_w + dir_w * hf.t;
      // The nearest vertex carries the rock flag.
      const int vi = std::clamp(static_cast<int>(std::lround(hf.x / s.cell_m)), 0, s.nx);
      const int vj = std::clamp(static_cast<int>(std::lround(hf.y / s.cell_m)), 0, s.ny);
      hit.kind = s.rock[static_cast<std::size_t>(vj) * s.stride() + vi] ? SurfaceKind::kRock
                                                                        : SurfaceKind::kGround;
      return hit;
    }
  }
  if (t_pipe > 0) {
    RayHit hit;
    hit.range_m = t_pipe;
    hit.point_w = origin_w + dir_w * t_pipe;
    hit.kind = SurfaceKind::kPipe;
    return hit;
  }
  return std::nullopt;
}

}  // namespace ta::sim
