#pragma once
// What the atlas stores, as plain values: scans in the ingest queue, submaps,
// graph edges, the site anchor, API tokens and classification models. One
// spelling across these fields and the SQL columns of schema/*.sql.

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "ta/core/ids.hpp"
#include "ta/core/mesh.hpp"
#include "ta/core/pose.hpp"
#include "ta/core/scan.hpp"
#include "ta/geo/site.hpp"
#include "ta/meshing/statistics.hpp"

namespace ta::storage {

using Sha256Digest = std::array<std::uint8_t, 32>;

enum class ScanStatus { kQueued, kProcessing, kDone, kFailed };
const char* scanStatusName(ScanStatus status);  // "queued", "processing", ...

// A scan as the queue knows it (without its points).
struct ScanRecord {
  ScanId scan_id;
  std::string rover_id;
  std::int64_t captured_at_ms = 0;
  std::int64_t received_at_ms = 0;
  std::int64_t updated_at_ms = 0;
  std::size_t point_count = 0;
  bool points_kept = true;  // false once retention dropped the raw points
  Sha256Digest payload_sha256{};
  ScanStatus status = ScanStatus::kQueued;
  std::string error;               // why it failed, when it did
  int attempts = 0;                // times a worker claimed it
  std::optional<SubmapId> submap;  // when done (and not deleted since)
};

// A page of the scan queue's records, in the order they were received:
// those of `status` and `rover_id` when given, after the cursor `after` (0
// for the first page; a page's next_after for the next), at most `limit`.
struct ScanQuery {
  std::optional<ScanStatus> status;
  std::optional<std::string> rover_id;
  std::int64_t after = 0;
  std::size_t limit = 100;
};
inline constexpr std::size_t kMaxScanPageLimit = 1000;

struct ScanPage {
  std::vector<ScanRecord> scans;
  std::optional<std::int64_t> next_after;  // the cursor of the next page, if there is one
};

// An axis-aligned box in the site frame W, metres. A 2D query box has
// z = -inf..+inf.
struct Box3 {
  Eigen::Vector3d min_m = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d max_m = Eigen::Vector3d::Constant(-std::numeric_limits<double>::infinity());

