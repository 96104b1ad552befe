#pragma once
// The atlas: one SQLite file holding the scan queue, submaps and their
// spatial index, the coarse DEM, the atlas graph, API tokens and
// classification models. Opening applies the embedded schema migrations.
//
// Threads: every method may be called from any thread. Writes go through one
// writer connection, one at a time, each in its own IMMEDIATE transaction
// committed with synchronous=FULL (a returned success is on disk); reads use
// a small pool of reader connections and see the last committed state (WAL),
// so queries never wait for a write in progress. A ":memory:" atlas has a
// single connection.
//
// Meshes are Draco-encoded by the atlas itself, and a blob is decoded only
// after its stored SHA-256 matches; a mismatch or a failed decode is
// kCorrupt naming the submap, never data.

#include <array>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "ta/core/dem_grid.hpp"
#include "ta/core/mesh.hpp"
#include "ta/core/result.hpp"
#include "ta/core/scan.hpp"
#include "ta/meshing/pipeline.hpp"
#include "ta/storage/records.hpp"
#include "ta/terrain/class_map.hpp"
#include "ta/terrain/classify.hpp"
#include "ta/traverse/cost.hpp"
#include "ta/traverse/route.hpp"

namespace ta::storage {

struct OpenOptions {
  bool create = true;           // create the file when it does not exist
  bool read_only = false;       // no migrations, no writes
  std::size_t max_readers = 4;  // reader connections kept open
  // true: every commit is fsynced before it returns (synchronous=FULL), the
  // promise the queue makes. false (synchronous=NORMAL): a power loss may
  // drop the last commits but never corrupts; only for bulk loads that can
  // be redone from their source (benchmarks, rebuilds).
  bool fsync_each_commit = true;
};

// What enqueueScan did.
struct EnqueueOutcome {
  bool inserted = false;  // false: the same scan was already there
  ScanRecord record;
};

// Meshing parameters a remesh asked for (remeshScan), each in place of the
// meshing pool's own when set; all unset for a pushed scan. Names as in
// meshing::MeshingParams and the CLI flags.
struct RemeshParams {
  std::optional<double> target_ratio;  // decimation.target_ratio
  std::optional<double> max_error_m;   // decimation.max_error_m
  std::optional<double> max_range_m;   // crop.max_range_m
};

// What proves a claim (schema/0013): 16 random bytes written with it. A
// claim's store, failure, give-back and lease renewals commit only while the
// scan's row still holds its token; a later claim of the scan (after the
// lease ended) writes another.
struct ClaimToken {
  std::array<std::uint8_t, 16> bytes{};
  bool operator==(const ClaimToken&) const = default;
};

// How a worker claims (claimNextScan).
struct ClaimParams {
  // How long the claim holds without a renewal (renewLease); past it another
  // worker may take the scan. Milliseconds, within kMinLeaseMs..kMaxLeaseMs.
  std::int64_t lease_ms = 30'000;
  // A scan whose lease ended after this many claims is failed ("gave up
  // after N attempts") rather than claimed again: each claim that died
  // (a crash mid-mesh, a SIGKILL) counts, so a scan that kills its workers
  // does not kill them for ever.
  int max_attempts = 3;
};
inline constexpr std::int64_t kMinLeaseMs = 200;
inline constexpr std::int64_t kMaxLeaseMs = 3'600'000;

// A scan a worker claimed (status now processing, under its lease).
struct ClaimedScan {
  Scan scan;
  int attempts = 0;  // including this claim
  ClaimToken token;  // what the claim's store, failure and renewals present
  RemeshParams remesh;
  // The pose of the submap this claim replaces (a remesh of a scan whose
  // submap is still there), which a pose edit may have moved from the
  // sidecar's: the new submap keeps it.
  std::optional<Pose> current_T_WS;
};

// What storeSubmap needs beside the meshed scan.
struct SubmapSource {
  ScanMeta meta;  // the scan's metadata (its id must be queued or processing)
  // The claim a worker stores under (ClaimedScan::token): the store commits
  // only while the scan is processing under this token (kConflict "lease"
  // otherwise). Unset: a tool's or a test's store of a scan nobody claimed.
  std::optional<ClaimToken> claim;
  std::size_t input_points = 0;
  meshing::DecimationParams decimation;  // as used: max_error_m is the promise kept
  std::string software;                  // provenance
  // Label the submap with the active model from its stored statistics, in
  // its transaction (a model that does not parse leaves it unclassified).
  bool classify = false;
};

// The active classification model, parsed (classify.hpp).
struct ActiveModel {
  int version = 0;
  terrain::TerrainModel model;
};

// What relabelSubmaps did.
struct RelabelReport {
  int model_version = 0;
  std::size_t submaps = 0;  // looked at
  std::size_t changed = 0;  // whose class, probabilities or model version changed (version bumped)
  std::array<std::size_t, kTerrainClassCount> class_counts{};
};

// A class map query: the ground grid (class_map.hpp) of cell_m cells over a
// region, from the submaps that meet it and pass the filters.
struct ClassMapQuery {
  RegionQuery region;            // box required; limit and cursor are ignored
  std::optional<double> cell_m;  // default: the model's cell size
  std::size_t max_cells = 1'000'000;
  std::size_t max_submaps = 10'000;
};
struct ClassMapAnswer {
  int model_version = 0;  // the active model's; 0 without one
  terrain::ClassMap map;
  std::size_t submaps = 0;  // that met the region and were measured
};

// A cost map query (traverse/cost.hpp): the 0.1 m cells of an xy box.
struct CostMapQuery {
  double min_x_m = 0, min_y_m = 0, max_x_m = 0, max_y_m = 0;  // W
  traverse::RoverProfile profile;
  bool dem_fallback = true;           // cells no submap measured take the DEM's slope
  std::size_t max_cells = 2'000'000;  // of 0.1 m; a cell is ~56 bytes merged
  std::size_t max_submaps = 2'000;
};
struct CostMapAnswer {
  traverse::CostGrid grid;
  std::size_t submaps = 0;    // that met the box and were measured
  std::size_t dem_cells = 0;  // filled from the DEM
};

// A route query: the request (ends, unknown ground, weight, budget) and the
// profile; the search runs on the cost map of the ends' box grown by
// margin_m, cut to the atlas (submap boxes and the DEM).
struct RouteQuery {
  traverse::RouteRequest request;
  traverse::RoverProfile profile;
  double margin_m = 20;
  bool dem_fallback = true;
};
struct RouteAnswer {
  traverse::Route route;
  std::size_t submaps = 0;
};
// A named rover profile as the atlas stores it (schema/0011).
struct NamedProfile {
  std::string name;
  traverse::RoverProfile profile;
  std::int64_t version = 0;        // 1 when made, one more at every edit
  std::int64_t updated_at_ms = 0;  // of the last edit; 0 for the shipped "default"
};

// Per-submap findings of checkAtlas.
struct CheckIssue {
  std::string where;  // "submap 17", "scan 3f2b...", "dem tile (256, 0)", "sqlite", "rtree"
  std::string detail;
};
struct CheckReport {
  std::size_t submaps_checked = 0;
  std::size_t scans_checked = 0;
  std::size_t dem_tiles_checked = 0;
  std::vector<CheckIssue> issues;  // empty: the atlas is sound
  // Sound but worth knowing, not counted by ok(): the submaps whose
  // surface_error_m is unknown ("one-way only": direction (b) of the bound
  // never proven for them; a compaction from the raw scan proves it).
  std::vector<CheckIssue> warnings;
  bool ok() const { return issues.empty(); }
};
using CheckProgress = std::function<void(std::size_t done, std::size_t total)>;

class Atlas {
 public:
  // Opens (or creates) the atlas at `path` (":memory:" for a private in-memory
  // one) and brings its schema up to date in one transaction. An atlas whose
  // schema is newer than this program is refused with kUnsupported; one that
  // is not SQLite, whose SQLite header cannot be read, or whose schema
  // version (file header, atlas_info row, tables) does not agree with
  // itself, with kCorrupt; so is, read-only, an empty database (no tables:
  // there is no atlas to read). Nothing is changed on failure.
  //
  // `path` chooses the backend: a postgresql:// (or postgres://) URL is a
  // PostgreSQL 15 + PostGIS database (which must exist; its schema is made
  // or migrated as a file's is, schema/pg/), anything else a SQLite file.
  static Result<std::unique_ptr<Atlas>> open(const std::string& path,
                                             const OpenOptions& options = {});
  // False when `path` is a SQLite file that does not exist; a PostgreSQL
  // URL is taken to exist (opening it tells whether it does).
  static bool exists(const std::string& path);
  ~Atlas();
  Atlas(const Atlas&) = delete;
  Atlas& operator=(const Atlas&) = delete;

