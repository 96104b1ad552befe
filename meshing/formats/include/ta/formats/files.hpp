#pragma once
// Point files on disk: the format a file name says, whole-file reads with a
// size cap, and atomic writes.

#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>

#include "ta/core/result.hpp"
#include "ta/core/scan.hpp"

namespace ta::formats {

enum class PointFormat { kPly, kXyz };

// Picks a format from a file name: .ply -> PLY; .xyz, .csv, .txt -> XYZ.
Result<PointFormat> pointFormatFromPath(const std::filesystem::path& path);

// Reads a whole file into memory; refuses files above `max_bytes`.
Result<std::string> readFileBytes(const std::filesystem::path& path,
                                  std::uintmax_t max_bytes = std::uintmax_t{4} << 30);

// Reads a point file in the format its name says.
Result<PointCloud> readPointFile(const std::filesystem::path& path);

// Writes bytes to `path` atomically (temporary file + rename).
Status writeFileBytes(const std::filesystem::path& path, std::string_view bytes);

}  // namespace ta::formats
