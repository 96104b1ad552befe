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
//        &class=flat|hill|obstacles &rover_id=ROVER_ID (alias: rover)
//        &from=RFC3339 (inclusive) &to=RFC3339 (exclusive)
//        &limit=1..10000 (default 100) &cursor=NEXT_CURSOR
//                                     {submaps: [submap...], next_cursor: string | null}
//   GET  /v1/submaps/{id}             one submap with its levels of detail
//                                     ({..., levels: [level...]}, finest first),
//                                     ETag "<id>-<version>";
//                                     If-None-Match with it answers 304, no body
//   GET  /v1/submaps/{id}/mesh        the mesh as bytes (&max_error_m=: the
//                                     coarsest level of detail within it, said by
//                                     X-Level-Max-Error-M and X-Level-Error-M):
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
//        ?format=obj                  Wavefront OBJ text, model/obj
//                                     (GLB and OBJ: `atlas export submap`'s files,
//                                     from storage/export.hpp's one writer: GLB
//                                     with _CLASS and _SLOPE_DEG per vertex)
//        &frame=sensor (default)|site vertices in S, or mapped by the submap's T_WS
//                                     (GLB: relative to a local origin that the
//                                     node matrix adds back with z-up -> glTF's
//                                     y-up; storage/glb.hpp, export.hpp)
//                                     Content-Disposition names the file; ETag
//                                     of the submap's version and the request,
//                                     If-None-Match with it answers 304
//   PUT  /v1/scans/{scan_id}          push a scan (rover): multipart/form-data with
//                                     a part "meta" (the sidecar JSON, sidecar.hpp;
//                                     its scan_id must be the path's) and a part
//                                     "points": PLY, PCD or LAS, recognised by
//                                     their magic (formats/files.hpp), or XYZ
//                                     text sent as text/*; LAZ and E57 are 415
//                                     naming a conversion.
//                                     The raw scan is committed durably, then 202
//                                     with the scan's record and Location. The same
//                                     push again answers 202 with the record as it
//                                     is now; the same id with other content 409;
//                                     a full meshing queue 503 with Retry-After.
//                                     Draco is refused (415): it is an output.
//                                     422 ("points") when fewer than 3 points in
//                                     directions not all on one line would be left
//                                     after the crop (crop below), 422
//                                     ("meta.captured_at") for a time outside
//                                     1970-01-01..9999-12-31.
//   POST /v1/scans/{scan_id}/remesh   admin. Optional body application/json
//                                     {target_ratio?, max_error_m?, max_range_m?}
//                                     over the pool's own parameters; a done or
//                                     failed scan with its raw points is queued
//                                     again (202 with its record); its new submap
//                                     replaces the old one at the old one's pose,
//                                     or rebuilds a deleted one. 409 when queued or
//                                     processing, or its points were dropped.
//   PATCH /v1/submaps/{id}/pose       admin. Body application/json, a pose as GET
//                                     shows it: {t, q, covariance?} (|q| = 1
//                                     within 1e-4, normalized). If-Match
//                                     "<id>-<version>" required (428 without it,
//                                     412 when stale; "*" for any version). The
//                                     box and statistics are recomputed; answers
//                                     the updated submap with its new ETag
//   DELETE /v1/submaps/{id}           admin. If-Match optional, honoured (412);
//                                     its graph edges go too; 204
//   GET  /v1/scans?status=&rover_id=&limit=&cursor=
//                                     read-own: {scans: [the records below, oldest
//                                     first, failed ones with their error],
//                                     next_cursor}; a rover lists its own only
//   GET  /v1/scans/{scan_id}          read-own: readers, and a rover for its own
//                                     scans (another rover's answers 404 as a
//                                     missing one does). The queue's record:
//                                     status, error | null,
//                                     attempts, received_at(_ms), submap_id | null, ...
//        ?wait_ms=0..60000            long poll: answer once the scan is done or
//                                     failed, or when the wait is over (200 either
//                                     way; the status says which)
//   GET  /v1/elevation?x=&y=          {x, y, z_m | null, source: submap|dem|unknown,
//                                     submap_id | null}
//   POST /v1/elevation                body {"points": [[x, y], ...]} (at most
//                                     kMaxElevationPoints), {results: [...]}
//   GET  /metrics                     Prometheus text (metrics.hpp), text/plain; public
//   GET  /v1/graph?submap=ID          {submap, edges: [{id, from, to, T_from_to,
//                                     source, created_at(_ms)}]}
//   GET  /v1/ogc...                   OGC API - Features over the submaps:
//                                     landing page, /conformance, /collections,
//                                     /collections/submaps, .../items (GeoJSON,
//                                     application/geo+json; bbox in OGC order,
//                                     datetime, limit, cursor via the next link),
//                                     .../items/{id}; with the CRS extension (crs,
//                                     bbox-crs, Content-Crs): the site's CRSs through
//                                     PROJ, W alone without a site
//                                     (api/src/ogc.cpp says what departs from OGC)
//   GET  /openapi.json                the OpenAPI 3.1 definition of every route
//                                     (api/openapi.json, served as is; public)
//   POST /v1/graph                    admin. Body application/json {from, to,
//                                     T_from_to {t, q, covariance?}, source} (the
//                                     GET shape without id and created_at); both
//                                     submaps must exist (400 naming from/to);
//                                     201 with the edge as GET shows it
//   DELETE /v1/graph/{edge_id}        admin. 204; 404 for an unknown edge
//   GET  /v1/dem                      the coarse DEM as an ESRI ASCII grid (text/plain,
//                                     what PUT takes; formats/esri_grid.hpp writeEsriAscii),
//                                     ETag over its text; 404 without a DEM
//   GET  /v1/site                     the site anchor (api/src/site.cpp): {name, body,
//                                     latitude_deg, longitude_deg, height_m, crs,
//                                     crs_name, geographic_crs, geographic_crs_name,
//                                     site_frame_wkt}, ETag; 404 without one
//   PUT  /v1/site                     admin. Body application/json {name?, body,
//                                     latitude_deg, longitude_deg, height_m, crs?}; PROJ
//                                     checks crs against body (400 naming crs); 200 as GET
//   GET  /v1/region/mesh?bbox=&format=glb|glb-plain|ply|obj&clip=&class=&rover_id=&from=&to=
//        &max_error_m=                the submaps in the box merged at their current
//                                     poses (what `atlas export region` writes), each
//                                     at its coarsest level within max_error_m
//   GET  /v1/region/dem?bbox=&cell_m=&format=tiff|asc
//                                     the fused DEM (GeoTIFF in W's PROJ-made CRS)
//                                     Both bounded (kMaxRegion*: 413 naming bbox or
//                                     cell_m); ETag from the database, 304 on a match
//   GET  /v1/tiles/tileset.json       3D Tiles 1.1 over the atlas (api/src/tiles.cpp,
//                                     storage/tiles.hpp): a quadtree of box-bounded
//                                     tiles in W, the root's transform placing W on
//                                     the body (geo/site.hpp siteToBodyFixed) when a
//                                     site is set; ETag over the submaps' versions
//                                     and the site; 404 without submaps
//   GET  /v1/tiles/{level}/{x}/{y}/{part}.glb
//                                     a leaf's content: GLB with Draco, at most
//                                     tile_max_triangles triangles; ETag over the
//                                     versions of the submaps touching the tile;
//                                     404 for a tile the tree does not hold
//   GET  /                            the web viewer's index.html, from
//                                     ServiceOptions::web_root; public
//   GET  /assets/{file}               a file of its assets/ folder (bundle, Draco
//                                     decoder) by name only: [A-Za-z0-9._-], no
//                                     leading dot, links out of the folder not
//                                     followed; else 404. Public; ETag, no-cache
//   PUT  /v1/dem[?source=NAME]        admin. Body text/plain, an ESRI ASCII grid
//                                     (formats/esri_grid.hpp parseEsriAscii); replaces
//                                     the coarse DEM; 200 with the DEM info of
//                                     /v1/atlas; a bad grid is 400 naming its line
//   GET  /v1/costmap                  traversability costs of a box (issue 23)
//        ?bbox=minx,miny,maxx,maxy (required) &cell_m (a multiple of 0.1, default
//        0.1) &profile (default "default") &format=json|tiff
//                                     json: {frame, x0_m, y0_m, cell_m, cols, rows,
//                                     profile, submaps, dem_cells, known_share,
//                                     lethal_share, cost: [row-major from the south,
//                                     0..1, 1 lethal, null unknown]}; tiff: the same
//                                     costs as a float32 GeoTIFF in the site's CRS;
//                                     a cell is the worst of its 0.1 m cells
//   GET  /v1/route?from=x,y&to=x,y    the cheapest route (traverse/route.hpp)
//        [&profile][&unknown=forbid|cost:C]
//                                     GeoJSON Feature, LineString in W, properties
//                                     length_m, max_slope_deg, max_pitch_deg,
//                                     max_step_m, unknown_share, dem_share, cost,
//                                     expanded_cells; 422 when there is none, its
//                                     field route.lethal|route.unknown|route.outside;
//                                     503 over the search's budget
//   POST /v1/route/check              {polyline: [[x, y], ...], half_width_m,
//                                     profile, unknown} -> {safe, unsafe: [{from_m,
//                                     to_m, from, to, reason}], properties}
//   GET  /v1/profiles                 {profiles: [RoverProfile]}: the atlas's named
//                                     rover profiles (schema/0011), "default" among them
//   GET  /v1/profiles/{name}          {name, max_slope_deg, max_step_m, max_roughness_m,
//                                     radius_m, height_m, wheel_m, version, updated_at_ms};
//                                     404 (field "profile") for a name not stored
//   PUT  /v1/profiles/{name}          admin. Body those limits (wheel_m optional, 0.3):
//                                     makes or replaces the profile, 200 with it; wrong
//                                     types 400, a limit out of range 422 naming it.
//                                     profile=NAME on the three routes above picks one
//                                     (404 for a name not stored)
//   GET  /v1/classification           terrain classes over a region
//        ?bbox=minx,miny,maxx,maxy[,minz,maxz] (required) &class
//        &rover_id (alias: rover) &from &to &cell_m &cells=true|false
//                                     (filters as /v1/submaps; no limit or cursor;
//                                     at most 100000 submaps, else 400 "bbox")
//                                     {bbox, submaps, unclassified, classes {flat,
//                                     hill, obstacles, unclassified: {submaps,
//                                     projected_area_m2}}, cells | null,
//                                     cells_note?}. submaps counts the submaps of
//                                     each class (their own label) meeting the
//                                     bbox; projected_area_m2 is the ground of the
//                                     class map's cells of that class, each cell
//                                     once by the per-cell rule
//                                     (terrain/cell_rule.hpp): equal to
//                                     cells.areas_m2. cells is the class map
//                                     (storage Atlas::classMap; at most 250000
//                                     cells and 5000 submaps, else 400 "bbox", even
//                                     with cells=false, whose areas need it); null
//                                     with cells_note when no model labels cells
//                                     (then a cell counts under its winning
//                                     submap's class) or with cells=false
//
// Admin JSON bodies: Content-Type application/json (415 otherwise), at most
// 64 KiB (413), nested at most kMaxJsonDepth levels; unknown keys, wrong types
// and sizes, numbers past double are 400 naming the field ("t[2]",
// "T_from_to.q"). A failed write changes nothing.
//
// A submap: {id, scan_id, rover_id, captured_at(_ms), pose {t, q,
// covariance?}, sensor, box {min, max}, counts, decimation {target_ratio,
// max_error_m, achieved_ratio, measured_error_m, point_error_m,
// surface_error_m | null (unknown: "one-way only")}, mesh {mesh_bytes,
// position_bits, quantization_error_m}, statistics {... slope_histogram
// {bin_deg, counts, area_fraction}, slope_histogram_full}, class {name,
// probability {flat, hill, obstacles}, model_version} | null, version,
// created_at(_ms), updated_at(_ms), software}.
//
// Unknown paths answer 404, known paths with another method 405 with Allow,
// unknown query parameters 400 naming them.
//
// Tokens and roles (DESIGN.md): every route but /healthz needs
// "Authorization: Bearer <token>" with a token made by `atlas token create`
// (the scheme is case-insensitive; exactly one header with exactly one
// token). Roles:
//   operator  every read route above (GET, HEAD, POST /v1/elevation)
//   admin     every read route, the admin routes (DEM, pose edits,
//             deletes, compaction), and pushing scans for any rover
//   rover     pushing scans and reading their records (GET /v1/scans/{id},
//             its long poll included), and only scans whose rover_id is the
//             token's name, up to an optional "@label": a rover token
//             named "rover-1" or "rover-1@2027-03" pushes for rover-1
//             (the label lets a rover get a new token: names stay taken
//             after a revocation)
// In that order the router answers, before any handler runs:
//   400 (field "target", or the parameter's name) for a request target that
//       carries a credential: a query parameter named access_token, token,
//       api_key, ... or anything shaped like a token ("ta_" + 43 base64url
//       characters), percent-encoded or not. Never looked up; revoke it.
//   404 / 405 for the path and method, as above.
//   401 for a missing, repeated, malformed, unknown or revoked token: one
//       body for all of them (field "authorization") and the header
//       WWW-Authenticate: Bearer realm="terrain-atlas".
//   403 (field "authorization") for a valid token whose role the route
//       does not take, naming the roles it does.
// None of these reads the body: Service::admit gives them from a request's
// header alone, and atlasd sends them before it reads a byte of the body
// (then closes the connection), so a caller without the right token cannot
// make the server hold an upload.
// With ServiceOptions::allow_anonymous_reads a read route answers a
// request without an Authorization header, and any valid token of any role;
// a token that is sent is still checked (a bad one is 401, never anonymous).
// A handler sees the caller in Call::caller (api/src/handlers.hpp): set for
// every request that sent a valid token, empty for an anonymous read. The
// router checks the role of a push but cannot know the scan's rover id: the
// push handler calls mayPushFor (api/src/auth.hpp), 403 ("rover_id") when a
// rover token pushes another rover's scan. Tokens are never logged or
// echoed: no error quotes the Authorization header.

