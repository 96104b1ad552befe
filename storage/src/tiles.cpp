// The 3D Tiles quadtree over the submaps and its leaves' contents (tiles.hpp).
#include "ta/storage/tiles.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <map>
#include <utility>

#include "ta/terrain/merge.hpp"

namespace ta::storage {
namespace {

std::optional<TerrainClass> tileClassOf(const SubmapRecord& r) {
  if (!r.classification) return std::nullopt;
  return r.classification->terrain_class;
}

// A stored level of detail of a submap in W at its pose (tiles.hpp).
struct PlacedLevel {
  SubmapLevel level;
  double error_m = 0;  // level.measuredErrorM() + its quantization bound
  terrain::MergedMesh mesh;
  std::vector<Eigen::Vector2d> centroids;
};

// A submap's mesh in W at its pose, with its triangles' centroids, and its
// coarse levels likewise (finest first).
struct PlacedSubmap {
  const SubmapRecord* record = nullptr;
  terrain::MergedMesh mesh;
  std::vector<Eigen::Vector2d> centroids;
  std::vector<PlacedLevel> levels;
};

Error namedFor(Error e, SubmapId id) {
  const std::string where = "submap " + std::to_string(id.value);
  if (e.where.find("submap") == std::string::npos) e.where = where + ": " + e.where;
  return e;
}

void place(const Mesh& mesh_s, const SubmapRecord& r, terrain::MergedMesh& mesh,
           std::vector<Eigen::Vector2d>& centroids) {
  terrain::appendPart(mesh, mesh_s, r.T_WS, r.id.value, tileClassOf(r), terrain::MeshFrame::kSite);
  centroids.reserve(mesh.triangles.size());
  for (const auto& t : mesh.triangles) {
    const Eigen::Vector3d c =
        (mesh.vertices[t[0]] + mesh.vertices[t[1]] + mesh.vertices[t[2]]) / 3.0;
    centroids.emplace_back(c.x(), c.y());
  }
}

// The stored level `level` of submap `id` (as submapLevels lists it), read
// by its guaranteed error: the coarsest level within that is this one
// unless a coarser level claims no more (then not, and nullopt).
Result<std::optional<Atlas::LevelMesh>> levelMeshOf(Atlas& atlas, SubmapId id,
                                                    const SubmapLevel& level) {
  auto got = atlas.submapLevelMesh(id, level.measuredErrorM());
  if (!got.ok()) return namedFor(got.error(), id);
  if (!got->level.coarse || got->level.max_error_m != level.max_error_m)
    return std::optional<Atlas::LevelMesh>();
  return std::optional<Atlas::LevelMesh>(std::move(got).value());
}

Result<PlacedSubmap> placeSubmap(Atlas& atlas, const SubmapRecord& r, bool with_levels) {
  auto mesh_s = atlas.submapMesh(r.id);
  if (!mesh_s.ok()) return namedFor(mesh_s.error(), r.id);
  PlacedSubmap out;
  out.record = &r;
  place(*mesh_s, r, out.mesh, out.centroids);
  if (!with_levels) return out;
  auto levels = atlas.submapLevels(r.id);
  if (!levels.ok()) return namedFor(levels.error(), r.id);
  for (const SubmapLevel& level : *levels) {
    if (!level.coarse) continue;
    TA_ASSIGN_OR_RETURN(auto got, levelMeshOf(atlas, r.id, level));
    if (!got) continue;
    PlacedLevel& l = out.levels.emplace_back();
    l.level = got->level;
    l.error_m = got->level.measuredErrorM() + got->level.quantization_error_m;
    place(got->mesh_s, r, l.mesh, l.centroids);
  }
  return out;
}

// The tile index of coordinate v at a level of edge `edge_m`: the same
// arithmetic for the tree and for the contents, so both agree on every
// triangle (edges are powers of two, so a child's index halves exactly).
std::int64_t cellOf(double v, double edge_m) {
  return static_cast<std::int64_t>(std::floor(v / edge_m));
}

bool inTile(const Eigen::Vector2d& c, const TileKey& key) {
  const double e = key.edgeM();
  return cellOf(c.x(), e) == key.x && cellOf(c.y(), e) == key.y;
}

// Appends to `out` the triangles of `in` (one part, placed) whose centroid
// is in `key`, from the `skip`-th such on and at most `take` of them, with
// their per-triangle values and their vertices' intensity and colour
// (MergedMesh's rules for parts without); returns how many it saw in the
// tile (skipped ones included, up to skip + take).
std::size_t appendInTile(terrain::MergedMesh& out, const terrain::MergedMesh& in,
                         const std::vector<Eigen::Vector2d>& centroids, const TileKey& key,
                         std::size_t skip, std::size_t take) {
  std::vector<std::uint32_t> remap(in.vertices.size(), UINT32_MAX);
  std::vector<std::uint32_t> from;  // the vertex of `in` each appended one is
  const std::size_t first_vertex = out.vertices.size();
  std::size_t seen = 0;
  for (std::size_t t = 0; t < centroids.size() && seen < skip + take; ++t) {
    if (!inTile(centroids[t], key)) continue;
    if (seen++ < skip) continue;
    Triangle tri = in.triangles[t];
    for (auto& v : tri) {
      if (remap[v] == UINT32_MAX) {
        remap[v] = static_cast<std::uint32_t>(out.vertices.size());
        out.vertices.push_back(in.vertices[v]);
        from.push_back(v);
      }
      v = remap[v];
    }
    out.triangles.push_back(tri);
    out.face_part.push_back(in.face_part[t]);
    out.face_class.push_back(in.face_class[t]);
    out.face_slope_deg.push_back(in.face_slope_deg[t]);
  }
  if (from.empty()) return seen;
  if (!in.vertex_intensity.empty() || !out.vertex_intensity.empty()) {
    constexpr float kNone = std::numeric_limits<float>::quiet_NaN();
    out.vertex_intensity.resize(first_vertex, kNone);
    for (const auto v : from)
      out.vertex_intensity.push_back(in.vertex_intensity.empty() ? kNone : in.vertex_intensity[v]);
  }
  std::vector<Rgb> colour;
  if (!in.vertex_colour.empty() && !in.colour_missing) {
    colour.reserve(from.size());
    for (const auto v : from) colour.push_back(in.vertex_colour[v]);
  }
  terrain::appendVertexColour(out, first_vertex, colour, in.colour_bits);
  return seen;
}

struct TriRef {
  std::uint32_t submap;  // index into the placed submaps
  std::uint32_t triangle;
};

double leafErrorOf(const SubmapRecord& r) {
  return std::max(kMinTileErrorM, r.measured_error_m + r.quantization_error_m);
}

double diagonalOf(const Box3& b) {
  if (b.empty()) return 0;
  return (b.max_m - b.min_m).norm();
}

class TreeBuilder {
 public:
  TreeBuilder(const std::vector<PlacedSubmap>& placed, const std::vector<SubmapRecord>& records,
              const TileParams& params)
      : placed_(placed), records_(records), params_(params) {}

