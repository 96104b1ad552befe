#pragma once
// Compaction of an atlas (`atlas compact`): what to change is planned from
// one snapshot, then carried out one item per transaction, so a kill at any
// moment leaves a valid atlas in which every submap is either as it was or
// wholly rewritten. In this order:
//
// 1. Supersede (opt in). A submap is superseded, and deleted with its index
//    entry and graph edges (its scan row stays), when a submap of the same
//    rover captured strictly later covers the same place: their site-frame
//    xy boxes overlap with intersection over union >= supersede_iou (0.9 by
//    default). "Strictly later" makes the relation acyclic, so of any group
//    of scans of one place the newest always survives.
// 2. Re-decimate submaps stored (created_at_ms) before now - older_than to
//    target_ratio, under the submap's own max_error_m, when target_ratio is
//    higher than the ratio the submap was built with:
//    - from the raw scan when the atlas still holds it: the pipeline again
//      (default crop, shadow and statistics parameters, as `atlas ingest`),
//      Draco-encoded, decoded and measured exactly against every retained
//      point, as storeSubmap does, and direction (b) proven and enforced
//      by meshScan (MeshingParams::prove_surface): both directions anew
//      (point_error_m, surface_error_m), so this also fixes a one-way-only
//      submap;
//    - else from the stored mesh. The original points are gone; what is
//      known is that each was within e = measured_error_m of the stored
//      surface A. The new surface B is accepted only if a proven upper bound
//      d on the distance from every point of A (its triangles, not only its
//      vertices: boundSurfaceDistance in ta/meshing/surface_distance.hpp)
//      to the decoded B has e + d <= max_error_m; then every original point
//      is within e + d of B (triangle inequality), and e + d is stored as
//      the submap's new point_error_m, so the budget left shrinks with
//      every mesh-only compaction and a later one sees it. Direction (b)
//      the same way round: proveSurfaceBound (ta/meshing/surface_proof.hpp)
//      of the new mesh before Draco against the stored one (with the
//      points splits added, below), plus B's quantization error, gives
//      d', and s + d' <= max_error_m, s the stored surface_error_m, becomes
//      the new surface_error_m; measured_error_m is the larger of the two.
//      The decimation holds d' as meshScan holds direction (b): the collapse
//      loop's check, then enforceSurface (ta/meshing/pipeline.hpp), which
//      keeps the stored vertices under an unproven triangle and decimates
//      again, with the stored mesh as the reference.
//      A submap whose surface_error_m is unknown ("one-way only") has no s:
//      it is skipped, the reason naming it, unless its raw scan is kept. Decimating the
//      stored mesh keeps its vertices within 60 % of the budget
//      b = max_error_m - e (less the Draco share), but between them the
//      stored surface can end farther away (where edges of the two meshes
//      cross over rough ground); the points of A the proof finds farther
//      than 0.3 b are added to the decimation's input (splitting the stored
//      triangle they lie in, which leaves A as it is) and it runs again, up
//      to 10 rounds. A submap still unproven then, or with less than
//      min_budget_m left, is skipped with the reason. In practice this needs
//      budget: a submap built at 0.5 with its direction (b) figure refined
//      (`--surface-refine-rounds`; the proof alone reports about the bound)
//      goes to 0.75 this way, one built at 0.75 or more (12-14 mm of 15 mm spent)
//      mostly cannot go further (docs/BENCHMARKS.md).
//    A rewrite that would not have fewer vertices and fewer bytes is skipped
//    ("no gain": with little budget left, Draco's finer grid can cost more
//    than the vertices removed save).
//    Each rewrite is conditional on the submap's version seen when planning,
//    recomputes the statistics and box at the submap's current pose, bumps
//    its version and keeps its class (re-label with the active model after).
//    Mesh-only rewrites keep effective_range_m and the full-resolution slope
//    histogram as built, as a pose update does.
//    Prove one-way submaps (opt in, prove_one_way): a submap whose
//    surface_error_m is unknown, whose raw scan is kept and which this run
//    neither deletes nor re-decimates keeps its mesh and gets direction (b)
//    proven: its raw scan is meshed again as ingest did (default crop and
//    shadow parameters, the submap's own target and bound, the default
//    quantization share, no proof), which is the stored mesh exactly when
//    it encodes to the stored bytes; that mesh is proven against its
//    full-resolution one, plus the stored quantization error, and becomes
//    surface_error_m, the larger of the two directions measured_error_m,
//    and the version is bumped. Skipped with the reason when the pipeline
//    refuses the raw scan or does not give the stored bytes back (other
//    parameters or software at ingest).
// 3. Drop the raw points of done scans received (received_at_ms) before
//    now - raw_retention; queued, processing and failed scans keep theirs.
// 4. Rebuild the R*Tree if it disagrees with the submap boxes (missing,
//    orphan or misplaced entries), in one transaction.
// 5. VACUUM and truncate the WAL, so the file shrinks by what was freed
//    (SQLite writes the new copy through the WAL first: it needs free disk
//    space about the size of the compacted atlas).
//
// A dry run plans and computes everything (the new meshes included, so the
// bytes saved are what a real run would save) and writes nothing: it may be
// given an atlas opened read-only.

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "ta/core/result.hpp"
#include "ta/storage/atlas.hpp"