  static Box3 of2d(double min_x, double min_y, double max_x, double max_y);
  // A submap's box: the vertices of mesh_s (sensor frame S) taken to the site
  // frame W by T_WS, each coordinate in double. What the submaps row, its
  // R*Tree entry and `atlas check` hold; empty() for a mesh without vertices.
  static Box3 ofMesh(const Mesh& mesh_s, const Pose& T_WS);
  bool empty() const { return (min_m.array() > max_m.array()).any(); }
  bool intersects(const Box3& other) const;
  void extend(const Eigen::Vector3d& p);
};

struct SubmapCounts {
  std::size_t input_points = 0;     // points in the raw scan
  std::size_t retained_points = 0;  // vertices of the full-resolution mesh
  std::size_t vertices_full = 0;
  std::size_t triangles_full = 0;
  std::size_t vertices = 0;  // of the stored mesh
  std::size_t triangles = 0;
};

struct SubmapClass {
  TerrainClass terrain_class = TerrainClass::kFlat;
  std::array<double, kTerrainClassCount> probability{};  // flat, hill, obstacles
  int model_version = 0;
};

// A submap without its mesh blob.
struct SubmapRecord {
  SubmapId id;
  ScanId scan_id;
  std::string rover_id;
  std::int64_t captured_at_ms = 0;
  Pose T_WS;
  SensorInfo sensor;
  Box3 box_w;                       // of the mesh in W at the current pose
  std::size_t mesh_bytes = 0;       // size of the Draco blob
  int position_bits = 0;            // Draco position quantization
  double quantization_error_m = 0;  // bound on how far quantization moved a vertex
  SubmapCounts counts;
  double target_ratio = 0;  // decimation asked for
  double max_error_m = 0;
  double achieved_ratio = 0;
  // The bound both ways (DESIGN.md, "Decimation semantics"), on the decoded
  // stored mesh. point_error_m, direction (a): the largest distance of a
  // retained point to it (exact; after a mesh-only compaction a proven upper
  // bound). surface_error_m, direction (b): a proven upper bound of the
  // distance from any point of its surface to the full-resolution surface,
  // quantization included; absent when never proven ("one-way only": stored
  // before schema 0006, or meshed without the proof). measured_error_m is
  // their maximum, or point_error_m while surface_error_m is unknown.
  double measured_error_m = 0;
  double point_error_m = 0;
  std::optional<double> surface_error_m;
  meshing::ScanStatistics statistics;  // in W at the current pose
  std::optional<SubmapClass> classification;
  std::int64_t version = 1;  // bumped on every change (ETag)
  std::int64_t created_at_ms = 0;
  std::int64_t updated_at_ms = 0;
  std::string software;  // provenance: the program that built it
};

// A submap's measured_error_m from its two directions (SubmapRecord).
inline double combinedError(double point_error_m, std::optional<double> surface_error_m) {
  return surface_error_m ? std::max(point_error_m, *surface_error_m) : point_error_m;
}

// What a submap is, as caches and ETags key it, without the rest of its
// record: ids may be reused after a delete, so the creation time too.
struct SubmapVersion {
  SubmapId id;
  std::int64_t version = 1;
  std::int64_t created_at_ms = 0;
  Box3 box_w;
};

// One level of detail of a submap (schema/0010, Atlas::submapLevels): its
// own mesh (coarse false: max_error_m and the errors are the record's) or a
// coarser one, both directions of the bound on the decoded level against
// the full-resolution scan, Draco quantization included.
struct SubmapLevel {
  bool coarse = false;
  double max_error_m = 0;                 // the level's promise, metres
  double point_error_m = 0;               // direction (a), SubmapRecord's sense
  std::optional<double> surface_error_m;  // direction (b); absent only for a one-way submap's own
  std::size_t vertices = 0, triangles = 0, mesh_bytes = 0;
  int position_bits = 0;
  double quantization_error_m = 0;
  // The guaranteed two-sided error: what a reader may rely on, and what
  // levels are chosen by (the larger direction; point_error_m alone while
  // surface_error_m is unknown).
  double measuredErrorM() const { return combinedError(point_error_m, surface_error_m); }
};

// Of `levels` (finest first, as Atlas::submapLevels gives them), the index
// of the coarsest whose measuredErrorM() is at most max_error_m; 0 (the
// submap's own mesh) when none is, a request finer than it included.
// Precondition: levels is not empty.
std::size_t coarsestLevelWithin(const std::vector<SubmapLevel>& levels, double max_error_m);

// Submaps whose W box meets `box` (all when absent) and that pass every
// filter given, in ascending id order, at most `limit`, after the cursor.
struct RegionQuery {
  std::optional<Box3> box;
  std::optional<TerrainClass> terrain_class;
  std::optional<std::string> rover_id;
  std::optional<std::int64_t> captured_from_ms;  // inclusive
  std::optional<std::int64_t> captured_to_ms;    // exclusive
  std::size_t limit = 100;                       // 1..kMaxRegionLimit
  std::optional<SubmapId> after;                 // the cursor: ids greater than this
};
inline constexpr std::size_t kMaxRegionLimit = 10000;

struct SubmapPage {
  std::vector<SubmapRecord> submaps;
  std::optional<SubmapId> next_after;  // the cursor of the next page, if there is one
};

// What names one state of a submap record, as the database holds it: any
// change to the record bumps its version and updated_at_ms, and an id that
// comes back after a delete has another updated_at_ms. A cache of anything
// made from a record alone may be keyed by it.
struct SubmapKey {
  SubmapId id;
  std::int64_t version = 0;
  std::int64_t updated_at_ms = 0;
  bool operator==(const SubmapKey&) const = default;
};

struct SubmapKeyPage {
  std::vector<SubmapKey> submaps;
  std::optional<SubmapId> next_after;  // as SubmapPage's
};

// An edge of the atlas graph: T_from_to maps points in the `to` submap's
// sensor frame into the `from` submap's (its covariance in the pose).
struct GraphEdge {
  std::int64_t id = 0;  // assigned by the atlas
  SubmapId from;
  SubmapId to;
  Pose T_from_to;
  std::string source;  // "icp", "visual-odometry", "operator"...
  std::int64_t created_at_ms = 0;
};

// Where the site frame W sits on its body (geo/site.hpp, which checks it
// and makes its CRS), so every output can be georeferenced.
using geo::SiteAnchor;

enum class Role { kRover, kOperator, kAdmin };
const char* roleName(Role role);
Result<Role> parseRole(const std::string& name, const std::string& where);

struct ApiToken {
  std::int64_t id = 0;
  std::string name;
  Role role = Role::kOperator;
  Sha256Digest token_sha256{};
  std::int64_t created_at_ms = 0;
  std::optional<std::int64_t> revoked_at_ms;
};

struct ClassModel {
  int version = 0;     // assigned by the atlas: 1, 2, ...
  std::string params;  // JSON
  std::int64_t created_at_ms = 0;
  bool active = false;
  std::string note;
};

struct DemInfo {
  double x0_m = 0, y0_m = 0, cell_m = 0;
  std::size_t ncols = 0, nrows = 0;
  std::string source;
  std::int64_t imported_at_ms = 0;
};

// Where an elevation answer came from.
enum class ElevationSource { kSubmap, kDem, kUnknown };
const char* elevationSourceName(ElevationSource source);

struct Elevation {
  ElevationSource source = ElevationSource::kUnknown;
  double z_m = 0;                  // meaningful unless kUnknown
  std::optional<SubmapId> submap;  // when source is kSubmap
};

struct AtlasSummary {
  std::size_t submaps = 0;
  std::size_t scans_queued = 0, scans_processing = 0, scans_done = 0, scans_failed = 0;
  Box3 extent_w;  // union of the submap boxes
  // The latest change to any submap (made, re-posed, re-labelled, compacted);
  // none without submaps. Lets a client poll for changes cheaply.
  std::optional<std::int64_t> updated_at_ms;
  std::array<std::size_t, kTerrainClassCount> class_counts{};  // classified submaps per class
  std::size_t unclassified = 0;
  std::optional<DemInfo> dem;
};

}  // namespace ta::storage
