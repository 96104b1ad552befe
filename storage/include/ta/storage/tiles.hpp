#pragma once
// 3D Tiles over the atlas (GET /v1/tiles/...): a quadtree of tiles over the
// site's submaps, each leaf's content the submaps' stored 1.5 cm meshes in
// the site frame W, at most max_triangles triangles a content.
//
// The grid. A tile is a square of W's xy plane, addressed (level, x, y): its
// edge is kTopTileM / 2^level metres and it covers [x e, (x + 1) e) x
// [y e, (y + 1) e) (half-open). The grid is anchored at W's origin, not at
// the atlas's extent, so a tile's address and content depend only on the
// submaps near it: a new submap far away changes none of them. The
// top-level tiles (level 0) that hold a triangle are the root's children.
//
// Which triangle goes where. Every triangle of every submap, at its current
// pose, belongs to the one tile of each level whose square holds its
// centroid (in W, double). No triangle is cut or repeated, so a content's
// triangle count is exact; its vertices may reach past the square by under
// a triangle, and a tile's bounding box (box_w) is that of its triangles'
// vertices grown by kTileBoxMarginM on every side (an inner tile's: the
// union of its children's), so it contains its content and its children.
//
// The tree. A tile holding more than max_triangles triangles is split into
// its four children (the empty ones left out), down to kMaxTileLevel; a tile
// at or under the budget is a leaf. A leaf at kMaxTileLevel that still holds
// more (a pile of submaps over one spot) has several contents ("parts"),
// each at most max_triangles triangles, in the order below.
//
// Geometric error (metres). A leaf's is the largest, over the submaps whose
// triangles it holds, of their stored measured two-sided error
// (SubmapRecord::measured_error_m, the 1.5 cm level) plus their Draco
// quantization bound (the tile's GLB is quantized again within it,
// export.hpp encodeExportMesh), and never under kMinTileErrorM.
//
// Inner tiles show the stored levels of detail (schema/0010). A level's
// error here is its guaranteed two-sided error plus its quantization bound
// (SubmapLevel::measuredErrorM() + quantization_error_m, as for a leaf). An
// inner tile's error budget is kInnerTileErrorPerEdge of its edge; for each
// submap touching its square (submapsTouching), of its stored coarse levels
// whose error is over the children's largest (so the error grows up the
// tree), the coarsest within the budget, else the finest of them. The
// content is those levels' triangles whose centroid is in the square (the
// same rule as a leaf's, so sibling contents never repeat a triangle), and
// the tile's geometric error the largest of their errors: over the
// children's, within the budget where the levels allow. A tile has no
// content (3D Tiles allows it), and the geometric error of showing nothing
// over its box (its diagonal, at least twice its children's), when a submap
// touching it has no level coarser than its children show (one stored
// before levels or with levels off, whose terrain this leaves out of the
// far view rather than show the tile without it), or when the levels' triangles
// there are over max_triangles. An inner tile's box also holds its content.

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "ta/core/result.hpp"
#include "ta/storage/atlas.hpp"
#include "ta/storage/export.hpp"
#include "ta/storage/records.hpp"

namespace ta::storage {

inline constexpr double kTopTileM = 256;                 // the edge of a level-0 tile
inline constexpr int kMaxTileLevel = 14;                 // 256 m / 2^14: 1.6 cm
inline constexpr std::size_t kMaxTileTriangles = 65536;  // a content's most triangles
inline constexpr double kMinTileErrorM = 1e-4;           // no tile claims to be exact
inline constexpr double kTileBoxMarginM = 0.0005;        // a leaf's box past its vertices
// An inner tile's error budget, per metre of its edge: 0.125 m at 8 m, 1 m at 64 m.
inline constexpr double kInnerTileErrorPerEdge = 1.0 / 64;

struct TileKey {
  int level = 0;
  std::int64_t x = 0, y = 0;

  double edgeM() const;  // kTopTileM / 2^level
  // The square in W, z unbounded (its max x and y are not inside it).
  Box3 square() const;
  // "level/x/y", as the tiles' URIs spell it.
  std::string path() const;
};

// The level an inner tile shows of one submap.
struct InnerTilePick {
  SubmapId id;
  double level_max_error_m = 0;  // the stored level's promise (SubmapLevel::max_error_m)
  double error_m = 0;            // its measuredErrorM() + quantization_error_m
};

struct TileNode {
  TileKey key;
  Box3 box_w;  // of its content's vertices, or its children's boxes
  double geometric_error_m = 0;
  std::size_t triangles = 0;  // the triangles whose centroid is in its square
  // Contents: ceil(triangles / max_triangles) for a leaf; 1 or 0 for an
  // inner tile, as it shows levels of detail or nothing.
  std::size_t parts = 0;
  std::vector<InnerTilePick> picks;  // an inner tile's content: per submap, ascending id
  std::vector<TileNode> children;
  bool leaf() const { return children.empty(); }
};

struct TileTree {
  std::vector<TileNode> top;  // level-0 tiles holding a triangle, by x then y
  Box3 box_w;                 // their union
  double geometric_error_m = 0;
  std::size_t triangles = 0;
};

struct TileParams {
  std::size_t max_triangles = kMaxTileTriangles;  // 1..kMaxTileTriangles
};

// The tree over `records` (every submap of the atlas, as allSubmaps lists
// them): each submap's mesh decoded and placed at its pose (above). An
// atlas without submaps gives an empty tree (no top tiles). Errors:
// kInvalid ("max_triangles") outside 1..kMaxTileTriangles; kCorrupt naming
// a submap whose mesh fails its checksum or decode.
Result<TileTree> buildTileTree(Atlas& atlas, const std::vector<SubmapRecord>& records,
                               const TileParams& params);

// The tile of `tree` at `key`, or nullptr when the tree has none there.
const TileNode* findTile(const TileTree& tree, const TileKey& key);

// Whether a footprint (box_w in x and y, closed) meets the tile's square.
bool footprintMeets(const Box3& box_w, const TileKey& key);

// The submaps of `records` whose footprint (box_w in x and y, closed) meets
// the tile's square: every submap that can hold a triangle of the tile, so
// what its content (and its ETag) is made of. A pose edit or a new submap
// touches exactly the tiles whose square meets its old or new footprint.
std::vector<SubmapRecord> submapsTouching(const std::vector<SubmapRecord>& records,
                                          const TileKey& key);

// A leaf's content `part` in W: the triangles of `touching` (as
// submapsTouching gives them) whose centroid lies in the tile's square, in
// ascending submap id and then triangle order, the part-th run of
// max_triangles of them. Errors: kNotFound ("tile") when that run is empty;
// kCorrupt naming a submap.
Result<MeshExport> tileContent(Atlas& atlas, const std::vector<SubmapRecord>& touching,
                               const TileKey& key, std::size_t part, const TileParams& params);

// An inner tile's content in W: of each submap of `touching` (as
// submapsTouching gives them) that `picks` names (TileNode::picks), the
// triangles of that stored level whose centroid lies in the tile's square,
// in ascending submap id and then triangle order; quantization_error_m and
// the level fields those of the levels. Errors: kNotFound ("tile") when no
// triangle is left; kConflict ("tile") when a submap no longer has the
// level picked (the tree is older than the atlas: ask tileset.json again);
// kCorrupt naming a submap's level.
Result<MeshExport> innerTileContent(Atlas& atlas, const std::vector<SubmapRecord>& touching,
                                    const TileKey& key, const std::vector<InnerTilePick>& picks);

}  // namespace ta::storage
