// `atlas check`: the atlas verified end to end, from one snapshot.
#include <cmath>
#include <optional>

#include "atlas_impl.hpp"
#include "draco_codec.hpp"
#include "hash.hpp"
#include "heights.hpp"
#include "levels.hpp"
#include "raw_points.hpp"
#include "ta/core/bounds.hpp"

namespace ta::storage {
namespace {

// Rows of a one-column query, as text (for the SQLite check pragmas).
Result<std::vector<std::string>> textRows(Database& db, const std::string& sql) {
  TA_ASSIGN_OR_RETURN(Query st, db.prepare(sql));
  return collectRows<std::string>(st, [](Statement& row) { return row.columnText(0); });
}

Result<std::vector<std::int64_t>> idRows(Database& db, const std::string& sql) {
  TA_ASSIGN_OR_RETURN(Query st, db.prepare(sql));
  return collectRows<std::int64_t>(st, [](Statement& row) { return row.columnInt(0); });
}

// A slope histogram is a pair of blobs in the submap row, under the row's
// checksum since schema/0008 (a row stored before it was checksummed as it
// was); what they must add up to catches what was damaged before: a count per
// bin of 90 / bin_deg that sums to the mesh's triangles (when they are known:
// the full-resolution one stays as built through a mesh-only compaction,
// which changes triangles_full), and area fractions in [0, 1] that sum to 1
// (or are all 0, for a mesh of no area). Empty when it holds.
std::string histogramProblem(const meshing::SlopeHistogram& h, std::optional<std::size_t> triangles,
                             const char* name) {
  const std::string n(name);
  if (!(h.bin_deg > 0 && h.bin_deg <= 90)) return n + ": bin width is not in (0, 90] degrees";
  const auto bins = static_cast<std::size_t>(std::llround(90.0 / h.bin_deg));
  if (h.counts.size() != bins || h.area_fraction.size() != bins) {
    return n + ": " + std::to_string(h.counts.size()) + " counts and " +
           std::to_string(h.area_fraction.size()) + " area fractions for " + std::to_string(bins) +
           " bins";
  }
  std::uint64_t counted = 0;
  for (const std::uint32_t c : h.counts) counted += c;
  if (triangles && counted != *triangles) {
    return n + ": counts add up to " + std::to_string(counted) + " triangles, the mesh has " +
           std::to_string(*triangles);
  }
  double sum = 0;
  for (const double f : h.area_fraction) {
    if (!(f >= 0 && f <= 1 + 1e-9)) return n + ": an area fraction is outside [0, 1]";
    sum += f;
  }
  if (sum != 0 && !(std::abs(sum - 1) <= 1e-6)) {
    return n + ": area fractions add up to " + std::to_string(sum) + ", not 1";
  }
  return {};
}

}  // namespace

Result<CheckReport> Atlas::check(const CheckProgress& progress) {
  TA_ASSIGN_OR_RETURN(auto r, impl_->reader());
  Transaction tx(r.db(), Transaction::kDeferred);
  TA_RETURN_IF_ERROR(tx.begun());
  return checkAtlasIn(r.db(), progress);
}

Result<CheckReport> checkAtlasIn(Database& db, const CheckProgress& progress) {
  CheckReport report;
  auto issue = [&](std::string where, std::string detail) {
    report.issues.push_back({std::move(where), std::move(detail)});
  };

  if (db.dialect() == Dialect::kPostgres) {
    // PostgreSQL has no integrity_check (its pages carry their own
    // checksums, read on every access); what can go wrong beside it is an
    // index left invalid (a failed concurrent build), and the spatial index
    // is generated from the box columns, so a footprint that disagrees with
    // its box means the table was written around the schema.
    TA_ASSIGN_OR_RETURN(const auto invalid,
                        textRows(db,
                                 "SELECT c.relname FROM pg_index i JOIN pg_class c ON c.oid = "
                                 "i.indexrelid JOIN pg_namespace n ON n.oid = c.relnamespace "
                                 "WHERE n.nspname = current_schema() AND NOT i.indisvalid "
                                 "ORDER BY c.relname"));
    for (const auto& name : invalid) issue("postgresql", "index " + name + " is invalid");
    TA_ASSIGN_OR_RETURN(
        const auto misplaced,
        idRows(db,
               "SELECT id FROM submaps WHERE footprint_w IS NULL OR NOT footprint_w ~= "
               "ST_MakeEnvelope(min_x_m, min_y_m, max_x_m, max_y_m) ORDER BY id"));
    for (auto id : misplaced)
      issue("submap " + std::to_string(id), "spatial index box does not contain its box");
  } else {
    TA_ASSIGN_OR_RETURN(const auto integrity, textRows(db, "PRAGMA integrity_check"));
    for (const auto& line : integrity) {
      if (line != "ok") issue("sqlite", line);
    }
    TA_ASSIGN_OR_RETURN(const auto rtree, textRows(db, "SELECT rtreecheck('submap_rtree')"));
    for (const auto& line : rtree) {
      if (line != "ok") issue("rtree", line);
    }
    TA_ASSIGN_OR_RETURN(const auto unindexed,
                        idRows(db,
                               "SELECT s.id FROM submaps s WHERE NOT EXISTS "
                               "(SELECT 1 FROM submap_rtree r WHERE r.id = s.id)"));
    for (auto id : unindexed)
      issue("submap " + std::to_string(id), "missing from the spatial index");
    TA_ASSIGN_OR_RETURN(const auto orphans,
                        idRows(db,
                               "SELECT r.id FROM submap_rtree r WHERE NOT EXISTS "
                               "(SELECT 1 FROM submaps s WHERE s.id = r.id)"));
    for (auto id : orphans) issue("rtree", "entry " + std::to_string(id) + " has no submap");
    // The float32 copy must contain the exact box (SQLite rounds outward).
    TA_ASSIGN_OR_RETURN(
        const auto misplaced,
        idRows(db,
               "SELECT s.id FROM submaps s JOIN submap_rtree r ON r.id = s.id WHERE "
               "r.min_x > s.min_x_m OR r.max_x < s.max_x_m OR r.min_y > s.min_y_m OR "
               "r.max_y < s.max_y_m OR r.min_z > s.min_z_m OR r.max_z < s.max_z_m"));
    for (auto id : misplaced)
      issue("submap " + std::to_string(id), "spatial index box does not contain its box");
  }
  TA_ASSIGN_OR_RETURN(const auto meshless,
                      idRows(db,
                             "SELECT s.id FROM submaps s WHERE NOT EXISTS "
                             "(SELECT 1 FROM submap_meshes m WHERE m.submap_id = s.id)"));
  for (auto id : meshless) issue("submap " + std::to_string(id), "has no mesh blob");
  TA_ASSIGN_OR_RETURN(const auto not_done,
                      idRows(db,
                             "SELECT s.id FROM submaps s JOIN scans c ON c.id = s.scan_row "
                             "WHERE c.status <> 'done'"));
  for (auto id : not_done) issue("submap " + std::to_string(id), "its scan is not marked done");

  TA_ASSIGN_OR_RETURN(const auto ids, idRows(db, "SELECT id FROM submaps ORDER BY id"));
  TA_ASSIGN_OR_RETURN(const auto scan_rows,
                      idRows(db, "SELECT scan_row FROM scan_points ORDER BY scan_row"));
  const std::size_t total = ids.size() + scan_rows.size();
  std::size_t done = 0;
  for (const auto raw_id : ids) {
    const SubmapId id{raw_id};
    const std::string where = "submap " + std::to_string(raw_id);
    ++report.submaps_checked;
    if (progress) progress(++done, total);
    auto loaded = loadSubmap(db, id);
    if (!loaded.ok() && loaded.error().code == ErrorCode::kCorrupt) {
      issue(where, loaded.error().detail);
      // Its mesh blob has a checksum of its own: a second finding, not hidden by the first.
      if (auto blob = loadVerifiedBlob(db, id); !blob.ok()) issue(where, blob.error().detail);
      continue;
    }
    TA_ASSIGN_OR_RETURN(const SubmapRecord record, std::move(loaded));
    if (!record.surface_error_m) {
      report.warnings.push_back(
          {where,
           "one-way only: surface_error_m is unknown (direction (b) of the bound was never "
           "proven; compacting it from its raw scan proves it)"});
    }
    // The bounds every write is held to (ta/core/bounds.hpp): a row beyond
    // them was written around storage (by hand, or before the bounds).
    if (Status s = checkStoredPose(record.T_WS, "pose"); !s.ok()) {
      issue(where, "out of bounds: " + s.error().message());
    }
    if (Status s = checkSubmapBox(record.box_w.min_m, record.box_w.max_m, "bbox"); !s.ok()) {
      issue(where, "out of bounds: " + s.error().message());
    }
    for (const std::string& problem :
         {histogramProblem(record.statistics.slope_histogram, record.counts.triangles,
                           "slope histogram"),
          histogramProblem(record.statistics.slope_histogram_full, std::nullopt,
                           "full-resolution slope histogram")}) {
      if (!problem.empty()) issue(where, problem);
    }
    // Its levels of detail (schema/0010), each as the mesh is checked:
    // checksum, decode and counts; and finer than the mesh they stand for
    // (a level at or under the submap's own bound would be served in its place).
    if (auto levels = readCoarseLevels(db, id); !levels.ok()) {
      issue(where, "levels: " + levels.error().message());
    } else {
      for (const SubmapLevel& level : *levels) {
        const std::string at = levelWhere(id, level.max_error_m);
        if (!(level.max_error_m > record.max_error_m))
          issue(at, "is not coarser than the submap's own bound");
        auto level_blob = loadLevelBlob(db, id, level.max_error_m);
        if (!level_blob.ok()) {
          issue(at, level_blob.error().detail);
          continue;
        }
        auto level_mesh = decodeDraco(*level_blob, at);
        if (!level_mesh.ok()) {
          issue(at, level_mesh.error().detail);
        } else if (level_mesh->vertexCount() != level.vertices ||
                   level_mesh->triangleCount() != level.triangles) {
          issue(at, "mesh has " + std::to_string(level_mesh->vertexCount()) + " vertices and " +
                        std::to_string(level_mesh->triangleCount()) + " triangles, the row says " +
                        std::to_string(level.vertices) + " and " + std::to_string(level.triangles));
        }
      }
    }
    auto blob = loadVerifiedBlob(db, id);
    if (!blob.ok()) {
      issue(where, blob.error().detail);
      continue;
    }
    auto mesh = decodeDraco(*blob, where);
    if (!mesh.ok()) {
      issue(where, mesh.error().detail);
      continue;
    }
    if (mesh->vertexCount() != record.counts.vertices ||
        mesh->triangleCount() != record.counts.triangles) {
      issue(where, "mesh has " + std::to_string(mesh->vertexCount()) + " vertices and " +
                       std::to_string(mesh->triangleCount()) + " triangles, the row says " +
                       std::to_string(record.counts.vertices) + " and " +
                       std::to_string(record.counts.triangles));
    }
    const Box3 box = Box3::ofMesh(*mesh, record.T_WS);
    const double off = std::max((box.min_m - record.box_w.min_m).cwiseAbs().maxCoeff(),
                                (box.max_m - record.box_w.max_m).cwiseAbs().maxCoeff());
    if (!(off <= 1e-6)) issue(where, "stored box does not match its mesh at its pose");
    // Its height grid (schema/0012): checksum and unpacking, then the grid
    // its mesh makes at its pose, bit for bit. None is a warning: the next
    // open for writing fills it.
    auto heights = readHeights(db, id);
    if (!heights.ok()) {
      issue(where, heights.error().detail);
    } else if (!*heights) {
      report.warnings.push_back({where,
                                 "has no stored height grid (the next open for writing "
                                 "makes it)"});
    } else if (auto made = traverse::rasterizeHeights(*mesh, record.T_WS);
               made.ok() && !sameHeights((*heights)->grid, *made)) {
      issue(where, "stored height grid is not its mesh's at its pose");
    }
  }
  {
    TA_ASSIGN_OR_RETURN(Query st,
                        db.prepare("SELECT id, tx_m, ty_m, tz_m, qw, qx, qy, qz, covariance, "
                                   "covariance_sha256 IS NOT NULL AND covariance_sha256 = "
                                   "ta_sha256_fields(covariance) FROM graph_edges ORDER BY id"));
    for (;;) {
      TA_ASSIGN_OR_RETURN(const bool row, st->step());
      if (!row) break;
      if (st->columnInt(9) != 1) {
        issue("edge " + std::to_string(st->columnInt(0)), "covariance fails its checksum");
        continue;
      }
      Pose T_from_to;
      T_from_to.translation_m = {st->columnDouble(1), st->columnDouble(2), st->columnDouble(3)};
      T_from_to.rotation = Eigen::Quaterniond(st->columnDouble(4), st->columnDouble(5),
                                              st->columnDouble(6), st->columnDouble(7));
      if (!st->columnIsNull(8)) {
        const auto v = unpackF64(st->columnBlob(8));
        if (v.size() == 36) {
          T_from_to.covariance =
              Eigen::Map<const Eigen::Matrix<double, 6, 6, Eigen::RowMajor>>(v.data());
        }
      }
      if (Status s = checkStoredPose(T_from_to, "T_from_to", PoseKind::kRelative); !s.ok()) {
        issue("edge " + std::to_string(st->columnInt(0)), "out of bounds: " + s.error().message());
      }
    }
  }
  {
    TA_ASSIGN_OR_RETURN(
        const auto damaged_models,
        idRows(db,
               "SELECT version FROM class_models WHERE params_sha256 IS NULL OR params_sha256 <> "
               "ta_sha256(params) ORDER BY version"));
    for (auto v : damaged_models)
      issue("model " + std::to_string(v), "parameters fail their checksum");
  }
  {
    // The DEM: every tile against its checksum, then (all sound) the grid
    // they make together.
    std::vector<DemTile> tiles;
    const Status walked = forEachDemTile(db, [&](DemTile tile, Status verified) -> Status {
      ++report.dem_tiles_checked;
      if (!verified.ok()) {
        issue(verified.error().where, verified.error().detail);
      } else {
        tiles.push_back(std::move(tile));
      }
      return {};
    });
    TA_RETURN_IF_ERROR(walked);
    TA_ASSIGN_OR_RETURN(Query st, db.prepare("SELECT x0_m, y0_m, cell_m, ncols, nrows FROM dem"));
    TA_ASSIGN_OR_RETURN(const bool has_dem, st->step());
    if (has_dem && tiles.size() == report.dem_tiles_checked) {
      DemGrid header;
      header.x0_m = st->columnDouble(0);
      header.y0_m = st->columnDouble(1);
      header.cell_m = st->columnDouble(2);
      header.ncols = static_cast<std::size_t>(st->columnInt(3));
      header.nrows = static_cast<std::size_t>(st->columnInt(4));
      if (auto grid = assembleDem(std::move(header), tiles); !grid.ok()) {
        issue(grid.error().where, grid.error().detail);
      }
    } else if (!has_dem && report.dem_tiles_checked > 0) {
      issue("dem", std::to_string(report.dem_tiles_checked) + " tiles but no DEM header row");
    }
  }
  for (const auto row_id : scan_rows) {
    ++report.scans_checked;
    if (progress) progress(++done, total);
    TA_ASSIGN_OR_RETURN(
        Query st,
        db.prepare("SELECT s.scan_id, s.sidecar, p.points, s.payload_sha256, s.point_count "
                   "FROM scans s JOIN scan_points p ON p.scan_row = s.id WHERE s.id = ?"));
    st->bind(1, row_id);
    TA_ASSIGN_OR_RETURN(const bool row, st->step());
    if (!row) continue;
    const std::string where = "scan " + scanIdFromBlob(st->columnBlob(0)).str();
    const std::string sidecar = st->columnText(1);
    auto packed = decompressPoints(st->columnBlob(2), std::size_t{1} << 30, where);
    if (!packed.ok()) {
      issue(where, packed.error().detail);
      continue;
    }
    const Sha256Digest digest = payloadDigestOf(sidecar, *packed);
    if (st->columnBlob(3) !=
        std::string_view(reinterpret_cast<const char*>(digest.data()), digest.size())) {
      issue(where, "raw scan does not match its payload hash");
      continue;
    }
    auto cloud = unpackPoints(*packed, where);
    if (!cloud.ok()) {
      issue(where, cloud.error().detail);
    } else if (cloud->size() != static_cast<std::size_t>(st->columnInt(4))) {
      issue(where, "point count does not match its points");
    }
  }
  return report;
}

}  // namespace ta::storage
