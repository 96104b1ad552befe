#pragma once
// Stored height grids (schema/0012): each submap's traverse::HeightGrid,
// packed, checksummed and kept in the transaction of every change of its
// mesh or pose. Private to storage.

#include <optional>
#include <string>
#include <string_view>

#include "database.hpp"
#include "ta/core/ids.hpp"
#include "ta/core/mesh.hpp"
#include "ta/core/pose.hpp"
#include "ta/traverse/height_grid.hpp"

namespace ta::storage {

// A height grid in its stored form: the window, the seen cells and the zstd
// of the three float arrays as byte planes (schema/0012's heights_zstd).
struct PackedHeights {
  traverse::GridWindow window;
  std::size_t seen_cells = 0;
  std::string zstd;
};

// The height grid of a decoded mesh (in S) at T_WS, packed: what every
// writer stores. Errors: rasterizeHeights's (a mesh too large for a grid),
// and zstd's (kInternal).
Result<PackedHeights> packedHeightsOf(const Mesh& decoded_s, const Pose& T_WS);

// Replaces submap id's row with `packed`.
Status writeHeights(Database& db, SubmapId id, const PackedHeights& packed);

// packedHeightsOf, or none for a mesh whose grid would pass
// kMaxHeightGridCells (a tool's mesh, not a LIDAR's): such a submap keeps no
// grid, and a cost map rasterizes it itself (and refuses it as too large).
Result<std::optional<PackedHeights>> heightsOrNone(const Mesh& decoded_s, const Pose& T_WS);

// Replaces submap id's row with `packed`, or deletes it for none.
Status replaceHeights(Database& db, SubmapId id, const std::optional<PackedHeights>& packed);

// Submap id's stored grid and the submap's version in the same snapshot;
// nullopt without a row. Errors: kCorrupt naming the submap when the blob
// fails its checksum or does not unpack to the row's window.
struct StoredHeights {
  traverse::HeightGrid grid;
  std::int64_t submap_version = 0;
};
Result<std::optional<StoredHeights>> readHeights(Database& db, SubmapId id);

// Whether two grids hold the same window and the same values, bit for bit.
bool sameHeights(const traverse::HeightGrid& a, const traverse::HeightGrid& b);

// Gives every submap without a row its height grid, from its decoded mesh at
// its pose, in batches that each commit (an interrupted fill resumes at the
// next open). A submap whose row or mesh fails its checksum is left without
// one (`atlas check` names it). Called by Atlas::open for writing.
Status fillHeights(Database& db);

}  // namespace ta::storage
