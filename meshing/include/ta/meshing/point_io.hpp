#pragma once
// Point-cloud file formats: PLY (ascii, binary little- and big-endian), XYZ/CSV
// text, and the layout of the Canadian Space Agency's Mars emulation terrain
// dataset (a `.xyz` point file in the sensor frame plus a `.gt` file holding
// the 4x4 sensor pose T_WS).
//
// Readers never trust a count in the input: an element count is checked
// against the bytes that remain before anything is allocated. Every error
// names where it happened ("ply: byte 212", "xyz: line 17") and what is wrong.

#include <filesystem>
#include <string>
#include <string_view>

#include "ta/meshing/result.hpp"
#include "ta/meshing/scan.hpp"

namespace ta {

enum class PlyEncoding { kAscii, kBinaryLittleEndian, kBinaryBigEndian };

// Reads the `vertex` element of a PLY file: x, y, z as float or double (any
// PLY scalar type is accepted), `intensity` kept when present (any scalar
// type, stored as float), other vertex properties and other elements skipped.
Result<PointCloud> readPly(std::string_view bytes);

// Writes x, y, z as float (and intensity as float when the cloud has it).
std::string writePly(const PointCloud& cloud, PlyEncoding encoding);

// Reads text with one point per line: x y z [intensity], separated by
// whitespace or commas; `#` starts a comment; blank lines are skipped. A first
// line that is a header of names ("x,y,z") is skipped too. Extra columns past
// the fourth are ignored.
Result<PointCloud> readXyz(std::string_view text);

// Writes "x y z[ intensity]\n" per point with round-trip precision.
std::string writeXyz(const PointCloud& cloud);

// Reads a CSA dataset `.gt` file: a 4x4 homogeneous matrix T_WS (16 numbers,
// row-major, whitespace or commas). The rotation must be orthonormal (1e-4)
// and the last row 0 0 0 1.
Result<Pose> readCsaPose(std::string_view text);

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

}  // namespace ta
