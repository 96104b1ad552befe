#pragma once
// Point files: which format a file holds (by its first bytes, then by its
// name), reading any of them into the sensor frame, whole-file reads with a
// size cap, and atomic writes.

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>

#include "ta/core/pose.hpp"
#include "ta/core/result.hpp"
#include "ta/core/scan.hpp"

namespace ta::formats {

// The point formats we know. LAZ and E57 are recognised only to be refused
// with a conversion to suggest (Debian 12 has no decoder for either).
enum class PointFormat { kPly, kXyz, kPcd, kLas, kLaz, kE57 };

// The name users know a format by ("PLY", "LAS", ...).
const char* pointFormatName(PointFormat format);

// Picks a format from a file name: .ply -> PLY; .xyz, .csv, .txt -> XYZ;
// .pcd -> PCD; .las -> LAS; .laz -> LAZ; .e57 -> E57.
Result<PointFormat> pointFormatFromPath(const std::filesystem::path& path);

// The format whose magic opens `bytes`: a "ply" line; a PCD header ("#"
// lines, then VERSION or FIELDS); "LASF" (LAZ when the point format id says
// compressed); "ASTM-E57". nullopt when none does (XYZ text has no magic).
std::optional<PointFormat> pointFormatFromMagic(std::string_view bytes);

// The format of a file's bytes: its magic when it has one, whatever the
// name; otherwise the name's, when that is a format without magic (XYZ).
// Errors (`where` = the path): kInvalid for a file named for a format with
// magic (scan.pcd) whose bytes do not open with it; kUnsupported for an
// unknown or missing extension.
Result<PointFormat> choosePointFormat(std::string_view bytes, const std::filesystem::path& path);

// The points of a file in the sensor frame, and the pose the file itself
// carries (PCD's VIEWPOINT), for a caller with no sidecar to say otherwise.
struct PointFile {
  PointFormat format = PointFormat::kPly;
  PointCloud cloud;
  std::optional<Pose> T_WS;
};

// Reads `bytes` as `format`. `T_WS` is the scan's pose when a sidecar (or a
// CSA .gt) gives one: LAS needs it, its points being in the site frame.
// Errors: the reader's, naming its line or byte ("pcd: line 4"); kInvalid
// ("las") for LAS without a pose; kUnsupported for LAZ and E57, naming a
// conversion.
Result<PointFile> readPoints(std::string_view bytes, PointFormat format,
                             const std::optional<Pose>& T_WS);

// What to tell a user with an E57 file: convert it, and how.
std::string e57ConversionHint();

// Reads a whole file into memory; refuses files above `max_bytes`.
Result<std::string> readFileBytes(const std::filesystem::path& path,
                                  std::uintmax_t max_bytes = std::uintmax_t{4} << 30);

// Reads a point file in the format its bytes say (choosePointFormat), with
// readPoints. Errors name the file ("scan.pcd: pcd: line 4").
Result<PointFile> readPointFile(const std::filesystem::path& path, const std::optional<Pose>& T_WS);

// readPointFile for files in the sensor frame with no pose of their own
// to report (the simulator's, a test's): the cloud alone.
Result<PointCloud> readPointFile(const std::filesystem::path& path);

// Writes bytes to `path` atomically (temporary file + rename).
Status writeFileBytes(const std::filesystem::path& path, std::string_view bytes);

}  // namespace ta::formats
