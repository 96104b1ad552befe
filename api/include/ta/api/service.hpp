#pragma once
// The atlas API without a transport: handle() maps a Request to a Response.
// It is safe to call from several threads at once (the Atlas is).
//
// Routes (all JSON unless said; every error is application/problem+json with
// a "field" naming the offending input; HEAD is answered wherever GET is,
// with GET's headers and body — the transport drops the body):
//
//   GET  /healthz                     {status: "ok", version}
//   GET  /v1/atlas                    the summary: submaps, scans_queued,
//                                     scans_processing, scans_done,
//                                     scans_failed, extent {min, max} | null,
//                                     class_counts {flat, hill, obstacles},
//                                     unclassified, dem {x0_m, y0_m, cell_m,
//                                     ncols, nrows, source, imported_at(_ms)} | null
//   GET  /v1/submaps                  a page of submaps, ascending id:
//        ?bbox=minx,miny,maxx,maxy[,minz,maxz]   (W, metres; min <= max)
//        &class=flat|hill|obstacles &rover=ROVER_ID
//        &from=RFC3339 (inclusive) &to=RFC3339 (exclusive)
//        &limit=1..10000 (default 100) &cursor=NEXT_CURSOR
//                                     {submaps: [submap...], next_cursor: string | null}
//   GET  /v1/submaps/{id}             one submap, ETag "<id>-<version>";
//                                     If-None-Match with it answers 304, no body
//   GET  /v1/submaps/{id}/mesh        the mesh as bytes:
//        ?format=ply (default)        binary little-endian PLY (float x y z,
//                                     uchar/uint faces), application/octet-stream
//        ?format=draco                the stored Draco blob, application/x-draco,
//                                     sensor frame only
//        ?format=glb                  binary glTF 2.0, model/gltf-binary, the
//                                     primitive Draco-compressed (KHR_draco_mesh_
//                                     compression, required) within the stored
//                                     blob's quantization_error_m again
//        ?format=glb-plain            the same without Draco: float positions,
//                                     exact
//        &frame=sensor (default)|site vertices in S, or mapped by the submap's T_WS
//                                     (GLB: vertices stay in S, the node matrix
//                                     carries T_WS and z-up -> glTF's y-up;
//                                     storage/glb.hpp)
//                                     Content-Disposition names the file
//   PATCH /v1/submaps/{id}/pose       admin. Body application/json, a pose as GET
//                                     shows it: {t, q, covariance?} (|q| = 1
//                                     within 1e-4, normalized). If-Match
//                                     "<id>-<version>" required (428 without it,
//                                     412 when stale; "*" for any version). The
//                                     box and statistics are recomputed; answers
//                                     the updated submap with its new ETag
//   DELETE /v1/submaps/{id}           admin. If-Match optional, honoured (412);
//                                     its graph edges go too; 204
//   GET  /v1/scans/{scan_id}          the queue's record: status, error | null,
//                                     attempts, received_at(_ms), submap_id | null, ...
//   GET  /v1/elevation?x=&y=          {x, y, z_m | null, source: submap|dem|unknown,
//                                     submap_id | null}
//   POST /v1/elevation                body {"points": [[x, y], ...]} (at most
//                                     kMaxElevationPoints), {results: [...]}
//   GET  /v1/graph?submap=ID          {submap, edges: [{id, from, to, T_from_to,
//                                     source, created_at(_ms)}]}
//   POST /v1/graph                    admin. Body application/json {from, to,
//                                     T_from_to {t, q, covariance?}, source} (the
//                                     GET shape without id and created_at); both
//                                     submaps must exist (400 naming from/to);
//                                     201 with the edge as GET shows it
//   DELETE /v1/graph/{edge_id}        admin. 204; 404 for an unknown edge
//   PUT  /v1/dem[?source=NAME]        admin. Body text/plain, an ESRI ASCII grid
//                                     (storage/dem.hpp parseEsriAscii); replaces
//                                     the coarse DEM; 200 with the DEM info of
//                                     /v1/atlas; a bad grid is 400 naming its line
//   GET  /v1/classification           per-class totals of the submaps whose W box
//        ?bbox=minx,miny,maxx,maxy[,minz,maxz] (required) &class &rover &from &to
//                                     (as /v1/submaps; no limit or cursor; at most
//                                     100000 submaps, else 400 "bbox")
//                                     {bbox, submaps, classes {flat, hill,
//                                     obstacles, unclassified: {submaps,
//                                     projected_area_m2}}, cells: null, cells_note}.
//                                     An area is the sum of whole submaps'
//                                     projected_area_m2: overlapping submaps count
//                                     twice and a submap reaching past the bbox
//                                     counts whole. cells (a per-ground-cell class
//                                     map) is null until the classification issue
//                                     lands
//
// Admin JSON bodies: Content-Type application/json (415 otherwise), at most
// 64 KiB (413), nested at most kMaxJsonDepth levels; unknown keys, wrong types
// and sizes, numbers past double are 400 naming the field ("t[2]",
// "T_from_to.q"). A failed write changes nothing.
//
// A submap: {id, scan_id, rover_id, captured_at(_ms), pose {t, q,
// covariance?}, sensor, box {min, max}, counts, decimation {target_ratio,
// max_error_m, achieved_ratio, measured_error_m}, mesh {mesh_bytes,
// position_bits, quantization_error_m}, statistics {... slope_histogram
// {bin_deg, counts, area_fraction}, slope_histogram_full}, class {name,
// probability {flat, hill, obstacles}, model_version} | null, version,
// created_at(_ms), updated_at(_ms), software}.
//
// Unknown paths answer 404, known paths with another method 405 with Allow,
// unknown query parameters 400 naming them.

#include <cstddef>
#include <string>

#include "ta/api/http.hpp"
#include "ta/storage/atlas.hpp"

namespace ta::api {

inline constexpr std::size_t kMaxElevationPoints = 10000;

struct ServiceInfo {
  std::string version;     // program version, reported by /healthz
  std::string atlas_path;  // the atlas file served
};

class Service {
 public:
  // `atlas` must outlive the service.
  Service(ServiceInfo info, storage::Atlas& atlas);

  // Routes the request (see above). Never throws.
  Response handle(const Request& request) const;

 private:
  ServiceInfo info_;
  storage::Atlas* atlas_;
};

}  // namespace ta::api
