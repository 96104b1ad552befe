// The coarse DEM in the atlas (schema/0004_site_dem.sql) and elevation
// queries over submaps and DEM.
#include <algorithm>
#include <cmath>

#include "atlas_impl.hpp"
#include "draco_codec.hpp"
#include "hash.hpp"
#include "ta/storage/dem.hpp"
#include "ta/terrain/cell_rule.hpp"

namespace ta::storage {
namespace {

constexpr std::size_t kDemTileCells = 256;
constexpr std::size_t kMeshCacheEntries = 32;  // decoded submaps kept for elevation queries
constexpr std::size_t kMaxElevationCandidates = 64;

Result<std::optional<DemInfo>> readDemInfo(Database& db) {
  TA_ASSIGN_OR_RETURN(
      Query st,
      db.prepare("SELECT x0_m, y0_m, cell_m, ncols, nrows, source, imported_at_ms FROM dem"));
  TA_ASSIGN_OR_RETURN(const bool row, st->step());
  if (!row) return std::optional<DemInfo>();
  DemInfo d;
  d.x0_m = st->columnDouble(0);
  d.y0_m = st->columnDouble(1);
  d.cell_m = st->columnDouble(2);
  d.ncols = static_cast<std::size_t>(st->columnInt(3));
  d.nrows = static_cast<std::size_t>(st->columnInt(4));
  d.source = st->columnText(5);
  d.imported_at_ms = st->columnInt(6);
  return std::optional<DemInfo>(std::move(d));
}

}  // namespace

Status forEachDemTile(Database& db, const std::function<Status(DemTile, Status)>& f) {
  TA_ASSIGN_OR_RETURN(
      Query st, db.prepare("SELECT col0, row0, cols, rows, heights, heights_sha256 FROM dem_tiles "
                           "ORDER BY row0, col0"));
  while (true) {
    TA_ASSIGN_OR_RETURN(const bool row, st->step());
    if (!row) return {};
    DemTile t;
    t.col0 = static_cast<std::size_t>(st->columnInt(0));
    t.row0 = static_cast<std::size_t>(st->columnInt(1));
    t.cols = static_cast<std::size_t>(st->columnInt(2));
    t.rows = static_cast<std::size_t>(st->columnInt(3));
    t.bytes = std::string(st->columnBlob(4));
    Status verified;
    if (st->columnBlob(5) != digestView(sha256(t.bytes))) {
      verified = Error::corrupt(demTileWhere(t.col0, t.row0), "heights fail their checksum");
    }
    TA_RETURN_IF_ERROR(f(std::move(t), std::move(verified)));
  }
}

namespace {

Result<std::optional<DemGrid>> readDem(Database& db) {
  // Header and tiles from one snapshot.
  Transaction tx(db, Transaction::kDeferred);
  TA_RETURN_IF_ERROR(tx.begun());
  TA_ASSIGN_OR_RETURN(const auto info, readDemInfo(db));
  if (!info) return std::optional<DemGrid>();
  DemGrid header;
  header.x0_m = info->x0_m;
  header.y0_m = info->y0_m;
  header.cell_m = info->cell_m;
  header.ncols = info->ncols;
  header.nrows = info->nrows;
  std::vector<DemTile> tiles;
  const Status walked = forEachDemTile(db, [&](DemTile tile, Status verified) -> Status {
    if (verified.ok()) tiles.push_back(std::move(tile));
    return verified;
  });
  TA_RETURN_IF_ERROR(walked);
  TA_ASSIGN_OR_RETURN(DemGrid grid, assembleDem(std::move(header), tiles));
  return std::optional<DemGrid>(std::move(grid));
}

}  // namespace

Status Atlas::importDem(const DemGrid& grid, const std::string& source) {
  TA_RETURN_IF_ERROR(validateDemGrid(grid, "dem"));
  const auto tiles = tileDem(grid, kDemTileCells);
  TA_ASSIGN_OR_RETURN(auto w, impl_->writerLock());
  Transaction tx(*w.db, Transaction::kImmediate);
  TA_RETURN_IF_ERROR(tx.begun());
  TA_RETURN_IF_ERROR(w.db->exec("DELETE FROM dem_tiles; DELETE FROM dem;"));
  {
    TA_ASSIGN_OR_RETURN(
        Query st,
        w.db->prepare("INSERT INTO dem (id, x0_m, y0_m, cell_m, ncols, nrows, tile_cells, source, "
                      "imported_at_ms) VALUES (1, ?, ?, ?, ?, ?, ?, ?, ?)"));
    st->bind(1, grid.x0_m).bind(2, grid.y0_m).bind(3, grid.cell_m);
    st->bind(4, static_cast<std::int64_t>(grid.ncols))
        .bind(5, static_cast<std::int64_t>(grid.nrows));
    st->bind(6, static_cast<std::int64_t>(kDemTileCells)).bind(7, source).bind(8, nowMs());
    TA_RETURN_IF_ERROR(st->run());
  }
  for (const auto& t : tiles) {
    TA_ASSIGN_OR_RETURN(Query st,
                        w.db->prepare("INSERT INTO dem_tiles (col0, row0, cols, rows, "
                                      "heights, heights_sha256) VALUES (?, ?, ?, ?, ?, ?)"));
    st->bind(1, static_cast<std::int64_t>(t.col0)).bind(2, static_cast<std::int64_t>(t.row0));
    st->bind(3, static_cast<std::int64_t>(t.cols))
        .bind(4, static_cast<std::int64_t>(t.rows))
        .bindBlob(5, t.bytes)
        .bindBlob(6, digestView(sha256(t.bytes)));
    TA_RETURN_IF_ERROR(st->run());
  }
  TA_RETURN_IF_ERROR(tx.commit());
  // Two imports within a millisecond would share a cache key: drop it here.
  std::lock_guard lock(impl_->cache_mu);
  impl_->dem_cache.reset();
  impl_->dem_cached_at.reset();
  return {};
}

Result<std::optional<DemGrid>> Atlas::dem() {
  TA_ASSIGN_OR_RETURN(auto r, impl_->reader());
  return readDem(r.db());
}

Result<std::optional<DemInfo>> Atlas::demInfo() {
  TA_ASSIGN_OR_RETURN(auto r, impl_->reader());
  return readDemInfo(r.db());
}

// ---- Ray casts -----------------------------------------------------------------

SiteMesh buildSiteMesh(const Mesh& mesh_s, const Pose& T_WS) {
  SiteMesh m;
  m.triangles = mesh_s.triangles;
  m.vertices_w.reserve(mesh_s.vertices_s.size());
  Eigen::Vector2d lo = Eigen::Vector2d::Constant(INFINITY),
                  hi = Eigen::Vector2d::Constant(-INFINITY);
  for (const auto& v : mesh_s.vertices_s) {
    m.vertices_w.push_back(T_WS.apply(v.cast<double>()));
    lo = lo.cwiseMin(m.vertices_w.back().head<2>());
    hi = hi.cwiseMax(m.vertices_w.back().head<2>());
  }
  if (m.triangles.empty()) return m;
  // About two triangles per cell on average.
  const double area = std::max((hi - lo).prod(), 1e-6);
  m.cell = std::max(std::sqrt(2.0 * area / static_cast<double>(m.triangles.size())), 1e-3);
  m.x0 = lo.x();
  m.y0 = lo.y();
  m.cols = std::min<std::size_t>(static_cast<std::size_t>((hi.x() - lo.x()) / m.cell) + 1, 4096);
  m.rows = std::min<std::size_t>(static_cast<std::size_t>((hi.y() - lo.y()) / m.cell) + 1, 4096);
  m.cell = std::max((hi.x() - lo.x()) / static_cast<double>(m.cols),
                    (hi.y() - lo.y()) / static_cast<double>(m.rows));
  m.cell = std::max(m.cell, 1e-6);
  auto cellRange = [&](const Triangle& t, std::size_t& c0, std::size_t& c1, std::size_t& r0,
                       std::size_t& r1) {
    double x_lo = INFINITY, x_hi = -INFINITY, y_lo = INFINITY, y_hi = -INFINITY;
    for (auto i : t) {
      x_lo = std::min(x_lo, m.vertices_w[i].x());
      x_hi = std::max(x_hi, m.vertices_w[i].x());
      y_lo = std::min(y_lo, m.vertices_w[i].y());
      y_hi = std::max(y_hi, m.vertices_w[i].y());
    }
    auto clampIndex = [](double v, std::size_t n) {
      return static_cast<std::size_t>(std::clamp(v, 0.0, static_cast<double>(n - 1)));
    };
    c0 = clampIndex((x_lo - m.x0) / m.cell, m.cols);
    c1 = clampIndex((x_hi - m.x0) / m.cell, m.cols);
    r0 = clampIndex((y_lo - m.y0) / m.cell, m.rows);
    r1 = clampIndex((y_hi - m.y0) / m.cell, m.rows);
  };
  std::vector<std::uint32_t> counts(m.cols * m.rows + 1, 0);
  for (const auto& t : m.triangles) {
    std::size_t c0, c1, r0, r1;
    cellRange(t, c0, c1, r0, r1);
    for (std::size_t r = r0; r <= r1; ++r) {
      for (std::size_t c = c0; c <= c1; ++c) ++counts[r * m.cols + c + 1];
    }
  }
  for (std::size_t i = 1; i < counts.size(); ++i) counts[i] += counts[i - 1];
  m.cell_start = counts;
  m.cell_triangles.resize(counts.back());
  for (std::uint32_t ti = 0; ti < m.triangles.size(); ++ti) {
    std::size_t c0, c1, r0, r1;
    cellRange(m.triangles[ti], c0, c1, r0, r1);
    for (std::size_t r = r0; r <= r1; ++r) {
      for (std::size_t c = c0; c <= c1; ++c) m.cell_triangles[counts[r * m.cols + c]++] = ti;
    }
  }
  return m;
}

std::optional<double> castDown(const SiteMesh& m, double x, double y) {
  const auto hit = castDownHit(m, x, y);
  if (!hit) return std::nullopt;
  return hit->z_m;
}

std::optional<RayHit> castDownHit(const SiteMesh& m, double x, double y) {
  if (m.cols == 0 || m.rows == 0) return std::nullopt;
  const double cx = (x - m.x0) / m.cell, cy = (y - m.y0) / m.cell;
  // A point on the far edge belongs to the last cell.
  if (!(cx >= 0 && cy >= 0 && cx <= static_cast<double>(m.cols) &&
        cy <= static_cast<double>(m.rows))) {
    return std::nullopt;
  }
  const auto c = std::min(static_cast<std::size_t>(cx), m.cols - 1);
  const auto r = std::min(static_cast<std::size_t>(cy), m.rows - 1);
  std::optional<double> top;
  terrain::CentreCover cover;
  for (auto k = m.cell_start[r * m.cols + c]; k < m.cell_start[r * m.cols + c + 1]; ++k) {
    const Triangle& t = m.triangles[m.cell_triangles[k]];
    const Eigen::Vector3d& a = m.vertices_w[t[0]];
    const Eigen::Vector3d& b = m.vertices_w[t[1]];
    const Eigen::Vector3d& d = m.vertices_w[t[2]];
    // Vertical triangles contain nothing: no vertical ray meets their inside.
    const auto uv = terrain::coversXy(a, b, d, x, y);
    if (!uv) continue;
    cover.add(a, b, d);
    const double z = a.z() + uv->x() * (b.z() - a.z()) + uv->y() * (d.z() - a.z());
    if (!top || z > *top) top = z;
  }
  if (!top) return std::nullopt;
  return RayHit{*top, cover.meanEdgeM()};
}

Result<Elevation> Atlas::elevationAt(double x_m, double y_m) {
  if (!std::isfinite(x_m)) return Error::invalid("x", "must be a finite number");
  if (!std::isfinite(y_m)) return Error::invalid("y", "must be a finite number");
  struct Candidate {
    std::int64_t id, version, captured_at_ms;
    Pose pose;
  };
  std::vector<Candidate> candidates;
  std::optional<DemInfo> dem_info;
  {
    TA_ASSIGN_OR_RETURN(auto r, impl_->reader());
    // The newest first, so the cap drops the oldest of a crowded spot.
    TA_ASSIGN_OR_RETURN(
        Query st,
        r.db().prepare(std::string("SELECT s.id, s.version, s.captured_at_ms, "
                                   "s.tx_m, s.ty_m, s.tz_m, s.qw, s.qx, s.qy, s.qz ") +
                       (r.db().dialect() == Dialect::kPostgres
                            ? "FROM submaps s WHERE s.footprint_w && ST_MakePoint(?1, ?2) "
                            : "FROM submap_rtree t CROSS JOIN submaps s ON s.id = t.id "
                              "WHERE t.min_x <= ?1 AND t.max_x >= ?1 AND t.min_y <= ?2 "
                              "AND t.max_y >= ?2 ") +
                       "AND s.min_x_m <= ?1 AND s.max_x_m >= ?1 AND s.min_y_m <= ?2 "
                       "AND s.max_y_m >= ?2 ORDER BY s.captured_at_ms DESC, s.id DESC LIMIT ?3"));
    st->bind(1, x_m).bind(2, y_m).bind(3, static_cast<std::int64_t>(kMaxElevationCandidates));
    while (true) {
      TA_ASSIGN_OR_RETURN(const bool row, st->step());
      if (!row) break;
      Candidate c{st->columnInt(0), st->columnInt(1), st->columnInt(2), {}};
      c.pose.translation_m = {st->columnDouble(3), st->columnDouble(4), st->columnDouble(5)};
      c.pose.rotation = Eigen::Quaterniond(st->columnDouble(6), st->columnDouble(7),
                                           st->columnDouble(8), st->columnDouble(9));
      candidates.push_back(std::move(c));
    }
    TA_ASSIGN_OR_RETURN(dem_info, readDemInfo(r.db()));
  }
  terrain::CellClaim best;
  double best_z = 0;
  for (const auto& c : candidates) {
    std::shared_ptr<const SiteMesh> mesh;
    const auto key = std::make_pair(c.id, c.version);
    {
      std::lock_guard lock(impl_->cache_mu);
      auto& lru = impl_->mesh_lru;
      const auto it =
          std::find_if(lru.begin(), lru.end(), [&](const auto& e) { return e.first == key; });
      if (it != lru.end()) {
        lru.splice(lru.begin(), lru, it);
        mesh = it->second;
      }
    }
    if (!mesh) {
      TA_ASSIGN_OR_RETURN(const Mesh mesh_s, submapMesh(SubmapId{c.id}));
      mesh = std::make_shared<const SiteMesh>(buildSiteMesh(mesh_s, c.pose));
      std::lock_guard lock(impl_->cache_mu);
      impl_->mesh_lru.emplace_front(key, mesh);
      if (impl_->mesh_lru.size() > kMeshCacheEntries) impl_->mesh_lru.pop_back();
    }
    const auto hit = castDownHit(*mesh, x_m, y_m);
    if (!hit) continue;
    const terrain::CellClaim claim{hit->mean_edge_m, c.captured_at_ms, c.id};
    if (!terrain::winsCell(claim, best)) continue;
    best = claim;
    best_z = hit->z_m;
  }
  if (best.source_id >= 0)
    return Elevation{ElevationSource::kSubmap, best_z, SubmapId{best.source_id}};
  if (dem_info) {
    std::shared_ptr<const DemGrid> grid;
    {
      std::lock_guard lock(impl_->cache_mu);
      if (impl_->dem_cached_at == dem_info->imported_at_ms) grid = impl_->dem_cache;
    }
    if (!grid) {
      TA_ASSIGN_OR_RETURN(auto loaded, dem());
      if (loaded) {
        grid = std::make_shared<const DemGrid>(std::move(*loaded));
        std::lock_guard lock(impl_->cache_mu);
        impl_->dem_cache = grid;
        impl_->dem_cached_at = dem_info->imported_at_ms;
      }
    }
    if (grid) {
      if (const auto z = sampleDem(*grid, x_m, y_m))
        return Elevation{ElevationSource::kDem, *z, std::nullopt};
    }
  }
  return Elevation{};
}

const char* elevationSourceName(ElevationSource source) {
  switch (source) {
    case ElevationSource::kSubmap:
      return "submap";
    case ElevationSource::kDem:
      return "dem";
    case ElevationSource::kUnknown:
      return "unknown";
  }
  return "?";
}

}  // namespace ta::storage