  // The schema version the atlas is at (after open: latestSchemaVersion()).
  Result<int> schemaVersion();
  static int latestSchemaVersion();
  const std::string& path() const;

  // ---- The scan queue ------------------------------------------------------

  // Commits a scan (metadata and raw points, compressed) as queued, durably.
  // Idempotent on scan id: the same id with the same payload (sidecar fields
  // and points) returns the stored record with inserted = false; the same id
  // with another payload is kConflict ("scan_id"). Errors: invalid meta
  // (kInvalid naming the field), kBusy, kIo.
  Result<EnqueueOutcome> enqueueScan(const Scan& scan, std::int64_t received_at_ms);

  // The SHA-256 that enqueueScan keys idempotency on, for a scan as given.
  static Sha256Digest payloadDigest(const Scan& scan);

  Result<ScanRecord> scanRecord(const ScanId& id);  // kNotFound
  // The raw scan back, verified against its payload hash (kCorrupt if it
  // does not match; kNotFound if unknown or its points were dropped).
  Result<Scan> loadScan(const ScanId& id);

  // Claims the oldest scan that is queued, or processing under a lease that
  // has ended (its worker died or stalled), for processing under a new
  // token and a lease of params.lease_ms (attempts + 1); or nothing. In the
  // same transaction it first gives back the claims releaseClaim could not,
  // and fails the processing scans whose lease ended after
  // params.max_attempts claims ("gave up after N attempts"). Safe beside
  // other processes claiming from the same atlas: each scan goes to one
  // claim at a time. Errors: kInvalid ("lease_ms") out of range; a raw scan
  // that cannot be read is failed and returned as kCorrupt; storage's.
  Result<std::optional<ClaimedScan>> claimNextScan(const ClaimParams& params = {});
  // Extends a claim's lease to lease_ms from now, while the scan is still
  // processing under `token`; kConflict ("lease") when it is not (the lease
  // ended and another claim took the scan, or it was given back or failed),
  // changing nothing.
  Status renewLease(const ScanId& id, const ClaimToken& token, std::int64_t lease_ms);
  // Marks a claimed scan failed with a reason, while it is processing under
  // `token` (kConflict "lease" otherwise, changing nothing).
  Status failScan(const ScanId& id, const ClaimToken& token, const std::string& error);
  // Marks a queued or processing scan failed with a reason, whoever holds it
  // (an operator's or a test's; a worker passes its token). kNotFound if
  // there is none.
  Status failScan(const ScanId& id, const std::string& error);
  // Puts a failed or processing scan back in the queue (for a retry); a
  // processing one loses its claim (its worker's store is then refused).
  Status requeueScan(const ScanId& id);
  // Queues a done or failed scan whose raw points are kept to be meshed
  // again with `params` over the pool's own (POST /v1/scans/{id}/remesh),
  // durably, like a push: its attempts start again and its error is
  // cleared. Its submap, if it still has one, is replaced when the new one
  // is stored (storeSubmap), keeping its current pose; a deleted one is
  // rebuilt. Errors: kNotFound ("scan_id") for an unknown scan; kConflict
  // ("scan_id") for one queued or processing already, or whose raw points
  // were dropped.
  Result<ScanRecord> remeshScan(const ScanId& id, const RemeshParams& params, std::int64_t now_ms);
  // Gives a claimed scan back to the queue after a store that may succeed
  // later failed, while it is processing under `token` (kConflict "lease"
  // otherwise). When that cannot be written (the disk full, its I/O
  // failing, the database locked: kIo, kBusy), the claim is remembered and
  // given back by this atlas's next claimNextScan that commits, else its
  // lease ends and any worker takes the scan: a full disk never leaves an
  // acknowledged scan processing for good.
  Status releaseClaim(const ScanId& id, const ClaimToken& token);
  // At a start, after a crash: scans left 'processing' by claims no process
  // holds go back to 'queued', except those already claimed max_attempts
  // times, which fail ("gave up after N attempts"). Which claims no one
  // holds: those whose lease ended (or that have none); and, when no other
  // process (nor this atlas) holds claims on the file, every one, so a
  // restart after a crash meshes at once what the crash left. Claim holders
  // make themselves known by a shared flock(2) on ATLAS.claims, taken by an
  // Atlas's first claim and kept while it is open; the kernel drops it with
  // a killed process. Safe beside live workers in other processes: their
  // claims are left alone. An in-memory atlas has one handle: every
  // processing scan is its own, and all are requeued. Returns how many were
  // requeued.
  Result<std::size_t> recoverInterrupted(int max_attempts);
  Result<std::vector<ScanRecord>> listScans(std::optional<ScanStatus> status, std::size_t limit);
  // A page of scan records (ScanQuery), oldest first, failed ones with their
  // error: what GET /v1/scans lists. Errors: storage's (kBusy, kIo).
  Result<ScanPage> queryScans(const ScanQuery& query);
  // Drops the raw points of done scans received before `before_ms`
  // (retention); returns how many.
  Result<std::size_t> dropRawPoints(std::int64_t before_ms);

