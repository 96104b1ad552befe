#pragma once
// Levels of detail of submaps (schema/0010): encoding, writing and reading
// them. Private to storage; the public calls are Atlas::submapLevels,
// submapLevelDraco, submapLevelMesh, levelMaxErrors and setLevelMaxErrors.

#include <string>
#include <vector>

#include "database.hpp"
#include "draco_codec.hpp"
#include "ta/meshing/pipeline.hpp"
#include "ta/storage/records.hpp"

namespace ta::storage {

// A level ready to be written: its blob and both errors on the decoded
// level, each within max_error_m.
struct EncodedLevel {
  double max_error_m = 0;
  DracoEncoding encoding;
  std::size_t vertices = 0, triangles = 0;
  double point_error_m = 0, surface_error_m = 0;
};

// Draco-encodes each level with quantization_share of its max_error_m for
// quantization and keeps those whose both directions, on the decoded level,
// are proven within max_error_m: direction (b) is the level's proven figure
// plus the quantization error (decodedSurfaceError), direction (a) its exact
// pre-Draco figure plus the same (a decoded triangle's points are each
// within the quantization error of the encoded one's, so a point within d
// of the one is within d + q of the other), which spares measuring every
// retained point three times more. A level without a proof (the pipeline's
// prove_surface off), or that Draco cannot encode within its budget, is
// left out: the submap keeps the levels it can promise.
std::vector<EncodedLevel> encodeLevels(const std::vector<meshing::MeshLevel>& levels,
                                       double quantization_share);

// Replaces the levels of submap `id` by `levels`, in the caller's transaction.
Status writeLevels(Database& db, SubmapId id, const std::vector<EncodedLevel>& levels);
// Adds `levels` beside those submap `id` has (none of the same max_error_m).
Status addLevels(Database& db, SubmapId id, const std::vector<EncodedLevel>& levels);

// The coarse levels of submap `id` (coarse true), by max_error_m.
Result<std::vector<SubmapLevel>> readCoarseLevels(Database& db, SubmapId id);

// The level of `record` and its stored coarse levels: what submapLevels gives.
std::vector<SubmapLevel> levelsOf(const SubmapRecord& record, std::vector<SubmapLevel> coarse);

// The verified blob of the coarse level at max_error_m of submap `id`.
// Errors: kNotFound, kCorrupt ("submap N level E").
Result<std::string> loadLevelBlob(Database& db, SubmapId id, double max_error_m);

// "submap 17 level 0.2": where a level's errors are reported.
std::string levelWhere(SubmapId id, double max_error_m);

// The atlas_info value for a list of level promises, and back (kCorrupt at
// "atlas_info" for one that does not parse).
std::string formatLevelMaxErrors(const std::vector<double>& max_errors_m);
Result<std::vector<double>> parseLevelMaxErrors(const std::string& value);
// kInvalid ("level_max_errors_m") unless each is finite, in (0, 10] m and
// over the one before, and there are at most 8.
Status validateLevelMaxErrors(const std::vector<double>& max_errors_m);
// The atlas's setting, read through `db`.
Result<std::vector<double>> readLevelMaxErrors(Database& db);

}  // namespace ta::storage