  TileNode build(const TileKey& key, const std::vector<TriRef>& refs) const {
    TileNode node;
    node.key = key;
    node.triangles = refs.size();
    if (refs.size() > params_.max_triangles && key.level < kMaxTileLevel) {
      std::map<std::pair<std::int64_t, std::int64_t>, std::vector<TriRef>> quarters;
      const double child_edge = key.edgeM() / 2;
      for (const auto& ref : refs) {
        const auto& c = placed_[ref.submap].centroids[ref.triangle];
        quarters[{cellOf(c.x(), child_edge), cellOf(c.y(), child_edge)}].push_back(ref);
      }
      double children_error = 0;
      for (const auto& [xy, child_refs] : quarters) {
        node.children.push_back(build({key.level + 1, xy.first, xy.second}, child_refs));
        const TileNode& child = node.children.back();
        children_error = std::max(children_error, child.geometric_error_m);
        node.box_w.extend(child.box_w.min_m);
        node.box_w.extend(child.box_w.max_m);
      }
      std::vector<std::uint32_t> present;  // the submaps with triangles in the tile
      for (const auto& ref : refs) {
        if (present.empty() || present.back() != ref.submap) present.push_back(ref.submap);
      }
      std::sort(present.begin(), present.end());
      present.erase(std::unique(present.begin(), present.end()), present.end());
      if (!chooseLevels(node, present, children_error)) {
        // Nothing shown: the error of drawing nothing over the box.
        const double box_error = std::max(diagonalOf(node.box_w), key.edgeM());
        node.geometric_error_m = std::max(box_error, 2 * children_error);
      }
      return node;
    }
    node.parts = (refs.size() + params_.max_triangles - 1) / params_.max_triangles;
    node.geometric_error_m = kMinTileErrorM;
    std::uint32_t last_submap = UINT32_MAX;
    for (const auto& ref : refs) {
      const PlacedSubmap& p = placed_[ref.submap];
      for (const auto v : p.mesh.triangles[ref.triangle]) node.box_w.extend(p.mesh.vertices[v]);
      if (ref.submap != last_submap) {
        node.geometric_error_m = std::max(node.geometric_error_m, leafErrorOf(*p.record));
        last_submap = ref.submap;
      }
    }
    // Half a millimetre on every side: a flat content's box would have no
    // thickness, which some clients take as degenerate. Inner boxes are
    // unions of these, so they still hold every child.
    node.box_w.min_m.array() -= kTileBoxMarginM;
    node.box_w.max_m.array() += kTileBoxMarginM;
    return node;
  }

