// Error-bounded decimation by half-edge collapses (decimate.hpp).
//
// Bookkeeping that makes the bound a guarantee rather than a hope:
//  - every removed vertex is an input point that must stay within the bound;
//    it is assigned to one live triangle and its distance to that triangle is
//    kept <= bound. A collapse of v onto u rewrites only the triangles around
//    v, so only the points assigned to them (and v itself) can change: they
//    are re-assigned among the new triangles around u, and the collapse is
//    refused if any of them would end farther than the bound;
//  - a boundary edge remembers the input boundary vertices it replaced; a
//    boundary collapse is refused unless all of them lie within the bound of
//    the new edge. That bounds the move of the outer boundary and of every
//    hole in both directions (the old polyline lies in the bound's tube
//    around the new edge, and so the new edge lies within the bound of it);
//  - a collapse must keep every new triangle facing the sensor (its direction
//    triangle positively oriented on the unit sphere), so the mesh stays a
//    fold-free picture of what the sensor saw, and keep the link condition,
//    so it stays manifold.
// The order of collapses comes from quadric error metrics (Garland and
// Heckbert 1997), which are cheap; the exact check above runs only on the
// collapse about to be taken. A vertex whose every collapse fails waits until
// a neighbouring collapse changes its triangles.
//
// The collapses run in passes (decimate, stripPass): first over strips of
// consecutive vertices, each strip its own Decimator with the vertices of
// the triangles that cross into other strips frozen, so strips share nothing
// they write and run on any number of threads; the strip layout depends on
// the vertex count alone, so the output is the same bytes for any thread
// count. Small strips also keep each Decimator's arrays in the cache. A
// strip pass, then a pass over bands around its seams alone (the vertices
// between them passed through untouched, frozen where they meet a band),
// on large meshes a pass over fewer, larger strips (stripPlan), then one
// pass over the whole mesh with nothing frozen, each starting from
// the points, boundary records and quadrics the one before left: the
// bookkeeping above carries through, so the bound stays a guarantee.
//
// The parts, each in its own file: decimator.hpp (the collapse engine, one
// pass), decimate_strips.hpp (the strip passes and their layouts),
// decimate_quadric.hpp (the quadrics), decimate_queue.hpp (the queue),
// decimate_fans.hpp (the triangles around each vertex), decimate_seed.hpp
// (what one pass hands the next). This file holds the public entry points.
#include "ta/meshing/decimate.hpp"

#include <Eigen/Geometry>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <numbers>
#include <string>
#include <utility>
#include <vector>

#include "decimate_index.hpp"
#include "decimate_measure.hpp"
#include "decimate_seed.hpp"
#include "decimate_strips.hpp"
#include "decimator.hpp"

