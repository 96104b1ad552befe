// Submaps as export meshes and the fused DEM (export.hpp).
#include "ta/storage/export.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "atlas_impl.hpp"
#include "ta/storage/dem.hpp"
#include "ta/terrain/cell_rule.hpp"

namespace ta::storage {
namespace {

std::optional<TerrainClass> classOf(const SubmapRecord& r) {
  if (!r.classification) return std::nullopt;
  return r.classification->terrain_class;
}

std::string submapWhere(SubmapId id) {
  return "submap " + std::to_string(id.value);
}

}  // namespace

Result<std::vector<SubmapRecord>> allSubmaps(Atlas& atlas, RegionQuery query) {
  std::vector<SubmapRecord> out;
  query.limit = kMaxRegionLimit;
  query.after.reset();
  while (true) {
    TA_ASSIGN_OR_RETURN(auto page, atlas.querySubmaps(query));
    for (auto& s : page.submaps) out.push_back(std::move(s));
    if (!page.next_after) break;
    query.after = page.next_after;
  }
  return out;
}

namespace {

// A submap's mesh as asked: its own, or its coarsest level within
// max_error_m, with that level.
Result<Atlas::LevelMesh> meshAsAsked(Atlas& atlas, const SubmapRecord& r,
                                     std::optional<double> max_error_m) {
  if (max_error_m) return atlas.submapLevelMesh(r.id, *max_error_m);
  Atlas::LevelMesh out;
  TA_ASSIGN_OR_RETURN(out.mesh_s, atlas.submapMesh(r.id));
  out.level.max_error_m = r.max_error_m;
  out.level.point_error_m = r.point_error_m;
  out.level.surface_error_m = r.surface_error_m;
  out.level.quantization_error_m = r.quantization_error_m;
  return out;
}

void noteLevel(MeshExport& out, const SubmapLevel& level) {
  out.quantization_error_m = std::max(out.quantization_error_m, level.quantization_error_m);
  out.level_max_error_m = std::max(out.level_max_error_m, level.max_error_m);
  out.level_error_m = std::max(out.level_error_m, level.measuredErrorM());
}

}  // namespace

Result<MeshExport> exportSubmapMesh(Atlas& atlas, SubmapId id, terrain::MeshFrame frame,
                                    std::optional<double> max_error_m) {
  TA_ASSIGN_OR_RETURN(auto record, atlas.submap(id));
  TA_ASSIGN_OR_RETURN(const Atlas::LevelMesh got, meshAsAsked(atlas, record, max_error_m));
  MeshExport out;
  out.frame = frame;
  terrain::appendPart(out.mesh, got.mesh_s, record.T_WS, id.value, classOf(record), frame);
  noteLevel(out, got.level);
  out.submaps.push_back(std::move(record));
  return out;
}

Result<MeshExport> exportRegionMesh(Atlas& atlas, const RegionQuery& query, bool clip,
                                    const ExportProgress& progress) {
  if (clip && !query.box) return Error::invalid("bbox", "clipping needs a box");
  TA_ASSIGN_OR_RETURN(auto records, allSubmaps(atlas, query));
  return mergeRegionMesh(atlas, records, clip ? query.box : std::nullopt, progress);
}

Result<MeshExport> mergeRegionMesh(Atlas& atlas, const std::vector<SubmapRecord>& records,
                                   const std::optional<Box3>& clip_box,
                                   const ExportProgress& progress,
                                   std::optional<double> max_error_m) {
  const bool clip = clip_box.has_value();
  if (records.empty()) return Error::notFound("region", "no submap matches the box and filters");
  MeshExport out;
  std::size_t corners = 0;
  for (std::size_t i = 0; i < records.size(); ++i) {
    const auto& r = records[i];
    corners += r.counts.triangles * 3;
    if (corners > (std::size_t{1} << 31)) {
      return Error::tooLarge("region",
                             "more than 2^31 triangle corners; narrow the box or the filters");
    }
    auto got = meshAsAsked(atlas, r, max_error_m);
    if (!got.ok()) {
      Error e = got.error();
      if (e.where.find("submap") == std::string::npos && e.where != "max_error_m")
        e.where = submapWhere(r.id) + ": " + e.where;
      return e;
    }
    terrain::MergedMesh part;
    terrain::appendPart(part, got->mesh_s, r.T_WS, r.id.value, classOf(r),
                        terrain::MeshFrame::kSite);
    if (clip) {
      const Box3& b = *clip_box;
      part = terrain::clipToBox(part, b.min_m.x(), b.min_m.y(), b.max_m.x(), b.max_m.y());
    }
    if (part.triangles.empty()) {
      if (progress) progress(i + 1, records.size());
      continue;
    }
    const auto offset = static_cast<std::uint32_t>(out.mesh.vertices.size());
    // The intensity of submaps that have one; NaN for those that do not.
    if (!part.vertex_intensity.empty() || !out.mesh.vertex_intensity.empty()) {
      constexpr float kNone = std::numeric_limits<float>::quiet_NaN();
      out.mesh.vertex_intensity.resize(offset, kNone);
      if (part.vertex_intensity.empty()) part.vertex_intensity.assign(part.vertices.size(), kNone);
      out.mesh.vertex_intensity.insert(out.mesh.vertex_intensity.end(),
                                       part.vertex_intensity.begin(), part.vertex_intensity.end());
    }
    out.mesh.vertices.insert(out.mesh.vertices.end(), part.vertices.begin(), part.vertices.end());
    terrain::appendVertexColour(out.mesh, offset,
                                part.colour_missing ? std::vector<Rgb>{} : part.vertex_colour,
                                part.colour_bits);
    for (auto t : part.triangles) {
      for (auto& v : t) v += offset;
      out.mesh.triangles.push_back(t);
    }
    out.mesh.face_part.insert(out.mesh.face_part.end(), part.face_part.begin(),
                              part.face_part.end());
    out.mesh.face_class.insert(out.mesh.face_class.end(), part.face_class.begin(),
                               part.face_class.end());
    out.mesh.face_slope_deg.insert(out.mesh.face_slope_deg.end(), part.face_slope_deg.begin(),
                                   part.face_slope_deg.end());
    noteLevel(out, got->level);
    out.submaps.push_back(r);
    if (progress) progress(i + 1, records.size());
  }
  if (out.mesh.triangles.empty())
    return Error::notFound("region", "clipping to the box leaves no triangle");
  return out;
}

Result<GlbEncoding> encodeExportGlb(const MeshExport& in, bool draco,
                                    double max_quantization_error_m) {
  const terrain::MergedMesh& m = in.mesh;
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  if (in.frame == terrain::MeshFrame::kSite && !m.vertices.empty()) {
    Eigen::Vector3d lo = m.vertices.front(), hi = m.vertices.front();
    for (const auto& v : m.vertices) {
      lo = lo.cwiseMin(v);
      hi = hi.cwiseMax(v);
    }
    origin = (0.5 * (lo + hi)).array().round().matrix();
  }
  Mesh local;
  local.vertices_s.reserve(m.vertices.size());
  for (const auto& v : m.vertices) local.vertices_s.push_back((v - origin).cast<float>());
  local.triangles = m.triangles;
  // glTF's COLOR_0 as normalized unsigned bytes or shorts (Draco's COLOR,
  // draco_codec.hpp), only when every submap had a colour.
  if (m.colourEverywhere()) {
    local.colour = m.vertex_colour;
    local.colour_bits = m.colour_bits;
  }
  GlbOptions options;
  options.draco = draco;
  options.max_quantization_error_m = max_quantization_error_m;
  if (in.frame == terrain::MeshFrame::kSite) {
    Pose T;
    T.translation_m = origin;
    options.T_WS = T;
  }
  GlbVertexAttribute cls{"_CLASS", {}};
  for (auto c : terrain::vertexClass(m)) cls.values.push_back(static_cast<float>(c));
  options.attributes.push_back(std::move(cls));
  options.attributes.push_back({"_SLOPE_DEG", terrain::vertexSlopeDeg(m)});
  // glTF accessors take no NaN: the intensity only when every submap had one.
  if (m.intensityEverywhere()) options.attributes.push_back({"_INTENSITY", m.vertex_intensity});
  return encodeGlb(local, options);
}

Result<std::string> encodeExportMesh(const MeshExport& mesh, ExportFormat format,
                                     const std::vector<std::string>& comments) {
  switch (format) {
    case ExportFormat::kGlb:
    case ExportFormat::kGlbPlain: {
      const double q = mesh.quantization_error_m > 0 ? mesh.quantization_error_m : 0.001;
      TA_ASSIGN_OR_RETURN(auto glb, encodeExportGlb(mesh, format == ExportFormat::kGlb, q));
      return std::move(glb.bytes);
    }
    case ExportFormat::kPly:
      return terrain::writeMergedPly(mesh.mesh, comments);
    case ExportFormat::kObj:
      return terrain::writeMergedObj(mesh.mesh, comments);
  }
  return Error::internal("export", "unknown export format");  // not reached
}

Result<FusedDem> fuseDem(Atlas& atlas, const FusedDemRequest& q, const ExportProgress& progress) {
  if (!std::isfinite(q.min_x_m) || !std::isfinite(q.min_y_m) || !std::isfinite(q.max_x_m) ||
      !std::isfinite(q.max_y_m)) {
    return Error::invalid("bbox", "must be four finite numbers");
  }
  if (!(q.min_x_m < q.max_x_m) || !(q.min_y_m < q.max_y_m)) {
    return Error::invalid("bbox", "min must be below max on both axes");
  }
  if (!std::isfinite(q.cell_m) || q.cell_m < kMinDemCellM) {
    return Error::invalid("cell_m", "must be a finite number >= " + std::to_string(kMinDemCellM));
  }
  const double cols_d = std::ceil((q.max_x_m - q.min_x_m) / q.cell_m - 1e-9);
  const double rows_d = std::ceil((q.max_y_m - q.min_y_m) / q.cell_m - 1e-9);
  if (cols_d * rows_d > static_cast<double>(kMaxDemCells)) {
    return Error::tooLarge("cell_m", "the box holds " + std::to_string(cols_d * rows_d) +
                                         " cells, over " + std::to_string(kMaxDemCells) +
                                         "; use a larger cell or a smaller box");
  }
  FusedDem out;
  DemGrid& g = out.grid;
  g.x0_m = q.min_x_m;
  g.y0_m = q.min_y_m;
  g.cell_m = q.cell_m;
  g.ncols = std::max<std::size_t>(static_cast<std::size_t>(cols_d), 1);
  g.nrows = std::max<std::size_t>(static_cast<std::size_t>(rows_d), 1);
  g.heights_m.assign(g.ncols * g.nrows, std::numeric_limits<float>::quiet_NaN());
  TA_RETURN_IF_ERROR(validateDemGrid(g, "bbox"));  // the coordinate limits of ta/core/dem_grid.hpp
  out.source.assign(g.heights_m.size(), CellSource::kNodata);

  const Box3 box = Box3::of2d(g.x0_m, g.y0_m, g.x0_m + static_cast<double>(g.ncols) * g.cell_m,
                              g.y0_m + static_cast<double>(g.nrows) * g.cell_m);
  RegionQuery query;
  query.box = box;
  TA_ASSIGN_OR_RETURN(auto records, allSubmaps(atlas, query));
  // Per cell: the per-cell rule's winner so far (terrain/cell_rule.hpp) and
  // which record it is.
  constexpr std::uint32_t kNone = std::numeric_limits<std::uint32_t>::max();
  std::vector<terrain::CellClaim> claim(g.heights_m.size());
  std::vector<std::uint32_t> owner(g.heights_m.size(), kNone);
  auto centreX = [&](std::size_t c) { return g.x0_m + (static_cast<double>(c) + 0.5) * g.cell_m; };
  auto centreY = [&](std::size_t r) { return g.y0_m + (static_cast<double>(r) + 0.5) * g.cell_m; };
  // Cells whose centre lies in [lo, hi] along an axis starting at o.
  auto cellRange = [&](double lo, double hi, double o, std::size_t n, std::size_t& first,
                       std::size_t& last) {
    const double a = std::ceil((lo - o) / g.cell_m - 0.5),
                 b = std::floor((hi - o) / g.cell_m - 0.5);
    if (b < 0 || a > static_cast<double>(n - 1) || a > b) return false;
    first = static_cast<std::size_t>(std::max(a, 0.0));
    last = static_cast<std::size_t>(std::min(b, static_cast<double>(n - 1)));
    return true;
  };
  for (std::size_t i = 0; i < records.size(); ++i) {
    const auto& r = records[i];
    std::size_t c0, c1, r0, r1;
    if (cellRange(r.box_w.min_m.x(), r.box_w.max_m.x(), g.x0_m, g.ncols, c0, c1) &&
        cellRange(r.box_w.min_m.y(), r.box_w.max_m.y(), g.y0_m, g.nrows, r0, r1)) {
      auto mesh_s = atlas.submapMesh(r.id);
      if (!mesh_s.ok()) {
        Error e = mesh_s.error();
        if (e.where.find("submap") == std::string::npos)
          e.where = submapWhere(r.id) + ": " + e.where;
        return e;
      }
      const SiteMesh site = buildSiteMesh(*mesh_s, r.T_WS);
      for (std::size_t row = r0; row <= r1; ++row) {
        for (std::size_t col = c0; col <= c1; ++col) {
          const std::size_t k = row * g.ncols + col;
          const auto hit = castDownHit(site, centreX(col), centreY(row));
          if (!hit) continue;
          const terrain::CellClaim offer{hit->mean_edge_m, r.captured_at_ms, r.id.value};
          if (!terrain::winsCell(offer, claim[k])) continue;
          g.heights_m[k] = static_cast<float>(hit->z_m);
          claim[k] = offer;
          owner[k] = static_cast<std::uint32_t>(i);
        }
      }
    }
    if (progress) progress(i + 1, records.size() + 1);
  }
  std::vector<bool> used(records.size(), false);
  for (std::size_t k = 0; k < owner.size(); ++k) {
    if (owner[k] == kNone) continue;
    out.source[k] = CellSource::kSubmap;
    ++out.cells_from_submaps;
    used[owner[k]] = true;
  }
  out.submaps_used = static_cast<std::size_t>(std::count(used.begin(), used.end(), true));
  TA_ASSIGN_OR_RETURN(const auto dem, atlas.dem());
  for (std::size_t row = 0; row < g.nrows; ++row) {
    for (std::size_t col = 0; col < g.ncols; ++col) {
      const std::size_t k = row * g.ncols + col;
      if (out.source[k] != CellSource::kNodata) continue;
      std::optional<double> z;
      if (dem) z = sampleDem(*dem, centreX(col), centreY(row));
      if (z) {
        g.heights_m[k] = static_cast<float>(*z);
        out.source[k] = CellSource::kDem;
        ++out.cells_from_dem;
      } else {
        ++out.cells_nodata;
      }
    }
  }
  if (progress) progress(records.size() + 1, records.size() + 1);
  return out;
}

}  // namespace ta::storage