#include <chrono>
#include <cstddef>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "ta/api/http.hpp"
#include "ta/api/ingest_queue.hpp"
#include "ta/api/metrics.hpp"
#include "ta/meshing/triangulate.hpp"
#include "ta/storage/atlas.hpp"

namespace ta::api {

inline constexpr std::size_t kMaxElevationPoints = 10000;
inline constexpr std::int64_t kMaxScanWaitMs = 60000;
inline constexpr std::size_t kMaxScanMetaBytes = 64 << 10;
// The region products' bounds (api/src/region.cpp): past one, 413 naming the
// parameter, before anything is decoded.
inline constexpr double kMaxRegionAreaM2 = 250000;           // the box (500 m x 500 m)
inline constexpr std::size_t kMaxRegionSubmaps = 2000;       // submaps merged into a mesh
inline constexpr std::size_t kMaxRegionTriangles = 4000000;  // triangles of a mesh
inline constexpr std::size_t kMaxRegionDemCells = 4194304;   // cells of a DEM (2048 x 2048)
inline constexpr double kMinRegionDemCellM = 0.01;           // the finest DEM cell

struct ServiceInfo {
  std::string version;     // program version, reported by /healthz
  std::string atlas_path;  // the atlas file served
};

// One method of one route of the router's table.
struct RouteInfo {
  std::string pattern;  // "/v1/submaps/{}": each "{}" matches one path segment
  std::string method;   // "GET", "POST", ... (HEAD is answered wherever GET is)
  std::string access;   // who may call it: "public", "read", "read-own", "rover" or "admin"
};

// Every route and method the service answers, in table order, so that tests
// can hold the OpenAPI document to it.
std::vector<RouteInfo> routeTable();

// The OpenAPI 3.1 document that GET /openapi.json serves (api/openapi.json,
// embedded at build time), as JSON text.
std::string_view openApiDocument();

struct ServiceOptions {
  // true: read routes answer requests without a token (a local operator's
  // console on a trusted network, `atlasd --allow-anonymous-reads`). Off by
  // default: the atlas is not public.
  bool allow_anonymous_reads = false;
  // The meshing pool pushed scans are handed to. Without one, pushed scans
  // are committed but nothing here meshes them (another process may:
  // `atlas ingest` resumes a queue).
  IngestQueue* ingest = nullptr;
  // The server's counters; without them /metrics has only the atlas's gauges.
  Metrics* metrics = nullptr;
  // The folder of the web viewer's bundle (index.html and assets/, as `make
  // build` writes it into the build folder's web/), served at / and
  // /assets/{file}; empty: those answer 404.
  std::string web_root = {};
  // The crop the meshing pool runs with (its max_range_m, narrowed by each
  // scan's sensor, and duplicate_angle_rad): a push that would leave fewer
  // than 3 points in directions not all on one line is refused with 422 by
  // the same rule (meshing::checkTriangulable) rather than accepted to fail.
  meshing::CropParams crop = {};
  // The most triangles a 3D Tiles content holds (GET /v1/tiles/...):
  // 1..65536 (storage/tiles.hpp kMaxTileTriangles); fewer make a deeper
  // tree of the same atlas (tests, `atlasd --tile-max-triangles`).
  std::size_t tile_max_triangles = 65536;
  // How often a long poll (GET /v1/scans/{id}?wait_ms=) reads the database
  // when no change notice woke it: the fallback for writers this process
  // does not hear (another process on a SQLite file). A notice
  // (Service::changed, HttpServer::wake) wakes it at once, so on PostgreSQL
  // and for this process's own writes the answer comes as the scan
  // settles. 1..60000 ms (`atlasd --long-poll-interval-ms`).
  std::chrono::milliseconds long_poll_interval{1000};
};

// What a request's header alone decides, before a byte of its body is read.
struct Admission {
  // Set when the header already fails: the answer handle() would give (400
  // for a credential in the target, 404, 405, 401, 403). The transport sends
  // it without reading the body, then closes the connection.
  std::optional<Response> refusal;
  // The header carried a valid token that the route takes (never with a
  // refusal), as Response::authenticated.
  bool authenticated = false;
};

class SubmapJsonCache;
class TileCache;  // api/src/tile_cache.hpp

class Service {
 public:
  // `atlas` (and options.ingest and options.metrics, when set) must outlive
  // the service.
  Service(ServiceInfo info, storage::Atlas& atlas, ServiceOptions options = {});