  // ---- Submaps -------------------------------------------------------------

  // Stores the submap of a scan and marks the scan done, in one transaction.
  // Before it commits, the mesh is Draco-encoded with a quantization error of
  // at most source.decimation.reserved_error_m, decoded again, and the exact
  // distance from every retained point (meshed.full_resolution's vertices) to
  // the decoded mesh is measured: over source.decimation.max_error_m is
  // kInternal ("draco") and nothing is stored. That distance is the record's
  // point_error_m; its surface_error_m is meshed.report.decimation's
  // surface_error_proven_m plus the quantization error (draco_codec.hpp's
  // decodedSurfaceError), or unknown when the proof did not run
  // (MeshingParams::prove_surface off: 0). Its statistics are those of the
  // decoded mesh at the scan's pose (meshing::storedMeshStatistics, with
  // meshed.statistics' effective range and full-resolution histogram), so
  // they are what a pose edit or the recompute on open would give. The
  // levels of meshed.levels are stored beside it (schema/0010), each
  // Draco-encoded with the same share of its own promise for quantization,
  // those whose two directions on the decoded level are proven within their
  // promise (a level without a proof is left out). With source.claim set, it
  // commits only while the scan is processing under that token (a worker
  // whose lease ended and whose scan another claim took is refused, so each
  // scan is stored once). Errors: the scan is not in the queue (kNotFound),
  // already done (kConflict "scan_id"), its claim lost (kConflict "lease").
  Result<SubmapRecord> storeSubmap(const SubmapSource& source, const meshing::MeshedScan& meshed);

