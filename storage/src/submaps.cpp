// Submaps and their spatial index (schema/0003_submaps.sql).
#include <algorithm>
#include <cassert>
#include <cmath>
#include <cstring>
#include <optional>

#include "atlas_impl.hpp"
#include "draco_codec.hpp"
#include "hash.hpp"
#include "heights.hpp"
#include "levels.hpp"
#include "submap_columns.hpp"
#include "ta/core/bounds.hpp"
#include "ta/storage/quantization_share.hpp"

namespace ta::storage {

const std::string& submapColumns() {
  static const std::string columns =
      "s.id, s.scan_id, s.rover_id, s.captured_at_ms, s.tx_m, s.ty_m, s.tz_m, s.qw, s.qx, s.qy, "
      "s.qz, s.pose_covariance, s.sensor_model, s.mast_height_m, s.hfov_deg, s.vfov_deg, "
      "s.max_range_m, " +
      boxAndStatisticsColumns("s.") +
      ", s.mesh_bytes, s.position_bits, s.quantization_error_m, s.input_points, s.retained_points, "
      "s.vertices_full, s.triangles_full, s.vertices, s.triangles, s.target_ratio, s.max_error_m, "
      "s.achieved_ratio, s.measured_error_m, s.point_error_m, s.surface_error_m, s.class, "
      "s.p_flat, s.p_hill, s.p_obstacles, "
      "s.class_model_version, s.version, s.created_at_ms, s.updated_at_ms, s.software, "
      // 1 when the small blobs match their checksum (schema/0008), computed
      // by SQLite over the bytes it holds.
      "s.blobs_sha256 IS NOT NULL AND s.blobs_sha256 = ta_sha256_fields(s.pose_covariance, "
      "s.slope_counts, s.slope_area_fraction, s.slope_counts_full, s.slope_area_fraction_full)";
  return columns;
}

// ---- Packing -------------------------------------------------------------------

std::string packU32(const std::vector<std::uint32_t>& v) {
  std::string out(v.size() * 4, '\0');
  if (!v.empty()) std::memcpy(out.data(), v.data(), out.size());
  return out;
}

std::string packF64(const double* v, std::size_t n) {
  std::string out(n * 8, '\0');
  if (n) std::memcpy(out.data(), v, out.size());
  return out;
}

std::vector<std::uint32_t> unpackU32(std::string_view bytes) {
  std::vector<std::uint32_t> v(bytes.size() / 4);
  if (!v.empty()) std::memcpy(v.data(), bytes.data(), v.size() * 4);
  return v;
}

std::vector<double> unpackF64(std::string_view bytes) {
  std::vector<double> v(bytes.size() / 8);
  if (!v.empty()) std::memcpy(v.data(), bytes.data(), v.size() * 8);
  return v;
}

namespace {

std::string submapWhere(SubmapId id) {
  return "submap " + std::to_string(id.value);
}

// "?, ?, ..., ?": n parameters.
std::string placeholders(int n) {
  std::string out;
  for (int i = 0; i < n; ++i) out += i ? ", ?" : "?";
  return out;
}

void bindPose(Binder& b, const Pose& p) {
  b(p.translation_m.x())(p.translation_m.y())(p.translation_m.z());
  b(p.rotation.w())(p.rotation.x())(p.rotation.y())(p.rotation.z());
  if (p.covariance) {
    // Row-major on disk; Eigen is column-major, and the matrix is symmetric
    // anyway, but say what is meant.
    const Eigen::Matrix<double, 6, 6, Eigen::RowMajor> rm = *p.covariance;
    b.blob(packF64(rm.data(), 36));
  } else {
    b.null();
  }
}

Pose poseFromRow(Statement& st, int first) {
  Pose p;
  p.translation_m = {st.columnDouble(first), st.columnDouble(first + 1),
                     st.columnDouble(first + 2)};
  p.rotation = Eigen::Quaterniond(st.columnDouble(first + 3), st.columnDouble(first + 4),
                                  st.columnDouble(first + 5), st.columnDouble(first + 6));
  if (!st.columnIsNull(first + 7)) {
    const auto v = unpackF64(st.columnBlob(first + 7));
    if (v.size() == 36)
      p.covariance = Eigen::Map<const Eigen::Matrix<double, 6, 6, Eigen::RowMajor>>(v.data());
  }
  return p;
}

// Equal to the bit, covariance included: what bindPose would write again.
bool samePose(const Pose& a, const Pose& b) {
  return a.translation_m == b.translation_m && a.rotation.coeffs() == b.rotation.coeffs() &&
         a.covariance.has_value() == b.covariance.has_value() &&
         (!a.covariance || *a.covariance == *b.covariance);
}

Status checkVersion(Database& db, SubmapId id, std::optional<std::int64_t> if_version) {
  TA_ASSIGN_OR_RETURN(Query st, db.prepare("SELECT version FROM submaps WHERE id = ?"));
  st->bind(1, id.value);
  TA_ASSIGN_OR_RETURN(const bool row, st->step());
  if (!row) return Error::notFound("submap_id", "no submap " + std::to_string(id.value));
  if (if_version && st->columnInt(0) != *if_version) {
    return Error::precondition("version", submapWhere(id) + " is at version " +
                                              std::to_string(st->columnInt(0)) + ", not " +
                                              std::to_string(*if_version));
  }
  return {};
}

}  // namespace

// ---- Rows ----------------------------------------------------------------------

Result<SubmapRecord> submapFromRow(Statement& st) {
  SubmapRecord r;
  r.id = SubmapId{st.columnInt(0)};
  if (st.columnInt(kSubmapColumnCount - 1) != 1) {
    return Error::corrupt(submapWhere(r.id),
                          "pose covariance or slope histograms fail their checksum");
  }
  r.scan_id = scanIdFromBlob(st.columnBlob(1));
  r.rover_id = st.columnText(2);
  r.captured_at_ms = st.columnInt(3);
  r.T_WS = poseFromRow(st, 4);
  r.sensor.model = st.columnText(12);
  r.sensor.mast_height_m = st.columnDouble(13);
  r.sensor.hfov_deg = st.columnDouble(14);
  r.sensor.vfov_deg = st.columnDouble(15);
  r.sensor.max_range_m = st.columnDouble(16);
  readBoxAndStatistics(st, 17, r.box_w, r.statistics);
  int c = 17 + kBoxAndStatisticsColumnCount;
  r.mesh_bytes = static_cast<std::size_t>(st.columnInt(c++));
  r.position_bits = static_cast<int>(st.columnInt(c++));
  r.quantization_error_m = st.columnDouble(c++);
  auto count = [&] { return static_cast<std::size_t>(st.columnInt(c++)); };
  r.counts.input_points = count();
  r.counts.retained_points = count();
  r.counts.vertices_full = count();
  r.counts.triangles_full = count();
  r.counts.vertices = count();
  r.counts.triangles = count();
  r.target_ratio = st.columnDouble(c++);
  r.max_error_m = st.columnDouble(c++);
  r.achieved_ratio = st.columnDouble(c++);
  r.measured_error_m = st.columnDouble(c++);
  r.point_error_m = st.columnDouble(c++);
  if (!st.columnIsNull(c)) r.surface_error_m = st.columnDouble(c);
  ++c;
  if (!st.columnIsNull(c)) {
    auto k = parseTerrainClass(st.columnText(c), "class");
    if (k.ok()) {
      SubmapClass sc;
      sc.terrain_class = *k;
      sc.probability = {st.columnDouble(c + 1), st.columnDouble(c + 2), st.columnDouble(c + 3)};
      sc.model_version = static_cast<int>(st.columnInt(c + 4));
      r.classification = sc;
    }
  }
  c += 5;
  r.version = st.columnInt(c++);
  r.created_at_ms = st.columnInt(c++);
  r.updated_at_ms = st.columnInt(c++);
  r.software = st.columnText(c++);
  ++c;  // the checksum's verdict, read first
  assert(c == kSubmapColumnCount);
  return r;
}

Result<SubmapRecord> loadSubmap(Database& db, SubmapId id) {
  TA_ASSIGN_OR_RETURN(Query st,
                      db.prepare("SELECT " + submapColumns() + " FROM submaps s WHERE s.id = ?"));
  st->bind(1, id.value);
  TA_ASSIGN_OR_RETURN(const bool row, st->step());
  if (!row) return Error::notFound("submap_id", "no submap " + std::to_string(id.value));
  return submapFromRow(*st);
}

Result<std::string> loadVerifiedBlob(Database& db, SubmapId id) {
  TA_ASSIGN_OR_RETURN(
      Query st,
      db.prepare("SELECT mesh_draco, mesh_sha256 FROM submap_meshes WHERE submap_id = ?"));
  st->bind(1, id.value);
  TA_ASSIGN_OR_RETURN(const bool row, st->step());
  if (!row)
    return Error::notFound("submap_id",
                           "no submap " + std::to_string(id.value) + " (or no mesh for it)");
  std::string blob(st->columnBlob(0));
  if (st->columnBlob(1) != digestView(sha256(blob))) {
    return Error::corrupt(submapWhere(id), "mesh blob fails its checksum");
  }
  return blob;
}

// ---- Box3 ----------------------------------------------------------------------

Box3 Box3::of2d(double min_x, double min_y, double max_x, double max_y) {
  Box3 b;
  const double inf = std::numeric_limits<double>::infinity();
  b.min_m = {min_x, min_y, -inf};
  b.max_m = {max_x, max_y, inf};
  return b;
}

bool Box3::intersects(const Box3& o) const {
  return (min_m.array() <= o.max_m.array()).all() && (o.min_m.array() <= max_m.array()).all();
}

void Box3::extend(const Eigen::Vector3d& p) {
  min_m = min_m.cwiseMin(p);
  max_m = max_m.cwiseMax(p);
}

Box3 Box3::ofMesh(const Mesh& mesh_s, const Pose& T_WS) {
  Box3 box;
  for (const auto& v : mesh_s.vertices_s) box.extend(T_WS.apply(v.cast<double>()));
  return box;
}

// ---- Store ---------------------------------------------------------------------

Result<SubmapRecord> Atlas::storeSubmap(const SubmapSource& source,
                                        const meshing::MeshedScan& meshed) {
  TA_RETURN_IF_ERROR(validatePose(source.meta.T_WS, "pose"));
  TA_RETURN_IF_ERROR(meshing::validateDecimationParams(source.decimation, "decimation"));
  if (meshed.mesh.triangles.empty())
    return Error::invalid("mesh", "the submap mesh has no triangles");
  TA_RETURN_IF_ERROR(validateReservedError(source.decimation.reserved_error_m,
                                           source.decimation.max_error_m,
                                           "decimation.reserved_error_m"));
  // Encode, decode and measure outside the write lock: the bound is checked
  // on exactly what a reader will get back.
  TA_ASSIGN_OR_RETURN(
      const VerifiedEncoding verified,
      encodeVerified(meshed.mesh, source.decimation.reserved_error_m,
                     meshed.full_resolution.vertices_s, source.decimation.max_error_m));
  const DracoEncoding& encoding = verified.encoding;
  const Mesh& decoded = verified.decoded;
  const double point_error = verified.measured_error_m;
  const std::optional<double> surface_error =
      decodedSurfaceError(meshed.report.decimation.surface_error_proven_m, meshed.mesh,
                          verified.encoding, verified.decoded);
  const Box3 box = Box3::ofMesh(decoded, source.meta.T_WS);
  TA_ASSIGN_OR_RETURN(const meshing::ScanStatistics statistics,
                      statisticsAtPose(decoded, source.meta.T_WS, source.meta.sensor,
                                       meshed.statistics.slope_histogram.bin_deg,
                                       meshed.statistics.effective_range_m,
                                       meshed.statistics.slope_histogram_full));
  // The R*Tree row must stay finite and within the site, whatever a caller
  // hands in (a tool's mesh is not cropped by the pipeline).
  TA_RETURN_IF_ERROR(checkSubmapBox(box.min_m, box.max_m, "bbox"));
  const Sha256Digest checksum = sha256(encoding.bytes);
  TA_ASSIGN_OR_RETURN(const std::optional<PackedHeights> heights,
                      heightsOrNone(decoded, source.meta.T_WS));
  // The levels with the mesh's quantization share of each one's promise.
  const std::vector<EncodedLevel> levels = encodeLevels(
      meshed.levels, source.decimation.reserved_error_m / source.decimation.max_error_m);
  const ScanMeta& meta = source.meta;
  const auto& report = meshed.report.decimation;

  TA_ASSIGN_OR_RETURN(auto w, impl_->writerLock());
  Transaction tx(*w.db, Transaction::kImmediate);
  TA_RETURN_IF_ERROR(tx.begun());
  std::int64_t scan_row = 0;
  {
    TA_ASSIGN_OR_RETURN(Query st, w.db->prepare("SELECT id, status, claim_token IS NOT NULL AND "
                                                "claim_token = ? FROM scans WHERE scan_id = ?"));
    st->bindBlob(1, source.claim ? std::string_view(
                                       reinterpret_cast<const char*>(source.claim->bytes.data()),
                                       source.claim->bytes.size())
                                 : std::string_view());
    st->bindBlob(2, scanIdBlob(meta.scan_id));
    TA_ASSIGN_OR_RETURN(const bool row, st->step());
    if (!row)
      return Error::notFound("scan_id", "scan " + meta.scan_id.str() + " is not in the queue");
    const std::string status = st->columnText(1);
    // A claimed scan is stored by the claim that holds it, once: a worker
    // whose lease ended and whose scan another claim took changes nothing.
    if (source.claim && (status != "processing" || st->columnInt(2) == 0)) {
      return Error::conflict("lease", "the claim of scan " + meta.scan_id.str() +
                                          " no longer holds (its lease ended and another claim "
                                          "took it, or it was given back or failed): not stored");
    }
    if (status == "done") {
      return Error::conflict("scan_id", "scan " + meta.scan_id.str() + " already has its submap");
    }
    scan_row = st->columnInt(0);
  }
  // A remesh replaces the submap the scan still has (remeshScan): the old
  // row goes in this transaction (with its index row, blob and graph edges)
  // and the new one takes its id at the next version, so that an ETag of
  // the old mesh never matches the new one.
  std::optional<std::int64_t> replaced_id;
  std::int64_t version = 1;
  {
    TA_ASSIGN_OR_RETURN(Query st,
                        w.db->prepare("SELECT id, version FROM submaps WHERE scan_row = ?"));
    st->bind(1, scan_row);
    TA_ASSIGN_OR_RETURN(const bool row, st->step());
    if (row) {
      replaced_id = st->columnInt(0);
      version = st->columnInt(1) + 1;
    }
  }
  if (replaced_id) {
    TA_ASSIGN_OR_RETURN(Query st, w.db->prepare("DELETE FROM submaps WHERE id = ?"));
    st->bind(1, *replaced_id);
    TA_RETURN_IF_ERROR(st->run());
  }
  const std::int64_t now = nowMs();
  SubmapId id{0};
  {
    // A new row takes the next id (leaving the column out is the form both
    // backends number; PostgreSQL's identity refuses an explicit NULL), a
    // replacing one the id it replaces.
    TA_ASSIGN_OR_RETURN(
        Query st,
        w.db->prepare(
            std::string("INSERT INTO submaps (") + (replaced_id ? "id, " : "") +
            "scan_row, scan_id, rover_id, captured_at_ms, tx_m, ty_m, "
            "tz_m, "
            "qw, qx, qy, qz, pose_covariance, sensor_model, mast_height_m, hfov_deg, vfov_deg, "
            "max_range_m, " +
            boxAndStatisticsColumns() +
            ", mesh_bytes, position_bits, quantization_error_m, input_points, retained_points, "
            "vertices_full, triangles_full, vertices, triangles, target_ratio, max_error_m, "
            "achieved_ratio, measured_error_m, point_error_m, surface_error_m, version, "
            "created_at_ms, updated_at_ms, software) VALUES (" +
            placeholders(17 + (replaced_id ? 1 : 0) + kBoxAndStatisticsColumnCount + 15) +
            ", ?, ?, ?, ?) RETURNING id"));
    Binder b(*st);
    if (replaced_id) b(*replaced_id);
    b(scan_row).blob(scanIdBlob(meta.scan_id))(std::string_view(meta.rover_id))(
        meta.captured_at_ms);
    bindPose(b, meta.T_WS);
    b(std::string_view(meta.sensor.model))(meta.sensor.mast_height_m)(meta.sensor.hfov_deg);
    b(meta.sensor.vfov_deg)(meta.sensor.max_range_m);
    bindBoxAndStatistics(b, box, statistics);
    b(encoding.bytes.size())(encoding.position_bits)(encoding.quantization_error_m);
    b(source.input_points)(meshed.full_resolution.vertexCount())(report.vertices_before)(
        report.triangles_before);
    b(decoded.vertexCount())(decoded.triangleCount());
    b(source.decimation.target_ratio)(source.decimation.max_error_m)(report.achieved_ratio);
    b(combinedError(point_error, surface_error))(point_error);
    surface_error ? b(*surface_error) : b.null();
    b(version)(now)(now)(std::string_view(source.software));
    TA_ASSIGN_OR_RETURN(id.value, insertedId(st));
  }
  if (source.classify) TA_RETURN_IF_ERROR(classifyStored(*impl_, *w.db, id, statistics));
  {
    TA_ASSIGN_OR_RETURN(
        Query st,
        w.db->prepare(
            "INSERT INTO submap_meshes (submap_id, mesh_draco, mesh_sha256) VALUES (?, ?, ?)"));
    st->bind(1, id.value).bindBlob(2, encoding.bytes).bindBlob(3, digestView(checksum));
    TA_RETURN_IF_ERROR(st->run());
  }
  TA_RETURN_IF_ERROR(writeLevels(*w.db, id, levels));
  if (heights) TA_RETURN_IF_ERROR(writeHeights(*w.db, id, *heights));
  {
    TA_ASSIGN_OR_RETURN(
        Query st,
        w.db->prepare("UPDATE scans SET status = 'done', error = NULL, updated_at_ms = ?, "
                      "claim_token = NULL, lease_expires_at_ms = NULL WHERE id = ?"));
    st->bind(1, now).bind(2, scan_row);
    TA_RETURN_IF_ERROR(st->run());
  }
  TA_ASSIGN_OR_RETURN(SubmapRecord record, loadSubmap(*w.db, id));
  TA_RETURN_IF_ERROR(tx.commit());
  return record;
}

// ---- Read ----------------------------------------------------------------------

Result<SubmapRecord> Atlas::submap(SubmapId id) {
  TA_ASSIGN_OR_RETURN(auto r, impl_->reader());
  return loadSubmap(r.db(), id);
}

Result<std::optional<SubmapId>> Atlas::submapOfScan(const ScanId& id) {
  TA_ASSIGN_OR_RETURN(auto r, impl_->reader());
  TA_ASSIGN_OR_RETURN(Query st, r.db().prepare("SELECT id FROM submaps WHERE scan_id = ?"));
  st->bindBlob(1, scanIdBlob(id));
  TA_ASSIGN_OR_RETURN(const bool row, st->step());
  if (!row) return std::optional<SubmapId>();
  return std::optional<SubmapId>(SubmapId{st->columnInt(0)});
}

Result<std::string> Atlas::submapDraco(SubmapId id) {
  TA_ASSIGN_OR_RETURN(auto r, impl_->reader());
  return loadVerifiedBlob(r.db(), id);
}

Result<Mesh> Atlas::submapMesh(SubmapId id) {
  TA_ASSIGN_OR_RETURN(const std::string blob, submapDraco(id));
  return decodeDraco(blob, submapWhere(id));
}

Result<std::vector<SubmapVersion>> Atlas::submapVersions() {
  TA_ASSIGN_OR_RETURN(auto r, impl_->reader());
  TA_ASSIGN_OR_RETURN(Query st,
                      r.db().prepare("SELECT id, version, created_at_ms, min_x_m, min_y_m, min_z_m,"
                                     " max_x_m, max_y_m, max_z_m FROM submaps ORDER BY id"));
  std::vector<SubmapVersion> out;
  while (true) {
    TA_ASSIGN_OR_RETURN(const bool row, st->step());
    if (!row) break;
    SubmapVersion v;
    v.id = SubmapId{st->columnInt(0)};
    v.version = st->columnInt(1);
    v.created_at_ms = st->columnInt(2);
    v.box_w.min_m = {st->columnDouble(3), st->columnDouble(4), st->columnDouble(5)};
    v.box_w.max_m = {st->columnDouble(6), st->columnDouble(7), st->columnDouble(8)};
    out.push_back(v);
  }
  return out;
}

namespace {

// kInvalid naming the limit or the box a region query may not have.
Status checkRegionQuery(const RegionQuery& q) {
  if (q.limit < 1 || q.limit > kMaxRegionLimit) {
    return Error::invalid("limit", "must be within 1.." + std::to_string(kMaxRegionLimit));
  }
  if (q.box) {
    const Box3& b = *q.box;
    if (std::isnan(b.min_m.sum()) || std::isnan(b.max_m.sum()) || !b.min_m.head<2>().allFinite() ||
        !b.max_m.head<2>().allFinite()) {
      return Error::invalid("bbox", "has a non-finite x or y bound");
    }
    if (b.empty()) return Error::invalid("bbox", "min is greater than max");
  }
  return {};
}

// The statement of a region query selecting `columns` (of "s.", the
// submaps table), its parameters bound.
Result<Query> regionStatement(Database& db, const RegionQuery& q, const std::string& columns) {
  TA_RETURN_IF_ERROR(checkRegionQuery(q));
  const bool has_box = q.box.has_value();
  const auto z_range = has_box ? regionZRange(*q.box) : std::nullopt;
  const bool has_z = z_range.has_value();
  // The R*Tree narrows by its float32 boxes (rounded outward), the exact
  // double columns decide. CROSS JOIN keeps the R*Tree the outer loop.
  std::string sql = "SELECT " + columns;
  if (has_box && db.dialect() == Dialect::kPostgres) {
    // PostgreSQL: the GiST index over the footprint (and over the 3D box
    // with &&&) narrows, the same exact columns decide.
    sql +=
        " FROM submaps s WHERE s.id > ?1"
        " AND s.footprint_w && ST_MakeEnvelope(?2, ?4, ?3, ?5)"
        " AND s.max_x_m >= ?2 AND s.min_x_m <= ?3 AND s.max_y_m >= ?4 AND s.min_y_m <= ?5";
    if (has_z)
      sql +=
          " AND s.box_w &&& ST_MakeLine(ST_MakePoint(?2, ?4, ?6), ST_MakePoint(?3, ?5, ?7))"
          " AND s.max_z_m >= ?6 AND s.min_z_m <= ?7";
  } else if (has_box) {
    sql +=
        " FROM submap_rtree r CROSS JOIN submaps s ON s.id = r.id WHERE r.id > ?1"
        " AND r.max_x >= ?2 AND r.min_x <= ?3 AND r.max_y >= ?4 AND r.min_y <= ?5"
        " AND s.max_x_m >= ?2 AND s.min_x_m <= ?3 AND s.max_y_m >= ?4 AND s.min_y_m <= ?5";
    if (has_z)
      sql += " AND r.max_z >= ?6 AND r.min_z <= ?7 AND s.max_z_m >= ?6 AND s.min_z_m <= ?7";
  } else {
    sql += " FROM submaps s WHERE s.id > ?1";
  }
  sql +=
      // A filter left out is a NULL parameter. The casts give PostgreSQL
      // each parameter's type where it first meets it; SQLite evaluates the
      // constant test once, not per row, when it comes first.
      " AND (CAST(?8 AS TEXT) IS NULL OR s.class = ?8)"
      " AND (CAST(?9 AS TEXT) IS NULL OR s.rover_id = ?9)"
      " AND (CAST(?10 AS BIGINT) IS NULL OR s.captured_at_ms >= ?10)"
      " AND (CAST(?11 AS BIGINT) IS NULL OR s.captured_at_ms < ?11)"
      " ORDER BY s.id LIMIT ?12";

  TA_ASSIGN_OR_RETURN(Query st, db.prepare(sql));
  st->bind(1, q.after ? q.after->value : std::int64_t{0});
  if (has_box) {
    st->bind(2, q.box->min_m.x())
        .bind(3, q.box->max_m.x())
        .bind(4, q.box->min_m.y())
        .bind(5, q.box->max_m.y());
    if (has_z) st->bind(6, z_range->first).bind(7, z_range->second);
  }
  st->bindOptional(8, q.terrain_class
                          ? std::optional<std::string_view>(terrainClassName(*q.terrain_class))
                          : std::nullopt);
  st->bindOptional(9, q.rover_id)
      .bindOptional(10, q.captured_from_ms)
      .bindOptional(11, q.captured_to_ms);
  st->bind(12, static_cast<std::int64_t>(q.limit + 1));
  return st;
}

}  // namespace

Result<SubmapPage> Atlas::querySubmaps(const RegionQuery& q) {
  TA_ASSIGN_OR_RETURN(auto r, impl_->reader());
  TA_ASSIGN_OR_RETURN(Query st, regionStatement(r.db(), q, submapColumns()));
  SubmapPage page;
  while (true) {
    TA_ASSIGN_OR_RETURN(const bool row, st->step());
    if (!row) break;
    if (page.submaps.size() == q.limit) {
      page.next_after = page.submaps.back().id;
      break;
    }
    TA_ASSIGN_OR_RETURN(SubmapRecord record, submapFromRow(*st));
    page.submaps.push_back(std::move(record));
  }
  return page;
}

Result<SubmapKeyPage> Atlas::querySubmapKeys(const RegionQuery& q) {
  // A SQLite file's keys from memory while no commit has changed them
  // (submap_key_index.hpp); the statement below answers the same.
  if (impl_->submap_keys) {
    TA_RETURN_IF_ERROR(checkRegionQuery(q));
    TA_ASSIGN_OR_RETURN(const auto index, impl_->submap_keys->current());
    if (index) {
      ++impl_->region_keys_from_memory;
      return index->query(q);
    }
  }
  ++impl_->region_keys_from_database;
  TA_ASSIGN_OR_RETURN(auto r, impl_->reader());
  TA_ASSIGN_OR_RETURN(Query st, regionStatement(r.db(), q, "s.id, s.version, s.updated_at_ms"));
  SubmapKeyPage page;
  while (true) {
    TA_ASSIGN_OR_RETURN(const bool row, st->step());
    if (!row) break;
    if (page.submaps.size() == q.limit) {
      page.next_after = page.submaps.back().id;
      break;
    }
    page.submaps.push_back({SubmapId{st->columnInt(0)}, st->columnInt(1), st->columnInt(2)});
  }
  return page;
}

Atlas::RegionKeyCounts Atlas::regionKeyCounts() const {
  return {impl_->region_keys_from_memory, impl_->region_keys_from_database,
          impl_->submap_keys ? impl_->submap_keys->reads() : 0};
}

// ---- Change --------------------------------------------------------------------

Result<SubmapRecord> Atlas::updateSubmapPose(SubmapId id, const Pose& T_WS,
                                             std::optional<std::int64_t> if_version) {
  TA_RETURN_IF_ERROR(validatePose(T_WS, "pose"));
  TA_ASSIGN_OR_RETURN(auto w, impl_->writerLock());
  Transaction tx(*w.db, Transaction::kImmediate);
  TA_RETURN_IF_ERROR(tx.begun());
  TA_RETURN_IF_ERROR(checkVersion(*w.db, id, if_version));
  TA_ASSIGN_OR_RETURN(const SubmapRecord old, loadSubmap(*w.db, id));
  // The same pose again (a client retrying, a relocalizer re-sending):
  // nothing to do, and nothing written, not even the version.
  if (samePose(old.T_WS, T_WS)) {
    TA_RETURN_IF_ERROR(tx.commit());
    return old;
  }
  TA_ASSIGN_OR_RETURN(const std::string blob, loadVerifiedBlob(*w.db, id));
  TA_ASSIGN_OR_RETURN(const Mesh mesh, decodeDraco(blob, submapWhere(id)));
  auto measured =
      statisticsAtPose(mesh, T_WS, old.sensor, old.statistics.slope_histogram.bin_deg,
                       old.statistics.effective_range_m, old.statistics.slope_histogram_full);
  if (!measured.ok()) return Error::corrupt(submapWhere(id), measured.error().message());
  const meshing::ScanStatistics s = std::move(measured).value();
  const Box3 box = Box3::ofMesh(mesh, T_WS);
  TA_RETURN_IF_ERROR(checkSubmapBox(box.min_m, box.max_m, "bbox"));
  {
    TA_ASSIGN_OR_RETURN(
        Query st,
        w.db->prepare(std::string("UPDATE submaps SET tx_m = ?, ty_m = ?, tz_m = ?, "
                                  "qw = ?, qx = ?, qy = ?, qz = ?, pose_covariance = ?, ") +
                      boxAndStatisticsSet() +
                      ", version = version + 1, updated_at_ms = ? WHERE id = ?"));
    Binder b(*st);
    bindPose(b, T_WS);
    bindBoxAndStatistics(b, box, s);
    b(nowMs())(id.value);
    TA_RETURN_IF_ERROR(st->run());
  }
  // The class follows the statistics: a re-localized hillside may read
  // differently in W.
  TA_RETURN_IF_ERROR(classifyStored(*impl_, *w.db, id, s));
  // The heights too: the floor in W moves with the pose.
  TA_ASSIGN_OR_RETURN(const std::optional<PackedHeights> heights, heightsOrNone(mesh, T_WS));
  TA_RETURN_IF_ERROR(replaceHeights(*w.db, id, heights));
  TA_ASSIGN_OR_RETURN(SubmapRecord record, loadSubmap(*w.db, id));
  TA_RETURN_IF_ERROR(tx.commit());
  return record;
}

Result<SubmapRecord> Atlas::setSubmapClass(SubmapId id, const SubmapClass& c) {
  for (double p : c.probability) {
    if (!(p >= 0 && p <= 1))
      return Error::invalid("class.probability", "each probability must be within [0, 1]");
  }
  TA_ASSIGN_OR_RETURN(auto w, impl_->writerLock());
  Transaction tx(*w.db, Transaction::kImmediate);
  TA_RETURN_IF_ERROR(tx.begun());
  TA_RETURN_IF_ERROR(checkVersion(*w.db, id, std::nullopt));
  {
    TA_ASSIGN_OR_RETURN(
        Query st,
        w.db->prepare("UPDATE submaps SET class = ?, p_flat = ?, p_hill = ?, p_obstacles = ?, "
                      "class_model_version = ?, version = version + 1, updated_at_ms = ? "
                      "WHERE id = ?"));
    Binder b(*st);
    b(std::string_view(terrainClassName(c.terrain_class)))(c.probability[0])(c.probability[1])(
        c.probability[2]);
    b(c.model_version)(nowMs())(id.value);
    TA_RETURN_IF_ERROR(st->run());
  }
  TA_ASSIGN_OR_RETURN(SubmapRecord record, loadSubmap(*w.db, id));
  TA_RETURN_IF_ERROR(tx.commit());
  return record;
}

Status Atlas::deleteSubmap(SubmapId id, std::optional<std::int64_t> if_version) {
  TA_ASSIGN_OR_RETURN(auto w, impl_->writerLock());
  Transaction tx(*w.db, Transaction::kImmediate);
  TA_RETURN_IF_ERROR(tx.begun());
  TA_RETURN_IF_ERROR(checkVersion(*w.db, id, if_version));
  TA_ASSIGN_OR_RETURN(Query st, w.db->prepare("DELETE FROM submaps WHERE id = ?"));
  st->bind(1, id.value);
  TA_RETURN_IF_ERROR(st->run());
  return tx.commit();
}

// ---- Statistics ----------------------------------------------------------------

Result<meshing::ScanStatistics> statisticsAtPose(
    const Mesh& decoded_s, const Pose& T_WS, const SensorInfo& sensor, double slope_bin_deg,
    double effective_range_m, const meshing::SlopeHistogram& slope_histogram_full) {
  meshing::StatisticsParams params;
  params.slope_bin_deg = slope_bin_deg;
  TA_RETURN_IF_ERROR(meshing::validateStatisticsParams(params));
  return meshing::storedMeshStatistics(decoded_s, T_WS, sensor, params, effective_range_m,
                                       slope_histogram_full);
}

namespace {

// Submaps recomputed per transaction: each is decoded, so a batch is a few
// hundred milliseconds of a 31k-point campaign.
constexpr std::int64_t kRecomputeBatch = 64;

Result<int> statisticsVersionIn(Database& db) {
  TA_ASSIGN_OR_RETURN(Query st,
                      db.prepare("SELECT value FROM atlas_info WHERE key = 'statistics_version'"));
  TA_ASSIGN_OR_RETURN(const bool row, st->step());
  if (!row) return 0;
  const std::string v = st->columnText(0);
  if (v.empty() || v.find_first_not_of("0123456789") != std::string::npos || v.size() > 6) {
    return Error::corrupt("atlas_info", "statistics_version is '" + v + "', not a number");
  }
  return std::stoi(v);
}

}  // namespace

// Submaps stored before the statistics were always those of the decoded
// mesh at the current pose (statistics version 0: ingest measured the mesh
// before Draco; compaction the same) carry figures a pose edit to the same
// pose would change. This step brings them to what every writer computes
// today, once per statistics version, at open; a batch commits on its own,
// so an interrupted recompute resumes (an unchanged submap is left alone).
Status recomputeStatistics(Atlas::Impl& impl, Database& db) {
  {
    TA_ASSIGN_OR_RETURN(const int version, statisticsVersionIn(db));
    if (version >= kStatisticsVersion) return {};
  }
  std::int64_t after = 0;
  while (true) {
    Transaction tx(db, Transaction::kImmediate);
    TA_RETURN_IF_ERROR(tx.begun());
    std::vector<SubmapRecord> batch;
    std::int64_t last = after;  // the batch's last row, read or not
    {
      TA_ASSIGN_OR_RETURN(Query st,
                          db.prepare("SELECT " + submapColumns() +
                                     " FROM submaps s WHERE s.id > ? ORDER BY s.id LIMIT ?"));
      st->bind(1, after).bind(2, kRecomputeBatch);
      TA_RETURN_IF_ERROR(forEachRow(st, [&](Statement& row) -> Status {
        last = row.columnInt(0);
        auto record = submapFromRow(row);
        if (record.ok()) {
          batch.push_back(std::move(*record));
          return {};
        }
        // A row that fails its checksum keeps its figures, as a mesh does
        // below: `atlas check` names it.
        if (record.error().code == ErrorCode::kCorrupt) return {};
        return std::move(record).takeError();
      }));
    }
    if (last == after) {
      TA_RETURN_IF_ERROR(
          db.exec("INSERT INTO atlas_info (key, value) VALUES ('statistics_version', '" +
                  std::to_string(kStatisticsVersion) +
                  "') ON CONFLICT (key) DO UPDATE SET value = excluded.value"));
      return tx.commit();
    }
    const std::int64_t now = nowMs();
    for (const SubmapRecord& r : batch) {
      // A mesh that fails its checksum or does not decode keeps its figures:
      // `atlas check` names it, and opening the atlas must not fail on it.
      auto blob = loadVerifiedBlob(db, r.id);
      if (!blob.ok() && blob.error().code != ErrorCode::kCorrupt)
        return std::move(blob).takeError();
      if (!blob.ok()) continue;
      auto mesh = decodeDraco(*blob, submapWhere(r.id));
      if (!mesh.ok()) continue;
      // A damaged bin width likewise: `atlas check` is where it is reported.
      auto measured =
          statisticsAtPose(*mesh, r.T_WS, r.sensor, r.statistics.slope_histogram.bin_deg,
                           r.statistics.effective_range_m, r.statistics.slope_histogram_full);
      if (!measured.ok()) continue;
      const meshing::ScanStatistics& s = *measured;
      if (s == r.statistics) continue;
      TA_ASSIGN_OR_RETURN(Query st,
                          db.prepare("UPDATE submaps SET " + boxAndStatisticsSet() +
                                     ", version = version + 1, updated_at_ms = ? WHERE id = ?"));
      Binder b(*st);
      bindBoxAndStatistics(b, r.box_w, s);
      b(now)(r.id.value);
      TA_RETURN_IF_ERROR(st->run());
      TA_RETURN_IF_ERROR(classifyStored(impl, db, r.id, s));
    }
    TA_RETURN_IF_ERROR(tx.commit());
    after = last;
  }
}

}  // namespace ta::storage
