// 3D Tiles 1.1 over the atlas: GET /v1/tiles/tileset.json and its tiles'
// contents GET /v1/tiles/{level}/{x}/{y}/{part}.glb, the leaves' of the 1.5 cm
// meshes, the inner tiles' of the stored levels of detail (storage/tiles.hpp
// makes the tree and the contents; export.hpp's one GLB writer encodes them).
//
// Frames. Every tile's content and bounding box are in the site frame W. The
// GLB writer puts W's z-up into glTF's y-up in the node matrix, and 3D Tiles
// turns a content's glTF y-up back into z-up at load (3D Tiles 1.1, "glTF
// transforms": the fixed rotation about x), so the contents land in W as
// the boxes say. Only the root's `transform` places W on the body: T_BW
// (geo/site.hpp siteToBodyFixed, PROJ) to EPSG:4978 on Earth or to the
// body's IAU_2015 body-fixed geocentric frame on Mars and the Moon; without
// a site anchor the root has no transform (W stays a local frame).
//
// Caching. Both answers carry an ETag made of what the database holds, never
// of this process (tile_cache.hpp): the tileset's of every submap's id,
// version and creation time, the site and the content budget; a tile's of
// those of the submaps whose footprint touches its square (tiles.hpp
// submapsTouching), so a new submap or a pose edit changes exactly the
// tiles its old or new footprint meets. A matching If-None-Match is 304.
// Tiles are answered with Cache-Control: no-cache (revalidate each time:
// their URIs stay while their content changes).

#include "ta/storage/tiles.hpp"

#include <cstdio>
#include <optional>
#include <string>
#include <vector>

#include "handlers.hpp"
#include "json.hpp"
#include "query.hpp"
#include "ta/core/version.hpp"
#include "ta/geo/site.hpp"
#include "ta/storage/export.hpp"
#include "tile_cache.hpp"