  Result<SubmapRecord> submap(SubmapId id);  // kNotFound
  Result<std::optional<SubmapId>> submapOfScan(const ScanId& id);
  // The mesh in the sensor frame S (checksum verified, decoded).
  Result<Mesh> submapMesh(SubmapId id);
  // The Draco blob as stored, checksum verified.
  Result<std::string> submapDraco(SubmapId id);

  // ---- Levels of detail (schema/0010) -----------------------------------------

  // A submap's levels, finest first: its own mesh (coarse false, from the
  // record), then each coarser level it has (SubmapLevel), by max_error_m.
  // A submap stored before schema 0010, with levels off or by a mesh-only
  // tool, has its own alone. Errors: kNotFound.
  Result<std::vector<SubmapLevel>> submapLevels(SubmapId id);

  // The coarsest level of a submap whose guaranteed two-sided error
  // (SubmapLevel::measuredErrorM) is at most max_error_m, with its Draco blob
  // (checksum verified): the call for "the mesh within E" (the mesh routes,
  // 3D Tiles, whose geometricError is level.measuredErrorM()). A request
  // finer than every level gets the submap's own mesh. Errors: max_error_m
  // not finite and positive (kInvalid, "max_error_m"), kNotFound, a blob
  // failing its checksum (kCorrupt "submap N level 0.2").
  struct LevelDraco {
    SubmapLevel level;
    std::string draco;
  };
  Result<LevelDraco> submapLevelDraco(SubmapId id, double max_error_m);
  // The same, decoded (S). Errors as above and decodeDraco's (kCorrupt).
  struct LevelMesh {
    SubmapLevel level;
    Mesh mesh_s;
  };
  Result<LevelMesh> submapLevelMesh(SubmapId id, double max_error_m);

