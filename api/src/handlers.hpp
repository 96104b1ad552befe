#pragma once
// The route handlers behind router.cpp's table. Each one parses and
// validates its input, makes (as far as storage allows) one storage call and
// turns the result into JSON; an Error it returns becomes a problem+json
// response through problemFor (router.cpp), so a handler never builds error
// responses itself — except 428 (admin.cpp), an HTTP notion with no ErrorCode.

#include <chrono>
#include <optional>
#include <string>
#include <vector>

#include "json.hpp"
#include "query.hpp"
#include "ta/api/http.hpp"
#include "ta/api/service.hpp"
#include "ta/storage/atlas.hpp"

namespace ta::api {

// Who sent a request, from its bearer token; absent for anonymous reads.
struct Caller {
  std::string name;  // the token's name; a rover token's is ROVER_ID or ROVER_ID@LABEL (mayPushFor)
  storage::Role role = storage::Role::kOperator;
};

class SubmapJsonCache;
class TileCache;

struct Call {
  const ServiceInfo& info;
  storage::Atlas& atlas;
  const Request& request;
  const QueryParams& query;
  std::vector<std::string> captures;          // the decoded "{...}" path segments, in order
  std::optional<Caller> caller;               // set by the router's token check
  IngestQueue* ingest = nullptr;              // the meshing pool, when there is one
  const Metrics* metrics = nullptr;           // the server's counters, when there are any
  std::string_view web_root = {};             // ServiceOptions::web_root
  const meshing::CropParams* crop = nullptr;  // ServiceOptions::crop
  SubmapJsonCache* submap_json = nullptr;     // the service's, for region queries
  TileCache* tiles = nullptr;                 // the service's tile cache (tile_cache.hpp)
  std::size_t tile_max_triangles = 65536;     // ServiceOptions::tile_max_triangles
  std::chrono::milliseconds long_poll_interval{1000};  // ServiceOptions::long_poll_interval
};

using Handler = Result<Response> (*)(const Call& call);

// conditional.cpp: entity tags and 304s.
// Whether an If-None-Match value (RFC 9110 13.1.2: "*" or a list of weakly
// compared entity tags) names `etag` (quotes included).
bool noneMatchHits(std::string_view if_none_match, const std::string& etag);
// A strong entity tag of `bytes`, quotes included: it changes whenever they do.
std::string contentEtag(std::string_view bytes);
// 304 Not Modified with its validator repeated (RFC 9110 15.4.5).
Response notModified(const std::string& etag);
// The site anchor as part of a cache key ("no-site" when there is none).
std::string siteKey(const std::optional<geo::SiteAnchor>& site);

// atlas_info.cpp
Result<Response> getHealth(const Call& call);  // GET /healthz
Result<Response> getAtlas(const Call& call);   // GET /v1/atlas
Result<Response> getGraph(const Call& call);   // GET /v1/graph?submap=ID

// submaps.cpp
// The region filters of the query string (bbox, class, rover, from, to; with
// `paged`, limit and cursor too), each validated naming its parameter.
Result<storage::RegionQuery> regionQueryOf(const QueryParams& query, bool paged);
Result<Response> listSubmaps(const Call& call);    // GET /v1/submaps?bbox=...
Result<Response> getSubmap(const Call& call);      // GET /v1/submaps/{id}
Result<Response> getSubmapMesh(const Call& call);  // GET /v1/submaps/{id}/mesh

// admin.cpp: the admin writes. Each validates all of its input before its one
// storage call (one transaction), so an error changes nothing.
Result<Response> patchSubmapPose(const Call& call);  // PATCH /v1/submaps/{id}/pose
Result<Response> deleteSubmap(const Call& call);     // DELETE /v1/submaps/{id}
Result<Response> putDem(const Call& call);           // PUT /v1/dem (ESRI ASCII grid)
Result<Response> postGraphEdge(const Call& call);    // POST /v1/graph
Result<Response> deleteGraphEdge(const Call& call);  // DELETE /v1/graph/{edge_id}

// classification.cpp
Result<Response> getClassification(const Call& call);  // GET /v1/classification?bbox=...

// traverse.cpp: where a rover can drive (issue 23).
Result<Response> getCostmap(const Call& call);  // GET /v1/costmap?bbox=&cell_m=&profile=&format=
Result<Response> getRoute(const Call& call);    // GET /v1/route?from=x,y&to=x,y&profile=&unknown=
Result<Response> postRouteCheck(const Call& call);  // POST /v1/route/check {"polyline": ...}
Result<Response> listProfiles(const Call& call);    // GET /v1/profiles
Result<Response> getProfile(const Call& call);      // GET /v1/profiles/{name}
Result<Response> putProfile(const Call& call);      // PUT /v1/profiles/{name} (admin)
Result<Response> deleteProfile(const Call& call);   // DELETE /v1/profiles/{name} (admin)

// scans.cpp
// GET /v1/scans[?status=&rover_id=&limit=&cursor=]: readers see every rover's, a rover its own.
Result<Response> listScans(const Call& call);
Result<Response> getScan(const Call& call);  // GET /v1/scans/{scan_id}[?wait_ms=]
// POST /v1/scans/{scan_id}/remesh (admin): a kept raw scan meshed again
// through the queue, with the pool's parameters or the body's.
Result<Response> postScanRemesh(const Call& call);
Result<Response> putScan(const Call& call);  // PUT /v1/scans/{scan_id} (multipart: meta, points)

// metrics.cpp
Result<Response> getMetrics(const Call& call);  // GET /metrics

// elevation.cpp
Result<Response> getElevation(const Call& call);   // GET /v1/elevation?x=&y=
Result<Response> postElevation(const Call& call);  // POST /v1/elevation {"points": [[x, y], ...]}

// ogc.cpp: OGC API - Features over the submaps (GeoJSON, site frame W)
Result<Response> getOgcLanding(const Call& call);      // GET /v1/ogc
Result<Response> getOgcConformance(const Call& call);  // GET /v1/ogc/conformance
Result<Response> getOgcCollections(const Call& call);  // GET /v1/ogc/collections
Result<Response> getOgcCollection(const Call& call);   // GET /v1/ogc/collections/{collectionId}
Result<Response> getOgcItems(const Call& call);  // GET /v1/ogc/collections/{collectionId}/items
Result<Response> getOgcItem(
    const Call& call);  // GET /v1/ogc/collections/{collectionId}/items/{featureId}

// openapi.cpp: the API definition, embedded at build time from api/openapi.json
Result<Response> getOpenApi(const Call& call);  // GET /openapi.json

// static_files.cpp: the web viewer from ServiceOptions::web_root (public)
Result<Response> getViewerIndex(const Call& call);  // GET /  (index.html)
Result<Response> getViewerAsset(const Call& call);  // GET /assets/{file}

// dem.cpp
Result<Response> getDem(const Call& call);  // GET /v1/dem (ESRI ASCII grid)

// site.cpp: the site anchor
Result<Response> getSite(const Call& call);  // GET /v1/site
Result<Response> putSite(const Call& call);  // PUT /v1/site (admin)
// The anchor as GET /v1/site shows it (without the WKT), with PROJ's names
// of its CRS. Errors: kInvalid for a stored anchor PROJ no longer reads.
Result<Json> siteJson(const geo::SiteAnchor& site);

// region.cpp: region products
Result<Response> getRegionMesh(const Call& call);  // GET /v1/region/mesh?bbox=...
Result<Response> getRegionDem(const Call& call);   // GET /v1/region/dem?bbox=...&cell_m=...

// tiles.cpp: 3D Tiles 1.1 over the atlas
Result<Response> getTileset(const Call& call);  // GET /v1/tiles/tileset.json
Result<Response> getTile(const Call& call);     // GET /v1/tiles/{level}/{x}/{y}/{part}.glb

}  // namespace ta::api