namespace ta::api {
namespace {

// The submaps' part of a key: what each is, as the database holds it (ids
// may be reused after a delete, creation times are not).
std::string versionsKey(const std::vector<storage::SubmapVersion>& versions) {
  std::string key;
  for (const auto& v : versions) {
    key += std::to_string(v.id.value) + ":" + std::to_string(v.version) + ":" +
           std::to_string(v.created_at_ms) + ",";
  }
  return key;
}

std::vector<storage::SubmapVersion> versionsOf(const std::vector<storage::SubmapRecord>& records) {
  std::vector<storage::SubmapVersion> out;
  for (const auto& r : records) out.push_back({r.id, r.version, r.created_at_ms, r.box_w});
  return out;
}

// Tiles are revalidated on every use: their tags change with the submaps.
Response notModifiedAnswer(const std::string& etag) {
  Response r = notModified(etag);
  r.headers.emplace_back("Cache-Control", "no-cache");
  return r;
}

// 3D Tiles' box: centre, then the three half-axes (x, y, z), in the tile's
// frame (W). storage's boxes have a margin already (tiles.hpp), so no axis
// has zero extent.
Json boxJson(const storage::Box3& b) {
  const Eigen::Vector3d c = 0.5 * (b.min_m + b.max_m);
  const Eigen::Vector3d h = 0.5 * (b.max_m - b.min_m);
  return Json::array({c.x(), c.y(), c.z(), h.x(), 0.0, 0.0, 0.0, h.y(), 0.0, 0.0, 0.0, h.z()});
}

Json tileJson(const storage::TileNode& n) {
  Json t = {{"boundingVolume", {{"box", boxJson(n.box_w)}}},
            {"geometricError", n.geometric_error_m}};
  const std::string base = n.key.path() + "/";
  if (n.parts == 1) {
    t["content"] = {{"uri", base + "0.glb"}};
  } else if (n.parts > 1) {
    Json contents = Json::array();
    for (std::size_t p = 0; p < n.parts; ++p)
      contents.push_back({{"uri", base + std::to_string(p) + ".glb"}});
    t["contents"] = std::move(contents);
  }
  if (!n.children.empty()) {
    Json children = Json::array();
    for (const auto& c : n.children) children.push_back(tileJson(c));
    t["children"] = std::move(children);
  }
  return t;
}

Result<Json> tilesetJson(const storage::TileTree& tree,
                         const std::optional<geo::SiteAnchor>& site) {
  Json root = {{"boundingVolume", {{"box", boxJson(tree.box_w)}}},
               {"geometricError", tree.geometric_error_m},
               {"refine", "REPLACE"}};
  if (site) {
    TA_ASSIGN_OR_RETURN(const Eigen::Matrix4d T_BW, geo::siteToBodyFixed(*site));
    Json m = Json::array();
    for (int col = 0; col < 4; ++col) {
      for (int row = 0; row < 4; ++row) m.push_back(T_BW(row, col));  // column-major
    }
    root["transform"] = std::move(m);
  }
  Json children = Json::array();
  for (const auto& n : tree.top) children.push_back(tileJson(n));
  root["children"] = std::move(children);
  Json asset = {{"version", "1.1"},
                {"generator", std::string("terrain-atlas ") + std::string(kVersion)}};
  Json out = {{"asset", std::move(asset)},
              {"geometricError", tree.geometric_error_m},
              {"root", std::move(root)}};
  // Where W is, for a client that wants the site's own frame back.
  out["extras"] = {{"frame", "site frame W (x east, y north, z up, metres)"},
                   {"triangles", tree.triangles}};
  if (site) out["extras"]["site_crs"] = site->crs;
  return out;
}

storage::TileParams paramsOf(const Call& call) {
  storage::TileParams params;
  params.max_triangles = call.tile_max_triangles;
  return params;
}

// The atlas's submaps as the tree was made of them, and the tree.
struct AtlasState {
  std::vector<storage::SubmapVersion> versions;
  std::shared_ptr<const storage::TileTree> tree;
};

// The tree of the atlas's current submaps: from the cache when their ids,
// versions and creation times (a light read) are those it was built of,
// else built from their records and kept under the records' own key (a
// write between the two reads only makes this answer the newer state).
Result<AtlasState> currentTree(const Call& call) {
  AtlasState state;
  TA_ASSIGN_OR_RETURN(state.versions, call.atlas.submapVersions());
  const std::string budget = std::to_string(call.tile_max_triangles) + "|";
  if (call.tiles != nullptr) state.tree = call.tiles->tree(budget + versionsKey(state.versions));
  if (state.tree) return state;
  TA_ASSIGN_OR_RETURN(const auto records, storage::allSubmaps(call.atlas, {}));
  TA_ASSIGN_OR_RETURN(auto tree, storage::buildTileTree(call.atlas, records, paramsOf(call)));
  state.versions = versionsOf(records);
  state.tree = std::make_shared<const storage::TileTree>(std::move(tree));
  if (call.tiles != nullptr) call.tiles->putTree(budget + versionsKey(state.versions), state.tree);
  return state;
}

}  // namespace

Result<Response> getTileset(const Call& call) {
  TA_RETURN_IF_ERROR(call.query.allowOnly({}));
  TA_ASSIGN_OR_RETURN(const auto state, currentTree(call));
  if (state.tree->top.empty())
    return Error::notFound("tiles", "the atlas holds no submap yet: no tiles to show");
  TA_ASSIGN_OR_RETURN(const auto site, call.atlas.site());
  const std::string etag = contentEtag("tileset|" + std::string(kVersion) + "|" +
                                       std::to_string(call.tile_max_triangles) + "|" +
                                       siteKey(site) + "|" + versionsKey(state.versions));
  if (noneMatchHits(call.request.header("if-none-match"), etag)) return notModifiedAnswer(etag);
  std::string body;
  if (auto cached = call.tiles ? call.tiles->bytes(etag) : std::nullopt; cached) {
    body = std::move(*cached);
  } else {
    TA_ASSIGN_OR_RETURN(const Json j, tilesetJson(*state.tree, site));
    body = j.dump();
    if (call.tiles != nullptr) call.tiles->putBytes(etag, body);
  }
  Response r;
  r.content_type = "application/json";
  r.body = std::move(body);
  r.headers.emplace_back("ETag", etag);
  r.headers.emplace_back("Cache-Control", "no-cache");
  return r;
}

Result<Response> getTile(const Call& call) {
  TA_RETURN_IF_ERROR(call.query.allowOnly({}));
  storage::TileKey key;
  TA_ASSIGN_OR_RETURN(const auto level,
                      parseInteger(call.captures[0], "level", 0, storage::kMaxTileLevel));
  key.level = static_cast<int>(level);
  constexpr std::int64_t kMaxIndex = std::int64_t{1} << 40;
  TA_ASSIGN_OR_RETURN(key.x, parseInteger(call.captures[1], "x", -kMaxIndex, kMaxIndex));
  TA_ASSIGN_OR_RETURN(key.y, parseInteger(call.captures[2], "y", -kMaxIndex, kMaxIndex));
  const std::string& last = call.captures[3];
  const std::string suffix = ".glb";
  if (last.size() <= suffix.size() ||
      last.compare(last.size() - suffix.size(), suffix.size(), suffix) != 0) {
    return Error::notFound("part", "a tile's content is {part}.glb, not " + quoteInput(last));
  }
  TA_ASSIGN_OR_RETURN(const auto part, parseInteger(last.substr(0, last.size() - suffix.size()),
                                                    "part", 0, std::int64_t{1} << 20));
  TA_ASSIGN_OR_RETURN(const auto state, currentTree(call));
  const storage::TileNode* node = storage::findTile(*state.tree, key);
  if (node == nullptr || static_cast<std::size_t>(part) >= node->parts) {
    return Error::notFound("tile", "the tileset has no content " + key.path() + "/" +
                                       std::to_string(part) + ".glb (ask tileset.json again)");
  }
  std::vector<storage::SubmapVersion> touching;
  for (const auto& v : state.versions) {
    if (storage::footprintMeets(v.box_w, key)) touching.push_back(v);
  }
  const auto etagOf = [&](const std::vector<storage::SubmapVersion>& made_of) {
    return contentEtag("tile|" + std::string(kVersion) + "|" +
                       std::to_string(call.tile_max_triangles) + "|" + key.path() + "/" +
                       std::to_string(part) + "|" + versionsKey(made_of));
  };
  std::string etag = etagOf(touching);
  if (noneMatchHits(call.request.header("if-none-match"), etag)) return notModifiedAnswer(etag);
  std::string bytes;
  if (auto cached = call.tiles ? call.tiles->bytes(etag) : std::nullopt; cached) {
    bytes = std::move(*cached);
  } else {
    // The records of the submaps near the tile (the R*Tree's float boxes may
    // add a neighbour; submapsTouching keeps the exact ones).
    storage::RegionQuery near;
    near.box = key.square();
    TA_ASSIGN_OR_RETURN(const auto candidates, storage::allSubmaps(call.atlas, near));
    const auto records = storage::submapsTouching(candidates, key);
    etag = etagOf(versionsOf(records));  // what the bytes are made of, should a write have come
    TA_ASSIGN_OR_RETURN(const auto mesh,
                        node->leaf()
                            ? storage::tileContent(call.atlas, records, key,
                                                   static_cast<std::size_t>(part), paramsOf(call))
                            : storage::innerTileContent(call.atlas, records, key, node->picks));
    TA_ASSIGN_OR_RETURN(bytes, storage::encodeExportMesh(mesh, storage::ExportFormat::kGlb, {}));
    if (call.tiles != nullptr) call.tiles->putBytes(etag, bytes);
  }
  Response r;
  r.content_type = "model/gltf-binary";
  r.body = std::move(bytes);
  r.headers.emplace_back("ETag", etag);
  r.headers.emplace_back("Cache-Control", "no-cache");
  return r;
}

}  // namespace ta::api