  // The levels ingest makes in this atlas (atlas_info 'level_max_errors_m'):
  // promises in metres, ascending; empty for none. Storage's default is
  // meshing::kDefaultLevelMaxErrorsM. A level whose working bound would not
  // be over a scan's own bound is skipped for that scan.
  Result<std::vector<double>> levelMaxErrors();
  // Sets them for the scans meshed from now on (stored submaps keep theirs
  // until a compaction). Errors: kInvalid ("level_max_errors_m") unless
  // each is finite, within (0, 10] m and over the one before; at most 8.
  Status setLevelMaxErrors(const std::vector<double>& max_errors_m);

  // Submaps in a region, with filters, paged by id (records.hpp). Errors:
  // limit outside 1..kMaxRegionLimit, an inverted or non-finite box (kInvalid).
  Result<SubmapPage> querySubmaps(const RegionQuery& query);
  // The page querySubmaps gives, as the keys of its records (no record is
  // read): for a caller that keeps what it made of each record by key.
  // Errors: querySubmaps'. On a SQLite file it answers from the atlas's keys
  // in memory, read again after any connection's commit (its data_version).
  Result<SubmapKeyPage> querySubmapKeys(const RegionQuery& query);
  // How querySubmapKeys has answered since open: from the keys in memory, or
  // from the database (PostgreSQL, an in-memory atlas, or while the keys are
  // being read again), and how often it read them again.
  struct RegionKeyCounts {
    std::uint64_t from_memory = 0, from_database = 0, index_reads = 0;
  };
  RegionKeyCounts regionKeyCounts() const;

  // Every submap's id, version, creation time and W box, ascending id: the
  // few columns that say whether anything changed (GET /v1/tiles keys its
  // caches and ETags by them), read without the records' other fields.
  // Errors: storage's (kBusy, kIo).
  Result<std::vector<SubmapVersion>> submapVersions();

  // Re-localizes a submap: a new T_WS, its W box and every statistic of the
  // decoded mesh recomputed in the new frame (storeSubmap's rule; the
  // effective range and the full-resolution slope histogram stay as built:
  // that mesh is not kept), its class with the active model, version
  // bumped; the blob is untouched. The pose it already has (to the bit,
  // covariance included) changes nothing, not even the version.
  // `if_version` makes it conditional (kPrecondition on a mismatch).
  // Errors: kNotFound, invalid pose.
  Result<SubmapRecord> updateSubmapPose(SubmapId id, const Pose& T_WS,
                                        std::optional<std::int64_t> if_version = std::nullopt);
  // Sets the terrain class (version bumped).
  Result<SubmapRecord> setSubmapClass(SubmapId id, const SubmapClass& classification);
  // Deletes a submap, its index entry and its graph edges. The scan row stays.
  Status deleteSubmap(SubmapId id, std::optional<std::int64_t> if_version = std::nullopt);

  // ---- Elevation -----------------------------------------------------------

  // Height of the terrain at W (x, y): from the submap the per-cell rule
  // (terrain/cell_rule.hpp) picks among those whose mesh covers the point at
  // its current pose (the finest triangles there, ties to the newest; of
  // the 64 newest whose box holds the point), a vertical ray from above (the
  // highest surface of that submap wins); else the coarse DEM (dem.hpp
  // sampleDem), else kUnknown.
  Result<Elevation> elevationAt(double x_m, double y_m);

  // ---- Site, DEM, graph ----------------------------------------------------

