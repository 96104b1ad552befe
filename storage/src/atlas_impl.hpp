#pragma once
// Atlas internals shared by its .cpp files: the writer connection, the reader
// pool, and the caches of decoded data. Private to storage.

#include <atomic>
#include <functional>
#include <list>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "claims_file.hpp"
#include "database.hpp"
#include "notice_hub.hpp"
#include "submap_key_index.hpp"
#include "ta/core/time.hpp"
#include "ta/storage/atlas.hpp"
#include "ta/storage/dem.hpp"
#include "ta/traverse/height_grid.hpp"

namespace ta::storage {

// A submap's mesh in W with a uniform xy grid over its triangles, for
// vertical ray casts (elevation queries).
struct SiteMesh {
  std::vector<Eigen::Vector3d> vertices_w;
  std::vector<Triangle> triangles;
  double x0 = 0, y0 = 0, cell = 1;
  std::size_t cols = 0, rows = 0;
  std::vector<std::uint32_t> cell_start;  // cols*rows + 1 offsets into cell_triangles
  std::vector<std::uint32_t> cell_triangles;
};

// Highest z of the mesh at (x, y), if a triangle covers it.
std::optional<double> castDown(const SiteMesh& mesh, double x_m, double y_m);
// The same, with the mean edge length of every triangle covering (x, y): how
// finely the mesh samples the terrain there, its offer to the per-cell rule
// (terrain/cell_rule.hpp) that elevationAt and the fused DEM apply.
struct RayHit {
  double z_m = 0;
  double mean_edge_m = 0;
};
std::optional<RayHit> castDownHit(const SiteMesh& mesh, double x_m, double y_m);
SiteMesh buildSiteMesh(const Mesh& mesh_s, const Pose& T_WS);

struct Atlas::Impl {
  std::string path;  // a SQLite path, or a postgresql:// URL
  // Which SQL the connections speak: the few statements no one form of
  // which both backends accept pick theirs by it.
  Dialect dialect = Dialect::kSqlite;
  bool memory = false;  // one connection for everything
  bool read_only = false;
  std::size_t max_readers = 4;

  std::mutex write_mu;  // one writer at a time
  std::unique_ptr<Database> writer;
  // This process's listeners of what the writer commits (change_feed.hpp;
  // SQLite's notices: PostgreSQL's come through LISTEN).
  std::shared_ptr<NoticeHub> notices = std::make_shared<NoticeHub>();

  // Claims releaseClaim could not give back (the atlas could not be
  // written); claimNextScan retries them (scans.cpp).
  struct Unreleased {
    ScanId scan_id;
    ClaimToken token;
    bool operator==(const Unreleased&) const = default;
  };
  std::mutex unreleased_mu;
  std::vector<Unreleased> unreleased;
  // The shared lock on ATLAS.claims this atlas holds from its first claim
  // on (claims_file.hpp; none for an in-memory atlas), under claims_mu.
  std::mutex claims_mu;
  std::optional<ClaimsFile> claims_held;
  // On PostgreSQL, the advisory lock standing for ATLAS.claims, held shared
  // by the writer connection (scans.cpp).
  bool claims_advisory = false;

  std::mutex pool_mu;
  std::vector<std::unique_ptr<Database>> idle_readers;
  // Region queries' keys from memory: a SQLite file only (an in-memory
  // atlas's one connection hears no data_version of its own commits).
  std::unique_ptr<SubmapKeyIndexCache> submap_keys;
  std::atomic<std::uint64_t> region_keys_from_memory{0}, region_keys_from_database{0};

  // Caches for elevation queries, keyed by (submap id, version) and by the
  // DEM import time.
  std::mutex cache_mu;
  std::list<std::pair<std::pair<std::int64_t, std::int64_t>, std::shared_ptr<const SiteMesh>>>
      mesh_lru;
  std::optional<std::int64_t> dem_cached_at;
  std::shared_ptr<const DemGrid> dem_cache;

  // The active class model parsed, by version; per-submap cell measures by
  // (submap id, version, grid settings), in cells of the global grid
  // aligned on multiples of cell_m (classification.cpp).
  std::mutex model_mu;
  std::shared_ptr<const ActiveModel> model_cache;
  struct CellsKey {
    std::int64_t id = 0, version = 0;
    double cell_m = 0, min_coverage = 0, neighbourhood_m = 0;
    bool operator==(const CellsKey&) const = default;
  };
  struct GlobalCell {
    std::int64_t col = 0,
                 row =
                     0;  // cell (col, row) spans [col * cell_m, (col + 1) * cell_m) in x, same in y
    terrain::CellFeatures features{};
    double centre_edge_m = 0;  // the per-cell rule's offer (cell_rule.hpp)
  };
  // Traversability (traversability.cpp): per-submap height grids by
  // (submap id, version), and their costs by (id, version, profile), each
  // list bounded by the bytes it holds.
  struct CostKey {
    std::int64_t id = 0, version = 0;
    traverse::RoverProfile profile;
    bool operator==(const CostKey& o) const {
      return id == o.id && version == o.version &&
             profile.max_slope_deg == o.profile.max_slope_deg &&
             profile.max_step_m == o.profile.max_step_m &&
             profile.max_roughness_m == o.profile.max_roughness_m &&
             profile.radius_m == o.profile.radius_m && profile.height_m == o.profile.height_m &&
             profile.wheel_m == o.profile.wheel_m;
    }
  };
  std::mutex traverse_mu;
  std::list<
      std::pair<std::pair<std::int64_t, std::int64_t>, std::shared_ptr<const traverse::HeightGrid>>>
      heights_lru;
  std::size_t heights_bytes = 0;
  std::list<std::pair<CostKey, std::shared_ptr<const traverse::CostGrid>>> costs_lru;
  std::size_t costs_bytes = 0;

