// Region products: the terrain of a box as one answer. GET /v1/region/mesh
// merges the submaps in the box at their current poses, exactly as `atlas
// export region` does (storage/export.hpp mergeRegionMesh, its one writer);
// GET /v1/region/dem is the fused DEM by the per-cell rule (export.hpp
// fuseDem), each cell equal to GET /v1/elevation at its centre, as GeoTIFF
// in the site's CRS (geo/raster_io.hpp) or an ESRI ASCII grid. PLY, OBJ
// and ASCII grids are streamed (BodyStream): the mesh or grid is held, the
// file is made a piece at a time as it is sent; GLB and GeoTIFF are built
// whole, within the area limit.
//
// Bounded: a box of at most kMaxRegionAreaM2, at most kMaxRegionSubmaps
// submaps and kMaxRegionTriangles triangles for a mesh, kMaxRegionDemCells
// cells for a DEM; past a limit the answer is 413 naming the parameter,
// before any mesh is decoded. Answers carry an ETag made of what the
// database holds (the ids and versions of the submaps the box selects, the
// coarse DEM's import, the site anchor) and of the request, never of this
// process's state, so any server of the atlas gives the same tag; a
// matching If-None-Match answers 304 without building anything.

#include <cmath>
#include <cstdio>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "handlers.hpp"
#include "json.hpp"
#include "ta/core/version.hpp"
#include "ta/formats/esri_grid.hpp"
#include "ta/geo/raster_io.hpp"
#include "ta/storage/export.hpp"
#include "ta/terrain/merge.hpp"