namespace ta::storage {

struct CompactParams {
  std::int64_t now_ms = 0;  // the clock ages are measured on (0: the system clock)
  std::optional<std::int64_t>
      older_than_ms;  // re-decimate submaps stored this long ago or earlier; none: no re-decimation
  double target_ratio = 0.95;       // [0, 1)
  double quantization_share = 0.1;  // (0, 0.5] of the error budget left to Draco, as ingest
  double min_budget_m = 0.001;  // mesh-only re-decimation needs this much of max_error_m unspent
  std::optional<std::int64_t>
      raw_retention_ms;  // drop raw points older than this; none: keep them all
  bool supersede = false;
  double supersede_iou = 0.9;  // (0, 1]
  bool prove_one_way = false;  // prove direction (b) of one-way submaps from their raw scans
  bool vacuum = true;
  bool dry_run = false;
};

// Ranges; errors name the field ("older_than_ms", "target_ratio", ...).
Status validateCompactParams(const CompactParams& params);

enum class CompactAction {
  kSupersede,
  kRedecimateRaw,
  kRedecimateMesh,
  kProveSurface,
  kDropRaw,
  kRebuildIndex,
  kVacuum
};
// "supersede", "redecimate-raw", "redecimate-mesh", "prove-surface", ...
const char* compactActionName(CompactAction action);

// One change, planned or done.
struct CompactItem {
  CompactAction action = CompactAction::kVacuum;
  std::optional<SubmapId> submap;
  std::optional<ScanId> scan_id;
  std::string detail;             // why, or what came of it
  std::int64_t bytes_before = 0;  // mesh blob / raw points / file bytes, before
  std::int64_t bytes_after = 0;   // after (for a skipped item: as before)
  bool skipped = false;           // planned but not done (reason in detail)
  // Re-decimation: vertices before and after, new ratio and error.
  std::size_t vertices_before = 0, vertices_after = 0;
  double achieved_ratio = 0, measured_error_m = 0;
  double point_error_m = 0;               // the two directions of measured_error_m
  std::optional<double> surface_error_m;  // (SubmapRecord)
};

struct CompactSummary {
  std::vector<CompactItem> items;
  std::int64_t file_bytes_before = 0;  // the atlas file plus its WAL
  std::int64_t file_bytes_after =
      0;                         // after VACUUM (dry run: an estimate, before minus what is saved)
  std::int64_t bytes_saved = 0;  // blobs shrunk or dropped, plus free pages reclaimed
  bool index_rebuilt = false;
};

// Called once before the first item (finished null, done 0) and after each
// item is finished, committed unless a dry run (done counts it).
using CompactProgress =
    std::function<void(std::size_t done, std::size_t total, const CompactItem* finished)>;

// Plans and, unless params.dry_run, carries out a compaction (see the file
// comment). A failure of one submap's re-decimation (its bound not provable,
// its pipeline refusing the raw scan, a concurrent change) skips that submap
// with the reason; storage errors (busy, I/O, corrupt blob) stop the run and
// are returned, everything committed before them staying committed.
// Errors: invalid params; kUnsupported for a real run on a read-only atlas.
Result<CompactSummary> compactAtlas(Atlas& atlas, const CompactParams& params,
                                    const CompactProgress& progress = {});

}  // namespace ta::storage