  // Routes the request (see above). Never throws.
  Response handle(const Request& request) const;

  // The checks of handle() that need no body, in the same order and with
  // the same answers: the credential check of the target, the route and
  // method, the token and its role. `header` is a request whose body has
  // not been read (its body is ignored). handle() makes these checks again,
  // so a request admitted here and refused there (a token revoked between
  // the two) is still refused. Never throws; may touch the database (the
  // token lookup), so not on an I/O thread.
  Admission admit(const Request& header) const;

  // A change notice (storage/change_feed.hpp) heard: frees the cache
  // entries it names (a submap's JSON, the tile tree), all of them for
  // kAnyChange, and counts it (Metrics::countNotice). Only memory: every
  // cached answer is keyed by what the database holds and checked against
  // it, notice or not. Thread-safe; never touches the database.
  void changed(std::string_view notice) const;

 private:
  // handle() without its catch: the route, its checks, the handler's call.
  // Sets the matched route pattern and whether a token was presented.
  Response dispatch(const Request& request, std::string_view& route_pattern,
                    bool& authenticated) const;

  ServiceInfo info_;
  ServiceOptions options_;
  storage::Atlas* atlas_;
  // The JSON text of submap records by key (submap_json_cache.hpp): what
  // region queries answer, made once per version of a record.
  std::shared_ptr<SubmapJsonCache> submap_json_;
  std::shared_ptr<TileCache> tiles_;  // tiles and tilesets keyed by what the atlas holds
};

}  // namespace ta::api
