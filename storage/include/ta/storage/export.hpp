#pragma once
// What the atlas hands to export tools: submaps as one mesh in the site
// frame W (merged, optionally clipped; meshing/merge.hpp), that mesh as GLB,
// and a fused DEM of a region. Formats that need third-party libraries
// (GeoTIFF through GDAL) are written by the tools; everything here is plain
// values.
//
// Fused DEM rule: the height of a cell is the terrain at its centre
//   1. from the submap that samples that spot most finely: of the submaps
//      whose mesh (at its current pose) covers the centre, the one the
//      per-cell rule picks (terrain/cell_rule.hpp: the smallest mean edge
//      length of its triangles over the centre, ties to the newest); within
//      a submap the highest surface (a vertical ray from above, so a tunnel
//      gives its roof);
//   2. else from the coarse DEM (dem.hpp sampleDem: bilinear);
//   3. else nodata (NaN).
// "Finest wins" rather than "newest wins": a scan's triangles grow with
// range, so the one taken nearest a spot carries its detail best, whenever
// it was taken. Atlas::elevationAt and the class map apply the same rule, so
// the fused DEM's height at a cell centre is elevationAt's there.

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "ta/core/dem_grid.hpp"
#include "ta/core/result.hpp"
#include "ta/storage/atlas.hpp"
#include "ta/storage/glb.hpp"
#include "ta/storage/records.hpp"
#include "ta/terrain/merge.hpp"

namespace ta::storage {

// Called with the units done so far and the total (submaps, or rows).
using ExportProgress = std::function<void(std::size_t done, std::size_t total)>;

// Every submap that `query` selects (its box and filters), all pages:
// query.limit and query.after are ignored. Errors: those of querySubmaps.
Result<std::vector<SubmapRecord>> allSubmaps(Atlas& atlas, RegionQuery query);

struct MeshExport {
  terrain::MergedMesh mesh;  // W (or S for a submap asked in its sensor frame)
  terrain::MeshFrame frame = terrain::MeshFrame::kSite;
  std::vector<SubmapRecord> submaps;  // the parts, in mesh order
  // The largest Draco quantization bound of the parts' stored meshes: how far
  // their vertices may already be from the meshes as built.
  double quantization_error_m = 0;
  // The levels of detail served (Atlas::submapLevelDraco), the largest over
  // the parts: their promise, and their guaranteed two-sided error
  // (SubmapLevel::measuredErrorM). A part's own mesh counts as its level.
  double level_max_error_m = 0;
  double level_error_m = 0;
};

// One submap's mesh in W at its current pose (kSite) or in S (kSensor), with
// class and slope per triangle; with max_error_m, the coarsest level of
// detail within it (Atlas::submapLevelDraco), else its own mesh. Errors:
// kNotFound ("submap N"), kCorrupt naming the submap, max_error_m not
// finite and positive (kInvalid "max_error_m").
Result<MeshExport> exportSubmapMesh(Atlas& atlas, SubmapId id, terrain::MeshFrame frame,
                                    std::optional<double> max_error_m = std::nullopt);

// The submaps `query` selects, each mapped into W by its current pose,
// merged into one mesh (parts in id order); with `clip`, cut to query.box
// (clipToBox), and submaps left with no triangle are dropped from
// `submaps`. Errors: kInvalid ("bbox") for clip without a box; kNotFound
// ("region") when nothing is selected or clipping leaves no triangle;
// kCorrupt naming the submap; kTooLarge ("region") past 2^31 corners.
Result<MeshExport> exportRegionMesh(Atlas& atlas, const RegionQuery& query, bool clip,
                                    const ExportProgress& progress = {});

// The merge behind exportRegionMesh, for a caller that listed the submaps
// itself (GET /v1/region/mesh keys its ETag by the listed versions, then
// merges exactly those): `records` at their poses as given, each cut to
// `clip_box` when set; with max_error_m, each submap's coarsest level of
// detail within it (exportSubmapMesh). Errors: as exportRegionMesh's.
Result<MeshExport> mergeRegionMesh(Atlas& atlas, const std::vector<SubmapRecord>& records,
                                   const std::optional<Box3>& clip_box,
                                   const ExportProgress& progress = {},
                                   std::optional<double> max_error_m = std::nullopt);

// The merged mesh as GLB (glb.hpp) with per-vertex "_CLASS" (0 flat,
// 1 hill, 2 obstacles, -1 unclassified) and "_SLOPE_DEG" (vertexSlopeDeg).
// A site-frame mesh is written relative to a local origin (the centre of its
// box, rounded to the metre) that the node matrix adds back, so float
// vertices keep their precision far from W's origin; a sensor-frame one as
// is. With Draco, positions are quantized within max_quantization_error_m.
// Errors: those of encodeGlb.
Result<GlbEncoding> encodeExportGlb(const MeshExport& mesh, bool draco,
                                    double max_quantization_error_m);

// The files an export mesh is written as, by `atlas export` and by
// GET /v1/submaps/{id}/mesh alike.
enum class ExportFormat { kGlb, kGlbPlain, kPly, kObj };

// `mesh` as a file of `format`: GLB (encodeExportGlb, with Draco for kGlb)
// re-quantized within the parts' own stored bound (mesh.quantization_error_m,
// 1 mm when it is 0), so a GLB vertex is within twice that bound of the mesh
// as built; PLY (terrain::writeMergedPly) or OBJ (terrain::writeMergedObj),
// with `comments` as their header comments. Errors: those of encodeExportGlb.
Result<std::string> encodeExportMesh(const MeshExport& mesh, ExportFormat format,
                                     const std::vector<std::string>& comments);

// A fused DEM request: the grid covers [min_x, max_x] x [min_y, max_y] of W
// with square cells of cell_m, from (min_x, min_y); the column and row counts
// are rounded up, so the grid may reach past max_x / max_y by under a cell.
struct FusedDemRequest {
  double min_x_m = 0, min_y_m = 0, max_x_m = 0, max_y_m = 0;
  double cell_m = 0.05;
};

enum class CellSource : std::uint8_t { kNodata = 0, kDem = 1, kSubmap = 2 };

struct FusedDem {
  DemGrid grid;                    // heights_m NaN where nodata
  std::vector<CellSource> source;  // per cell, as heights_m
  std::size_t cells_from_submaps = 0, cells_from_dem = 0, cells_nodata = 0;
  std::size_t submaps_used = 0;  // submaps that gave at least one cell
};

// The fused DEM of a region (rule above). Errors: kInvalid at "bbox"
// (non-finite or inverted) or "cell_m" (not finite, under kMinDemCellM);
// kTooLarge ("cell_m") past kMaxDemCells cells; kCorrupt naming a submap.
Result<FusedDem> fuseDem(Atlas& atlas, const FusedDemRequest& request,
                         const ExportProgress& progress = {});

}  // namespace ta::storage
