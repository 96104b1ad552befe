// Compaction (ta/storage/compact.hpp): plan from one snapshot, then one
// transaction per change.
#include "ta/storage/compact.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <limits>
#include <map>
#include <set>

#include "atlas_access.hpp"
#include "draco_codec.hpp"
#include "hash.hpp"
#include "heights.hpp"
#include "levels.hpp"
#include "submap_columns.hpp"
#include "ta/meshing/pipeline.hpp"
#include "ta/meshing/surface_distance.hpp"
#include "ta/meshing/surface_proof.hpp"
#include "ta/storage/ingest.hpp"
#include "ta/storage/quantization_share.hpp"

namespace ta::storage {
namespace {

// What the plan knows of a submap beside its record.
struct Candidate {
  SubmapRecord record;
  std::int64_t mesh_bytes = 0;
  std::optional<std::int64_t> raw_bytes;  // absent: the raw points were dropped
};

// A rewritten submap, ready to commit.
struct Rewrite {
  DracoEncoding encoding;
  Mesh decoded;
  meshing::ScanStatistics statistics;
  Box3 box;
  SubmapCounts counts;
  double achieved_ratio = 0;
  double point_error_m = 0;               // direction (a), records.hpp
  std::optional<double> surface_error_m;  // direction (b); unknown only from a raw scan
                                          // the proof could not bound
  double measuredErrorM() const { return combinedError(point_error_m, surface_error_m); }
  bool from_raw = false;
  // Levels of detail to write: all of the submap's anew (replace_levels,
  // from the raw scan), or those it lacks, added beside the ones it keeps
  // (from the mesh: a stored level is measured against the full-resolution
  // scan, which a rewrite of the mesh does not change).
  std::vector<EncodedLevel> levels;
  bool replace_levels = false;
};

std::string where(SubmapId id) {
  return "submap " + std::to_string(id.value);
}

std::string mm(double m) {
  char s[32];
  std::snprintf(s, sizeof s, "%.2f mm", 1e3 * m);
  return s;
}

std::int64_t fileBytes(const std::string& path) {
  if (path == ":memory:") return 0;
  std::error_code ec;
  std::int64_t total = 0;
  for (const auto& p : {path, path + "-wal"}) {
    const auto n = std::filesystem::file_size(p, ec);
    if (!ec) total += static_cast<std::int64_t>(n);
  }
  return total;
}

double xyArea(const Box3& b) {
  return std::max(0.0, b.max_m.x() - b.min_m.x()) * std::max(0.0, b.max_m.y() - b.min_m.y());
}

double xyIou(const Box3& a, const Box3& b) {
  const double ix = std::min(a.max_m.x(), b.max_m.x()) - std::max(a.min_m.x(), b.min_m.x());
  const double iy = std::min(a.max_m.y(), b.max_m.y()) - std::max(a.min_m.y(), b.min_m.y());
  if (ix <= 0 || iy <= 0) return 0;
  const double inter = ix * iy;
  const double uni = xyArea(a) + xyArea(b) - inter;
  return uni > 0 ? inter / uni : 0;
}

// ---- Planning ------------------------------------------------------------------

struct Snapshot {
  std::vector<Candidate> submaps;
  struct Raw {
    ScanId scan_id;
    std::int64_t bytes = 0;
    std::int64_t received_at_ms = 0;
  };
  std::vector<Raw> raw_done;    // done scans that keep their points
  std::int64_t free_bytes = 0;  // free pages VACUUM would return
  bool index_ok = true;
};

Result<Snapshot> takeSnapshot(Atlas::Impl& impl) {
  Snapshot s;
  TA_ASSIGN_OR_RETURN(auto r, impl.reader());
  Database& db = r.db();
  Transaction tx(db, Transaction::kDeferred);
  TA_RETURN_IF_ERROR(tx.begun());
  {
    TA_ASSIGN_OR_RETURN(
        Query st, db.prepare("SELECT " + submapColumns() +
                             ", length(m.mesh_draco), (SELECT length(p.points) FROM scan_points p "
                             "WHERE p.scan_row = s.scan_row) FROM submaps s JOIN submap_meshes m "
                             "ON m.submap_id = s.id ORDER BY s.id"));
    TA_RETURN_IF_ERROR(forEachRow(st, [&](Statement& row) -> Status {
      Candidate c;
      TA_ASSIGN_OR_RETURN(c.record, submapFromRow(row));
      c.mesh_bytes = row.columnInt(kSubmapColumnCount);
      if (!row.columnIsNull(kSubmapColumnCount + 1)) {
        c.raw_bytes = row.columnInt(kSubmapColumnCount + 1);
      }
      s.submaps.push_back(std::move(c));
      return {};
    }));
  }
  {
    TA_ASSIGN_OR_RETURN(
        Query st, db.prepare("SELECT c.scan_id, length(p.points), c.received_at_ms FROM scans c "
                             "JOIN scan_points p ON p.scan_row = c.id WHERE c.status = 'done' "
                             "ORDER BY c.id"));
    TA_RETURN_IF_ERROR(forEachRow(st, [&](Statement& row) {
      s.raw_done.push_back({scanIdFromBlob(row.columnBlob(0)), row.columnInt(1), row.columnInt(2)});
    }));
  }
  {
    // Free space inside the file on SQLite; PostgreSQL's dead tuples are its
    // autovacuum's to reuse, and a VACUUM FULL's to return (vacuum below).
    TA_ASSIGN_OR_RETURN(Query st, db.prepare(db.dialect() == Dialect::kPostgres
                                                 ? "SELECT CAST(0 AS bigint)"
                                                 : "SELECT page_size * freelist_count FROM "
                                                   "pragma_page_size, pragma_freelist_count"));
    TA_ASSIGN_OR_RETURN(const bool row, st->step());
    if (row) s.free_bytes = st->columnInt(0);
  }
  {
    // The same disagreements `atlas check` reports, counted.
    TA_ASSIGN_OR_RETURN(
        Query st,
        db.prepare(
            db.dialect() == Dialect::kPostgres
                ? "SELECT count(*) FROM submaps WHERE footprint_w IS NULL OR NOT "
                  "footprint_w ~= ST_MakeEnvelope(min_x_m, min_y_m, max_x_m, max_y_m)"
                : "SELECT (SELECT count(*) FROM submaps s WHERE NOT EXISTS (SELECT 1 FROM "
                  "submap_rtree r WHERE r.id = s.id)) + (SELECT count(*) FROM submap_rtree r "
                  "WHERE NOT EXISTS (SELECT 1 FROM submaps s WHERE s.id = r.id)) + (SELECT "
                  "count(*) FROM submaps s JOIN submap_rtree r ON r.id = s.id WHERE r.min_x > "
                  "s.min_x_m OR r.max_x < s.max_x_m OR r.min_y > s.min_y_m OR r.max_y < "
                  "s.max_y_m OR r.min_z > s.min_z_m OR r.max_z < s.max_z_m)"));
    TA_ASSIGN_OR_RETURN(const bool row, st->step());
    s.index_ok = row && st->columnInt(0) == 0;
  }
  return s;
}

// The submaps superseded under the rule of compact.hpp, each with the newest
// submap that supersedes it.
std::map<std::int64_t, std::pair<SubmapId, double>> superseded(
    const std::vector<Candidate>& submaps, double iou_min) {
  std::map<std::int64_t, std::pair<SubmapId, double>> out;
  for (const auto& older : submaps) {
    const SubmapRecord& a = older.record;
    for (const auto& newer : submaps) {
      const SubmapRecord& b = newer.record;
      if (b.rover_id != a.rover_id || b.captured_at_ms <= a.captured_at_ms) continue;
      const double iou = xyIou(a.box_w, b.box_w);
      if (iou < iou_min) continue;
      auto it = out.find(a.id.value);
      if (it == out.end()) {
        out[a.id.value] = {b.id, iou};
      } else {
        // Name the newest one that covers it.
        const auto found = std::find_if(submaps.begin(), submaps.end(), [&](const Candidate& c) {
          return c.record.id == it->second.first;
        });
        if (found != submaps.end() && b.captured_at_ms > found->record.captured_at_ms)
          it->second = {b.id, iou};
      }
    }
  }
  return out;
}

// ---- Re-decimation -------------------------------------------------------------

// Statistics of a re-decimated mesh (decoded) from its record, for the
// stored-mesh path: the full-resolution mesh is not kept, so the effective
// range and the full-resolution histogram stay as built.
Result<meshing::ScanStatistics> statisticsFromMesh(const Mesh& decoded, const SubmapRecord& r) {
  return statisticsAtPose(decoded, r.T_WS, r.sensor, r.statistics.slope_histogram.bin_deg,
                          r.statistics.effective_range_m, r.statistics.slope_histogram_full);
}

// The pipeline a submap's raw scan goes through again: default crop, shadow
// and statistics parameters (as `atlas ingest`), the submap's own bound.
meshing::MeshingParams meshingFor(const SubmapRecord& r, const CompactParams& p,
                                  double target_ratio) {
  meshing::MeshingParams meshing;
  meshing.decimation.target_ratio = target_ratio;
  meshing.decimation.max_error_m = r.max_error_m;
  meshing.decimation.reserved_error_m = quantizationBudgetM(p.quantization_share, r.max_error_m);
  meshing.statistics.slope_bin_deg = r.statistics.slope_histogram.bin_deg;
  return meshing;
}

// From the raw scan. kInvalid/kInternal mean "skip" (the pipeline refused,
// the bound failed after encoding); other errors are the atlas's.
Result<Rewrite> fromRaw(Atlas& atlas, const SubmapRecord& r, const CompactParams& p) {
  TA_ASSIGN_OR_RETURN(const Scan scan, atlas.loadScan(r.scan_id));
  // Direction (b) proven and enforced by meshScan's repair
  // (MeshingParams::prove_surface, on by default), so a compaction from the
  // raw scan always gives both directions.
  meshing::MeshingParams meshing = meshingFor(r, p, p.target_ratio);
  // The atlas's levels, made again from the scan with the new mesh.
  meshing.levels.reserved_share = p.quantization_share;
  TA_ASSIGN_OR_RETURN(const std::vector<double> level_errors, atlas.levelMaxErrors());
  for (const double e : level_errors) {
    if (meshing::levelFits(meshing, e)) meshing.levels.max_error_m.push_back(e);
  }
  auto meshed = meshing::meshScan(scan, meshing);
  if (!meshed.ok())
    return Error::invalid(meshed.error().where,
                          "the pipeline refused the raw scan: " + meshed.error().detail);
  Rewrite w;
  w.from_raw = true;
  w.levels = encodeLevels(meshed->levels, p.quantization_share);
  w.replace_levels = true;
  TA_ASSIGN_OR_RETURN(VerifiedEncoding verified,
                      encodeVerified(meshed->mesh, meshing.decimation.reserved_error_m,
                                     meshed->full_resolution.vertices_s, r.max_error_m));
  w.point_error_m = verified.measured_error_m;
  const double proven_m = meshed->report.decimation.surface_error_proven_m;
  w.surface_error_m =
      decodedSurfaceError(proven_m, meshed->mesh, verified.encoding, verified.decoded);
  w.encoding = std::move(verified.encoding);
  w.decoded = std::move(verified.decoded);
  // At the submap's current pose, which may differ from the scan's: the
  // full-resolution figures from the new full-resolution mesh, the rest
  // from the mesh as stored.
  const meshing::ScanStatistics full = meshing::computeStatistics(
      meshed->mesh, meshed->full_resolution, r.T_WS, r.sensor, meshing.statistics);
  TA_ASSIGN_OR_RETURN(
      w.statistics, statisticsAtPose(w.decoded, r.T_WS, r.sensor, meshing.statistics.slope_bin_deg,
                                     full.effective_range_m, full.slope_histogram_full));
  w.box = Box3::ofMesh(w.decoded, r.T_WS);
  const auto& d = meshed->report.decimation;
  w.counts = {scan.cloud.size(),       meshed->full_resolution.vertexCount(),
              d.vertices_before,       d.triangles_before,
              w.decoded.vertexCount(), w.decoded.triangleCount()};
  w.achieved_ratio = d.achieved_ratio;
  return w;
}

// Adds p_s (a point inside one of the triangles `part` of `mesh`, all in
// one plane) as a vertex, splitting the triangle that holds it in three with
// the winding kept. Returns 0 when p_s is on an edge or outside (nothing done).
std::size_t splitAt(Mesh& mesh, std::vector<std::uint32_t>& part, const Eigen::Vector3d& p_s) {
  for (const std::uint32_t t : part) {
    const Triangle tri = mesh.triangles[t];
    const Eigen::Vector3d a = mesh.vertices_s[tri[0]].cast<double>(),
                          b = mesh.vertices_s[tri[1]].cast<double>(),
                          c = mesh.vertices_s[tri[2]].cast<double>();
    const Eigen::Vector3d n = (b - a).cross(c - a);
    const double area2 = n.squaredNorm();
    if (!(area2 > 0)) continue;
    const double wa = (c - b).cross(p_s - b).dot(n) / area2,
                 wb = (a - c).cross(p_s - c).dot(n) / area2;
    const double wc = 1.0 - wa - wb;
    if (std::min({wa, wb, wc}) < 1e-4) continue;
    const auto v = static_cast<std::uint32_t>(mesh.vertices_s.size());
    mesh.vertices_s.push_back(p_s.cast<float>());
    // The new vertex's intensity and colour: its corners' by its weights.
    if (mesh.hasIntensity() && mesh.intensity.size() == v) {
      mesh.intensity.push_back(static_cast<float>(
          wa * mesh.intensity[tri[0]] + wb * mesh.intensity[tri[1]] + wc * mesh.intensity[tri[2]]));
    }
    if (mesh.hasColour() && mesh.colour.size() == v) {
      Rgb mixed;
      for (int k = 0; k < 3; ++k) {
        mixed[k] = static_cast<std::uint16_t>(std::lround(wa * mesh.colour[tri[0]][k] +
                                                          wb * mesh.colour[tri[1]][k] +
                                                          wc * mesh.colour[tri[2]][k]));
      }
      mesh.colour.push_back(mixed);
    }
    mesh.triangles[t] = {tri[0], tri[1], v};
    part.push_back(static_cast<std::uint32_t>(mesh.triangles.size()));
    mesh.triangles.push_back({tri[1], tri[2], v});
    part.push_back(static_cast<std::uint32_t>(mesh.triangles.size()));
    mesh.triangles.push_back({tri[2], tri[0], v});
    return 1;
  }
  return 0;
}

// The levels of detail a mesh-only rewrite adds: those of the atlas's
// setting the submap lacks (compact.hpp), each decimated from the new mesh
// before Draco (`base`, whose rewrite `w` holds its encoding and both
// errors) and measured by the triangle inequality: every retained point is
// within w.point_error_m of the decoded new mesh, every point of which is
// within d of the decoded level (boundSurfaceDistance); every point of the
// decoded level is within its proven distance to `base` plus its
// quantization (decodedSurfaceError) of `base`, which is within
// w.surface_error_m of the full-resolution surface. A level those sums do
// not keep within its promise is left out.
Result<std::vector<EncodedLevel>> levelsFromMesh(Atlas& atlas, const SubmapRecord& r,
                                                 const Mesh& base, const Rewrite& w,
                                                 const CompactParams& p) {
  std::vector<EncodedLevel> out;
  if (!w.surface_error_m) return out;
  TA_ASSIGN_OR_RETURN(const std::vector<double> wanted, atlas.levelMaxErrors());
  TA_ASSIGN_OR_RETURN(const auto have, atlas.submapLevels(r.id));
  const double spent = w.measuredErrorM();
  for (const double e : wanted) {
    if (!(e > r.max_error_m)) continue;
    const bool stored = std::any_of(have.begin(), have.end(), [&](const SubmapLevel& l) {
      return l.coarse && l.max_error_m == e;
    });
    if (stored) continue;
    const double q = quantizationBudgetM(p.quantization_share, e);
    const double left = e - q - spent;
    if (!(left > 0)) continue;
    Mesh level;
    meshing::DecimationParams d;
    d.target_ratio = 0.999;
    d.max_error_m = meshing::kLevelDecimationShare * left;
    d.surface_check = true;  // as meshScan's levels: direction (b) is proven next
    if (!meshing::decimate(base, level, d).ok()) continue;
    // Its vertices are among base's: their intensity and colour with them.
    carryVertexAttributes(base, level);
    compactVertices(level);
    if (level.triangles.empty()) continue;
    auto encoding = encodeDraco(level, q);
    if (!encoding.ok()) continue;
    auto decoded = decodeDraco(encoding->bytes, "draco");
    if (!decoded.ok()) continue;
    meshing::SurfaceProofParams proof_params;
    // Only whether the level holds: a triangle found over its bound is not
    // proven further for a tight figure.
    proof_params.tighten_unproven = false;
    proof_params.bound_m = e - encoding->quantization_error_m - *w.surface_error_m;
    if (!(proof_params.bound_m > 0)) continue;
    const meshing::SurfaceProof proof = meshing::proveSurfaceBound(level, base, proof_params);
    const auto to_base = decodedSurfaceError(proof.proven_m, level, *encoding, *decoded);
    const meshing::SurfaceDistanceBound from_base =
        meshing::boundSurfaceDistance(w.decoded, *decoded, 0.02 * e, e - w.point_error_m);
    if (!to_base || !proof.unproven_triangles.empty()) continue;
    EncodedLevel l;
    l.max_error_m = e;
    l.point_error_m = w.point_error_m + from_base.bound_m;
    l.surface_error_m = *w.surface_error_m + *to_base;
    if (!(l.point_error_m <= e) || !(l.surface_error_m <= e)) continue;
    l.vertices = decoded->vertexCount();
    l.triangles = decoded->triangleCount();
    l.encoding = std::move(encoding).value();
    out.push_back(std::move(l));
  }
  return out;
}

// From the stored mesh, with the accumulated error accounted for (compact.hpp).
Result<Rewrite> fromMesh(Atlas& atlas, const SubmapRecord& r, const CompactParams& p) {
  // Direction (b) of the new surface is its proven distance to the stored
  // surface plus the stored surface's own: without that, nothing bounds it.
  if (!r.surface_error_m) {
    return Error::invalid(where(r.id),
                          "one-way only (surface_error_m unknown: stored before the bound both "
                          "ways, or meshed without the surface proof); a mesh-only compaction "
                          "cannot bound its new surface, only a compaction from its raw scan can");
  }
  TA_ASSIGN_OR_RETURN(const Mesh old, atlas.submapMesh(r.id));
  // measured_error_m is the larger direction, so `budget` is what is left
  // of the bound in both; each direction is then held to its own remainder.
  const double budget = r.max_error_m - r.measured_error_m;
  const double point_budget = r.max_error_m - r.point_error_m;
  const double surface_budget = r.max_error_m - *r.surface_error_m;
  if (!(budget >= p.min_budget_m)) {
    return Error::invalid("budget", "only " + mm(budget) + " of the " + mm(r.max_error_m) +
                                        " bound is left unspent (measured " +
                                        mm(r.measured_error_m) + "), under the " +
                                        mm(p.min_budget_m) + " a mesh-only re-decimation needs");
  }
  // Vertices to remove from the stored mesh so the whole is target_ratio of
  // the full-resolution count.
  const double keep = (1.0 - p.target_ratio) * static_cast<double>(r.counts.vertices_full);
  const double ratio =
      1.0 - keep / static_cast<double>(std::max<std::size_t>(1, old.vertexCount()));
  if (!(ratio > 0))
    return Error::invalid("target_ratio", "no gain: the stored mesh is already at the target");
  const double q = quantizationBudgetM(p.quantization_share, budget);
  // Decimation of the stored mesh keeps its vertices within the bound, but
  // the stored surface between them can end farther from the new one (where
  // edges of the two meshes cross over rough ground). So: decimate, prove,
  // and where the proof finds parts of the stored surface too far, add those
  // points to the decimation's input (splitting the stored triangle they lie
  // in, which leaves the surface as it is) and decimate again.
  Mesh input = old;
  std::vector<std::vector<std::uint32_t>> parts(
      old.triangles.size());  // input triangles per stored triangle
  for (std::uint32_t t = 0; t < parts.size(); ++t) parts[t] = {t};
  double best_over = std::numeric_limits<double>::infinity();
  double split_abs_m = 0, split_rounding_m = 0;  // of the points splits added to input
  for (int round = 0; round < 10; ++round) {
    meshing::DecimationParams d;
    d.target_ratio = std::clamp(1.0 - keep / static_cast<double>(input.vertexCount()), 0.0, 0.999);
    d.max_error_m = 0.6 * (budget - q);
    // The collapse loop's check and the proof's repair, as in meshScan, with
    // `input` the reference: direction (b) of the new surface against the
    // stored one is enforced, not only tested. Its bound leaves room for
    // the split points' rounding and the new encoding's quantization (at
    // most q).
    d.surface_check = true;
    Mesh m;
    auto report = meshing::decimate(input, m, d);
    if (!report.ok()) return Error::invalid("decimate", report.error().detail);
    const double proof_bound_m = surface_budget - q - split_rounding_m;
    if (!(proof_bound_m > 0)) {
      return Error::invalid("bound", "the " + mm(surface_budget) +
                                         " left of the bound in direction (b) goes to Draco's " +
                                         mm(q) + " share; nothing is left to decimate with");
    }
    TA_RETURN_IF_ERROR(meshing::enforceSurface(input, m, *report, d, proof_bound_m));
    compactVertices(m);
    // The decimation keeps input's vertices where they were but not their
    // intensity and colour: given back by position.
    carryVertexAttributes(input, m);
    if (m.triangles.empty()) break;
    Rewrite w;
    TA_ASSIGN_OR_RETURN(w.encoding, encodeDraco(m, q));
    TA_ASSIGN_OR_RETURN(w.decoded, decodeDraco(w.encoding.bytes, "draco"));
    std::vector<meshing::SurfaceWitness> far;
    const meshing::SurfaceDistanceBound bound = meshing::boundSurfaceDistance(
        old, w.decoded, 0.05 * budget, std::numeric_limits<double>::infinity(), 1e-4, &far,
        0.3 * budget);
    // Direction (a): every original point was within point_error_m of A,
    // and every point of A is within bound.bound_m of B. Direction (b):
    // every point of B within d of A, and every point of A within
    // surface_error_m of the reference. d: the proof of the decimated mesh
    // against `input` (the proof walks from the reference vertices a
    // decimation keeps: input's, not A's where a split added one), whose
    // surface is A but for the float rounding of split points, plus that
    // rounding, plus the new encoding's quantization (decodedSurfaceError).
    double over = bound.bound_m - point_budget;
    std::size_t added = 0;
    if (over <= 0) {
      const std::optional<double> to_old =
          report->surface_triangles_unproven == 0
              ? decodedSurfaceError(report->surface_error_proven_m + split_rounding_m, m,
                                    w.encoding, w.decoded)
              : std::nullopt;
      over = to_old ? *to_old - surface_budget : std::numeric_limits<double>::infinity();
      w.point_error_m = r.point_error_m + bound.bound_m;
      if (to_old) w.surface_error_m = *r.surface_error_m + *to_old;
    }
    if (over <= 0) {
      TA_ASSIGN_OR_RETURN(w.levels, levelsFromMesh(atlas, r, m, w, p));
      TA_ASSIGN_OR_RETURN(w.statistics, statisticsFromMesh(w.decoded, r));
      w.box = Box3::ofMesh(w.decoded, r.T_WS);
      w.counts = r.counts;
      w.counts.vertices = w.decoded.vertexCount();
      w.counts.triangles = w.decoded.triangleCount();
      w.achieved_ratio = 1.0 - static_cast<double>(w.counts.vertices) /
                                   static_cast<double>(r.counts.vertices_full);
      return w;
    }
    best_over = std::min(best_over, over);
    for (const auto& witness : far) {
      const std::size_t n = splitAt(input, parts[witness.from_triangle], witness.point_s);
      if (n) split_abs_m = std::max(split_abs_m, witness.point_s.cwiseAbs().maxCoeff());
      added += n;
    }
    // A split point is stored as float: each coordinate within half an ulp
    // (2^-24 relative) of the point of A, and so is every point of the
    // triangles around it (convex combinations), sqrt(3) in 3D; 2 ulps for
    // the witness's own rounding.
    split_rounding_m = std::sqrt(3.0) * 0x1.0p-22 * split_abs_m;
    if (added == 0) break;
  }
  return Error::invalid("bound", "the new surface could not be proven within the " + mm(budget) +
                                     " left of the bound (best attempt " + mm(best_over) +
                                     " over)");
}

// Direction (b) of a one-way submap's stored mesh (compact.hpp). The proof
// walks from the reference vertices a decimation keeps, so it needs the mesh
// before Draco: the raw scan meshed again as ingest did (without the proof,
// at the submap's own target, bound and the default share), which is the
// stored mesh exactly when it encodes to the stored bytes on the stored grid
// (Draco is deterministic). Then the proof against its full-resolution mesh
// plus the quantization (decodedSurfaceError). kInvalid means "skip".
Result<double> proveOneWay(Atlas& atlas, const SubmapRecord& r, const CompactParams& p) {
  TA_ASSIGN_OR_RETURN(const Scan scan, atlas.loadScan(r.scan_id));
  TA_ASSIGN_OR_RETURN(const std::string blob, atlas.submapDraco(r.id));
  meshing::MeshingParams one_way = meshingFor(r, p, r.target_ratio);
  one_way.prove_surface = false;
  auto meshed = meshing::meshScan(scan, one_way);
  if (!meshed.ok())
    return Error::invalid(meshed.error().where,
                          "the pipeline refused the raw scan: " + meshed.error().detail);
  // The fewest bits within the stored bound are the stored bits.
  auto encoding = encodeDraco(meshed->mesh, r.quantization_error_m);
  if (!encoding.ok() || encoding->bytes != blob) {
    return Error::invalid(where(r.id),
                          "its raw scan no longer meshes to the stored mesh (other parameters or "
                          "software at ingest); a compaction from the raw scan to a higher target "
                          "proves both directions anew");
  }
  TA_ASSIGN_OR_RETURN(const Mesh decoded, decodeDraco(blob, where(r.id)));
  meshing::SurfaceProofParams params;
  params.bound_m = std::max(0.0, r.max_error_m - encoding->quantization_error_m);
  const meshing::SurfaceProof proof =
      meshing::proveSurfaceBound(meshed->mesh, meshed->full_resolution, params);
  const std::optional<double> surface =
      decodedSurfaceError(proof.proven_m, meshed->mesh, *encoding, decoded);
  if (!surface) return Error::invalid(where(r.id), "the surface proof found no bound");
  return *surface;
}

// kNotFound or kPrecondition unless submap r is still at the version planned.
Status checkPlannedVersion(Database& db, const SubmapRecord& r) {
  TA_ASSIGN_OR_RETURN(Query st, db.prepare("SELECT version FROM submaps WHERE id = ?"));
  st->bind(1, r.id.value);
  TA_ASSIGN_OR_RETURN(const bool row, st->step());
  if (!row) return Error::notFound(where(r.id), "deleted since compaction started");
  if (st->columnInt(0) != r.version)
    return Error::precondition(where(r.id), "changed since compaction started");
  return {};
}

// Records a one-way submap's proven direction (b), if it is still at the
// version planned.
Status commitSurfaceError(Atlas::Impl& impl, const SubmapRecord& r, double surface_error_m) {
  TA_ASSIGN_OR_RETURN(auto lock, impl.writerLock());
  Database& db = *lock.db;
  Transaction tx(db, Transaction::kImmediate);
  TA_RETURN_IF_ERROR(tx.begun());
  TA_RETURN_IF_ERROR(checkPlannedVersion(db, r));
  TA_ASSIGN_OR_RETURN(Query st,
                      db.prepare("UPDATE submaps SET surface_error_m = ?, measured_error_m = ?, "
                                 "version = version + 1, updated_at_ms = ? WHERE id = ?"));
  Binder b(*st);
  b(surface_error_m)(combinedError(r.point_error_m, surface_error_m))(nowMs())(r.id.value);
  TA_RETURN_IF_ERROR(st->run());
  return tx.commit();
}

// Commits a rewrite if the submap is still at the version planned.
Status commitRewrite(Atlas::Impl& impl, const SubmapRecord& r, const Rewrite& w,
                     double target_ratio) {
  TA_ASSIGN_OR_RETURN(auto lock, impl.writerLock());
  Database& db = *lock.db;
  Transaction tx(db, Transaction::kImmediate);
  TA_RETURN_IF_ERROR(tx.begun());
  TA_RETURN_IF_ERROR(checkPlannedVersion(db, r));
  {
    TA_ASSIGN_OR_RETURN(
        Query st, db.prepare("UPDATE submaps SET " + boxAndStatisticsSet() +
                             ", mesh_bytes = ?, position_bits = ?, quantization_error_m = ?, "
                             "input_points = ?, retained_points = ?, vertices_full = ?, "
                             "triangles_full = ?, vertices = ?, triangles = ?, target_ratio = ?, "
                             "achieved_ratio = ?, measured_error_m = ?, point_error_m = ?, "
                             "surface_error_m = ?, version = version + 1, "
                             "updated_at_ms = ?, software = ? WHERE id = ?"));
    Binder b(*st);
    bindBoxAndStatistics(b, w.box, w.statistics);
    b(w.encoding.bytes.size())(w.encoding.position_bits)(w.encoding.quantization_error_m);
    b(w.counts.input_points)(w.counts.retained_points);
    b(w.counts.vertices_full)(w.counts.triangles_full)(w.counts.vertices)(w.counts.triangles);
    b(target_ratio)(w.achieved_ratio)(w.measuredErrorM())(w.point_error_m);
    w.surface_error_m ? b(*w.surface_error_m) : b.null();
    b(nowMs());
    b(std::string_view(softwareVersion() + (w.from_raw ? " (compacted from the raw scan)"
                                                       : " (compacted from the mesh)")));
    b(r.id.value);
    TA_RETURN_IF_ERROR(st->run());
  }
  // The class follows the statistics.
  TA_RETURN_IF_ERROR(classifyStored(impl, db, r.id, w.statistics));
  {
    const Sha256Digest checksum = sha256(w.encoding.bytes);
    TA_ASSIGN_OR_RETURN(Query st,
                        db.prepare("UPDATE submap_meshes SET mesh_draco = ?, mesh_sha256 = ? "
                                   "WHERE submap_id = ?"));
    st->bindBlob(1, w.encoding.bytes);
    st->bindBlob(2,
                 std::string_view(reinterpret_cast<const char*>(checksum.data()), checksum.size()));
    st->bind(3, r.id.value);
    TA_RETURN_IF_ERROR(st->run());
  }
  TA_RETURN_IF_ERROR(w.replace_levels ? writeLevels(db, r.id, w.levels)
                                      : addLevels(db, r.id, w.levels));
  // The heights of the new mesh at the pose planned (checkPlannedVersion:
  // no pose edit since).
  TA_ASSIGN_OR_RETURN(const std::optional<PackedHeights> heights, heightsOrNone(w.decoded, r.T_WS));
  TA_RETURN_IF_ERROR(replaceHeights(db, r.id, heights));
  return tx.commit();
}

Status dropRaw(Atlas::Impl& impl, const ScanId& id) {
  TA_ASSIGN_OR_RETURN(auto lock, impl.writerLock());
  Transaction tx(*lock.db, Transaction::kImmediate);
  TA_RETURN_IF_ERROR(tx.begun());
  TA_ASSIGN_OR_RETURN(
      Query st, lock.db->prepare("DELETE FROM scan_points WHERE scan_row = (SELECT id FROM scans "
                                 "WHERE scan_id = ? AND status = 'done')"));
  st->bindBlob(1, scanIdBlob(id));
  TA_RETURN_IF_ERROR(st->run());
  return tx.commit();
}

Status rebuildIndex(Atlas::Impl& impl) {
  TA_ASSIGN_OR_RETURN(auto lock, impl.writerLock());
  // PostgreSQL's spatial index is GiST over generated columns: REINDEX
  // rebuilds it from them (a transaction of its own).
  if (impl.dialect == Dialect::kPostgres) {
    return lock.db->exec("REINDEX TABLE submaps", "reindex");
  }
  Transaction tx(*lock.db, Transaction::kImmediate);
  TA_RETURN_IF_ERROR(tx.begun());
  TA_RETURN_IF_ERROR(lock.db->exec(
      "DELETE FROM submap_rtree; INSERT INTO submap_rtree SELECT id, min_x_m, max_x_m, "
      "min_y_m, max_y_m, min_z_m, max_z_m FROM submaps;",
      "rtree"));
  return tx.commit();
}

Status vacuum(Atlas::Impl& impl) {
  TA_ASSIGN_OR_RETURN(auto lock, impl.writerLock());
  // PostgreSQL: VACUUM FULL rewrites each table into new files and gives the
  // old ones back (outside a transaction, as VACUUM must run), ANALYZE
  // refreshes the planner's statistics.
  if (impl.dialect == Dialect::kPostgres) {
    TA_RETURN_IF_ERROR(lock.db->exec("VACUUM (FULL, ANALYZE)", "vacuum"));
    return {};
  }
  // VACUUM is one transaction of its own (a kill leaves the old file or the
  // new one); the checkpoint then returns the freed pages to the file system.
  TA_RETURN_IF_ERROR(lock.db->exec("VACUUM", "vacuum"));
  return lock.db->exec("PRAGMA wal_checkpoint(TRUNCATE)", "vacuum");
}

}  // namespace

const char* compactActionName(CompactAction action) {
  switch (action) {
    case CompactAction::kSupersede:
      return "supersede";
    case CompactAction::kRedecimateRaw:
      return "redecimate-raw";
    case CompactAction::kRedecimateMesh:
      return "redecimate-mesh";
    case CompactAction::kProveSurface:
      return "prove-surface";
    case CompactAction::kDropRaw:
      return "drop-raw";
    case CompactAction::kRebuildIndex:
      return "rebuild-index";
    case CompactAction::kVacuum:
      return "vacuum";
  }
  return "?";
}

Status validateCompactParams(const CompactParams& p) {
  if (p.older_than_ms && *p.older_than_ms < 0)
    return Error::invalid("older_than_ms", "must be >= 0");
  if (p.raw_retention_ms && *p.raw_retention_ms < 0)
    return Error::invalid("raw_retention_ms", "must be >= 0");
  if (!(p.target_ratio >= 0 && p.target_ratio < 1))
    return Error::invalid("target_ratio", "must be within [0, 1)");
  TA_RETURN_IF_ERROR(validateQuantizationShare(p.quantization_share));
  if (!(p.min_budget_m > 0 && p.min_budget_m < 1))
    return Error::invalid("min_budget_m", "must be within (0, 1) m");
  if (!(p.supersede_iou > 0 && p.supersede_iou <= 1))
    return Error::invalid("supersede_iou", "must be within (0, 1]");
  if (p.now_ms < 0) return Error::invalid("now_ms", "must be >= 0");
  return {};
}

Result<CompactSummary> compactAtlas(Atlas& atlas, const CompactParams& p,
                                    const CompactProgress& progress) {
  TA_RETURN_IF_ERROR(validateCompactParams(p));
  Atlas::Impl& impl = AtlasAccess::impl(atlas);
  if (!p.dry_run && impl.read_only)
    return Error::unsupported("atlas", "the atlas is open read-only");
  const std::int64_t now = p.now_ms > 0 ? p.now_ms : nowMs();
  CompactSummary summary;
  summary.file_bytes_before = fileBytes(impl.path);
  TA_ASSIGN_OR_RETURN(const Snapshot snap, takeSnapshot(impl));

  // The plan, in the order it is carried out.
  std::vector<CompactItem> plan;
  std::vector<const Candidate*> plan_submap;  // per item, the submap it rewrites or deletes
  // An item for submap c, planned; returned for the caller to fill in more.
  const auto planSubmap = [&](CompactAction action, const Candidate& c) -> CompactItem& {
    CompactItem item;
    item.action = action;
    item.submap = c.record.id;
    item.scan_id = c.record.scan_id;
    item.bytes_before = c.mesh_bytes;
    item.vertices_before = c.record.counts.vertices;
    plan.push_back(item);
    plan_submap.push_back(&c);
    return plan.back();
  };
  const auto gone = p.supersede ? superseded(snap.submaps, p.supersede_iou)
                                : std::map<std::int64_t, std::pair<SubmapId, double>>{};
  for (const auto& c : snap.submaps) {
    const auto it = gone.find(c.record.id.value);
    if (it == gone.end()) continue;
    char detail[160];
    std::snprintf(detail, sizeof detail,
                  "superseded by submap %lld (same rover, captured later, xy box IoU %.2f)",
                  static_cast<long long>(it->second.first.value), it->second.second);
    planSubmap(CompactAction::kSupersede, c).detail = detail;
  }
  std::set<std::int64_t> redecimated;
  if (p.older_than_ms) {
    for (const auto& c : snap.submaps) {
      const SubmapRecord& r = c.record;
      if (gone.count(r.id.value)) continue;
      if (r.created_at_ms > now - *p.older_than_ms) continue;
      if (!(p.target_ratio > r.target_ratio + 1e-9)) continue;
      planSubmap(c.raw_bytes ? CompactAction::kRedecimateRaw : CompactAction::kRedecimateMesh, c);
      redecimated.insert(r.id.value);
    }
  }
  if (p.prove_one_way) {
    for (const auto& c : snap.submaps) {
      const SubmapRecord& r = c.record;
      if (r.surface_error_m || !c.raw_bytes || gone.count(r.id.value) ||
          redecimated.count(r.id.value))
        continue;
      planSubmap(CompactAction::kProveSurface, c);
    }
  }
  if (p.raw_retention_ms) {
    for (const auto& raw : snap.raw_done) {
      if (raw.received_at_ms >= now - *p.raw_retention_ms) continue;
      CompactItem item;
      item.action = CompactAction::kDropRaw;
      item.scan_id = raw.scan_id;
      item.bytes_before = raw.bytes;
      item.detail = "raw scan past retention";
      plan.push_back(item);
      plan_submap.push_back(nullptr);
    }
  }
  if (!snap.index_ok) {
    CompactItem item;
    item.action = CompactAction::kRebuildIndex;
    item.detail = "the spatial index disagrees with the submap boxes";
    plan.push_back(item);
    plan_submap.push_back(nullptr);
  }
  if (p.vacuum) {
    CompactItem item;
    item.action = CompactAction::kVacuum;
    item.bytes_before = summary.file_bytes_before;
    plan.push_back(item);
    plan_submap.push_back(nullptr);
  }

  std::int64_t saved = 0;
  if (progress) progress(0, plan.size(), nullptr);
  for (std::size_t k = 0; k < plan.size(); ++k) {
    CompactItem& item = plan[k];
    const Candidate* c = plan_submap[k];
    switch (item.action) {
      case CompactAction::kSupersede: {
        if (!p.dry_run) {
          auto st = atlas.deleteSubmap(c->record.id, c->record.version);
          if (!st.ok()) {
            if (st.error().code != ErrorCode::kNotFound &&
                st.error().code != ErrorCode::kPrecondition) {
              return std::move(st).takeError();
            }
            item.skipped = true;
            item.detail = st.error().detail;
            item.bytes_after = item.bytes_before;
            break;
          }
        }
        item.bytes_after = 0;
        break;
      }
      case CompactAction::kRedecimateRaw:
      case CompactAction::kRedecimateMesh: {
        auto w = item.action == CompactAction::kRedecimateRaw ? fromRaw(atlas, c->record, p)
                                                              : fromMesh(atlas, c->record, p);
        if (!w.ok()) {
          const ErrorCode code = w.error().code;
          if (code != ErrorCode::kInvalid && code != ErrorCode::kInternal)
            return std::move(w).takeError();
          item.skipped = true;
          item.detail = w.error().message();
          item.bytes_after = item.bytes_before;
          break;
        }
        if (w->counts.vertices >= c->record.counts.vertices) {
          item.skipped = true;
          item.detail = "no gain: " + std::to_string(w->counts.vertices) +
                        " vertices, not fewer than " + std::to_string(c->record.counts.vertices);
          item.bytes_after = item.bytes_before;
          break;
        }
        // A small budget left means a fine Draco grid: fewer vertices can
        // still take more bytes.
        if (static_cast<std::int64_t>(w->encoding.bytes.size()) >= item.bytes_before) {
          item.skipped = true;
          item.detail = "no gain: " + std::to_string(w->counts.vertices) + " vertices but " +
                        std::to_string(w->encoding.bytes.size()) + " bytes, not fewer than " +
                        std::to_string(item.bytes_before);
          item.bytes_after = item.bytes_before;
          break;
        }
        if (!p.dry_run) {
          auto st = commitRewrite(impl, c->record, *w, p.target_ratio);
          if (!st.ok()) {
            if (st.error().code != ErrorCode::kNotFound &&
                st.error().code != ErrorCode::kPrecondition) {
              return std::move(st).takeError();
            }
            item.skipped = true;
            item.detail = st.error().message();
            item.bytes_after = item.bytes_before;
            break;
          }
        }
        item.bytes_after = static_cast<std::int64_t>(w->encoding.bytes.size());
        item.vertices_after = w->counts.vertices;
        item.achieved_ratio = w->achieved_ratio;
        item.measured_error_m = w->measuredErrorM();
        item.point_error_m = w->point_error_m;
        item.surface_error_m = w->surface_error_m;
        char detail[200];
        std::snprintf(detail, sizeof detail,
                      "%zu -> %zu vertices, ratio %.2f %% -> %.2f %%, error %s of %s%s",
                      c->record.counts.vertices, w->counts.vertices, 100 * c->record.achieved_ratio,
                      100 * w->achieved_ratio, mm(w->measuredErrorM()).c_str(),
                      mm(c->record.max_error_m).c_str(), w->from_raw ? "" : " (accumulated bound)");
        item.detail = detail;
        break;
      }
      case CompactAction::kProveSurface: {
        // The mesh stays as it is.
        item.bytes_after = item.bytes_before;
        item.vertices_after = item.vertices_before;
        const SubmapRecord& r = c->record;
        auto proven = proveOneWay(atlas, r, p);
        Status st = proven.ok() ? Status{} : Status(proven.error());
        if (st.ok() && !p.dry_run) st = commitSurfaceError(impl, r, *proven);
        if (!st.ok()) {
          const ErrorCode code = st.error().code;
          if (code != ErrorCode::kInvalid && code != ErrorCode::kNotFound &&
              code != ErrorCode::kPrecondition)
            return std::move(st).takeError();
          item.skipped = true;
          item.detail = st.error().message();
          break;
        }
        item.achieved_ratio = r.achieved_ratio;
        item.point_error_m = r.point_error_m;
        item.surface_error_m = *proven;
        item.measured_error_m = combinedError(r.point_error_m, *proven);
        item.detail = "surface_error_m " + mm(*proven) + " (point_error_m " + mm(r.point_error_m) +
                      ", max_error_m " + mm(r.max_error_m) + "): no longer one-way only";
        break;
      }
      case CompactAction::kDropRaw: {
        if (!p.dry_run) TA_RETURN_IF_ERROR(dropRaw(impl, *item.scan_id));
        item.bytes_after = 0;
        break;
      }
      case CompactAction::kRebuildIndex: {
        if (!p.dry_run) TA_RETURN_IF_ERROR(rebuildIndex(impl));
        summary.index_rebuilt = !p.dry_run;
        break;
      }
      case CompactAction::kVacuum: {
        // Blobs freed by this run plus the free pages already there.
        const std::int64_t reclaim = saved + snap.free_bytes;
        if (!p.dry_run) {
          TA_RETURN_IF_ERROR(vacuum(impl));
          item.bytes_after = fileBytes(impl.path);
        } else {
          item.bytes_after = std::max<std::int64_t>(0, item.bytes_before - reclaim);
        }
        item.detail = "VACUUM and WAL truncation";
        break;
      }
    }
    if (item.action != CompactAction::kVacuum && !item.skipped)
      saved += item.bytes_before - item.bytes_after;
    if (progress) progress(k + 1, plan.size(), &item);
  }
  summary.items = std::move(plan);
  if (p.dry_run) {
    summary.bytes_saved = saved + (p.vacuum ? snap.free_bytes : 0);
    summary.file_bytes_after =
        std::max<std::int64_t>(0, summary.file_bytes_before - summary.bytes_saved);
  } else {
    summary.file_bytes_after = fileBytes(impl.path);
    summary.bytes_saved =
        impl.path == ":memory:" ? saved : summary.file_bytes_before - summary.file_bytes_after;
  }
  return summary;
}

}  // namespace ta::storage