namespace ta::api {
namespace {

Result<storage::Box3> requiredBox(const storage::RegionQuery& q) {
  if (!q.box) return Error::invalid("bbox", "required: minx,miny,maxx,maxy in W, metres");
  const auto& b = *q.box;
  const double area = (b.max_m.x() - b.min_m.x()) * (b.max_m.y() - b.min_m.y());
  if (!(area <= kMaxRegionAreaM2)) {
    return Error::tooLarge("bbox", "the box covers " + exactNumber(area) +
                                       " m2, over the limit of " + exactNumber(kMaxRegionAreaM2) +
                                       " m2; ask a smaller box");
  }
  return b;
}

// What the answer is made of, as the database holds it: the tag changes when
// a submap in the box is added, moved, re-labelled, compacted or deleted, or
// the DEM or site is replaced, and for no other reason.
std::string regionEtag(const Call& call, const char* product,
                       const std::vector<storage::SubmapRecord>& records,
                       const std::string& extra) {
  std::string key = std::string(product) + "|" + std::string(kVersion) + "|" + call.request.target +
                    "|" + extra + "|";
  for (const auto& r : records) {
    key += std::to_string(r.id.value) + ":" + std::to_string(r.version) + ",";
  }
  return contentEtag(key);
}

Response bytesAnswer(std::string bytes, std::string content_type, const std::string& filename,
                     const std::string& etag) {
  Response r;
  r.content_type = std::move(content_type);
  r.body = std::move(bytes);
  r.headers.emplace_back("ETag", etag);
  r.headers.emplace_back("Content-Disposition", "attachment; filename=\"" + filename + "\"");
  return r;
}

// What a streamed answer reads from, and its writer.
struct HeldMesh {
  HeldMesh(storage::MeshExport m, terrain::MergedMeshWriter::Format format,
           const std::vector<std::string>& comments)
      : mesh(std::move(m)), writer(mesh.mesh, format, comments) {}
  storage::MeshExport mesh;
  terrain::MergedMeshWriter writer;
};
struct HeldGrid {
  explicit HeldGrid(DemGrid g) : grid(std::move(g)), writer(grid) {}
  DemGrid grid;
  formats::EsriAsciiWriter writer;
};

// A streamed answer (PLY, OBJ, ASC): `held` keeps what `next` reads (the
// merged mesh, the fused grid) alive until the last piece is sent.
template <typename Held>
Response streamedAnswer(std::shared_ptr<Held> held, std::string content_type,
                        const std::string& filename, const std::string& etag) {
  Response r = bytesAnswer({}, std::move(content_type), filename, etag);
  r.stream = std::make_shared<BodyStream>();
  r.stream->next = [held](std::string& piece) { return held->writer.next(piece, kBodyPieceBytes); };
  return r;
}

Result<bool> clipOf(const QueryParams& q) {
  const std::string* v = q.find("clip");
  if (v == nullptr || *v == "false") return false;
  if (*v == "true") return true;
  return Error::invalid("clip", "must be true or false, got " + quoteInput(*v));
}

}  // namespace

Result<Response> getRegionMesh(const Call& call) {
  TA_RETURN_IF_ERROR(call.query.allowOnly(
      {"bbox", "class", "rover_id", "rover", "from", "to", "format", "clip", "max_error_m"}));
  TA_ASSIGN_OR_RETURN(const auto query,
                      regionQueryOf(call.query.without({"format", "clip", "max_error_m"}), false));
  TA_ASSIGN_OR_RETURN(const std::optional<double> max_error_m, parseMaxErrorM(call.query));
  const std::string* format_text = call.query.find("format");
  const std::string format = format_text ? *format_text : "glb";
  storage::ExportFormat kind;
  const char* content_type = "model/gltf-binary";
  const char* extension = ".glb";
  if (format == "glb") {
    kind = storage::ExportFormat::kGlb;
  } else if (format == "glb-plain") {
    kind = storage::ExportFormat::kGlbPlain;
  } else if (format == "ply") {
    kind = storage::ExportFormat::kPly;
    content_type = "application/octet-stream";
    extension = ".ply";
  } else if (format == "obj") {
    kind = storage::ExportFormat::kObj;
    content_type = "model/obj";
    extension = ".obj";
  } else {
    return Error::invalid("format",
                          "must be glb, glb-plain, ply or obj, got " + quoteInput(format));
  }
  TA_ASSIGN_OR_RETURN(const bool clip, clipOf(call.query));
  TA_ASSIGN_OR_RETURN(const storage::Box3 box, requiredBox(query));
  TA_ASSIGN_OR_RETURN(const auto records, storage::allSubmaps(call.atlas, query));
  if (records.size() > kMaxRegionSubmaps) {
    return Error::tooLarge("bbox", "the box and filters select " + std::to_string(records.size()) +
                                       " submaps, over the limit of " +
                                       std::to_string(kMaxRegionSubmaps) + "; ask a smaller box");
  }
  std::size_t triangles = 0;
  for (const auto& r : records) triangles += r.counts.triangles;
  if (triangles > kMaxRegionTriangles) {
    return Error::tooLarge("bbox", "the box's submaps hold " + std::to_string(triangles) +
                                       " triangles, over the limit of " +
                                       std::to_string(kMaxRegionTriangles) + "; ask a smaller box");
  }
  const std::string etag = regionEtag(call, "mesh", records, {});
  if (noneMatchHits(call.request.header("if-none-match"), etag)) return notModified(etag);
  TA_ASSIGN_OR_RETURN(
      auto mesh, storage::mergeRegionMesh(call.atlas, records,
                                          clip ? std::optional<storage::Box3>(box) : std::nullopt,
                                          {}, max_error_m));
  const std::vector<std::string> comments = {
      "terrain-atlas region " + exactNumber(box.min_m.x()) + "," + exactNumber(box.min_m.y()) +
          "," + exactNumber(box.max_m.x()) + "," + exactNumber(box.max_m.y()) +
          (clip ? ", clipped" : ""),
      "frame W (site: x east, y north, z up, metres)",
      std::to_string(mesh.submaps.size()) + " submaps"};
  if (kind == storage::ExportFormat::kPly || kind == storage::ExportFormat::kObj) {
    // encodeExportMesh's bytes, streamed: the merged mesh is held, its file
    // never whole.
    const auto level_max_error_m = mesh.level_max_error_m;
    const auto level_error_m = mesh.level_error_m;
    auto held = std::make_shared<HeldMesh>(std::move(mesh),
                                           kind == storage::ExportFormat::kPly
                                               ? terrain::MergedMeshWriter::Format::kPly
                                               : terrain::MergedMeshWriter::Format::kObj,
                                           comments);
    Response r =
        streamedAnswer(std::move(held), content_type, std::string("region") + extension, etag);
    addLevelHeaders(r, level_max_error_m, level_error_m);
    return r;
  }
  TA_ASSIGN_OR_RETURN(auto bytes, storage::encodeExportMesh(mesh, kind, comments));
  Response r = bytesAnswer(std::move(bytes), content_type, std::string("region") + extension, etag);
  addLevelHeaders(r, mesh.level_max_error_m, mesh.level_error_m);
  return r;
}

Result<Response> getRegionDem(const Call& call) {
  TA_RETURN_IF_ERROR(call.query.allowOnly({"bbox", "cell_m", "format"}));
  TA_ASSIGN_OR_RETURN(const auto query,
                      regionQueryOf(call.query.without({"cell_m", "format"}), false));
  TA_ASSIGN_OR_RETURN(const storage::Box3 box, requiredBox(query));
  const std::string* cell_text = call.query.find("cell_m");
  if (cell_text == nullptr) return Error::invalid("cell_m", "required: the cell size, metres");
  TA_ASSIGN_OR_RETURN(const double cell_m, parseFiniteNumber(*cell_text, "cell_m"));
  if (!(cell_m >= kMinRegionDemCellM)) {
    return Error::invalid("cell_m", "must be at least " + exactNumber(kMinRegionDemCellM) + " m");
  }
  const std::string* format_text = call.query.find("format");
  const std::string format = format_text ? *format_text : "tiff";
  if (format != "tiff" && format != "asc")
    return Error::invalid("format", "must be tiff or asc, got " + quoteInput(format));
  const double w = box.max_m.x() - box.min_m.x(), h = box.max_m.y() - box.min_m.y();
  if (!(w > 0 && h > 0))
    return Error::invalid("bbox", "a DEM needs a box of some area (min below max on both axes)");
  const double cells = std::ceil(w / cell_m) * std::ceil(h / cell_m);
  if (!(cells <= static_cast<double>(kMaxRegionDemCells))) {
    return Error::tooLarge("cell_m", "the box holds " + exactNumber(cells) + " cells of " +
                                         exactNumber(cell_m) + " m, over the limit of " +
                                         std::to_string(kMaxRegionDemCells) +
                                         "; use larger cells or a smaller box");
  }
  // The submaps that may speak for a cell: fuseDem's grid reaches past the
  // box by under a cell, so the tag's list does too.
  storage::RegionQuery around;
  around.box = storage::Box3::of2d(box.min_m.x() - cell_m, box.min_m.y() - cell_m,
                                   box.max_m.x() + cell_m, box.max_m.y() + cell_m);
  TA_ASSIGN_OR_RETURN(const auto records, storage::allSubmaps(call.atlas, around));
  TA_ASSIGN_OR_RETURN(const auto dem, call.atlas.demInfo());
  TA_ASSIGN_OR_RETURN(const auto site, call.atlas.site());
  const std::string dem_key =
      dem ? std::to_string(dem->imported_at_ms) + ";" + dem->source : std::string("no-dem");
  const std::string etag = regionEtag(call, "dem", records, dem_key + "|" + siteKey(site));
  if (noneMatchHits(call.request.header("if-none-match"), etag)) return notModified(etag);
  storage::FusedDemRequest request{box.min_m.x(), box.min_m.y(), box.max_m.x(), box.max_m.y(),
                                   cell_m};
  TA_ASSIGN_OR_RETURN(auto fused, storage::fuseDem(call.atlas, request));
  if (format == "asc") {  // writeEsriAscii's text, streamed
    return streamedAnswer(std::make_shared<HeldGrid>(std::move(fused.grid)),
                          "text/plain; charset=utf-8", "region.asc", etag);
  }
  TA_ASSIGN_OR_RETURN(auto tiff, geo::encodeGeoTiff(fused.grid, site));
  return bytesAnswer(std::move(tiff), "image/tiff; application=geotiff", "region.tif", etag);
}

}  // namespace ta::api
