// Submaps: region queries, one submap with its ETag, and its mesh.

#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "handlers.hpp"
#include "json.hpp"
#include "submap_json_cache.hpp"
#include "ta/core/mesh.hpp"
#include "ta/core/time.hpp"
#include "ta/core/version.hpp"
#include "ta/formats/ply.hpp"
#include "ta/storage/export.hpp"

namespace ta::api {
namespace {

const char* const kAxes[] = {"x", "y", "z"};

// minx,miny,maxx,maxy: a 2D box (every z); with ,minz,maxz: a 3D box.
Result<storage::Box3> parseBbox(const std::string& text) {
  TA_ASSIGN_OR_RETURN(const auto v, parseNumberList(text, "bbox"));
  if (v.size() != 4 && v.size() != 6) {
    return Error::invalid(
        "bbox",
        "expected 4 numbers (minx,miny,maxx,maxy) or 6 (minx,miny,maxx,maxy,minz,maxz), got " +
            std::to_string(v.size()));
  }
  storage::Box3 box = storage::Box3::of2d(v[0], v[1], v[2], v[3]);
  if (v.size() == 6) {
    box.min_m.z() = v[4];
    box.max_m.z() = v[5];
  }
  for (int k = 0; k < (v.size() == 4 ? 2 : 3); ++k) {
    if (box.min_m[k] > box.max_m[k]) {
      return Error::invalid("bbox", std::string("min") + kAxes[k] + " is greater than max" +
                                        kAxes[k] + " (" + shortNumber(box.min_m[k]) + " > " +
                                        shortNumber(box.max_m[k]) + ")");
    }
  }
  return box;
}

}  // namespace

Result<storage::RegionQuery> regionQueryOf(const QueryParams& q, bool paged) {
  if (paged) {
    TA_RETURN_IF_ERROR(
        q.allowOnly({"bbox", "class", "rover_id", "rover", "from", "to", "limit", "cursor"}));
  } else {
    TA_RETURN_IF_ERROR(q.allowOnly({"bbox", "class", "rover_id", "rover", "from", "to"}));
  }
  storage::RegionQuery rq;
  if (const auto* v = q.find("bbox")) {
    TA_ASSIGN_OR_RETURN(rq.box, parseBbox(*v));
  }
  if (const auto* v = q.find("class")) {
    TA_ASSIGN_OR_RETURN(rq.terrain_class, parseTerrainClass(v->substr(0, 60), "class"));
  }
  // rover_id, the name of the field it filters on; rover, the name these two
  // routes had first, stays an alias.
  const std::string* rover_id = q.find("rover_id");
  const std::string* rover = q.find("rover");
  if (rover_id && rover) {
    return Error::invalid("rover", "is an alias of rover_id: give one of them, not both");
  }
  if (rover_id || rover) {
    TA_RETURN_IF_ERROR(
        checkRoverId(rover_id ? *rover_id : *rover, rover_id ? "rover_id" : "rover"));
    rq.rover_id = rover_id ? *rover_id : *rover;
  }
  if (const auto* v = q.find("from")) {
    TA_ASSIGN_OR_RETURN(rq.captured_from_ms, parseRfc3339(*v, "from"));
  }
  if (const auto* v = q.find("to")) {
    TA_ASSIGN_OR_RETURN(rq.captured_to_ms, parseRfc3339(*v, "to"));
  }
  if (rq.captured_from_ms && rq.captured_to_ms && *rq.captured_from_ms > *rq.captured_to_ms) {
    return Error::invalid("from", "is later than 'to'");
  }
  if (const auto* v = q.find("limit")) {
    TA_ASSIGN_OR_RETURN(
        const auto limit,
        parseInteger(*v, "limit", 1, static_cast<std::int64_t>(storage::kMaxRegionLimit)));
    rq.limit = static_cast<std::size_t>(limit);
  }
  if (const auto* v = q.find("cursor")) {
    auto after = parseSubmapId(*v, "cursor");
    if (!after.ok())
      return Error::invalid("cursor", "not a next_cursor this service gave: " + quoteInput(*v));
    rq.after = *after;
  }
  return rq;
}

namespace {

// The cursor is the last id of the page in base 10; clients treat it as
// opaque, so it may change form later.
Json cursorJson(const std::optional<SubmapId>& next) {
  return next ? Json(std::to_string(next->value)) : Json(nullptr);
}

Response bytesResponse(std::string bytes, std::string content_type, const std::string& filename) {
  Response r;
  r.content_type = std::move(content_type);
  r.body = std::move(bytes);
  r.headers.emplace_back("Content-Disposition", "attachment; filename=\"" + filename + "\"");
  return r;
}

// The page read whole: its records, then their JSON.
Result<Response> pageFromRecords(const Call& call, const storage::RegionQuery& query) {
  TA_ASSIGN_OR_RETURN(const auto page, call.atlas.querySubmaps(query));
  Json list = Json::array();
  for (const auto& s : page.submaps) list.push_back(submapJson(s));
  return jsonResponse(200,
                      {{"submaps", std::move(list)}, {"next_cursor", cursorJson(page.next_after)}});
}

}  // namespace

// The page's keys, then each record's text from the cache, made (and kept)
// for the keys it lacks: the bytes pageFromRecords gives, its dump joined
// by hand. A record that changed or went between the two reads answers the
// page from one read instead.
Result<Response> listSubmaps(const Call& call) {
  TA_ASSIGN_OR_RETURN(const auto query, regionQueryOf(call.query, true));
  if (call.submap_json == nullptr) return pageFromRecords(call, query);
  TA_ASSIGN_OR_RETURN(const auto page, call.atlas.querySubmapKeys(query));
  auto texts = call.submap_json->find(page.submaps);
  for (std::size_t i = 0; i < texts.size(); ++i) {
    if (texts[i]) continue;
    const storage::SubmapKey& key = page.submaps[i];
    auto record = call.atlas.submap(key.id);
    if (!record.ok() || record->version != key.version ||
        record->updated_at_ms != key.updated_at_ms) {
      return pageFromRecords(call, query);
    }
    texts[i] = std::make_shared<const std::string>(
        submapJson(*record).dump(-1, ' ', false, Json::error_handler_t::replace));
    call.submap_json->put(key, texts[i]);
  }
  std::size_t bytes = 64;
  for (const auto& t : texts) bytes += t->size() + 1;
  Response r;
  r.body.reserve(bytes);
  r.body += "{\"submaps\":[";
  for (std::size_t i = 0; i < texts.size(); ++i) {
    if (i) r.body += ',';
    r.body += *texts[i];
  }
  r.body += "],\"next_cursor\":";
  r.body += cursorJson(page.next_after).dump();
  r.body += '}';
  return r;
}

Result<Response> getSubmap(const Call& call) {
  TA_RETURN_IF_ERROR(call.query.allowOnly({}));
  TA_ASSIGN_OR_RETURN(const SubmapId id, parseSubmapId(call.captures.at(0), "id"));
  TA_ASSIGN_OR_RETURN(const auto record, call.atlas.submap(id));
  const std::string etag = etagOf(record);
  if (noneMatchHits(call.request.header("if-none-match"), etag)) return notModified(etag);
  // With its levels of detail, finest first (its own mesh, then the coarser).
  TA_ASSIGN_OR_RETURN(Json j, submapWithLevelsJson(call.atlas, record));
  Response r = jsonResponse(200, std::move(j));
  r.headers.emplace_back("ETag", etag);
  return r;
}

namespace {
// The mesh of submap `id` as `format` in `frame` (validated), named `name`,
// at the coarsest level within max_error_m (its own mesh when absent).
Result<Response> submapMeshAnswer(const Call& call, SubmapId id, const std::string& format,
                                  const std::string& frame, const std::string& name,
                                  std::optional<double> max_error_m);
}  // namespace

Result<Response> getSubmapMesh(const Call& call) {
  TA_RETURN_IF_ERROR(call.query.allowOnly({"format", "frame", "max_error_m"}));
  TA_ASSIGN_OR_RETURN(const SubmapId id, parseSubmapId(call.captures.at(0), "id"));
  TA_ASSIGN_OR_RETURN(const std::optional<double> max_error_m, parseMaxErrorM(call.query));
  const std::string* format_text = call.query.find("format");
  const std::string* frame_text = call.query.find("frame");
  const std::string format = format_text ? *format_text : "ply";
  const std::string frame = frame_text ? *frame_text : "sensor";
  if (format != "ply" && format != "draco" && format != "glb" && format != "glb-plain" &&
      format != "obj") {
    return Error::invalid("format",
                          "must be ply, draco, glb, glb-plain or obj, got " + quoteInput(format));
  }
  if (frame != "sensor" && frame != "site") {
    return Error::invalid("frame", "must be sensor or site, got " + quoteInput(frame));
  }
  const std::string name = "submap-" + std::to_string(id.value) + "-" + frame;
  // The bytes follow from the submap's version (its pose, class and mesh),
  // the request and the writer: a tag of those, from the database alone.
  TA_ASSIGN_OR_RETURN(const auto current, call.atlas.submap(id));
  // The level served is part of what the bytes follow from.
  std::string level_key = "own";
  if (max_error_m) {
    TA_ASSIGN_OR_RETURN(const auto levels, call.atlas.submapLevels(id));
    level_key = exactNumber(levels[storage::coarsestLevelWithin(levels, *max_error_m)].max_error_m);
  }
  const std::string etag =
      contentEtag("submap-mesh|" + std::string(kVersion) + "|" + call.request.target + "|" +
                  etagOf(current) + "|level " + level_key);
  if (noneMatchHits(call.request.header("if-none-match"), etag)) return notModified(etag);
  TA_ASSIGN_OR_RETURN(Response r, submapMeshAnswer(call, id, format, frame, name, max_error_m));
  r.headers.emplace_back("ETag", etag);
  return r;
}

namespace {

Result<Response> submapMeshAnswer(const Call& call, SubmapId id, const std::string& format,
                                  const std::string& frame, const std::string& name,
                                  std::optional<double> max_error_m) {
  if (format == "draco") {
    // The blob is served as stored; re-encoding it in W would need a new
    // quantization bound, so site-frame Draco is refused rather than faked.
    if (frame == "site") {
      return Error::invalid(
          "frame",
          "draco meshes are served in the sensor frame only; ask frame=sensor and "
          "apply the submap's pose, or ask format=ply");
    }
    TA_ASSIGN_OR_RETURN(const auto current, call.atlas.submap(id));
    TA_ASSIGN_OR_RETURN(auto got,
                        call.atlas.submapLevelDraco(id, max_error_m.value_or(current.max_error_m)));
    Response r = bytesResponse(std::move(got.draco), "application/x-draco", name + ".drc");
    addLevelHeaders(r, got.level.max_error_m, got.level.measuredErrorM());
    return r;
  }

  if (format == "glb" || format == "glb-plain" || format == "obj") {
    // The files of `atlas export submap`, from the same writer: per-vertex
    // _CLASS and _SLOPE_DEG in the GLB, the class in the OBJ's group names.
    TA_ASSIGN_OR_RETURN(const auto mesh,
                        storage::exportSubmapMesh(call.atlas, id,
                                                  frame == "site" ? terrain::MeshFrame::kSite
                                                                  : terrain::MeshFrame::kSensor,
                                                  max_error_m));
    if (format == "obj") {
      const std::vector<std::string> comments = {
          "terrain-atlas submap " + std::to_string(id.value),
          frame == "site" ? "frame W (site: x east, y north, z up, metres)"
                          : "frame S (sensor: x forward, y left, z up, metres)"};
      TA_ASSIGN_OR_RETURN(auto obj,
                          storage::encodeExportMesh(mesh, storage::ExportFormat::kObj, comments));
      Response r = bytesResponse(std::move(obj), "model/obj", name + ".obj");
      addLevelHeaders(r, mesh.level_max_error_m, mesh.level_error_m);
      return r;
    }
    TA_ASSIGN_OR_RETURN(
        auto glb,
        storage::encodeExportMesh(
            mesh, format == "glb" ? storage::ExportFormat::kGlb : storage::ExportFormat::kGlbPlain,
            {}));
    Response r = bytesResponse(std::move(glb), "model/gltf-binary", name + ".glb");
    addLevelHeaders(r, mesh.level_max_error_m, mesh.level_error_m);
    return r;
  }

  TA_ASSIGN_OR_RETURN(const auto record, call.atlas.submap(id));
  TA_ASSIGN_OR_RETURN(auto got,
                      call.atlas.submapLevelMesh(id, max_error_m.value_or(record.max_error_m)));
  Mesh& mesh = got.mesh_s;
  if (frame == "site") {
    for (auto& v : mesh.vertices_s) v = record.T_WS.apply(v.cast<double>()).cast<float>();
  }
  Response r =
      bytesResponse(formats::writeMeshPly(mesh), "application/octet-stream", name + ".ply");
  addLevelHeaders(r, got.level.max_error_m, got.level.measuredErrorM());
  return r;
}

}  // namespace

}  // namespace ta::api
