#pragma once
// XYZ/CSV point text, and the pose file of the Canadian Space Agency's Mars
// emulation terrain dataset (a `.xyz` point file in the sensor frame beside a
// `.gt` file holding the 4x4 sensor pose T_WS).
//
// Every error names the line it happened on ("xyz: line 17") and what is
// wrong.

#include <string>
#include <string_view>

#include "ta/core/pose.hpp"
#include "ta/core/result.hpp"
#include "ta/core/scan.hpp"

namespace ta::formats {

// Reads text with one point per line: x y z [intensity], separated by
// whitespace or commas; `#` starts a comment; blank lines are skipped. A first
// line that is a header of names ("x,y,z") is skipped too. Extra columns past
// the fourth are ignored.
Result<PointCloud> readXyz(std::string_view text);

// Writes "x y z[ intensity]\n" per point with round-trip precision.
std::string writeXyz(const PointCloud& cloud);

// Reads a CSA dataset `.gt` file: a 4x4 homogeneous matrix T_WS (16 numbers,
// row-major, whitespace or commas). The rotation must be orthonormal (1e-4),
// the last row 0 0 0 1 and the translation within the site's bound
// (kMaxSiteCoordM, ta/core/bounds.hpp).
Result<Pose> readCsaPose(std::string_view text);

}  // namespace ta::formats