  // Sets (or replaces) the site anchor in one transaction. On PostgreSQL the
  // same transaction writes the site frame W's CRS into spatial_ref_sys and
  // gives the submap_footprints view its SRID (publishSiteCrs). Errors: those
  // of geo::validateSite (kInvalid at "site.<field>": a CRS PROJ does not
  // know or of another body among them), before anything is written; on
  // PostgreSQL those of publishSiteCrs, with nothing changed.
  Status setSite(const SiteAnchor& site);
  // The site anchor, or nullopt while none is set.
  Result<std::optional<SiteAnchor>> site();
  // On PostgreSQL: makes sure spatial_ref_sys holds the stored site's W (an
  // orthographic CRS about the anchor, PROJ's WKT and PROJ string) under an
  // SRID of 900000-998999 derived from its WKT, and that submap_footprints'
  // geometry carries it, so QGIS and GDAL draw the footprints in place.
  // Returns the SRID: 0 while the atlas has no site, and always on SQLite
  // (its view holds WKT text in W; there is no spatial_ref_sys). Every open
  // for writing and setSite do this; a tool that writes the site table by
  // other means (`atlas copy`) calls it after. Setting the same site again
  // reuses its row. Errors: kUnsupported on a read-only atlas; kIo naming
  // the GRANT to make when the database role may not insert into
  // spatial_ref_sys (setSite then changes nothing; an open goes on without
  // it); the server's.
  Result<int> publishSiteCrs();

  // Replaces the coarse DEM (validated first; kInvalid names the problem).
  Status importDem(const DemGrid& grid, const std::string& source);
  Result<std::optional<DemGrid>> dem();
  Result<std::optional<DemInfo>> demInfo();

  // Adds an edge (both submaps must exist: kNotFound) and returns its id.
  Result<std::int64_t> addGraphEdge(const GraphEdge& edge);
  // Edges touching `submap` (all when absent), by id.
  Result<std::vector<GraphEdge>> graphEdges(std::optional<SubmapId> submap = std::nullopt);
  Status deleteGraphEdge(std::int64_t id);

  // ---- Tokens and models ---------------------------------------------------

  // Stores a token's hash under a unique name (kConflict if taken).
  Result<ApiToken> addToken(const std::string& name, Role role, const Sha256Digest& token_sha256);
  // The unrevoked token with this hash, if any.
  Result<std::optional<ApiToken>> findToken(const Sha256Digest& token_sha256);
  Result<std::vector<ApiToken>> listTokens();
  Status revokeToken(const std::string& name);

  // Stores a model as the next version; `activate` makes it the active one.
  Result<ClassModel> addModel(const std::string& params_json, const std::string& note,
                              bool activate);
  Result<std::optional<ClassModel>> activeModel();
  Result<std::vector<ClassModel>> listModels();
  Status activateModel(int version);
  // The active model parsed, if there is one (cached by version). Errors:
  // the stored parameters do not parse (kCorrupt naming the version).
  Result<std::optional<ActiveModel>> activeTerrainModel();
  // Checks that `params_json` parses as a model (parseTerrainModel), stores
  // it as the next version and makes it active. Errors as parseTerrainModel.
  Result<ClassModel> addTerrainModel(const std::string& params_json, const std::string& note);

  // ---- Classification ------------------------------------------------------

  // Re-labels every submap with the active model from its current
  // statistics (in W at its current pose), in transactions of a few hundred
  // submaps; a submap whose class, probabilities and model version are
  // already those is left alone (no version bump). Errors: no active model
  // (kNotFound, "model"), storage failures.
  Result<RelabelReport> relabelSubmaps(const CheckProgress& progress = {});

  // The class of every ground cell of the query's box (class_map.hpp): each
  // submap meeting the box is decoded and measured at its current pose
  // (measurements cached per submap version and grid), the per-cell rule
  // (terrain/cell_rule.hpp) picks the submap that speaks for a cell, and the
  // active model's cell classifier labels it. Without an active model, or
  // with one that has no cell classifier, a cell takes its winning submap's
  // own class (map.labelled_by_cells false; the cell size is then
  // CellGridParams' default unless given), so per-class areas still count
  // each cell once. Errors: a box missing or bad, cell_m out of range
  // (kInvalid "cell_m"), more than max_cells cells or max_submaps submaps
  // (kInvalid "bbox"), a corrupt mesh.
  Result<ClassMapAnswer> classMap(const ClassMapQuery& query);