 private:
  // The placed submap of `id` (placed_ is in ascending id order), or null.
  const PlacedSubmap* placedOf(SubmapId id) const {
    const auto it = std::lower_bound(
        placed_.begin(), placed_.end(), id.value,
        [](const PlacedSubmap& p, std::int64_t v) { return p.record->id.value < v; });
    return it != placed_.end() && it->record->id == id ? &*it : nullptr;
  }

  // An inner tile's levels (tiles.hpp): fills node's picks, parts, error and
  // box and returns true, or returns false (nothing changed) when it shows
  // nothing. `present`: the placed submaps with triangles in the tile.
  bool chooseLevels(TileNode& node, const std::vector<std::uint32_t>& present,
                    double children_error_m) const {
    const double budget_m = kInnerTileErrorPerEdge * node.key.edgeM();
    std::vector<InnerTilePick> picks;
    Box3 content;
    std::size_t triangles = 0;
    double error_m = 0;
    for (const SubmapRecord& r : submapsTouching(records_, node.key)) {
      const PlacedSubmap* p = placedOf(r.id);
      if (p == nullptr) continue;
      const auto index = static_cast<std::uint32_t>(p - placed_.data());
      // Of the levels over the children's error, the coarsest within the
      // budget, else the finest.
      const PlacedLevel* best = nullptr;
      for (const PlacedLevel& l : p->levels) {
        if (!(l.error_m > children_error_m)) continue;
        const bool within = l.error_m <= budget_m;
        if (best == nullptr) {
          best = &l;
        } else if (within ? l.error_m > best->error_m || best->error_m > budget_m
                          : best->error_m > budget_m && l.error_m < best->error_m) {
          best = &l;
        }
      }
      if (best == nullptr) {
        // A submap the children show that has no coarser level: the tile
        // would leave its terrain out.
        if (std::binary_search(present.begin(), present.end(), index)) return false;
        continue;
      }
      std::size_t in_tile = 0;
      for (std::size_t t = 0; t < best->centroids.size(); ++t) {
        if (!inTile(best->centroids[t], node.key)) continue;
        ++in_tile;
        for (const auto v : best->mesh.triangles[t]) content.extend(best->mesh.vertices[v]);
      }
      if (in_tile == 0) continue;
      triangles += in_tile;
      if (triangles > params_.max_triangles) return false;
      picks.push_back({r.id, best->level.max_error_m, best->error_m});
      error_m = std::max(error_m, best->error_m);
    }
    if (picks.empty()) return false;
    node.picks = std::move(picks);
    node.parts = 1;
    node.geometric_error_m = error_m;
    content.min_m.array() -= kTileBoxMarginM;
    content.max_m.array() += kTileBoxMarginM;
    node.box_w.extend(content.min_m);
    node.box_w.extend(content.max_m);
    return true;
  }