  std::mutex cells_mu;
  std::list<std::pair<CellsKey, std::shared_ptr<const std::vector<GlobalCell>>>> cells_lru;

  // A connection for reading, returned to the pool on destruction. For an
  // in-memory atlas (one connection) it is the writer, held under write_mu.
  class Reader {
   public:
    Reader(Impl& impl, std::unique_ptr<Database> own);
    explicit Reader(Impl& impl);  // the writer, locked
    ~Reader();
    Reader(Reader&&) = default;
    Database& db() { return own_ ? *own_ : *impl_->writer; }

   private:
    Impl* impl_;
    std::unique_ptr<Database> own_;
    std::unique_lock<std::mutex> lock_;
  };
  Result<Reader> reader();

  // The writer, locked for the caller's scope.
  struct Writer {
    std::unique_lock<std::mutex> lock;
    Database* db;
  };
  Result<Writer> writerLock();
};

// What Atlas::check does (check.cpp), on `db` inside a transaction the
// caller holds: `atlas copy` checks the copy before it commits it.
Result<CheckReport> checkAtlasIn(Database& db, const CheckProgress& progress);

// Writes the site row as Atlas::setSite does, with its time: `atlas copy`
// writes a copied site through it, so that whatever a site brings with it on
// a backend comes along.
Status writeSite(Database& db, const SiteAnchor& site, std::int64_t updated_at_ms);
// The site row, or nothing when none is set.
Result<std::optional<SiteAnchor>> readSite(Database& db);

// Shared row readers and writers (submaps.cpp).
// The columns submapFromRow reads, in order ("s." is the submaps table), and
// how many: a query may select more after them.
const std::string& submapColumns();
inline constexpr int kSubmapColumnCount = 65;
// kCorrupt ("submap N") when the row's small blobs (pose covariance, slope
// histograms) fail their checksum (schema/0008): never a record of them.
Result<SubmapRecord> submapFromRow(Statement& st);
Result<SubmapRecord> loadSubmap(Database& db, SubmapId id);
Result<std::string> loadVerifiedBlob(Database& db, SubmapId id);

// The DEM's tiles (elevation.cpp), south to north and west to east, each
// with the outcome of its checksum (kCorrupt "dem tile (col0, row0)" when its
// heights fail it); f's error stops the walk and is returned.
Status forEachDemTile(Database& db, const std::function<Status(DemTile, Status)>& f);
inline std::string demTileWhere(std::size_t col0, std::size_t row0) {
  return "dem tile (" + std::to_string(col0) + ", " + std::to_string(row0) + ")";
}

// Little-endian blobs of numbers (histograms, covariances).
std::string packU32(const std::vector<std::uint32_t>& v);
std::string packF64(const double* v, std::size_t n);
std::vector<std::uint32_t> unpackU32(std::string_view bytes);
std::vector<double> unpackF64(std::string_view bytes);

std::string scanIdBlob(const ScanId& id);
ScanId scanIdFromBlob(std::string_view bytes);

// Classification helpers (classification.cpp).
// The active model read through `db` (inside the caller's transaction when
// it is the writer), parsed once per version; null when there is none.
Result<std::shared_ptr<const ActiveModel>> activeModelIn(Atlas::Impl& impl, Database& db);
// Writes a submap's class columns without touching its version.
Status writeSubmapClass(Database& db, SubmapId id, const SubmapClass& c);
// The class of a submap's statistics under a model.
SubmapClass classOf(const ActiveModel& model, const meshing::ScanStatistics& statistics);
// Installs the shipped default model as version 1, active, when the atlas
// has no model; when its active model is an older revision of the shipped
// default (atlas_info 'default_model_revision', terrain::kDefaultModelRevision),
// adds today's as the next version, active. True when it did that: the
// caller re-labels the submaps (Atlas::relabelSubmaps).
Result<bool> installDefaultModel(Database& db);
// Labels a submap from its statistics with the active model, without
// touching its version; no model leaves it as it is, and so does one that
// does not parse (kCorrupt: the atlas keeps working, `atlas classify` mends
// it once a good model is active). Other errors are the atlas's.
Status classifyStored(Atlas::Impl& impl, Database& db, SubmapId id,
                      const meshing::ScanStatistics& statistics);

// A submap's statistics at a pose, from its decoded mesh (storedMeshStatistics
// with the slope bins and the figures of the full-resolution mesh it keeps).
// Errors: a bin width that does not divide 90 degrees (kInvalid, from a
// caller; kCorrupt is the caller's to say for a stored one).
Result<meshing::ScanStatistics> statisticsAtPose(
    const Mesh& decoded_s, const Pose& T_WS, const SensorInfo& sensor, double slope_bin_deg,
    double effective_range_m, const meshing::SlopeHistogram& slope_histogram_full);

// The statistics version of the atlas (atlas.cpp): when atlas_info's
// 'statistics_version' is older, open recomputes every submap's statistics
// from its decoded mesh (recomputeStatistics, submaps.cpp).
// 1: of the decoded mesh at the current pose; 2: coverage as the union of
// the triangles inside the viewable sector; 3: a scan line through a corner
// counts the triangles above it only (coverage from the edges' cuts: the
// same figures except where a line meets a vertex exactly, or a sliver's two
// cuts round out of order).
inline constexpr int kStatisticsVersion = 3;
Status recomputeStatistics(Atlas::Impl& impl, Database& db);

}  // namespace ta::storage