namespace ta::meshing {
namespace {

// Which way "facing the sensor" turns on the sphere for the whole mesh
// (DecimatorSeed::facing_sign) is the sign most input triangles have
// (triangulateScan winds them negative; accept either): this is t's vote.
// det(a, b, c) of the positions has the sign of det of the unit directions
// the Decimator uses (each is a positive multiple), so the vote needs no
// normalization; only triangles within rounding of edge-on could vote
// differently, and a mesh of triangulateScan has all one sign.
bool facesNegative(const Mesh& mesh, const Triangle& t) {
  const Eigen::Vector3d a = mesh.vertices_s[t[0]].cast<double>(),
                        b = mesh.vertices_s[t[1]].cast<double>(),
                        c = mesh.vertices_s[t[2]].cast<double>();
  return a.dot(b.cross(c)) < 0;
}

}  // namespace

Status validateDecimationParams(const DecimationParams& params, const std::string& where) {
  if (!std::isfinite(params.target_ratio) || params.target_ratio < 0 || params.target_ratio >= 1) {
    return Error::invalid(where + ".target_ratio", "must be within [0, 1)");
  }
  // Below a micrometre the bound is lost in the rounding of float vertices
  // and of the measurement itself.
  if (!std::isfinite(params.max_error_m) || params.max_error_m < 1e-6 || params.max_error_m > 10) {
    return Error::invalid(where + ".max_error_m", "must be within [1e-6, 10] m");
  }
  if (!std::isfinite(params.reserved_error_m) || params.reserved_error_m < 0 ||
      params.reserved_error_m >= params.max_error_m) {
    return Error::invalid(where + ".reserved_error_m", "must be within [0, max_error_m)");
  }
  if (params.threads < 1 || params.threads > 256)
    return Error::invalid(where + ".threads", "must be within [1, 256]");
  return {};
}

Result<DecimationReport> decimate(const Mesh& input, Mesh& output, const DecimationParams& params) {
  return decimate(input, output, params, {});
}

Result<DecimationReport> decimate(const Mesh& input, Mesh& output, const DecimationParams& params,
                                  const std::vector<std::uint8_t>& keep) {
  std::vector<DecimationLevel> none;
  return decimate(input, output, params, keep, none);
}

Result<DecimationReport> decimate(const Mesh& input, Mesh& output, const DecimationParams& params,
                                  const std::vector<std::uint8_t>& keep,
                                  std::vector<DecimationLevel>& levels) {
  if (&input == &output) {
    if (!levels.empty()) return Error::invalid("levels", "need an output apart from the input");
    Mesh copy = std::move(output);
    auto report = decimate(copy, output, params, keep, levels);
    if (!report.ok()) output = std::move(copy);
    return report;
  }
  output = Mesh{};
  TA_RETURN_IF_ERROR(validateDecimationParams(params));
  if (!keep.empty() && keep.size() != input.vertices_s.size())
    return Error::invalid("decimate", "keep holds one entry per vertex");
  for (std::size_t i = 0; i < levels.size(); ++i) {
    const double below =
        i == 0 ? params.max_error_m - params.reserved_error_m : levels[i - 1].bound_m;
    const auto& l = levels[i];
    if (!std::isfinite(l.bound_m) || !(l.bound_m > below) || l.bound_m > 10)
      return Error::invalid("levels", "bounds must ascend, above the decimation's, at most 10 m");
    if (!std::isfinite(l.target_ratio) || l.target_ratio < 0 || l.target_ratio >= 1)
      return Error::invalid("levels.target_ratio", "must be within [0, 1)");
  }
  // Corners pack a triangle index in 30 bits (triOf), and the fans' array
  // (at most 15 corners a triangle) takes 32-bit offsets: 2^27 triangles is
  // 1.5 GiB of indices, far past any scan.
  if (input.triangles.size() >= (std::size_t{1} << 27) ||
      input.vertices_s.size() >= detail::kNone) {
    return Error::invalid("decimate", "too many triangles or vertices");
  }
  // One walk over the triangles checks them, finds the input points (the
  // vertices some triangle uses) and counts the votes of facesNegative.
  const std::size_t n = input.vertices_s.size();
  std::vector<std::uint8_t> used(n, 0);
  std::size_t negative = 0;
  for (const auto& t : input.triangles) {
    for (const auto v : t) {
      if (v >= n) return Error::invalid("decimate", "a triangle refers to a missing vertex");
      if (!input.vertices_s[v].allFinite())
        return Error::invalid("decimate", "a vertex is not finite");
      used[v] = 1;
    }
    negative += facesNegative(input, t);
  }
  DecimationReport report;
  report.bound_m = params.max_error_m - params.reserved_error_m;
  report.triangles_before = input.triangles.size();
  if (input.triangles.empty()) return report;
  // The points the bound is promised for, the vertices some triangle uses,
  // come back from writeBack with a final triangle near each: a start for
  // the measurement.
  std::vector<Eigen::Vector3f> input_points;
  std::vector<std::uint32_t> hints;
  // With levels, the output's snapshot, kept apart while the decimator
  // still works on `output` itself.
  Mesh checkpoint;
  {
    // Strips first, each toward the target with its seams frozen, then the
    // whole mesh with the seams free, from where the strips left it. The
    // strip passes read the input's vertices and write triangles of their
    // own; the last pass's mesh is the output.
    detail::DecimatorSeed seed;
    seed.facing_sign = 2 * negative >= input.triangles.size() ? -1.0 : 1.0;
    seed.used = std::move(used);
    seed.keep = keep;
    seed.cone_check = params.surface_check;
    seed.cos_max_incidence =
        std::cos(params.surface_check_incidence_deg * std::numbers::pi / 180.0);
    detail::EdgeLists reference_edges;
    if (params.surface_check) {
      reference_edges = detail::edgeLists(input.triangles, n);
      seed.reference_edges = &reference_edges;
    }
    std::vector<Triangle> triangles;
    bool first = true;
    for (const auto& layout : detail::stripPlan(n)) {
      const detail::StripPassInput pass{.vertices = input.vertices_s,
                                        .triangles = first ? input.triangles : triangles,
                                        .layout = layout,
                                        .bound_m = report.bound_m,
                                        .target_ratio = params.target_ratio,
                                        .threads = params.threads};
      seed = detail::stripPass(pass, std::move(seed), triangles);
      first = false;
    }
    if (first) triangles = input.triangles;
    detail::liveFirst(input.vertices_s, std::move(triangles), seed, output);
    detail::Decimator decimator(output, report.bound_m, std::move(seed));
    report.vertices_before = decimator.inputCount();
    const auto target_vertices = static_cast<std::size_t>(std::ceil(
        static_cast<double>(report.vertices_before) * (1.0 - params.target_ratio) - 1e-9));
    report.stopped_by_bound = !decimator.run(target_vertices);
    if (levels.empty()) {
      decimator.writeBack(input_points, hints);
    } else {
      // The output first, then each checkpoint of the continued run; the
      // points and hints of each measure it as the output's are measured.
      decimator.snapshot(checkpoint, input_points, hints);
      std::vector<Eigen::Vector3f> level_points;
      std::vector<std::uint32_t> level_hints;
      for (auto& level : levels) {
        DecimationReport& r = level.report;
        r = DecimationReport{};
        r.bound_m = level.bound_m;
        r.vertices_before = report.vertices_before;
        r.triangles_before = report.triangles_before;
        decimator.raiseBound(level.bound_m);
        const auto target = static_cast<std::size_t>(
            std::ceil(static_cast<double>(r.vertices_before) * (1.0 - level.target_ratio) - 1e-9));
        r.stopped_by_bound = !decimator.run(target);
        decimator.snapshot(level.mesh, level_points, level_hints);
        r.vertices_after = level.mesh.vertices_s.size();
        r.triangles_after = level.mesh.triangles.size();
        r.achieved_ratio =
            1.0 - static_cast<double>(r.vertices_after) / static_cast<double>(r.vertices_before);
        r.measured_max_error_m =
            measureMaxErrorFrom(level_points, level.mesh, level_hints, params.threads);
        if (!(r.measured_max_error_m <= r.bound_m)) {
          char detail[128];
          std::snprintf(detail, sizeof detail,
                        "level: measured max error %.9g m exceeds the bound %.9g m",
                        r.measured_max_error_m, r.bound_m);
          output = Mesh{};
          return Error::internal("decimate", detail);
        }
      }
    }
  }
  if (!levels.empty()) output = std::move(checkpoint);
  report.vertices_after = output.vertices_s.size();
  report.triangles_after = output.triangles.size();
  report.achieved_ratio = 1.0 - static_cast<double>(report.vertices_after) /
                                    static_cast<double>(report.vertices_before);
  report.measured_max_error_m = measureMaxErrorFrom(input_points, output, hints, params.threads);
  if (!(report.measured_max_error_m <= report.bound_m)) {
    output = Mesh{};
    char detail[128];
    std::snprintf(detail, sizeof detail, "measured max error %.9g m exceeds the bound %.9g m",
                  report.measured_max_error_m, report.bound_m);
    return Error::internal("decimate", detail);
  }
  return report;
}

Result<DecimationReport> decimate(Mesh& mesh, const DecimationParams& params) {
  Mesh input = std::move(mesh);
  auto report = decimate(input, mesh, params);
  if (!report.ok()) mesh = std::move(input);
  return report;
}

}  // namespace ta::meshing