  const std::vector<PlacedSubmap>& placed_;
  const std::vector<SubmapRecord>& records_;
  const TileParams& params_;
};

const TileNode* findIn(const std::vector<TileNode>& nodes, const TileKey& key) {
  for (const auto& n : nodes) {
    const int shift = key.level - n.key.level;
    if (shift < 0) continue;
    // n is key's ancestor (or key) when key's indices halve down to n's.
    if ((key.x >> shift) != n.key.x || (key.y >> shift) != n.key.y) continue;
    if (shift == 0) return &n;
    return findIn(n.children, key);
  }
  return nullptr;
}

}  // namespace

double TileKey::edgeM() const {
  return std::ldexp(kTopTileM, -level);
}

Box3 TileKey::square() const {
  const double e = edgeM();
  return Box3::of2d(static_cast<double>(x) * e, static_cast<double>(y) * e,
                    static_cast<double>(x + 1) * e, static_cast<double>(y + 1) * e);
}

std::string TileKey::path() const {
  return std::to_string(level) + "/" + std::to_string(x) + "/" + std::to_string(y);
}

Result<TileTree> buildTileTree(Atlas& atlas, const std::vector<SubmapRecord>& records,
                               const TileParams& params) {
  if (params.max_triangles < 1 || params.max_triangles > kMaxTileTriangles) {
    return Error::invalid("max_triangles",
                          "must be within 1.." + std::to_string(kMaxTileTriangles));
  }
  std::vector<PlacedSubmap> placed;
  placed.reserve(records.size());
  std::map<std::pair<std::int64_t, std::int64_t>, std::vector<TriRef>> top;
  std::vector<const SubmapRecord*> by_id;
  for (const auto& r : records) by_id.push_back(&r);
  std::sort(by_id.begin(), by_id.end(),
            [](const SubmapRecord* a, const SubmapRecord* b) { return a->id.value < b->id.value; });
  for (const SubmapRecord* r : by_id) {
    TA_ASSIGN_OR_RETURN(auto p, placeSubmap(atlas, *r, true));
    const auto index = static_cast<std::uint32_t>(placed.size());
    for (std::uint32_t t = 0; t < p.centroids.size(); ++t) {
      const auto& c = p.centroids[t];
      top[{cellOf(c.x(), kTopTileM), cellOf(c.y(), kTopTileM)}].push_back({index, t});
    }
    placed.push_back(std::move(p));
  }
  TileTree tree;
  const TreeBuilder builder(placed, records, params);
  double top_error = 0;
  for (const auto& [xy, refs] : top) {
    tree.top.push_back(builder.build({0, xy.first, xy.second}, refs));
    const TileNode& n = tree.top.back();
    tree.box_w.extend(n.box_w.min_m);
    tree.box_w.extend(n.box_w.max_m);
    tree.triangles += n.triangles;
    top_error = std::max(top_error, n.geometric_error_m);
  }
  tree.geometric_error_m = std::max(diagonalOf(tree.box_w), 2 * top_error);
  return tree;
}

const TileNode* findTile(const TileTree& tree, const TileKey& key) {
  return findIn(tree.top, key);
}

bool footprintMeets(const Box3& b, const TileKey& key) {
  if (b.empty()) return false;
  const Box3 s = key.square();
  return b.max_m.x() >= s.min_m.x() && b.min_m.x() <= s.max_m.x() && b.max_m.y() >= s.min_m.y() &&
         b.min_m.y() <= s.max_m.y();
}

std::vector<SubmapRecord> submapsTouching(const std::vector<SubmapRecord>& records,
                                          const TileKey& key) {
  std::vector<SubmapRecord> out;
  for (const auto& r : records) {
    if (footprintMeets(r.box_w, key)) out.push_back(r);
  }
  std::sort(out.begin(), out.end(),
            [](const SubmapRecord& a, const SubmapRecord& b) { return a.id.value < b.id.value; });
  return out;
}

Result<MeshExport> tileContent(Atlas& atlas, const std::vector<SubmapRecord>& touching,
                               const TileKey& key, std::size_t part, const TileParams& params) {
  if (params.max_triangles < 1 || params.max_triangles > kMaxTileTriangles) {
    return Error::invalid("max_triangles",
                          "must be within 1.." + std::to_string(kMaxTileTriangles));
  }
  const std::size_t first = part * params.max_triangles;
  const std::size_t end = first + params.max_triangles;
  std::size_t seen = 0;
  MeshExport out;
  out.frame = terrain::MeshFrame::kSite;
  for (const auto& r : touching) {
    if (seen >= end) break;
    TA_ASSIGN_OR_RETURN(const PlacedSubmap p, placeSubmap(atlas, r, false));
    const std::size_t triangles_before = out.mesh.triangles.size();
    seen += appendInTile(out.mesh, p.mesh, p.centroids, key, first - std::min(first, seen),
                         end - std::max(first, seen));
    const bool used = out.mesh.triangles.size() > triangles_before;
    if (used) {
      out.quantization_error_m = std::max(out.quantization_error_m, r.quantization_error_m);
      out.submaps.push_back(r);
    }
  }
  if (out.mesh.triangles.empty()) {
    return Error::notFound("tile", "tile " + key.path() + " has no part " + std::to_string(part));
  }
  return out;
}

Result<MeshExport> innerTileContent(Atlas& atlas, const std::vector<SubmapRecord>& touching,
                                    const TileKey& key, const std::vector<InnerTilePick>& picks) {
  MeshExport out;
  out.frame = terrain::MeshFrame::kSite;
  for (const auto& r : touching) {
    const auto pick = std::find_if(picks.begin(), picks.end(),
                                   [&](const InnerTilePick& k) { return k.id == r.id; });
    if (pick == picks.end()) continue;
    TA_ASSIGN_OR_RETURN(const auto levels, atlas.submapLevels(r.id));
    const auto level = std::find_if(levels.begin(), levels.end(), [&](const SubmapLevel& l) {
      return l.coarse && l.max_error_m == pick->level_max_error_m;
    });
    std::optional<Atlas::LevelMesh> got;
    if (level != levels.end()) {
      TA_ASSIGN_OR_RETURN(got, levelMeshOf(atlas, r.id, *level));
    }
    if (!got) {
      return Error::conflict("tile", "submap " + std::to_string(r.id.value) +
                                         " no longer has the level the tileset shows in tile " +
                                         key.path() + " (ask tileset.json again)");
    }
    terrain::MergedMesh mesh;
    std::vector<Eigen::Vector2d> centroids;
    place(got->mesh_s, r, mesh, centroids);
    if (appendInTile(out.mesh, mesh, centroids, key, 0, SIZE_MAX) == 0) continue;
    out.quantization_error_m = std::max(out.quantization_error_m, got->level.quantization_error_m);
    out.level_max_error_m = std::max(out.level_max_error_m, got->level.max_error_m);
    out.level_error_m = std::max(out.level_error_m, got->level.measuredErrorM());
    out.submaps.push_back(r);
  }
  if (out.mesh.triangles.empty()) {
    return Error::notFound("tile", "tile " + key.path() + " shows no level of detail");
  }
  return out;
}

}  // namespace ta::storage