  // ---- Traversability (issue 23) -----------------------------------------

  // Every named rover profile, by name; "default" ships with the atlas.
  Result<std::vector<NamedProfile>> profiles();
  // The profile named `name`. Errors: kInvalid "profile" for a malformed name
  // (traverse::validateProfileName), kNotFound "profile" for one not stored.
  Result<NamedProfile> profile(std::string_view name);
  // Makes or replaces the profile `name` (its version one more than
  // before) and returns it as stored. Costs are cached by a profile's
  // values, so the next cost map, route or check sees the edit. Errors:
  // kInvalid "profile" for a malformed name, kInvalid "profile.<field>" for a
  // value out of validateProfile's ranges; nothing is written then.
  Result<NamedProfile> setProfile(std::string_view name, const traverse::RoverProfile& profile);
  // Deletes the profile `name` and returns it as it was; the costs cached
  // for its values go too unless another stored profile has the same ones.
  // Errors: kInvalid "profile" for a malformed name, kNotFound "profile" for
  // one not stored, kConflict "profile" for the shipped "default" (what a
  // request naming no profile uses); nothing is changed then.
  Result<NamedProfile> deleteProfile(std::string_view name);
  // How many per-submap cost grids the atlas holds cached (for tests).
  std::size_t cachedCostGrids();

  // The merged cost map of the query's box for its profile: each submap
  // meeting the box gives its height grid (height_grid.hpp: of its decoded
  // mesh at its current pose, stored at ingest, pose edit and compaction
  // (schema/0012) and cached in memory by submap version) and its costs (cached by submap version
  // and profile); the per-cell rule merges them; with dem_fallback, cells left unknown take the
  // DEM's slope. Errors: a box bad (kInvalid "bbox"), more than max_cells cells or max_submaps
  // submaps (kTooLarge "bbox"), the profile's (kInvalid "profile.<field>"), a corrupt mesh.
  Result<CostMapAnswer> costMap(const CostMapQuery& query);

  // The cheapest route between the request's ends (traverse/route.hpp) on
  // the cost map around them. Errors: those of planRoute ("route.outside"
  // also when an end lies off every submap and the DEM), and costMap's.
  Result<RouteAnswer> route(const RouteQuery& query);

  // checkRoute (traverse/route.hpp) of a polyline or corridor on the cost
  // map of its box grown by the footprint. Errors: those of checkRoute and
  // costMap.
  Result<traverse::RouteCheck> checkRoute(const std::vector<Eigen::Vector2d>& polyline_w,
                                          double half_width_m,
                                          const traverse::RoverProfile& profile,
                                          const traverse::UnknownGround& unknown,
                                          double cost_weight = 4.0, bool dem_fallback = true);

  // ---- The whole atlas -----------------------------------------------------

  Result<AtlasSummary> summary();
  // PRAGMA integrity_check, the R*Tree against the submap boxes (both ways),
  // every blob's checksum and decode (and its counts), every kept raw scan's
  // payload hash, every DEM tile's checksum (and the grid they make), and
  // queue consistency (done scans have submaps); warns of
  // one-way-only submaps (CheckReport::warnings).
  Result<CheckReport> check(const CheckProgress& progress = {});

  struct Impl;

 private:
  // Storage's own code beyond this class (compaction, reports) reaches
  // Impl through it; it is defined only in storage/src.
  friend struct AtlasAccess;
  explicit Atlas(std::unique_ptr<Impl> impl);
  // A submap's height grid for costMap (traversability.cpp).
  Result<std::shared_ptr<const traverse::HeightGrid>> loadHeights(const SubmapRecord& submap);
  // Forgets the cached costs of every submap for these profile values.
  void dropCachedCosts(const traverse::RoverProfile& profile);
  std::unique_ptr<Impl> impl_;
};

}  // namespace ta::storage
